//! The in-process backend: the server's own batch engine (`wmr_server::session::Sessions`,
//! rayon-parallel stepping included) driven directly, without IPC. The same validation, the
//! same lifecycle and the same stepping as a server, so `backend="local"` measures what the
//! transport costs and nothing else.

use crate::backend::{Backend, Error, StepIn, StepOut};
use wmr_envs::task::{EpisodeInfo, ResetOptions, SpaceSpec, TaskConfig};
use wmr_server::session::{Failure, ResetBatch, Sessions};

/// The owner id of the one in-process client.
const OWNER: u128 = 0;

/// K environments in this process: one session of an engine of its own.
pub struct Local {
    engine: Sessions,
    id: u64,
    n_envs: usize,
    obs_dim: usize,
    spec: SpaceSpec,
}

fn request(f: Failure) -> Error {
    Error::request(f.message)
}

impl Local {
    /// K envs of the task `config`, their autoresets starting episodes with `reset_options`.
    pub fn new(num_envs: usize, config: TaskConfig, reset_options: ResetOptions) -> Result<Self, Error> {
        let mut engine = Sessions::new(num_envs);
        let o = engine.open_with(OWNER, num_envs, config, reset_options).map_err(request)?;
        // the same spec the server serves, resolved config included
        let spec = engine.spec(OWNER, o.session).map_err(request)?.clone();
        Ok(Self { engine, id: o.session, n_envs: o.n_envs, obs_dim: o.obs_dim, spec })
    }
}

impl Backend for Local {
    fn num_envs(&self) -> usize {
        self.n_envs
    }
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    fn spec(&self) -> &SpaceSpec {
        &self.spec
    }
    fn reset(
        &mut self,
        indices: &[u32],
        seeds: &[u64],
        options: &[ResetOptions],
        with_info: bool,
        obs: &mut [f32],
    ) -> Result<Vec<EpisodeInfo>, Error> {
        let batch = ResetBatch { envs: Some(indices), seeds, options, with_info };
        let r = self.engine.reset(OWNER, self.id, batch).map_err(request)?;
        obs.copy_from_slice(&r.obs);
        Ok(r.info)
    }
    fn step(&mut self, input: StepIn<'_>, out: StepOut<'_>) -> Result<(), Error> {
        self.engine.step(OWNER, self.id, input, |_, _| Ok(out)).map_err(request)
    }
    fn info(&mut self, indices: &[u32]) -> Result<Vec<Option<EpisodeInfo>>, Error> {
        self.engine.info(OWNER, self.id, Some(indices)).map_err(request)
    }
    fn metrics(&mut self, indices: &[u32]) -> Result<Vec<f64>, Error> {
        let m = self.engine.metrics(OWNER, self.id, Some(indices)).map_err(request)?;
        Ok(wmr_server::wire::query::metrics_rows(&m))
    }
    fn state(&mut self, out: &mut [f64]) -> Result<(), Error> {
        self.engine.state(OWNER, self.id, out).map_err(request)
    }
    fn close(&mut self) {
        let _ = self.engine.close(OWNER, self.id);
    }
}
