//! The server backend: a session on a `wmr-server serve` process over iceoryx2, through the
//! server crate's own client (`wmr_server::client`) and wire types.
//!
//! NOT YET CONNECTED: `wmr_server::client` is being written on the `server` branch; until it
//! lands every open fails with `ServerUnavailable`, so only `Session.local` works.

use crate::backend::{Backend, Error};

/// Opens a session of `num_envs` envs on server `name`.
pub fn open(name: &str, _num_envs: usize, _config_json: &str, _timeout_s: f64) -> Result<Box<dyn Backend>, Error> {
    Err(Error::Unavailable(format!("no wmr-gym server answers on '{name}' (this build has no server transport yet)")))
}

/// The per-user default server name.
pub fn default_name() -> String {
    let user = std::env::var("USER").unwrap_or_else(|_| "user".into());
    format!("wmr-gym-{user}")
}

/// Protocol version spoken by this build.
pub const PROTOCOL_VERSION: u32 = 0;

/// Runs `wmr-server` with `argv` (argv[0] is the program name).
pub fn run_server(_argv: Vec<String>) -> Result<i32, String> {
    Err("this build has no server yet".into())
}
