//! Hello: the version handshake, and the client's wake-up listener.

use super::codec::Message;
use serde::{Deserialize, Serialize};

/// Hello request: the client's wake-up listener, so the server can notify only it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct HelloRequest {
    /// `UniqueListenerId::value()` of the client's listener on the response event service.
    pub listener_id: u128,
    /// [`super::schema_fingerprint`] of the client.
    pub schema: u64,
}

impl Message for HelloRequest {
    const WHAT: &'static str = "hello request";
    const LIMIT: usize = 4096;
}

/// Hello reply.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct HelloReply {
    /// `wmr-server` crate version.
    pub server_version: String,
    /// [`super::PROTOCOL_VERSION`] of the server.
    pub protocol: u32,
    /// Total env slots of the server.
    pub max_envs: usize,
    /// Env slots currently free.
    pub free_envs: usize,
    /// Process id of the server (informational).
    pub pid: u32,
}

impl Message for HelloReply {
    const WHAT: &'static str = "hello reply";
}
