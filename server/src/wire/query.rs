//! Metrics, info and state: what a session's envs did, drew and are.
//!
//! * Metrics: the last finished episode of each asked env as a row of `f64`
//!   ([`super::METRIC_COLUMNS`], the rows a step answers with), all NaN for an env whose
//!   episode runs.
//! * Info: what the last reset of each asked env drew and planned (`None` for an env never
//!   reset), in bincode.
//! * State: the true state of every env, [`super::STATE_COLUMNS`] `f64`s each (NaN for an env
//!   never reset); the request has no payload.

use super::codec::Message;
use crate::task::EpisodeInfo;
use serde::{Deserialize, Serialize};

/// Metrics or info request: which envs.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct EnvsRequest {
    /// Env indices within the session; `None` = all, in order.
    pub envs: Option<Vec<u32>>,
}

impl Message for EnvsRequest {
    const WHAT: &'static str = "metrics or info request";
}

/// Info reply, one element per asked env.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InfoReply(pub Vec<Option<EpisodeInfo>>);

impl Message for InfoReply {
    const WHAT: &'static str = "info reply";
}

/// The metrics reply's rows for `metrics` (one per asked env): each finished episode's
/// [`super::METRIC_COLUMNS`], all NaN for an env whose episode runs.
pub fn metrics_rows(metrics: &[Option<&crate::task::EpisodeMetrics>]) -> Vec<f64> {
    let c = super::N_METRIC_COLUMNS;
    let mut rows = vec![f64::NAN; metrics.len() * c];
    for (row, m) in rows.chunks_exact_mut(c).zip(metrics) {
        if let Some(m) = m {
            m.write_columns(row);
        }
    }
    rows
}
