//! The in-process backend: the server's own batch engine (`wmr_server::session::Sessions`,
//! rayon-parallel stepping included) driven directly, without IPC. The same validation, the
//! same lifecycle and the same stepping as a server, so `backend="local"` measures what the
//! transport costs and nothing else.

use crate::backend::{Backend, Error, Records, StepIn, StepOut};
use serde_json::Value;
use wmr_envs::task::{ResetOptions, TaskConfig};
use wmr_server::session::{Failure, ResetBatch, Sessions};

/// The owner id of the one in-process client.
const OWNER: u128 = 0;

/// K environments in this process: one session of an engine of its own.
pub struct Local {
    engine: Sessions,
    id: u64,
    n_envs: usize,
    obs_dim: usize,
    spec: Value,
}

fn request(f: Failure) -> Error {
    Error::Request(f.message)
}

/// `v` in the JSON data model, refusing non-finite numbers as the server does (they would
/// become `null`).
fn value<T: serde::Serialize>(what: &str, v: &T) -> Result<Value, Error> {
    wmr_server::finite::check(v).map_err(|e| Error::Request(format!("cannot encode the {what}: {e}")))?;
    serde_json::to_value(v).map_err(|e| Error::Request(format!("cannot encode the {what}: {e}")))
}

/// `v` (one element per env) encoded as the server encodes its replies.
fn records<T: serde::Serialize>(what: &str, v: &[T]) -> Result<Records, Error> {
    wmr_server::finite::to_vec(v).map(Records).map_err(|e| Error::Request(format!("cannot encode the {what}: {e}")))
}

/// A typed value from the JSON data model (`Null`: its default), naming `what` in errors.
fn typed<T: serde::de::DeserializeOwned + Default>(what: &str, v: &Value) -> Result<T, String> {
    if v.is_null() {
        return Ok(T::default());
    }
    T::deserialize(v).map_err(|e| format!("invalid {what}: {e}"))
}

impl Local {
    /// K envs of the task configured by `config` (`Null`: defaults; unknown keys are rejected
    /// by name), their autoresets starting episodes with `reset_options` (`Null`: none).
    pub fn new(num_envs: usize, config: &Value, reset_options: &Value) -> Result<Self, Error> {
        let cfg: TaskConfig = typed("task config", config).map_err(Error::Request)?;
        let opts: ResetOptions = typed("reset options", reset_options).map_err(Error::Request)?;
        let mut engine = Sessions::new(num_envs);
        let o = engine.open_with(OWNER, num_envs, cfg, opts).map_err(request)?;
        // the same spec the server serves, resolved config included
        let spec = value("spec", engine.spec(OWNER, o.session).map_err(request)?)?;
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
    fn spec(&self) -> &Value {
        &self.spec
    }
    fn reset(
        &mut self,
        indices: &[u32],
        seeds: &[u64],
        options: &[Value],
        with_info: bool,
        obs: &mut [f32],
    ) -> Result<Records, Error> {
        let opts = options
            .iter()
            .enumerate()
            .map(|(j, o)| typed::<ResetOptions>(&format!("reset options for env {}", indices[j]), o))
            .collect::<Result<Vec<_>, _>>();
        let opts = match opts {
            Ok(o) => o,
            Err(m) => {
                // as a server does: the envs asked to replace their episodes do not go on
                self.engine.refuse_reset(OWNER, self.id, Some(indices)).map_err(request)?;
                return Err(Error::Request(m));
            }
        };
        let batch = ResetBatch { envs: Some(indices), seeds, options: &opts, with_info };
        let r = self.engine.reset(OWNER, self.id, batch).map_err(request)?;
        obs.copy_from_slice(&r.obs);
        records("reset info", &r.info)
    }
    fn step(&mut self, input: StepIn<'_>, out: StepOut<'_>) -> Result<(), Error> {
        self.engine.step(OWNER, self.id, input, |_, _| Ok(out)).map_err(request)
    }
    fn info(&mut self, indices: &[u32]) -> Result<Records, Error> {
        let i = self.engine.info(OWNER, self.id, Some(indices)).map_err(request)?;
        records("reset info", &i)
    }
    fn metrics(&mut self, indices: &[u32]) -> Result<Records, Error> {
        let m = self.engine.metrics(OWNER, self.id, Some(indices)).map_err(request)?;
        records("metrics", &m)
    }
    fn state(&mut self, out: &mut [f64]) -> Result<(), Error> {
        self.engine.state(OWNER, self.id, out).map_err(request)
    }
    fn close(&mut self) {
        let _ = self.engine.close(OWNER, self.id);
    }
}
