//! Open: a session of K envs with one task configuration; its reply carries the spec.

use super::codec::Message;
use crate::task::{ResetOptions, SpaceSpec, TaskConfig};
use serde::{Deserialize, Serialize};

/// Open request: K envs with one task configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OpenRequest {
    /// Number of envs of the session.
    pub n_envs: usize,
    /// The task configuration of every env.
    pub config: TaskConfig,
    /// Options of the episodes the session's autoresets start.
    pub reset_options: ResetOptions,
}

impl Message for OpenRequest {
    const WHAT: &'static str = "open request";
    /// One config: a sinusoid disturbance at its largest number of terms fits many times.
    const LIMIT: usize = 1 << 20;
}

/// Open reply.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OpenReply {
    /// Session id to put in later request headers.
    pub session: u64,
    /// Number of envs of the session.
    pub n_envs: usize,
    /// Observation length per env.
    pub obs_dim: usize,
    /// The session's spaces and resolved config (what a spec request answers).
    pub spec: SpaceSpec,
}

impl Message for OpenReply {
    const WHAT: &'static str = "open reply";
}

/// Spec reply: the spaces of a session (the request has no payload).
impl Message for SpaceSpec {
    const WHAT: &'static str = "spec reply";
}
