//! The status codes of the protocol's responses: what kind of failure a refused request met.
//! The engine names its failures with them ([`crate::session::Failure`]) and the wire carries
//! them in every response header ([`crate::wire::ResponseHeader`]).

/// Status of a response; anything but [`Status::Ok`] comes with a UTF-8 message payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum Status {
    /// Success.
    Ok = 0,
    /// Protocol version or layout fingerprint differ between client and server.
    VersionMismatch = 1,
    /// Malformed request: unknown kind, a payload that does not decode, wrong payload size,
    /// bad baseline mode.
    BadRequest = 2,
    /// The session id is not open (or belongs to another client).
    UnknownSession = 3,
    /// The batch size does not match the session's number of envs.
    BatchSize = 4,
    /// An agent action is NaN or infinite.
    NonFinite = 5,
    /// An env was stepped before its first reset (or after its episode ended).
    NotReset = 6,
    /// Unknown or invalid option, config field or scenario.
    BadOption = 7,
    /// Not enough free env slots or client slots on the server.
    Capacity = 8,
    /// The environment itself refused the operation.
    Task = 9,
    /// A server-side failure that is not the client's fault.
    Internal = 10,
    /// The server closed the session after an internal error (a panic) in its work; other
    /// sessions go on. Open a new session.
    SessionClosed = 11,
}

impl Status {
    /// Decodes a header's `status` field; unknown values map to [`Status::Internal`].
    pub fn from_u32(v: u32) -> Self {
        match v {
            0 => Self::Ok,
            1 => Self::VersionMismatch,
            2 => Self::BadRequest,
            3 => Self::UnknownSession,
            4 => Self::BatchSize,
            5 => Self::NonFinite,
            6 => Self::NotReset,
            7 => Self::BadOption,
            8 => Self::Capacity,
            9 => Self::Task,
            11 => Self::SessionClosed,
            _ => Self::Internal,
        }
    }
}
