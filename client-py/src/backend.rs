//! What a `Session` talks to: the server over iceoryx2 (`remote`), or the same task stepped in
//! this process (`local`, for debugging and for measuring what the IPC costs). Both fill the
//! caller's buffers, so the Python layer is identical for either.

/// Why a call failed, mapped onto the Python exceptions of `errors.rs`.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// The request was rejected; the session stays usable.
    Request(String),
    /// No server answers.
    Unavailable(String),
    /// The server stopped answering.
    Died(String),
    /// The server did not answer within the request timeout; the session is closed.
    Timeout(String),
    /// A Python signal handler raised while waiting (the error is kept by the backend).
    Interrupted,
}

/// Inputs and output buffers of a batched step: the engine's own types.
pub use wmr_server::session::{Autoreset, StepIn, StepOut};

/// Names of the columns of `Backend::state`, world frame, SI units (m, rad, s): the task's own.
pub use wmr_server::wire::STATE_COLUMNS;

/// Per-env records (reset info, metrics): a JSON array, one element per env, as the server
/// encodes it (`wmr_server::finite`, non-finite numbers refused); the in-process backend
/// encodes its engine's records the same way. Turned into Python objects in one pass once the
/// GIL is back (`pyvalue::json_to_python`: no value tree in between, which cost more than the
/// rest for thousands of envs).
#[derive(Debug, Clone, PartialEq)]
pub struct Records(pub Vec<u8>);

/// A batch of K environments. The config, options and spec cross this trait in the JSON data
/// model (`serde_json::Value`), reset info and metrics as [`Records`]: `pyvalue` converts them
/// from and to Python objects, the server backend encodes and decodes each once on the wire,
/// the local backend converts them to and from the engine's types.
pub trait Backend: Send {
    fn num_envs(&self) -> usize;
    fn obs_dim(&self) -> usize;
    /// The space spec (observation and action entries with names, units, bounds; the resolved
    /// config).
    fn spec(&self) -> &serde_json::Value;
    /// Resets envs `indices` with `seeds` and options (`Null`: none); writes their obs (M x D)
    /// and, when `with_info`, returns one reset-info object per env from the same reply (else an
    /// empty list: the vector env's autoreset does not need them).
    fn reset(
        &mut self,
        indices: &[u32],
        seeds: &[u64],
        options: &[serde_json::Value],
        with_info: bool,
        obs: &mut [f32],
    ) -> Result<Records, Error>;
    /// Steps all K envs, with the autoreset of `input`; `modes[i]` a
    /// [`wmr_server::wire::Mode`] code. The batch is checked whole (modes, finite agent
    /// actions, every env mid-episode) before any env steps. The metrics of the episodes that
    /// end are written when `out` has room for them.
    fn step(&mut self, input: StepIn<'_>, out: StepOut<'_>) -> Result<(), Error>;
    /// Metrics of the finished episodes of envs `indices` (checked in range), `Null` for an env
    /// whose episode runs: one round trip for any number of envs.
    fn metrics(&mut self, indices: &[u32]) -> Result<Records, Error>;
    /// What the last reset of envs `indices` drew and planned, `Null` for an env never reset.
    fn info(&mut self, indices: &[u32]) -> Result<Records, Error>;
    /// True state, K x `STATE_COLUMNS.len()`, f64.
    fn state(&mut self, out: &mut [f64]) -> Result<(), Error>;
    /// Releases the slots; idempotent.
    fn close(&mut self);
    /// Process id of the server, for a backend that has one.
    fn server_pid(&self) -> Option<u32> {
        None
    }
    /// The Python exception raised by a signal handler during the last wait, if any.
    fn take_signal(&mut self) -> Option<pyo3::PyErr> {
        None
    }
}
