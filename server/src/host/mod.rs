//! `wmr-server serve`: the event loop that hosts [`crate::session::Sessions`] over iceoryx2.
//!
//! One thread, one `WaitSet` (which also makes SIGINT/SIGTERM end the loop so every port,
//! service and the node are dropped and the shared memory is released).
//!
//! Loop: block in the `WaitSet` until a client's wake-up event (or the liveness interval),
//! then serve *rounds* ([`crate::ipc::round`]): each client with a request pending is answered
//! once before any is answered twice, whatever the request rates. A session whose last step
//! took long ([`ServeOptions::background_min_step`], 200 us) steps on the worker pool instead,
//! and a big reset ([`BACKGROUND_MIN_RESET_BYTES`]) runs there, while the loop answers the
//! others; each is answered when it is done ([`Host::finish_jobs`]): one big batch no longer
//! holds up every other client's step. After a round the
//! loop spins (adaptive budget, see [`crate::ipc::spin`]) for the next request before going
//! back to block.
//!
//! Vanished clients: every `liveness` interval the server runs iceoryx2's dead-node cleanup
//! (which removes the ports of killed processes from the services) and closes every session
//! whose owning client port is no longer connected, freeing its env slots. A client that exits
//! normally without closing its sessions is reclaimed the same way.
//!
//! Lifetime: a server runs until SIGINT or SIGTERM, or, with [`ServeOptions::idle_exit`] (what
//! an auto-started server gets), until it has had no client connected for that long. Other
//! signals that interrupt the wait (SIGCONT after a SIGSTOP, SIGTSTP, which iceoryx2 catches)
//! do not stop it. A panic inside one request closes that request's session and answers it
//! with [`Status::SessionClosed`](crate::wire::Status::SessionClosed); the other sessions go
//! on. The server's log lines go to stderr and are dropped when nobody reads it any more (a
//! starter that exited), never a panic.
//!
//! Files, one concern each:
//! * `mod.rs`: the options, the refusals and shutdowns, the constants, `Host` and [`serve`].
//! * `serve_loop.rs`: the event loop: the WaitSet, the busy phase, the rounds and liveness.
//! * `signals.rs`: the sticky record of SIGINT/SIGTERM chained in front of iceoryx2's handlers.
//! * `reclaim.rs`: closing the sessions of vanished clients.
//! * `jobs.rs`: the steps and resets that run on the worker pool, and their answers.
//! * `handlers.rs`: answering a request of each kind: decoding it and sending its reply.

mod handlers;
mod jobs;
mod reclaim;
mod serve_loop;
mod signals;

use crate::ipc::round::Rounds;
use crate::ipc::{self, RpcServer};
use crate::session::Sessions;
use crate::wire::{RequestHeader, ResponseHeader};
use anyhow::anyhow;
use iceoryx2::active_request::ActiveRequest;
use iceoryx2::port::notifier::{ListenerKey, Notifier};
use jobs::Jobs;
use rustc_hash::FxHashMap as HashMap;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

/// The service type of the server's ports (single-threaded event loop).
pub type ServerService = iceoryx2::service::ipc::Service;

type Request = ActiveRequest<ServerService, [u8], RequestHeader, [u8], ResponseHeader>;

/// Settings of `wmr-server serve`.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// Server name (see [`crate::ipc::validate_name`]).
    pub name: String,
    /// Env slots over all sessions.
    pub max_envs: usize,
    /// Clients connected at once.
    pub max_clients: usize,
    /// Upper bound of the adaptive spin after a round; 0 disables spinning.
    pub spin: Duration,
    /// Interval of the dead-client check.
    pub liveness: Duration,
    /// Threads that step large batches (see [`crate::session::PARALLEL_MIN_ENVS`]); 0 = one per
    /// available core.
    pub threads: usize,
    /// Exit once no client has been connected for this long (counted from the start too);
    /// `None` runs until SIGINT/SIGTERM.
    pub idle_exit: Option<Duration>,
    /// A session whose last step took at least this long steps on the worker pool while the
    /// request loop answers other sessions ([`BACKGROUND_MIN_STEP`]); `None`: never.
    pub background_min_step: Option<Duration>,
}

impl ServeOptions {
    /// Defaults for `name`: 4096 envs, 128 clients, 1 ms spin, 250 ms liveness interval, one
    /// stepping thread per core, no idle exit.
    pub fn new(name: &str) -> Self {
        Self {
            name: name.to_string(),
            max_envs: 4096,
            max_clients: 128,
            spin: Duration::from_micros(1000),
            liveness: Duration::from_millis(250),
            threads: 0,
            idle_exit: None,
            background_min_step: Some(BACKGROUND_MIN_STEP),
        }
    }
}

/// Why [`serve`] refused to start: another live server serves the name. A typed error, so
/// `serve` can announce it on stdout (`taken <name> <protocol>`) and exit with
/// [`crate::commands::serve::EXIT_NAME_TAKEN`] for starters to act on without reading prose.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NameTaken {
    /// The server name.
    pub name: String,
    /// Its request/response service.
    pub service: String,
}

impl std::fmt::Display for NameTaken {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "a wmr-server is already serving the name '{}' (service {}); stop it or pick another --name",
            self.name, self.service
        )
    }
}

impl std::error::Error for NameTaken {}

/// Why [`serve`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shutdown {
    /// A termination signal (SIGINT or SIGTERM) was received.
    Signal,
    /// The stop flag of [`serve_until`] was set.
    Stopped,
    /// No client was connected for [`ServeOptions::idle_exit`].
    Idle,
}

/// Writes one log line to stderr; a closed or full stderr (the starter that read it exited)
/// drops the line instead of panicking as `eprintln!` would.
#[macro_export]
macro_rules! log_line {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

/// The server's state: its ports, the session table and what the loop keeps between rounds.
struct Host {
    server: RpcServer<ServerService>,
    done: Notifier<ServerService>,
    rpc: ipc::RpcService<ServerService>,
    sessions: Sessions,
    /// Wake-up listener of each client, by `UniqueClientId::value()`.
    listeners: HashMap<u128, ListenerKey>,
    /// The rounds' request buffer and carried-over request ([`ipc::round`]).
    rounds: Rounds<Request>,
    scratch: Vec<u8>,
    /// When [`ipc::janitor::sweep`] last ran.
    last_sweep: Instant,
    /// Steps and resets running on the worker pool ([`Host::in_background`]).
    jobs: Jobs,
    /// [`ServeOptions::background_min_step`].
    background_min_step: Option<Duration>,
    /// How long the last step of each session took, by session id (timed while other sessions
    /// are open: only then can a step hold anyone up).
    step_cost: HashMap<u64, Duration>,
}

impl Host {
    /// A host of `opts` on the server port `server`, its service `rpc` and the answer notifier
    /// `done`, with no session open and no client known yet.
    fn new(
        opts: &ServeOptions,
        server: RpcServer<ServerService>,
        done: Notifier<ServerService>,
        rpc: ipc::RpcService<ServerService>,
    ) -> Self {
        Self {
            server,
            done,
            rpc,
            sessions: Sessions::new(opts.max_envs),
            listeners: HashMap::default(),
            rounds: Rounds::with_capacity(opts.max_clients),
            scratch: Vec::new(),
            last_sweep: Instant::now(),
            jobs: Jobs::new(),
            background_min_step: opts.background_min_step,
            step_cost: HashMap::default(),
        }
    }
}

/// Default of [`ServeOptions::background_min_step`]: a session whose last step took at least
/// this long is stepped on the worker pool while the request loop answers the other sessions,
/// when other sessions are open. Why: the loop answers a round's requests one after another,
/// so a batch that takes milliseconds (4096 envs, or 256 with 16 sinusoid terms) held up
/// every other client's step by as much: a one-env client beside such a batch kept 0.4 % of
/// its speed (`perf/fairness.py`). Measured, not estimated, so planning and disturbance
/// costs count; below it a step costs little more than handing it over (~10-20 us).
pub const BACKGROUND_MIN_STEP: Duration = Duration::from_micros(200);

/// A reset request at least this large (bincode bytes: ~450 envs' seeds, or fewer envs with
/// options), or one of a session of at least [`crate::session::PARALLEL_MIN_ENVS`] envs, runs
/// on the worker pool while other sessions are open, like a costly step: a reset of thousands
/// of envs with options each would otherwise hold every other client up.
pub const BACKGROUND_MIN_RESET_BYTES: usize = 4096;

/// Runs the server until SIGINT/SIGTERM; calls `ready` once it accepts requests.
///
/// Fails with a message naming the server name when another server already serves it.
pub fn serve(opts: &ServeOptions, ready: impl FnOnce() + Send) -> anyhow::Result<Shutdown> {
    serve_until(opts, ready, &AtomicBool::new(false))
}

/// [`serve`] that also returns (with [`Shutdown::Stopped`]) once `stop` is set; it is looked at
/// after every wake-up and at least every liveness interval. For in-process use (bench).
pub fn serve_until(opts: &ServeOptions, ready: impl FnOnce() + Send, stop: &AtomicBool) -> anyhow::Result<Shutdown> {
    // The request loop runs on a thread of the pool, so a large batch split with rayon runs
    // its first part right here and the other thread joins in when it is awake: no hand-off
    // and no wait for a wake-up when the batch is small or the other thread sleeps.
    worker_pool(opts.threads)?.install(|| serve_loop::serve_loop(opts, ready, stop))
}

/// The rayon pool a server steps batches on: `threads` threads, or one per core for 0.
pub fn worker_pool(threads: usize) -> anyhow::Result<rayon::ThreadPool> {
    let n = if threads == 0 { std::thread::available_parallelism().map_or(1, |n| n.get()) } else { threads };
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .thread_name(|i| format!("wmr-step-{i}"))
        .build()
        .map_err(|e| anyhow!("cannot start {n} stepping threads: {e}"))
}
