//! Reset: some envs of a session, with a seed and options each. The reply holds their first
//! observations as a raw `f32` region (header `n_envs` x `obs_dim`) and, when asked, their
//! reset info after it.

use super::codec::{pod, Message, WireError};
use crate::task::{EpisodeInfo, ResetOptions};
use serde::{Deserialize, Serialize};

/// Reset request: which envs, their seeds and their options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResetRequest {
    /// Env indices within the session; `None` resets all, in order.
    pub envs: Option<Vec<u32>>,
    /// One seed per reset env.
    pub seeds: Vec<u64>,
    /// Empty (no options), or one per reset env.
    pub options: Vec<ResetOptions>,
    /// Also answer with the reset info of each reset env, after the observations.
    pub with_info: bool,
}

impl Message for ResetRequest {
    const WHAT: &'static str = "reset request";
}

/// The reset info of the envs a reset answers for, after their observations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResetInfo(pub Vec<EpisodeInfo>);

impl Message for ResetInfo {
    const WHAT: &'static str = "reset info";
}

/// Writes a reset reply into `out`: the observations, then the info when there is some.
pub fn encode_reply(obs: &[f32], info: Option<&ResetInfo>, out: &mut Vec<u8>) -> Result<(), WireError> {
    out.clear();
    out.extend_from_slice(bytemuck::cast_slice(obs));
    info.map_or(Ok(()), |i| i.encode_into(out))
}

/// Reads a reset reply of `n` observations of `obs_dim` into `obs` (that long); returns the
/// info that follows them, when the request asked for it.
pub fn decode_reply(
    payload: &[u8],
    n: usize,
    obs_dim: usize,
    with_info: bool,
    obs: &mut [f32],
) -> Result<Option<ResetInfo>, WireError> {
    let len = 4 * n * obs_dim;
    if len > payload.len() || n * obs_dim != obs.len() {
        return Err(WireError(format!(
            "reset answer of {} bytes for {n} observations of {obs_dim} does not fill {} values",
            payload.len(),
            obs.len()
        )));
    }
    let (got, info) = payload.split_at(len);
    obs.copy_from_slice(pod(got)?);
    with_info.then(|| ResetInfo::decode(info)).transpose()
}
