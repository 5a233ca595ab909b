//! The iceoryx2 transport shared by the server ([`crate::host`]) and the client
//! ([`crate::client`]): service names, service builders with the exact same types and limits on
//! both sides, and the wait strategy ([`spin`]).
//!
//! A server name `NAME` owns three iceoryx2 services:
//!
//! * `wmr-gym/NAME/rpc`: request/response, `[u8]` payloads with the [`crate::wire`] headers.
//!   Exactly one server port; one client port per connected client.
//! * `wmr-gym/NAME/wake`: event; every client holds a notifier, the server one listener attached
//!   to its `WaitSet`. A client notifies after sending a request.
//! * `wmr-gym/NAME/done`: event; the server holds one notifier, every client one listener. The
//!   server notifies only the listener of the client it answered
//!   (`Notifier::notify_single_listener`), so clients never wake each other.
//!
//! iceoryx2 events are sticky (a notification sent before the listener waits is not lost) and
//! skip the system call while a previous notification is still unconsumed, so a peer that is
//! spinning instead of blocking costs the notifier one atomic compare-exchange, not a syscall.

pub mod diagnose;
pub mod janitor;
pub mod round;
pub mod spin;

use crate::wire::{RequestHeader, ResponseHeader, PAYLOAD_ALIGN};
use anyhow::{anyhow, Context};
use iceoryx2::port::client::Client;
use iceoryx2::port::server::Server;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, request_response};
use std::path::PathBuf;

/// The request/response service of a server name.
pub type RpcService<S> = request_response::PortFactory<S, [u8], RequestHeader, [u8], ResponseHeader>;
/// A client port of [`RpcService`].
pub type RpcClient<S> = Client<S, [u8], RequestHeader, [u8], ResponseHeader>;
/// The server port of [`RpcService`].
pub type RpcServer<S> = Server<S, [u8], RequestHeader, [u8], ResponseHeader>;
/// An event service ([`ServiceNames::wake`] or [`ServiceNames::done`]).
pub type EventService<S> = event::PortFactory<S>;

/// Longest accepted server name, bytes (iceoryx2 service names are bounded).
pub const MAX_NAME_LEN: usize = 64;

/// Checks a server name: 1 to [`MAX_NAME_LEN`] bytes of `[A-Za-z0-9._-]`, so it is safe inside
/// iceoryx2 service and file names.
pub fn validate_name(name: &str) -> anyhow::Result<()> {
    if name.is_empty() || name.len() > MAX_NAME_LEN {
        return Err(anyhow!("server name '{name}' must have 1 to {MAX_NAME_LEN} characters"));
    }
    if let Some(c) = name.chars().find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'))) {
        return Err(anyhow!("server name '{name}' contains '{c}'; use letters, digits, '.', '_' or '-'"));
    }
    Ok(())
}

/// The real uid of this process, from `/proc/self/status` (None where that cannot be read).
fn real_uid() -> Option<String> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status.lines().find_map(|l| l.strip_prefix("Uid:")).and_then(|l| l.split_whitespace().next().map(str::to_owned))
}

/// The default server name, scoped to the user so two users on one machine never collide:
/// `wmr-gym-u<uid>` (the real uid from `/proc/self/status`), else `wmr-gym-<$USER>`.
pub fn default_server_name() -> String {
    match real_uid() {
        Some(uid) => format!("wmr-gym-u{uid}"),
        None => {
            let user: String = std::env::var("USER")
                .unwrap_or_else(|_| "anon".into())
                .chars()
                .filter(|c| c.is_ascii_alphanumeric())
                .collect();
            format!("wmr-gym-{user}")
        }
    }
}

/// The iceoryx2 service names of one server name.
#[derive(Debug, Clone)]
pub struct ServiceNames {
    /// `wmr-gym/NAME/rpc`.
    pub rpc: ServiceName,
    /// `wmr-gym/NAME/wake`.
    pub wake: ServiceName,
    /// `wmr-gym/NAME/done`.
    pub done: ServiceName,
}

impl ServiceNames {
    /// Names for `name` (validated with [`validate_name`]).
    pub fn new(name: &str) -> anyhow::Result<Self> {
        validate_name(name)?;
        let mk = |s: &str| -> anyhow::Result<ServiceName> {
            ServiceName::new(&format!("wmr-gym/{name}/{s}"))
                .map_err(|e| anyhow!("invalid service name for '{name}': {e:?}"))
        };
        Ok(Self { rpc: mk("rpc")?, wake: mk("wake")?, done: mk("done")? })
    }
}

/// Limits the server creates its services with; clients open with no limits of their own.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Client ports (connected clients) at once.
    pub max_clients: usize,
}

impl Limits {
    /// Nodes that may open a service: every client, the server, and slack for nodes that died
    /// and are not cleaned up yet.
    fn max_nodes(&self) -> usize {
        self.max_clients + 8
    }
}

fn rpc_builder<S: Service>(
    node: &Node<S>,
    names: &ServiceNames,
) -> iceoryx2::service::builder::request_response::Builder<[u8], RequestHeader, [u8], ResponseHeader, S> {
    let align = Alignment::new(PAYLOAD_ALIGN).expect("PAYLOAD_ALIGN is a power of two");
    node.service_builder(&names.rpc)
        .request_response::<[u8], [u8]>()
        .request_user_header::<RequestHeader>()
        .response_user_header::<ResponseHeader>()
        .request_payload_alignment(align)
        .response_payload_alignment(align)
}

/// Creates the rpc service (server side). Fails with `AlreadyExists` when the name is served
/// or still held by clients of an earlier server.
pub fn create_rpc<S: Service>(
    node: &Node<S>,
    names: &ServiceNames,
    limits: Limits,
) -> Result<RpcService<S>, iceoryx2::service::builder::request_response::RequestResponseCreateError> {
    rpc_builder(node, names)
        .max_servers(1)
        .max_clients(limits.max_clients)
        .max_nodes(limits.max_nodes())
        // one request in flight per client: the client waits for each answer, which is also
        // what makes the server's round-robin fair (see `crate::host`).
        .max_active_requests_per_client(2)
        .max_loaned_requests(2)
        .max_response_buffer_size(2)
        .max_borrowed_responses_per_pending_response(1)
        .enable_fire_and_forget_requests(false)
        .create()
}

/// Opens the rpc service (client side).
pub fn open_rpc<S: Service>(
    node: &Node<S>,
    names: &ServiceNames,
) -> Result<RpcService<S>, iceoryx2::service::builder::request_response::RequestResponseOpenError> {
    rpc_builder(node, names).open()
}

/// Creates or opens an event service with room for every client.
pub fn event_service<S: Service>(
    node: &Node<S>,
    name: &ServiceName,
    limits: Limits,
) -> anyhow::Result<EventService<S>> {
    node.service_builder(name)
        .event()
        .max_notifiers(limits.max_clients + 2)
        .max_listeners(limits.max_clients + 2)
        .max_nodes(limits.max_nodes())
        .open_or_create()
        .map_err(|e| anyhow!("cannot create event service {name}: {e:?}"))
}

/// Opens an existing event service (client side).
pub fn open_event<S: Service>(node: &Node<S>, name: &ServiceName) -> anyhow::Result<EventService<S>> {
    node.service_builder(name).event().open().map_err(|e| anyhow!("cannot open event service {name}: {e:?}"))
}

/// iceoryx2's global config with one expired-connection buffer per client port instead of 128,
/// and `server_expired` buffers for the server port.
///
/// Why one for clients: every poll that finds nothing scans all of them, and a spinning waiter
/// polls all the time (a measured empty receive: ~1,100 instructions with 128, ~240 with 1). A
/// client has one peer, the server, and reads nothing a dead server left.
///
/// Why `server_expired` for the server: a server round borrows up to one request per client
/// slot at once, and a client killed while the server holds its request keeps its connection
/// in that buffer until the request is answered. iceoryx2 aborts the process (a
/// `fatal_panic`, "Expired connection buffer exceeded") when more dead clients hold borrowed
/// requests than the buffer has room for: with 1, two clients killed in one round took the
/// server down in a kill storm. The server passes its client slots.
///
/// It also puts every wmr-gym node in its own iceoryx2 namespace ([`namespace`]).
fn node_config(server_expired: usize) -> Config {
    namespace_as_global_config();
    let mut cfg = Config::global_config().clone();
    cfg.defaults.request_response.client_expired_connection_buffer = 1;
    cfg.defaults.request_response.server_expired_connection_buffer = server_expired.max(1);
    let (root, prefix) = namespace();
    match (Path::new(root.as_bytes()), FileName::new(prefix.as_bytes())) {
        (Ok(r), Ok(p)) => {
            cfg.global.set_root_path(&r);
            cfg.global.prefix = p;
        }
        _ => eprintln!("wmr-gym: ignoring an invalid iceoryx2 namespace (root '{root}', prefix '{prefix}')"),
    }
    cfg
}

/// Makes this process's iceoryx2 global config the one of its namespace ([`namespace`]), once,
/// before anything reads the global config.
///
/// Why: iceoryx2 0.10 cleans up a dead node with the config in the node's details file, and
/// with the global config where that file is missing, as it is for a process killed early in
/// its node's creation or in another node's cleanup. With iceoryx2's default global config
/// (root `/tmp/iceoryx2/`) such a node was never found and never cleaned up (~400 of 1,500
/// after a kill storm). iceoryx2 sets a global config only from a file: this writes the
/// namespace's config to `<root>.toml` (atomically, by rename) and loads it. Best effort: on
/// failure the defaults stay, as before.
fn namespace_as_global_config() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let (root, prefix) = namespace();
        let mut cfg = Config::default();
        let (Ok(r), Ok(p)) = (Path::new(root.as_bytes()), FileName::new(prefix.as_bytes())) else { return };
        cfg.global.set_root_path(&r);
        cfg.global.prefix = p;
        let Ok(text) = toml::to_string(&cfg) else { return };
        let file = format!("{}.toml", root.trim_end_matches('/'));
        if let Some(dir) = std::path::Path::new(&file).parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        if write_new_then_rename(std::path::Path::new(&file), text.as_bytes()).is_err() {
            return;
        }
        if let Ok(path) = FilePath::new(file.as_bytes()) {
            let _ = Config::setup_global_config_from_file(&path);
        }
    });
}

/// Writes `file` by renaming a new temporary file next to it onto it. The temporary file has an
/// unpredictable name and is created exclusively, never through a symbolic link
/// (`O_CREAT | O_EXCL | O_NOFOLLOW`), and the rename replaces a link at `file` rather than
/// writing through it: nobody who may write the folder can redirect the write to their target.
fn write_new_then_rename(file: &std::path::Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default().as_nanos();
    let tmp = PathBuf::from(format!("{}.{}.{nanos:x}", file.display(), std::process::id()));
    let written = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .custom_flags(libc::O_NOFOLLOW)
        .open(&tmp)
        .and_then(|mut f| f.write_all(bytes))
        .and_then(|()| std::fs::rename(&tmp, file));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// Environment variable naming the iceoryx2 root folder of all wmr-gym nodes (an absolute path).
pub const ROOT_ENV: &str = "WMR_GYM_IPC_ROOT";
/// Environment variable naming the prefix of all wmr-gym iceoryx2 files.
pub const PREFIX_ENV: &str = "WMR_GYM_IPC_PREFIX";

/// The iceoryx2 namespace (root folder, file prefix) of this process's nodes: `$WMR_GYM_IPC_ROOT`
/// and `$WMR_GYM_IPC_PREFIX` when set (a test run sets its own, so it can neither wedge nor be
/// wedged by another run or a user's server), else a per-user one: the root `iceoryx2/` in the
/// per-user folder ([`user_dir`]) and the prefix `wmr_u<uid>_`.
///
/// Why per user: iceoryx2's default root (`/tmp/iceoryx2/`, shared by every user and program on
/// the machine) is created by the first user with mode 0750, which then locks every other user
/// out, and anyone who may write there can disturb every node in it.
pub fn namespace() -> (String, String) {
    let uid = real_uid().unwrap_or_else(|| "x".into());
    let root = match std::env::var(ROOT_ENV) {
        Ok(r) if !r.is_empty() => r,
        _ => user_dir().join("iceoryx2").to_string_lossy().into_owned(),
    };
    let root = if root.ends_with('/') { root } else { format!("{root}/") };
    let prefix = match std::env::var(PREFIX_ENV) {
        Ok(p) if !p.is_empty() => p,
        _ => format!("wmr_u{uid}_"),
    };
    (root, prefix)
}

/// This user's wmr-gym folder (the default namespace's root and the server logs):
/// `$XDG_RUNTIME_DIR/wmr-gym` where `$XDG_RUNTIME_DIR` is set to a safe folder (absolute, this
/// user's, a directory and no symbolic link, no write for group or others), else
/// `<tmp>/wmr-gym-u<uid>`. The Python launcher picks the same (`_launcher.runtime_dir`).
pub fn user_dir() -> PathBuf {
    if let Some(xdg) = std::env::var_os("XDG_RUNTIME_DIR").map(PathBuf::from) {
        if xdg.is_absolute() && unsafe_dir_problem(&xdg).is_none() {
            return xdg.join("wmr-gym");
        }
    }
    let uid = real_uid().unwrap_or_else(|| "x".into());
    std::env::temp_dir().join(format!("wmr-gym-u{uid}"))
}

/// Makes this process's namespace safe to use before any file is written in it: the default
/// root's per-user folder ([`user_dir`]) is created with mode 0700, or, when it exists, must be
/// this user's directory (no symbolic link) that neither group nor others may write; otherwise
/// an error names the folder, its owner and mode, and the fix. A root given by
/// `$WMR_GYM_IPC_ROOT` is the user's choice and is not checked.
pub fn ensure_namespace() -> anyhow::Result<()> {
    if std::env::var(ROOT_ENV).is_ok_and(|r| !r.is_empty()) {
        return Ok(());
    }
    private_dir(&user_dir())
}

/// Creates `dir` with mode 0700 if it is missing, then checks it ([`unsafe_dir_problem`]).
fn private_dir(dir: &std::path::Path) -> anyhow::Result<()> {
    use std::os::unix::fs::DirBuilderExt;
    match std::fs::DirBuilder::new().mode(0o700).create(dir) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => return Err(anyhow!("cannot create the wmr-gym folder {}: {e}", dir.display())),
    }
    match unsafe_dir_problem(dir) {
        None => Ok(()),
        Some(why) => Err(anyhow!(
            "refusing the wmr-gym folder {}: {why}; another user may have made it to plant files or \
             hide servers: remove it (rm -r {0}, as its owner or root) so that wmr-gym makes it anew \
             with mode 0700, or set ${ROOT_ENV} to a folder of your own",
            dir.display()
        )),
    }
}

/// What makes the folder `dir` unsafe as this user's private folder, or None: it is a symbolic
/// link, not a directory, another user's, or writable by group or others.
pub fn unsafe_dir_problem(dir: &std::path::Path) -> Option<String> {
    use std::os::unix::fs::MetadataExt;
    let me = diagnose::effective_uid();
    let meta = match std::fs::symlink_metadata(dir) {
        Ok(m) => m,
        Err(e) => return Some(format!("cannot read it: {e}")),
    };
    let (owner, mode) = (meta.uid(), meta.mode() & 0o7777);
    let me_text = me.map_or_else(|| "?".into(), |u| u.to_string());
    if meta.file_type().is_symlink() {
        let target = std::fs::read_link(dir).map(|t| t.display().to_string()).unwrap_or_default();
        return Some(format!("it is a symbolic link (to '{target}', link owned by uid {owner}), not a folder"));
    }
    if !meta.is_dir() {
        return Some(format!("it is not a folder (owner uid {owner}, mode {mode:o})"));
    }
    if me.is_some_and(|u| u != owner) {
        return Some(format!("it belongs to uid {owner} (mode {mode:o}), not to this user (uid {me_text})"));
    }
    if mode & 0o022 != 0 {
        return Some(format!(
            "group or others may write it (mode {mode:o}, owner uid {owner}); chmod 700 it if you made it yourself"
        ));
    }
    None
}

/// Creates a client-side node with the given name; creating a node also removes stale resources
/// of dead nodes.
///
/// iceoryx2's own log is limited to errors (its warnings, e.g. about the missing config file,
/// would only confuse users) unless `IOX2_LOG_LEVEL` says otherwise.
pub fn create_node<S: Service>(name: &str) -> anyhow::Result<Node<S>> {
    create_node_with(name, 1)
}

/// Creates the node of a server with `max_clients` client slots (see [`node_config`]).
pub fn create_server_node<S: Service>(name: &str, max_clients: usize) -> anyhow::Result<Node<S>> {
    create_node_with(name, max_clients)
}

fn create_node_with<S: Service>(name: &str, server_expired: usize) -> anyhow::Result<Node<S>> {
    set_log_level_from_env_or(LogLevel::Error);
    ensure_namespace().context("iceoryx2 namespace")?;
    let node_name = NodeName::new(name).map_err(|e| anyhow!("invalid node name '{name}': {e:?}"))?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .config(&node_config(server_expired))
        .create::<S>()
        .map_err(|e| anyhow!("cannot create iceoryx2 node: {e:?}; {}", diagnose::namespace_problem()))
        .context("iceoryx2 node")?;
    diagnose::restrict_global_files();
    Ok(node)
}

/// State of a node by its id value, as seen through iceoryx2's liveness tracking.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Liveness {
    /// The node's process holds its monitoring token.
    Alive,
    /// The node is gone or its process died.
    Gone,
    /// Could not tell (permissions, transient state).
    Unknown,
}

/// Liveness of a process by pid, from `/proc/<pid>/stat` (a zombie, i.e. a killed child not yet
/// reaped, counts as gone). One small file read, versus a directory walk over every node of the
/// system for [`node_liveness`]; `Unknown` where `/proc` is not available.
pub fn process_liveness(pid: u32) -> Liveness {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => match stat_field(&stat, 0).and_then(|s| s.chars().next()) {
            Some('Z') | Some('X') | Some('x') => Liveness::Gone,
            Some(_) => Liveness::Alive,
            None => Liveness::Unknown,
        },
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            if std::path::Path::new("/proc/self/stat").exists() {
                Liveness::Gone
            } else {
                Liveness::Unknown
            }
        }
        Err(_) => Liveness::Unknown,
    }
}

/// Field `i` of a `/proc/<pid>/stat` line counted from the state letter (0), which follows the
/// parenthesised command name (that may itself hold spaces and parentheses).
fn stat_field(stat: &str, i: usize) -> Option<&str> {
    stat.rsplit_once(')')?.1.split_whitespace().nth(i)
}

/// The state letter of process `pid` (`R`, `S`, `T` stopped, `Z`...), None where unknown.
pub fn process_state(pid: u32) -> Option<char> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    stat_field(&stat, 0)?.chars().next()
}

/// When process `pid` started, in seconds since boot (field 22 of `/proc/<pid>/stat`, in clock
/// ticks), None where unknown.
pub fn process_start_s(pid: u32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let ticks: f64 = stat_field(&stat, 19)?.parse().ok()?;
    // SAFETY: sysconf has no preconditions
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    (hz > 0).then(|| ticks / hz as f64)
}

/// The process id in an iceoryx2 node id (an ipc node id is a `UniqueSystemId`, which holds
/// the pid of the process that made it); 0 if it does not fit.
pub fn node_pid(node_id: u128) -> u32 {
    let pid = iceoryx2_bb_posix::unique_system_id::UniqueSystemId::from(node_id).pid().value();
    u32::try_from(pid).unwrap_or(0)
}

/// Whether the process that made node `node_id` still runs: its pid is alive and that process
/// started no later than the node (a later start is another process under a reused pid).
/// A node id holds its creation time on the monotonic clock, seconds since boot here.
pub fn node_process_alive(node_id: u128) -> bool {
    let id = iceoryx2_bb_posix::unique_system_id::UniqueSystemId::from(node_id);
    let pid = node_pid(node_id);
    if pid == 0 || process_liveness(pid) != Liveness::Alive {
        return false;
    }
    let made = id.creation_time().as_duration().as_secs_f64();
    // ticks of 10 ms and two clocks: a second of slack
    process_start_s(pid).is_none_or(|started| started <= made + 1.0)
}

/// Looks a node up by `UniqueNodeId::value()` (walks every node of the system: costly with many
/// nodes, so the client uses it only where [`process_liveness`] cannot tell).
pub fn node_liveness<S: Service>(config: &Config, node_id: u128) -> Liveness {
    let mut found = Liveness::Gone;
    let r = Node::<S>::list(config, |state| {
        if state.node_id().value() == node_id {
            found = match state {
                NodeState::Alive(_) => Liveness::Alive,
                NodeState::Dead(_) => Liveness::Gone,
                _ => Liveness::Unknown,
            };
            CallbackProgression::Stop
        } else {
            CallbackProgression::Continue
        }
    });
    if r.is_err() {
        Liveness::Unknown
    } else {
        found
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names() {
        assert!(validate_name("ok-name_1.2").is_ok());
        assert!(validate_name("").is_err());
        let e = validate_name("a/b").unwrap_err().to_string();
        assert!(e.contains("'/'"), "{e}");
        assert!(validate_name(&"x".repeat(65)).is_err());
        assert_eq!(process_liveness(std::process::id()), Liveness::Alive);
        assert_eq!(process_liveness(u32::MAX - 1), Liveness::Gone);
        let d = default_server_name();
        assert!(d.starts_with("wmr-gym-"), "{d}");
        validate_name(&d).unwrap();
        let n = ServiceNames::new("t1").unwrap();
        assert_eq!(n.rpc.as_str(), "wmr-gym/t1/rpc");
    }
}
