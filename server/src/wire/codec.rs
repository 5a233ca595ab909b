//! How payloads are read: typed regions viewed in place ([`pod`], the step, reset observations,
//! state, metrics rows) and control messages in bincode ([`Message`]).

use serde::de::DeserializeOwned;
use serde::Serialize;

/// Why a payload could not be read as what its request kind says.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WireError(pub String);

impl std::fmt::Display for WireError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for WireError {}

/// `bytes` viewed as an aligned array of `T`.
pub fn pod<T: bytemuck::Pod>(bytes: &[u8]) -> Result<&[T], WireError> {
    bytemuck::try_cast_slice(bytes).map_err(|e| {
        WireError(format!("payload of {} bytes is not an aligned {} array: {e:?}", bytes.len(), type_name::<T>()))
    })
}

/// `bytes` viewed mutably as an aligned array of `T`.
pub fn pod_mut<T: bytemuck::Pod>(bytes: &mut [u8]) -> Result<&mut [T], WireError> {
    let len = bytes.len();
    bytemuck::try_cast_slice_mut(bytes)
        .map_err(|e| WireError(format!("payload of {len} bytes is not an aligned {} array: {e:?}", type_name::<T>())))
}

fn type_name<T>() -> &'static str {
    std::any::type_name::<T>()
}

/// Largest control message, bytes (a reset of thousands of envs with options each): what a
/// decoder may allocate for one.
pub const MAX_MESSAGE_BYTES: usize = 16 << 20;

/// bincode's standard encoding (little-endian, variable-length integers), with the
/// allocation limit of [`MAX_MESSAGE_BYTES`].
fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<MAX_MESSAGE_BYTES>()
}

/// A control message: a plain serde type (no untagged, flattened or internally tagged parts,
/// which bincode cannot decode), encoded with bincode.
pub trait Message: Serialize + DeserializeOwned {
    /// What the message is, for errors ("reset request").
    const WHAT: &'static str;
    /// Largest payload accepted for it, bytes.
    const LIMIT: usize = MAX_MESSAGE_BYTES;

    /// Appends the message's encoding to `out`.
    fn encode_into(&self, out: &mut Vec<u8>) -> Result<(), WireError> {
        bincode::serde::encode_into_std_write(self, out, config())
            .map(drop)
            .map_err(|e| WireError(format!("cannot encode the {}: {e}", Self::WHAT)))
    }

    /// The message's encoding.
    fn encode(&self) -> Result<Vec<u8>, WireError> {
        let mut out = Vec::new();
        self.encode_into(&mut out)?;
        Ok(out)
    }

    /// The message in `bytes`, which it must fill exactly and within [`Self::LIMIT`].
    fn decode(bytes: &[u8]) -> Result<Self, WireError> {
        if bytes.len() > Self::LIMIT {
            return Err(WireError(format!(
                "{} of {} bytes is larger than the limit of {} bytes",
                Self::WHAT,
                bytes.len(),
                Self::LIMIT
            )));
        }
        let (v, used) = bincode::serde::decode_from_slice(bytes, config())
            .map_err(|e| WireError(format!("invalid {}: {e}", Self::WHAT)))?;
        if used != bytes.len() {
            return Err(WireError(format!("invalid {}: {} bytes after its end", Self::WHAT, bytes.len() - used)));
        }
        Ok(v)
    }
}
