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

/// Output buffers of a batched step: the engine's own type.
pub use wmr_server::session::StepOut;

/// Names of the columns of `Backend::state`, world frame, SI units (m, rad, s): the task's own.
pub use wmr_server::wire::STATE_COLUMNS;

/// A batch of K environments.
pub trait Backend: Send {
    fn num_envs(&self) -> usize;
    fn obs_dim(&self) -> usize;
    /// The space spec (observation and action entries with names, units, bounds) as JSON.
    fn spec_json(&self) -> String;
    /// Resets envs `indices` with `seeds` and options JSON; writes their obs (M x D) and, when
    /// `with_info`, returns one reset-info JSON object per env (else an empty list: the vector
    /// env's autoreset does not need them, and for the server they cost a round trip).
    fn reset(
        &mut self,
        indices: &[u32],
        seeds: &[u64],
        options: &[Option<String>],
        with_info: bool,
        obs: &mut [f32],
    ) -> Result<Vec<String>, Error>;
    /// Steps all K envs; `modes[i]` a [`wmr_server::wire::Mode`] code. The batch is checked
    /// whole (modes, finite agent actions, every env mid-episode) before any env steps.
    fn step(&mut self, actions: &[f32], modes: &[u8], out: StepOut<'_>) -> Result<(), Error>;
    /// Metrics of the finished episodes of envs `indices` (checked in range), as one JSON
    /// array with `null` for an env whose episode runs: one round trip for any number of envs.
    fn metrics(&mut self, indices: &[u32]) -> Result<String, Error>;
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
