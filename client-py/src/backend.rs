//! What a `Session` talks to: the server over iceoryx2 (`remote`), or the same task stepped in
//! this process (`local`, for debugging and for measuring what the IPC costs). Both take and
//! give the engine's own types and fill the caller's buffers, so the Python layer (`session.rs`,
//! which alone converts Python objects) is identical for either.

pub use crate::errors::{Error, Kind};

/// Inputs and output buffers of a batched step: the engine's own types.
pub use wmr_server::session::{Autoreset, StepIn, StepOut};

/// Names of the columns of `Backend::state`, world frame, SI units (m, rad, s): the task's own.
pub use wmr_server::wire::STATE_COLUMNS;

use wmr_server::task::{EpisodeInfo, ResetOptions, SpaceSpec};

/// A batch of K environments.
pub trait Backend: Send {
    fn num_envs(&self) -> usize;
    fn obs_dim(&self) -> usize;
    /// The space spec (observation and action entries with names, units, bounds; the resolved
    /// config).
    fn spec(&self) -> &SpaceSpec;
    /// Resets envs `indices` with `seeds` and either no options or one per env; writes their
    /// obs (M x D) and, when `with_info`, returns one reset info per env from the same reply
    /// (else none: the vector env's autoreset does not need them).
    fn reset(
        &mut self,
        indices: &[u32],
        seeds: &[u64],
        options: &[ResetOptions],
        with_info: bool,
        obs: &mut [f32],
    ) -> Result<Vec<EpisodeInfo>, Error>;
    /// Steps all K envs, with the autoreset of `input`; `modes[i]` a
    /// [`wmr_server::wire::Mode`] code. The batch is checked whole (modes, finite agent
    /// actions, every env mid-episode) before any env steps. The metrics of the episodes that
    /// end are written when `out` has room for them.
    fn step(&mut self, input: StepIn<'_>, out: StepOut<'_>) -> Result<(), Error>;
    /// Metrics rows (`METRIC_COLUMNS`) of the finished episodes of envs `indices` (checked in
    /// range), all NaN for an env whose episode runs: one round trip for any number of envs.
    fn metrics(&mut self, indices: &[u32]) -> Result<Vec<f64>, Error>;
    /// What the last reset of envs `indices` drew and planned, `None` for an env never reset.
    fn info(&mut self, indices: &[u32]) -> Result<Vec<Option<EpisodeInfo>>, Error>;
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
