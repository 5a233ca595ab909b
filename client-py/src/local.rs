//! The in-process backend: the task of `wmr_envs::task` stepped directly, no IPC.

use crate::backend::{Backend, Error, StepOut, STATE_COLUMNS};
use wmr_envs::controller::ControllerKind;
use wmr_envs::robot::virtual_point;
use wmr_envs::task::{space_spec, Action, PoseEnv, ResetOptions, TaskConfig};

/// K environments in this process.
pub struct Local {
    envs: Vec<PoseEnv>,
    spec: String,
    obs_dim: usize,
}

impl Local {
    /// K envs of the task configured by `config_json` (unknown keys are rejected by name).
    pub fn new(num_envs: usize, config_json: &str) -> Result<Self, Error> {
        let cfg = TaskConfig::from_json(config_json).map_err(Error::Request)?;
        let mut spec = serde_json::to_value(space_spec(&cfg)).expect("spec serialises");
        spec["config"] = serde_json::to_value(&cfg).expect("config serialises");
        let spec = spec.to_string();
        let env = PoseEnv::new(cfg).map_err(|e| Error::Request(e.to_string()))?;
        let obs_dim = env.obs_dim();
        Ok(Self { envs: vec![env; num_envs], spec, obs_dim })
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

/// Reset info of an episode: what the Python layer needs to render and to check the physics.
pub fn reset_info(env: &PoseEnv) -> String {
    let ep = env.episode().expect("reset");
    let p = ep.plant.pose;
    let g = ep.plan.goal;
    let d = ep.plant.disturbance.at(0.0);
    serde_json::json!({
        "start": [p.x, p.y, p.theta],
        "goal": [g.x, g.y, g.theta],
        "disturbance_at_start": d,
        "disturbance_constant": ep.plant.disturbance.is_constant(),
        "direction": ep.plan.direction.name(),
        "trajectory": ep.plan.trajectory.label(),
        "reference": ep.plan.mode.name(),
        "l": ep.plan.l,
        "tau": ep.plan.tau,
        "control_period": ep.dt,
        "episode_steps": ep.n,
    })
    .to_string()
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
        obs: &mut [f32],
    ) -> Result<Vec<String>, Error> {
        let d = self.obs_dim;
        let mut infos = Vec::with_capacity(indices.len());
        for (j, &i) in indices.iter().enumerate() {
            let opts = ResetOptions::from_json(options[j].as_deref().unwrap_or("")).map_err(Error::Request)?;
            let env = &mut self.envs[i as usize];
            env.reset(seeds[j], &opts, &mut obs[j * d..(j + 1) * d]).map_err(|e| Error::Request(e.to_string()))?;
            infos.push(reset_info(env));
        }
        Ok(infos)
    }
    fn step(&mut self, actions: &[f32], modes: &[u8], out: StepOut<'_>) -> Result<(), Error> {
        let d = self.obs_dim;
        for (i, env) in self.envs.iter_mut().enumerate() {
            let act = mode_action(modes[i], [actions[2 * i], actions[2 * i + 1]], i)?;
            let o =
                env.step(act, &mut out.obs[i * d..(i + 1) * d]).map_err(|e| Error::Request(format!("env {i}: {e}")))?;
            out.reward[i] = o.reward;
            out.terminated[i] = o.terminated;
            out.truncated[i] = o.truncated;
            out.applied[2 * i] = o.applied[0];
            out.applied[2 * i + 1] = o.applied[1];
        }
        Ok(())
    }
    fn metrics(&mut self, index: usize) -> Result<Option<String>, Error> {
        Ok(self.envs[index].episode_metrics().map(|m| serde_json::to_string(m).expect("metrics serialise")))
    }
    fn state(&mut self, out: &mut [f64]) -> Result<(), Error> {
        let c = STATE_COLUMNS.len();
        for (i, env) in self.envs.iter().enumerate() {
            let row = &mut out[i * c..(i + 1) * c];
            match env.episode() {
                None => row.fill(f64::NAN),
                Some(ep) => {
                    let p = ep.plant.pose;
                    let z = virtual_point(&p, ep.plan.direction, ep.plan.l);
                    let (zd, _) = ep.reference();
                    row.copy_from_slice(&[ep.t(), p.x, p.y, p.theta, z.x, z.y, zd.x, zd.y]);
                }
            }
        }
        Ok(())
    }
    fn close(&mut self) {
        self.envs.clear();
    }
}
