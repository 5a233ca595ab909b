//! The in-process backend: the task of `wmr_envs::task` stepped directly, no IPC.

use crate::backend::{Backend, Error, StepOut, STATE_COLUMNS};
use wmr_envs::controller::ControllerKind;
use wmr_envs::task::{space_spec, Action, PoseEnv, ResetOptions, TaskConfig};

/// K environments in this process.
pub struct Local {
    envs: Vec<PoseEnv>,
    /// Envs whose last reset was refused: they must be reset before the next step (as on a
    /// server).
    refused: Vec<bool>,
    spec: String,
    obs_dim: usize,
}

/// JSON of a reply, refusing non-finite numbers as the server does.
fn json<T: serde::Serialize>(what: &str, v: &T) -> Result<String, Error> {
    wmr_server::finite::to_vec(v)
        .map(|b| String::from_utf8(b).expect("JSON is UTF-8"))
        .map_err(|e| Error::Request(format!("cannot encode the {what}: {e}")))
}

impl Local {
    /// K envs of the task configured by `config_json` (unknown keys are rejected by name).
    pub fn new(num_envs: usize, config_json: &str) -> Result<Self, Error> {
        let cfg = TaskConfig::from_json(config_json).map_err(Error::Request)?;
        // the same spec the server serves, resolved config included
        let spec = json("spec", &space_spec(&cfg))?;
        let env = PoseEnv::new(cfg).map_err(|e| Error::Request(e.to_string()))?;
        let obs_dim = env.obs_dim();
        Ok(Self { envs: vec![env; num_envs], refused: vec![false; num_envs], spec, obs_dim })
    }
}

fn mode_action(mode: u8, a: [f32; 2], i: usize) -> Result<Action, Error> {
    match mode {
        0 => Ok(Action::Agent(a)),
        1 => Ok(Action::Baseline(ControllerKind::Pi)),
        2 => Ok(Action::Baseline(ControllerKind::Stc)),
        m => Err(Error::Request(format!("env {i}: unknown step mode {m} (0 agent, 1 PI, 2 STC)"))),
    }
}

impl Local {
    fn reset_envs(
        &mut self,
        indices: &[u32],
        seeds: &[u64],
        options: &[Option<String>],
        with_info: bool,
        obs: &mut [f32],
    ) -> Result<Vec<String>, Error> {
        let d = self.obs_dim;
        let mut infos = Vec::with_capacity(indices.len());
        for (j, &i) in indices.iter().enumerate() {
            let opts = ResetOptions::from_json(options[j].as_deref().unwrap_or("")).map_err(Error::Request)?;
            let env = &mut self.envs[i as usize];
            env.reset(seeds[j], &opts, &mut obs[j * d..(j + 1) * d]).map_err(|e| Error::Request(e.to_string()))?;
            if with_info {
                infos.push(json("reset info", &env.episode_info())?);
            }
        }
        Ok(infos)
    }
}

impl Backend for Local {
    fn num_envs(&self) -> usize {
        self.envs.len()
    }
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    fn spec_json(&self) -> String {
        self.spec.clone()
    }
    fn reset(
        &mut self,
        indices: &[u32],
        seeds: &[u64],
        options: &[Option<String>],
        with_info: bool,
        obs: &mut [f32],
    ) -> Result<Vec<String>, Error> {
        let r = self.reset_envs(indices, seeds, options, with_info, obs);
        for &i in indices {
            self.refused[i as usize] = r.is_err();
        }
        r
    }
    fn step(&mut self, actions: &[f32], modes: &[u8], out: StepOut<'_>) -> Result<(), Error> {
        if let Some(i) = self.refused.iter().position(|&r| r) {
            return Err(Error::Request(format!(
                "env {i} stepped after its last reset was refused; reset it (with valid options) first"
            )));
        }
        let d = self.obs_dim;
        for (i, env) in self.envs.iter_mut().enumerate() {
            let act = mode_action(modes[i], [actions[2 * i], actions[2 * i + 1]], i)?;
            let o =
                env.step(act, &mut out.obs[i * d..(i + 1) * d]).map_err(|e| Error::Request(format!("env {i}: {e}")))?;
            out.reward[i] = o.reward;
            out.terminated[i] = o.terminated;
            out.truncated[i] = o.truncated;
            out.success[i] = o.success;
            out.applied[2 * i] = o.applied[0];
            out.applied[2 * i + 1] = o.applied[1];
        }
        Ok(())
    }
    fn metrics(&mut self, indices: &[u32]) -> Result<String, Error> {
        let m: Vec<_> = indices.iter().map(|&i| self.envs[i as usize].episode_metrics()).collect();
        json("metrics", &m)
    }
    fn state(&mut self, out: &mut [f64]) -> Result<(), Error> {
        let c = STATE_COLUMNS.len();
        for (row, env) in out.chunks_exact_mut(c).zip(&mut self.envs) {
            match env.state_row() {
                Some(r) => row.copy_from_slice(&r),
                None => row.fill(f64::NAN),
            }
        }
        Ok(())
    }
    fn close(&mut self) {
        self.envs.clear();
    }
}
