//! The wire protocol between `wmr-server serve` and its clients, defined once here.
//!
//! Transport: one iceoryx2 request/response service per server name whose request and response
//! payloads are byte slices (`[u8]`, aligned to [`PAYLOAD_ALIGN`]) behind fixed `#[repr(C)]`
//! user headers ([`RequestHeader`], [`ResponseHeader`]), plus two event services used only to
//! wake a blocked peer (see [`crate::ipc`]).
//!
//! * Hot path ([`RequestKind::Step`]): the payload is a fixed layout of typed regions computed
//!   by [`StepLayout`] (actions and baseline modes in; observations, rewards, applied actions,
//!   terminated and truncated flags out) for the whole batch. Both sides read and write those
//!   regions in place in shared memory: no serialization and no allocation per step.
//! * Cold path (hello, open, spec, reset, metrics, info, state, close): JSON text (serde_json)
//!   in the byte payload, so unknown option names are reported by name. The config and reset
//!   options are encoded once by the client and decoded once, typed, by the server; the spec,
//!   reset info and metrics are encoded once by the server and decoded once by the client (the
//!   Python module straight into Python objects). A reset answers with the observations of the
//!   reset envs as a raw `f32` region, followed, when the request asked `with_info`, by their
//!   reset info (a JSON array): one round trip. A state request answers with the true state of
//!   every env as a raw `f64` region ([`STATE_COLUMNS`] per env).
//! * Errors: a response whose header has `status != 0` ([`Status`]) carries a UTF-8 message
//!   naming the problem.
//!
//! Versioning: iceoryx2 checks the pinned type names, sizes and alignments of the headers when
//! a port connects, but not field order; every request therefore also carries
//! [`PROTOCOL_VERSION`] and [`LAYOUT_FINGERPRINT`] (a hash of the header sizes, alignments and
//! field offsets and of the step layout rules), and the server answers a mismatch with
//! [`Status::VersionMismatch`] naming both sides' values.

use crate::session::{Autoreset, StepIn, StepOut};
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Version of the protocol; bump on any change of meaning or layout.
///
/// 7: a step may autoreset the envs whose episode ends (seeds in the request, final
/// observations in the response) and answer with their metrics as fixed rows
/// ([`StepFlags`]); the open request may carry the autoreset's reset options, and its reply
/// carries the spec.
/// 6: the task config has the estimator entries (`estimator`, `estimator_params`,
/// `feedforward`, `observe_estimate`) and the metrics the estimate's errors (`estimate_*`,
/// `null` without an estimator); a version-5 server would refuse such a config as unknown keys.
/// 5: metrics and reset info may hold `null` for what is defined against the reference plan
/// (`final_point_error_m`, `tracking_mse_m2`, `direction`, `trajectory`) when an episode never
/// planned (lazy planning, `wmr_envs::task::PoseEnv`); a version-4 client would read them as
/// numbers and strings.
pub const PROTOCOL_VERSION: u32 = 7;

/// Columns of a [`RequestKind::State`] answer, per env (the task's own definition).
pub use crate::task::STATE_COLUMNS;

/// Alignment of the request and response byte payloads, bytes. Every region of
/// [`StepLayout`] starts at a multiple of 4, so `f32` views of the payload are aligned.
pub const PAYLOAD_ALIGN: usize = 8;

/// What a request asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum RequestKind {
    /// Version handshake; JSON [`HelloRequest`] -> JSON [`HelloReply`].
    Hello = 1,
    /// Opens a session of K envs; JSON [`OpenRequest`] -> JSON [`OpenReply`].
    Open = 2,
    /// Space spec of a session; empty -> JSON `SpaceSpec`.
    Spec = 3,
    /// Resets some envs of a session; JSON [`ResetRequest`] -> raw `f32` observations (header
    /// `n_envs` x `obs_dim`), then, with [`ResetRequest::with_info`], a JSON
    /// `Vec<EpisodeInfo>` of the same envs.
    Reset = 4,
    /// Steps every env of a session; [`StepLayout`] request -> [`StepLayout`] response.
    Step = 5,
    /// Metrics of finished episodes; JSON [`MetricsRequest`] -> JSON `Vec<Option<metrics>>`.
    Metrics = 6,
    /// Closes a session and frees its slots; empty -> empty.
    Close = 7,
    /// True state of every env of a session; empty -> raw `f64`, [`STATE_COLUMNS`] per env
    /// (NaN for an env never reset).
    State = 8,
    /// What the last reset of each env drew and planned; JSON [`InfoRequest`] -> JSON
    /// `Vec<Option<EpisodeInfo>>` (`null` for an env never reset).
    Info = 9,
}

impl RequestKind {
    /// Decodes a header's `kind` field; `None` for an unknown value.
    pub fn from_u32(v: u32) -> Option<Self> {
        Some(match v {
            1 => Self::Hello,
            2 => Self::Open,
            3 => Self::Spec,
            4 => Self::Reset,
            5 => Self::Step,
            6 => Self::Metrics,
            7 => Self::Close,
            8 => Self::State,
            9 => Self::Info,
            _ => return None,
        })
    }
}

/// Status of a response: the engine's failure kinds, as codes.
pub use crate::status::Status;

/// Fixed header of every request (an iceoryx2 request user header).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("wmr_gym::wire::RequestHeader")]
pub struct RequestHeader {
    /// [`PROTOCOL_VERSION`] of the sender.
    pub protocol: u32,
    /// [`RequestKind`] as `u32`.
    pub kind: u32,
    /// [`LAYOUT_FINGERPRINT`] of the sender.
    pub fingerprint: u64,
    /// Session id (0 for hello and open).
    pub session: u64,
    /// Sequence number chosen by the client, echoed in the response.
    pub seq: u64,
    /// Number of envs the payload is laid out for (step), or 0.
    pub n_envs: u32,
    /// A step's [`StepFlags`]; zero for every other kind.
    pub flags: u32,
}

/// Fixed header of every response (an iceoryx2 response user header).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("wmr_gym::wire::ResponseHeader")]
pub struct ResponseHeader {
    /// [`PROTOCOL_VERSION`] of the server.
    pub protocol: u32,
    /// [`Status`] as `u32`.
    pub status: u32,
    /// [`LAYOUT_FINGERPRINT`] of the server.
    pub fingerprint: u64,
    /// The request's `seq`.
    pub seq: u64,
    /// Number of envs the payload is laid out for, or 0.
    pub n_envs: u32,
    /// Observation length per env, or 0.
    pub obs_dim: u32,
}

/// 64-bit FNV-1a over `words`, usable in constants.
const fn fnv1a(words: &[u64]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut i = 0;
    while i < words.len() {
        let mut b = 0;
        while b < 8 {
            h ^= (words[i] >> (8 * b)) & 0xff;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
            b += 1;
        }
        i += 1;
    }
    h
}

/// Hash of everything both sides must agree on byte for byte: header sizes, alignments and
/// field offsets, the payload alignment, the step layout rules and the protocol version.
pub const LAYOUT_FINGERPRINT: u64 = {
    use core::mem::{align_of, offset_of, size_of};
    fnv1a(&[
        PROTOCOL_VERSION as u64,
        size_of::<RequestHeader>() as u64,
        align_of::<RequestHeader>() as u64,
        offset_of!(RequestHeader, protocol) as u64,
        offset_of!(RequestHeader, kind) as u64,
        offset_of!(RequestHeader, fingerprint) as u64,
        offset_of!(RequestHeader, session) as u64,
        offset_of!(RequestHeader, seq) as u64,
        offset_of!(RequestHeader, n_envs) as u64,
        offset_of!(RequestHeader, flags) as u64,
        size_of::<ResponseHeader>() as u64,
        align_of::<ResponseHeader>() as u64,
        offset_of!(ResponseHeader, protocol) as u64,
        offset_of!(ResponseHeader, status) as u64,
        offset_of!(ResponseHeader, fingerprint) as u64,
        offset_of!(ResponseHeader, seq) as u64,
        offset_of!(ResponseHeader, n_envs) as u64,
        offset_of!(ResponseHeader, obs_dim) as u64,
        PAYLOAD_ALIGN as u64,
        // Step layout rules: request regions (actions f32 x2, seeds u64 with an autoreset,
        // modes u8), response regions (metrics f64 x columns when asked, obs f32 x d, reward
        // f32, applied f32 x2, final obs f32 x d with a same-step autoreset, terminated u8,
        // truncated u8, success u8), in order, and the metric columns.
        0x5354_4550_5245_5132, // "STEPREQ2"
        0x5354_4550_5253_5033, // "STEPRSP3"
        N_METRIC_COLUMNS as u64,
    ])
};

/// Step mode codes, one `u8` per env in the step request: the task's own table.
pub use crate::task::Mode;

/// Columns of a metrics row in a step response: the task's own definition.
pub use crate::task::{METRIC_COLUMNS, METRIC_LABELS, N_METRIC_COLUMNS};

/// What a step request asks beyond the step, in its header's `flags`: bits 0-1 the autoreset
/// mode ([`Autoreset`]), bit 2 the metrics of the episodes that end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StepFlags {
    /// What happens to the envs whose episode ends.
    pub autoreset: Autoreset,
    /// Answer with the metrics of the episodes that end in the step.
    pub metrics: bool,
}

impl StepFlags {
    /// The header's `flags` word.
    pub fn to_u32(self) -> u32 {
        self.autoreset as u32 | (u32::from(self.metrics) << 2)
    }

    /// Decodes a header's `flags`; `None` for an unknown mode or bit.
    pub fn from_u32(v: u32) -> Option<Self> {
        if v & !0b111 != 0 {
            return None;
        }
        Some(Self { autoreset: Autoreset::from_code(v & 0b11)?, metrics: v & 0b100 != 0 })
    }
}

/// Byte layout of a step request and response for `n` envs with observations of `obs_dim`.
///
/// Request: `actions: [f32; 2n]` at 0, with an autoreset `seeds: [u64; n]` at `8n`, then
/// `modes: [u8; n]`.
/// Response: with metrics `metrics: [f64; n * N_METRIC_COLUMNS]` at 0, then `obs: [f32;
/// n*obs_dim]`, `reward: [f32; n]`, `applied: [f32; 2n]`, with a same-step autoreset
/// `final_obs: [f32; n*obs_dim]`, then `terminated: [u8; n]`, `truncated: [u8; n]`,
/// `success: [u8; n]`, contiguous in that order. Only the rows of the envs whose episode
/// ended (metrics) or that were reset in the step (final_obs) hold values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepLayout {
    /// Number of envs in the batch.
    pub n: usize,
    /// Observation length per env.
    pub obs_dim: usize,
    /// What the step asks beyond the step.
    pub flags: StepFlags,
}

/// Mutable view of a step request payload, for the client to fill in place.
#[derive(Debug)]
pub struct StepRequestMut<'a> {
    /// `[v, w]` normalised actions, env-major.
    pub actions: &'a mut [f32],
    /// With an autoreset, the seed of each env's next episode; else empty.
    pub seeds: &'a mut [u64],
    /// [`Mode`] bytes, one per env.
    pub modes: &'a mut [u8],
}

/// Borrowed view of a step response payload.
#[derive(Debug)]
pub struct StepResponseView<'a> {
    /// Observations, env-major, `obs_dim` per env.
    pub obs: &'a [f32],
    /// Rewards, one per env.
    pub reward: &'a [f32],
    /// Normalised `[v, w]` actually applied (the baseline's when one was asked for).
    pub applied: &'a [f32],
    /// 1 when the episode terminated at this step.
    pub terminated: &'a [u8],
    /// 1 when the episode was truncated at this step.
    pub truncated: &'a [u8],
    /// 1 when the pose after the step is within the success tolerance (`info["is_success"]`).
    pub success: &'a [u8],
    /// Same-step autoreset: last observations of the envs reset in the step; else empty.
    pub final_obs: &'a [f32],
    /// Metrics rows of the envs whose episode ended; empty unless asked for.
    pub metrics: &'a [f64],
}

/// Why a payload could not be viewed with a layout.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LayoutError(pub String);

impl std::fmt::Display for LayoutError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for LayoutError {}

fn cast<'a, T: bytemuck::Pod>(bytes: &'a [u8], what: &str) -> Result<&'a [T], LayoutError> {
    bytemuck::try_cast_slice(bytes)
        .map_err(|e| LayoutError(format!("payload of {} bytes is not an aligned {what} array: {e:?}", bytes.len())))
}

fn cast_mut<'a, T: bytemuck::Pod>(bytes: &'a mut [u8], what: &str) -> Result<&'a mut [T], LayoutError> {
    let len = bytes.len();
    bytemuck::try_cast_slice_mut(bytes)
        .map_err(|e| LayoutError(format!("payload of {len} bytes is not an aligned {what} array: {e:?}")))
}

fn f32s(bytes: &[u8]) -> Result<&[f32], LayoutError> {
    cast(bytes, "f32")
}

fn f32s_mut(bytes: &mut [u8]) -> Result<&mut [f32], LayoutError> {
    cast_mut(bytes, "f32")
}

impl StepLayout {
    /// The layout of a plain step (no autoreset, no metrics).
    pub fn plain(n: usize, obs_dim: usize) -> Self {
        Self { n, obs_dim, flags: StepFlags::default() }
    }

    fn seeds_len(&self) -> usize {
        if self.flags.autoreset == Autoreset::Off {
            0
        } else {
            8 * self.n
        }
    }

    fn metrics_len(&self) -> usize {
        if self.flags.metrics {
            8 * self.n * N_METRIC_COLUMNS
        } else {
            0
        }
    }

    fn final_obs_len(&self) -> usize {
        if self.flags.autoreset == Autoreset::SameStep {
            4 * self.n * self.obs_dim
        } else {
            0
        }
    }

    /// Bytes of a step request.
    pub fn request_len(&self) -> usize {
        9 * self.n + self.seeds_len()
    }

    /// Bytes of a step response.
    pub fn response_len(&self) -> usize {
        self.metrics_len() + 4 * self.n * self.obs_dim + 15 * self.n + self.final_obs_len()
    }

    fn check(&self, what: &str, got: usize, want: usize) -> Result<(), LayoutError> {
        if got == want {
            Ok(())
        } else {
            Err(LayoutError(format!("step {what} payload has {got} bytes, {want} expected for {} envs", self.n)))
        }
    }

    /// The engine's step input, viewed in place in a step request payload.
    pub fn request<'a>(&self, bytes: &'a [u8]) -> Result<StepIn<'a>, LayoutError> {
        self.check("request", bytes.len(), self.request_len())?;
        let (a, rest) = bytes.split_at(8 * self.n);
        let (seeds, m) = rest.split_at(self.seeds_len());
        Ok(StepIn { actions: f32s(a)?, modes: m, seeds: cast(seeds, "u64")?, autoreset: self.flags.autoreset })
    }

    /// Views a step request payload mutably.
    pub fn request_mut<'a>(&self, bytes: &'a mut [u8]) -> Result<StepRequestMut<'a>, LayoutError> {
        self.check("request", bytes.len(), self.request_len())?;
        let (a, rest) = bytes.split_at_mut(8 * self.n);
        let (seeds, m) = rest.split_at_mut(self.seeds_len());
        Ok(StepRequestMut { actions: f32s_mut(a)?, seeds: cast_mut(seeds, "u64")?, modes: m })
    }

    /// Views a step response payload.
    pub fn response<'a>(&self, bytes: &'a [u8]) -> Result<StepResponseView<'a>, LayoutError> {
        self.check("response", bytes.len(), self.response_len())?;
        let n = self.n;
        let (metrics, rest) = bytes.split_at(self.metrics_len());
        let (obs, rest) = rest.split_at(4 * n * self.obs_dim);
        let (reward, rest) = rest.split_at(4 * n);
        let (applied, rest) = rest.split_at(8 * n);
        let (final_obs, rest) = rest.split_at(self.final_obs_len());
        let (terminated, rest) = rest.split_at(n);
        let (truncated, success) = rest.split_at(n);
        Ok(StepResponseView {
            obs: f32s(obs)?,
            reward: f32s(reward)?,
            applied: f32s(applied)?,
            terminated,
            truncated,
            success,
            final_obs: f32s(final_obs)?,
            metrics: cast(metrics, "f64")?,
        })
    }

    /// The engine's output buffers over a step response payload, for the server to fill in
    /// place. The flag regions are zeroed first (so their bytes are valid `bool`s).
    pub fn step_out<'a>(&self, bytes: &'a mut [u8]) -> Result<StepOut<'a>, LayoutError> {
        self.check("response", bytes.len(), self.response_len())?;
        let n = self.n;
        let (metrics, rest) = bytes.split_at_mut(self.metrics_len());
        let (obs, rest) = rest.split_at_mut(4 * n * self.obs_dim);
        let (reward, rest) = rest.split_at_mut(4 * n);
        let (applied, rest) = rest.split_at_mut(8 * n);
        let (final_obs, flags) = rest.split_at_mut(self.final_obs_len());
        flags.fill(0);
        // SAFETY: every byte of `flags` is 0, a valid `bool`; `bool` has the size and alignment
        // of `u8`, and the engine writes only `bool`s through the view, which lives as long as
        // the borrow of `bytes`.
        let flags: &mut [bool] = unsafe { std::slice::from_raw_parts_mut(flags.as_mut_ptr().cast(), flags.len()) };
        let (terminated, rest) = flags.split_at_mut(n);
        let (truncated, success) = rest.split_at_mut(n);
        Ok(StepOut {
            obs: f32s_mut(obs)?,
            reward: f32s_mut(reward)?,
            applied: f32s_mut(applied)?,
            terminated,
            truncated,
            success,
            final_obs: f32s_mut(final_obs)?,
            metrics: cast_mut(metrics, "f64")?,
        })
    }

    /// Copies a step response payload into the engine's output type (on the client); the
    /// final observations and metrics rows of the envs whose episode ended, where `out` has
    /// room for them (the other rows are left as they are).
    pub fn copy_response(&self, bytes: &[u8], out: StepOut<'_>) -> Result<(), LayoutError> {
        let v = self.response(bytes)?;
        if out.envs(self.obs_dim) != Some(self.n) {
            return Err(LayoutError(format!("step output buffers do not hold {} envs of {}", self.n, self.obs_dim)));
        }
        out.obs.copy_from_slice(v.obs);
        out.reward.copy_from_slice(v.reward);
        out.applied.copy_from_slice(v.applied);
        for (flags, bytes) in [(out.terminated, v.terminated), (out.truncated, v.truncated), (out.success, v.success)] {
            flags.iter_mut().zip(bytes).for_each(|(f, &b)| *f = b != 0);
        }
        let (d, c) = (self.obs_dim, N_METRIC_COLUMNS);
        let final_obs = !v.final_obs.is_empty() && out.final_obs.len() == v.final_obs.len();
        let metrics = !v.metrics.is_empty() && out.metrics.len() == v.metrics.len();
        for i in (0..self.n).filter(|&i| v.terminated[i] != 0 || v.truncated[i] != 0) {
            if final_obs {
                out.final_obs[i * d..(i + 1) * d].copy_from_slice(&v.final_obs[i * d..(i + 1) * d]);
            }
            if metrics {
                out.metrics[i * c..(i + 1) * c].copy_from_slice(&v.metrics[i * c..(i + 1) * c]);
            }
        }
        Ok(())
    }
}

/// Views a raw `f32` payload (reset observations).
pub fn f32_payload(bytes: &[u8]) -> Result<&[f32], LayoutError> {
    f32s(bytes)
}

/// Views a raw `f64` payload (state).
pub fn f64_payload(bytes: &[u8]) -> Result<&[f64], LayoutError> {
    bytemuck::try_cast_slice(bytes)
        .map_err(|e| LayoutError(format!("payload of {} bytes is not an aligned f64 array: {e:?}", bytes.len())))
}

/// Views a raw `f32` payload mutably.
pub fn f32_payload_mut(bytes: &mut [u8]) -> Result<&mut [f32], LayoutError> {
    f32s_mut(bytes)
}

/// Hello request: the client's wake-up listener, so the server can notify only it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HelloRequest {
    /// `UniqueListenerId::value()` of the client's listener on the response event service,
    /// in decimal (JSON numbers cannot hold a u128).
    pub listener_id: String,
}

/// Hello reply.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HelloReply {
    /// `wmr-server` crate version.
    pub server_version: String,
    /// [`PROTOCOL_VERSION`] of the server.
    pub protocol: u32,
    /// Total env slots of the server.
    pub max_envs: usize,
    /// Env slots currently free.
    pub free_envs: usize,
    /// Process id of the server (informational).
    pub pid: u32,
}

/// Open request: K envs with one task configuration (a JSON object of `TaskConfig` fields).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenRequest {
    /// Number of envs of the session.
    pub n_envs: usize,
    /// `TaskConfig` as JSON; `null` for the defaults. Unknown fields are refused by name.
    #[serde(default)]
    pub config: serde_json::Value,
    /// `ResetOptions` of the episodes the session's autoresets start, as JSON; `null` for
    /// none. Unknown fields are refused by name.
    #[serde(default)]
    pub reset_options: serde_json::Value,
}

/// Open reply.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenReply {
    /// Session id to put in later request headers.
    pub session: u64,
    /// Number of envs of the session.
    pub n_envs: usize,
    /// Observation length per env.
    pub obs_dim: usize,
    /// The session's `SpaceSpec` (what a [`RequestKind::Spec`] request answers), so that a
    /// client has it from the open.
    pub spec: serde_json::Value,
}

/// Reset request: which envs, their seeds and their options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResetRequest {
    /// Env indices within the session; `None` resets all, in order.
    #[serde(default)]
    pub envs: Option<Vec<u32>>,
    /// One seed per reset env.
    pub seeds: Vec<u64>,
    /// Empty (no options), or one `ResetOptions` JSON object (or `null`) per reset env.
    #[serde(default)]
    pub options: Vec<serde_json::Value>,
    /// Also answer with the reset info of each reset env, after the observations.
    #[serde(default)]
    pub with_info: bool,
}

/// Metrics request: which envs (`None` = all).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsRequest {
    /// Env indices within the session; `None` = all, in order.
    #[serde(default)]
    pub envs: Option<Vec<u32>>,
}

/// Info request: which envs (`None` = all).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InfoRequest {
    /// Env indices within the session; `None` = all, in order.
    #[serde(default)]
    pub envs: Option<Vec<u32>>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_layout_round_trip() {
        let l = StepLayout::plain(3, 7);
        // u64 backing store gives the alignment the service guarantees.
        let mut store = vec![0u64; l.response_len().div_ceil(8)];
        let bytes = &mut bytemuck::cast_slice_mut::<u64, u8>(&mut store)[..l.response_len()];
        bytes.fill(0xff); // a flag region full of bytes that are not bools until step_out zeroes it
        {
            let m = l.step_out(bytes).unwrap();
            assert_eq!(m.obs.len(), 21);
            assert!(!m.terminated.iter().chain(m.truncated.iter()).chain(m.success.iter()).any(|&f| f));
            m.obs[20] = 1.5;
            m.reward[2] = -2.0;
            m.applied[5] = 0.25;
            m.terminated[1] = true;
            m.truncated[2] = true;
            m.success[0] = true;
        }
        let v = l.response(bytes).unwrap();
        assert_eq!((v.obs[20], v.reward[2], v.applied[5]), (1.5, -2.0, 0.25));
        assert_eq!((v.terminated, v.truncated, v.success), (&[0, 1, 0][..], &[0, 0, 1][..], &[1, 0, 0][..]));
        let (mut obs, mut rew, mut app) = (vec![0.0; 21], vec![0.0; 3], vec![0.0; 6]);
        let (mut t, mut u, mut c) = ([false; 3], [false; 3], [false; 3]);
        let out = StepOut::plain(&mut obs, &mut rew, &mut app, &mut t, &mut u, &mut c);
        l.copy_response(bytes, out).unwrap();
        assert_eq!(
            (obs[20], rew[2], app[5], t, u, c),
            (1.5, -2.0, 0.25, [false, true, false], [false, false, true], [true, false, false])
        );
        let e = l.response(&bytes[..10]).unwrap_err();
        assert!(e.0.contains("10 bytes"), "{e}");
        let mut rq = vec![0u64; l.request_len().div_ceil(8)];
        let rb = &mut bytemuck::cast_slice_mut::<u64, u8>(&mut rq)[..l.request_len()];
        let r = l.request_mut(rb).unwrap();
        assert_eq!((r.actions.len(), r.seeds.len(), r.modes.len()), (6, 0, 3));
    }

    #[test]
    fn autoreset_regions_are_laid_out_aligned_and_apart() {
        for autoreset in [Autoreset::SameStep, Autoreset::NextStep] {
            let flags = StepFlags { autoreset, metrics: true };
            assert_eq!(StepFlags::from_u32(flags.to_u32()), Some(flags));
            let l = StepLayout { n: 3, obs_dim: 5, flags };
            let mut rq = vec![0u64; l.request_len().div_ceil(8)];
            let rb = &mut bytemuck::cast_slice_mut::<u64, u8>(&mut rq)[..l.request_len()];
            let r = l.request_mut(rb).unwrap();
            r.seeds.copy_from_slice(&[7, u64::MAX, 9]);
            r.modes[2] = 2;
            let v = l.request(rb).unwrap();
            assert_eq!((v.seeds, v.modes, v.autoreset), (&[7, u64::MAX, 9][..], &[0, 0, 2][..], autoreset));
            let mut store = vec![0u64; l.response_len().div_ceil(8)];
            let bytes = &mut bytemuck::cast_slice_mut::<u64, u8>(&mut store)[..l.response_len()];
            {
                let m = l.step_out(bytes).unwrap();
                let same = autoreset == Autoreset::SameStep;
                assert_eq!((m.final_obs.len(), m.metrics.len()), (if same { 15 } else { 0 }, 3 * N_METRIC_COLUMNS));
                m.metrics[N_METRIC_COLUMNS] = 0.5;
                m.obs[0] = 2.0;
                if same {
                    m.final_obs[14] = 3.0;
                }
                m.success[2] = true;
            }
            let v = l.response(bytes).unwrap();
            assert_eq!((v.metrics[N_METRIC_COLUMNS], v.obs[0], v.success), (0.5, 2.0, &[0, 0, 1][..]));
            assert_eq!(v.final_obs.last().copied(), (autoreset == Autoreset::SameStep).then_some(3.0));
        }
        assert_eq!(StepFlags::from_u32(3), None, "mode 3 is not a mode");
        assert_eq!(StepFlags::from_u32(8), None, "bit 3 means nothing");
    }

    #[test]
    fn json_floats_round_trip_bit_exact() {
        // metrics cross the wire as JSON; serde_json's default float parser is off by one ulp
        // for these (seen on the paper suite), its float_roundtrip feature is exact
        for x in [0.10014397440675117_f64, 0.10000008379682615, 1.3552527156068805e-20, f64::MIN_POSITIVE] {
            let back: f64 = serde_json::from_str(&serde_json::to_string(&x).unwrap()).unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{x:e}");
        }
    }

    #[test]
    fn fingerprint_and_codes() {
        assert_ne!(LAYOUT_FINGERPRINT, 0);
        for k in 1..=9 {
            assert_eq!(RequestKind::from_u32(k).unwrap() as u32, k);
        }
        assert_eq!(RequestKind::from_u32(99), None);
        for s in 0..=11 {
            assert_eq!(Status::from_u32(s) as u32, s);
        }
        assert_eq!(Mode::from_code(3), None);
        assert_eq!(Mode::from_code(2), Some(Mode::Stc));
    }
}
