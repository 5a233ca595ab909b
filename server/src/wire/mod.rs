//! The wire protocol between `wmr-server serve` and its clients, defined once here, one
//! module per request kind (its request, its reply and their codec).
//!
//! Transport: one iceoryx2 request/response service per server name whose request and response
//! payloads are byte slices (`[u8]`, aligned to [`PAYLOAD_ALIGN`]) behind fixed `#[repr(C)]`
//! user headers ([`RequestHeader`], [`ResponseHeader`]), plus two event services used only to
//! wake a blocked peer (see [`crate::ipc`]).
//!
//! * Hot path ([`step`]): a fixed layout of typed regions for the whole batch, read and
//!   written in place in shared memory: no encoding and no allocation per step.
//! * Numbers in bulk are raw regions too: reset observations ([`reset`]), metrics rows and
//!   state ([`query`]).
//! * Control messages ([`hello`], [`open`], [`reset`], [`query`]) are plain serde types in
//!   bincode ([`codec::Message`]). They hold the engine's own types (`TaskConfig`,
//!   `ResetOptions`, `SpaceSpec`, `EpisodeInfo`), which a client builds from a user's
//!   options and checks by name (unknown fields) before anything is sent.
//! * Errors: a response whose header has `status != 0` ([`Status`]) carries a UTF-8 message
//!   naming the problem.
//!
//! Versioning: iceoryx2 checks the pinned type names, sizes and alignments of the headers when
//! a port connects, but not field order; every request therefore also carries
//! [`PROTOCOL_VERSION`] and [`LAYOUT_FINGERPRINT`] (a hash of the header sizes, alignments and
//! field offsets and of the step layout rules), and the server answers a mismatch with
//! [`Status::VersionMismatch`] naming both sides' values.

pub mod codec;
pub mod hello;
pub mod open;
pub mod query;
pub mod reset;
pub mod step;

pub use codec::{pod, pod_mut, Message, WireError};
pub use hello::{HelloReply, HelloRequest};
pub use open::{OpenReply, OpenRequest};
pub use query::{EnvsRequest, InfoReply};
pub use reset::{ResetInfo, ResetRequest};
pub use step::{StepFlags, StepLayout, StepRequestMut, StepResponseView};

use iceoryx2::prelude::ZeroCopySend;

/// Step mode codes, one `u8` per env in the step request: the task's own table.
pub use crate::task::Mode;

/// Columns of a metrics row (step and metrics replies): the task's own definition.
pub use crate::task::{METRIC_COLUMNS, METRIC_LABELS, N_METRIC_COLUMNS};

/// Version of the protocol; bump on any change of meaning or layout. The fields of the
/// control messages are checked apart, at the hello ([`schema_fingerprint`]).
///
/// 8: control messages in bincode instead of JSON (the config and options typed, checked by
/// the client); the metrics reply is rows of [`METRIC_COLUMNS`].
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
pub const PROTOCOL_VERSION: u32 = 8;

/// Hash of the control messages' fields: bincode does not name them, so a client and a
/// server built from different sources could read each other's configs wrongly; the hello
/// compares this. It covers the names and order of the fields of the config, the reset
/// options and the spec (their human forms, as the defaults hold them).
/// Computed once per process: every hello of a server compares it.
pub fn schema_fingerprint() -> u64 {
    use crate::task::{space_spec, ResetOptions, TaskConfig};
    static SCHEMA: std::sync::OnceLock<u64> = std::sync::OnceLock::new();
    *SCHEMA.get_or_init(|| {
        let cfg = TaskConfig::default();
        let text = serde_json::to_string(&(&cfg, ResetOptions::default(), space_spec(&cfg)))
            .expect("the default config, options and spec encode");
        let words: Vec<u64> = text.bytes().map(u64::from).collect();
        fnv1a(&words)
    })
}

/// Columns of a [`RequestKind::State`] answer, per env (the task's own definition).
pub use crate::task::STATE_COLUMNS;

/// Alignment of the request and response byte payloads, bytes. Every region of
/// [`StepLayout`] starts at a multiple of 4, so `f32` views of the payload are aligned.
pub const PAYLOAD_ALIGN: usize = 8;

/// What a request asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum RequestKind {
    /// Version handshake: [`HelloRequest`] -> [`HelloReply`].
    Hello = 1,
    /// Opens a session of K envs: [`OpenRequest`] -> [`OpenReply`].
    Open = 2,
    /// Space spec of a session: empty -> `SpaceSpec`.
    Spec = 3,
    /// Resets some envs of a session: [`ResetRequest`] -> raw `f32` observations (header
    /// `n_envs` x `obs_dim`), then, with [`ResetRequest::with_info`], a [`ResetInfo`].
    Reset = 4,
    /// Steps every env of a session: [`StepLayout`] request -> [`StepLayout`] response.
    Step = 5,
    /// Metrics of finished episodes: [`EnvsRequest`] -> raw `f64` rows of [`METRIC_COLUMNS`].
    Metrics = 6,
    /// Closes a session and frees its slots: empty -> empty.
    Close = 7,
    /// True state of every env of a session: empty -> raw `f64`, [`STATE_COLUMNS`] per env
    /// (NaN for an env never reset).
    State = 8,
    /// What the last reset of each env drew and planned: [`EnvsRequest`] -> [`InfoReply`].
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
        0x4249_4e43_4f44_4532, // "BINCODE2": control messages in bincode 2's standard encoding
        0x5354_4550_5245_5132, // "STEPREQ2"
        0x5354_4550_5253_5033, // "STEPRSP3"
        N_METRIC_COLUMNS as u64,
    ])
};

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn control_messages_round_trip_and_refuse_what_they_are_not() {
        use crate::task::{space_spec, DisturbanceOption, ResetOptions, TaskConfig};
        use wmr_envs::disturbance::DisturbanceModel;
        let model = DisturbanceModel::RandomConstant { low: [-0.1, -0.2], high: [0.1, 0.2] };
        let options = vec![
            ResetOptions { disturbance: Some(DisturbanceOption::Constant([0.1, 0.2])), ..Default::default() },
            ResetOptions {
                disturbance: Some(DisturbanceOption::Model(model.clone())),
                tau: Some(9.0),
                ..Default::default()
            },
        ];
        let reset = ResetRequest { envs: Some(vec![3, 1]), seeds: vec![u64::MAX, 0], options, with_info: true };
        assert_eq!(ResetRequest::decode(&reset.encode().unwrap()).unwrap(), reset);
        let config = TaskConfig { disturbance: model, ..TaskConfig::default() };
        let open = OpenRequest { n_envs: 4, config: config.clone(), reset_options: ResetOptions::default() };
        assert_eq!(OpenRequest::decode(&open.encode().unwrap()).unwrap(), open);
        let reply = OpenReply { session: 7, n_envs: 4, obs_dim: 9, spec: space_spec(&config) };
        assert_eq!(OpenReply::decode(&reply.encode().unwrap()).unwrap(), reply);
        let hello = HelloRequest { listener_id: u128::MAX - 1, schema: schema_fingerprint() };
        assert_eq!(HelloRequest::decode(&hello.encode().unwrap()).unwrap(), hello);
        // trailing bytes, a cut message, one over its limit, garbage
        let mut long = hello.encode().unwrap();
        long.push(0);
        assert!(HelloRequest::decode(&long).unwrap_err().0.contains("1 bytes after its end"));
        let bytes = open.encode().unwrap();
        assert!(OpenRequest::decode(&bytes[..bytes.len() - 3]).unwrap_err().0.starts_with("invalid open request"));
        let e = HelloRequest::decode(&[0; 4097]).unwrap_err();
        assert!(e.0.contains("larger than the limit of 4096 bytes"), "{e}");
        assert!(ResetRequest::decode(b"{not bincode").is_err());
    }
}
