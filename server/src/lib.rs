//! `wmr-server`: the command line (`cli`, one module per command in `commands`) over the pure
//! model of `wmr-envs`, and the iceoryx2 server and client of wmr-gym:
//!
//! * [`wire`]: the protocol, defined once (headers, step layout, control messages in bincode).
//! * [`ipc`]: iceoryx2 services and the adaptive wait strategy shared by both sides.
//! * [`session`]: the typed batch engine, without I/O or encoding (validation, stepping,
//!   reset, metrics), behind the server, the Python module's local backend and the bench.
//! * [`finite`]: JSON (the Python module's dicts) that refuses non-finite numbers instead of
//!   writing `null`.
//! * [`host`]: `wmr-server serve`'s event loop; it alone decodes requests and encodes replies.
//! * [`client`]: the Rust client used by the end-to-end tests and the Python module.

pub mod cli;
pub mod client;
pub mod commands;
pub mod finite;
pub mod host;
pub mod ipc;
pub mod session;
pub mod status;
pub mod wire;

/// The hosted task (re-exported so clients name the same types as the server).
pub use wmr_envs::task;
