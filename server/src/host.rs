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
//! with [`Status::SessionClosed`]; the other sessions go on. The server's log lines go to
//! stderr and are dropped when nobody reads it any more (a starter that exited), never a panic.

use crate::ipc::round::{RoundIo, Rounds};
use crate::ipc::spin::AdaptiveSpin;
use crate::ipc::{self, Limits, RpcServer, ServiceNames};
use crate::session::{Autoreset, Failure, Handled, Reset, ResetBatch, Sessions, StepBuffers, StepIn, Taken};
use crate::wire::{
    EnvsRequest, HelloReply, HelloRequest, InfoReply, Message, OpenReply, OpenRequest, RequestHeader, RequestKind,
    ResetInfo, ResetRequest, ResponseHeader, Status, StepFlags, StepLayout, WireError, LAYOUT_FINGERPRINT,
    PROTOCOL_VERSION,
};
use anyhow::{anyhow, bail};
use iceoryx2::active_request::ActiveRequest;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::{ListenerKey, Notifier};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::request_response::RequestResponseCreateError;
use iceoryx2::waitset::WaitSetRunResult;
use iceoryx2_bb_posix::signal::SignalHandler;
use rustc_hash::FxHashMap as HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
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

/// What a job on the worker pool produced.
enum JobOutput {
    /// A step's outputs.
    Step(StepBuffers),
    /// A reset's reply bytes (observations, then the info) and their shape.
    Reset { bytes: Vec<u8>, n: u32, d: u32 },
}

/// The work of a background request, run on the taken session on the worker pool.
type Job = Box<dyn FnOnce(&mut Taken) -> Handled<JobOutput> + Send>;

/// A request finished on the worker pool: the session, its results, or its panic.
struct JobDone {
    id: u64,
    taken: Taken,
    /// The request's outputs, its refusal, or the message of its panic.
    result: Result<Result<JobOutput, Failure>, String>,
    took: Duration,
}

/// The transport side of a round: iceoryx2's receive, and the answer with its client's wake-up.
impl RoundIo for Host {
    type Request = Request;

    /// The next pending request, if any (a failure to receive is logged, and reads as none).
    fn receive(&mut self) -> Option<Request> {
        match self.server.receive() {
            Ok(r) => r,
            Err(e) => {
                crate::log_line!("wmr-server: receive failed: {e:?}");
                None
            }
        }
    }

    /// Answers `req` ([`Host::respond`]) and wakes its client (in case it stopped spinning and
    /// blocks).
    fn answer(&mut self, req: Request) {
        let origin = Self::origin(&req);
        self.respond(origin, req);
        if let Some(key) = self.listeners.get(&origin) {
            let _ = self.done.notify_single_listener(key);
        }
    }

    fn origin(req: &Request) -> u128 {
        req.origin().value()
    }
}

/// The background steps and resets of a server: their requests, waiting for [`JobDone`].
struct Jobs {
    tx: std::sync::mpsc::Sender<JobDone>,
    rx: std::sync::mpsc::Receiver<JobDone>,
    pending: HashMap<u64, (Request, RequestHeader)>,
    next: u64,
}

impl Jobs {
    fn new() -> Self {
        let (tx, rx) = std::sync::mpsc::channel();
        Self { tx, rx, pending: HashMap::default(), next: 0 }
    }
}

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
    worker_pool(opts.threads)?.install(|| serve_loop(opts, ready, stop))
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

fn serve_loop(opts: &ServeOptions, ready: impl FnOnce(), stop: &AtomicBool) -> anyhow::Result<Shutdown> {
    if opts.max_envs == 0 || opts.max_clients == 0 {
        bail!("--max-envs and --max-clients must be at least 1");
    }
    let names = ServiceNames::new(&opts.name)?;
    let limits = Limits { max_clients: opts.max_clients };
    let node = ipc::create_server_node::<ServerService>("wmr-server", opts.max_clients)?;
    let (rpc, server) = create_rpc_or_explain(&node, &names, limits, &opts.name)?;
    let wake = ipc::event_service(&node, &names.wake, limits)?;
    let done_ev = ipc::event_service(&node, &names.done, limits)?;
    let listener: Listener<ServerService> =
        wake.listener_builder().create().map_err(|e| anyhow!("cannot create the wake-up listener: {e:?}"))?;
    let done = done_ev.notifier_builder().create().map_err(|e| anyhow!("cannot create the answer notifier: {e:?}"))?;
    let waitset =
        WaitSetBuilder::new().create::<ServerService>().map_err(|e| anyhow!("cannot create the WaitSet: {e:?}"))?;
    let wake_guard =
        waitset.attach_notification(&listener).map_err(|e| anyhow!("cannot attach the listener: {e:?}"))?;
    let tick_guard =
        waitset.attach_interval(opts.liveness).map_err(|e| anyhow!("cannot attach the liveness interval: {e:?}"))?;

    let mut host = Host {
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
    };
    let mut pace = Pace {
        spin: AdaptiveSpin::new(Duration::from_micros(5), opts.spin),
        last_liveness: Instant::now(),
        idle_since: None,
    };
    // iceoryx2 installs its SIGINT/SIGTERM handlers on the first WaitSet call: make one before
    // announcing readiness, so a signal sent right after `ready` also shuts down cleanly.
    let first = signalled(&waitset)?;
    termination::install();
    if first || termination::requested() {
        return Ok(Shutdown::Signal);
    }
    ready();
    // with an idle exit: idle since the start, so a server nobody connects to exits too
    pace.idle_since = Some(Instant::now());

    loop {
        if termination::requested() {
            return Ok(Shutdown::Signal);
        }
        let mut woke = false;
        let mut tick = false;
        let blocked = Instant::now();
        let r = waitset
            .wait_and_process_once(|id| {
                woke |= id.has_event_from(&wake_guard);
                tick |= id.has_event_from(&tick_guard);
                CallbackProgression::Continue
            })
            .map_err(|e| anyhow!("WaitSet failed: {e:?}"))?;
        // An interrupt is any signal that cut the wait short (SIGCONT after a SIGSTOP, SIGTSTP,
        // SIGINT, SIGTERM): wait again, and the WaitSet reports SIGINT/SIGTERM as a termination
        // request on that next call.
        if terminated(r) {
            return Ok(Shutdown::Signal);
        }
        if stop.load(Ordering::Relaxed) {
            return Ok(Shutdown::Stopped);
        }
        if woke {
            pace.spin.blocked_for(blocked.elapsed());
        }
        if let Some(end) = host.serve_busy(&node, opts, &waitset, &listener, &mut pace, tick)? {
            return Ok(end);
        }
    }
}

/// The request loop's timing state: its spin, the last liveness check and since when no
/// client has been connected.
struct Pace {
    spin: AdaptiveSpin,
    last_liveness: Instant,
    idle_since: Option<Instant>,
}

/// One zero-timeout pass through the WaitSet: true when SIGINT or SIGTERM arrived.
fn signalled(waitset: &WaitSet<ServerService>) -> anyhow::Result<bool> {
    let r = waitset
        .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, Duration::ZERO)
        .map_err(|e| anyhow!("WaitSet failed: {e:?}"))?;
    Ok(terminated(r))
}

impl Host {
    /// The busy phase after a wake-up: serves rounds while requests keep coming within the
    /// spin window, checks liveness on the tick (or when it is due), and every millisecond
    /// goes through the WaitSet with a zero timeout so signals are noticed. Returns the
    /// shutdown a signal or the idle grace asks for.
    fn serve_busy(
        &mut self,
        node: &Node<ServerService>,
        opts: &ServeOptions,
        waitset: &WaitSet<ServerService>,
        listener: &Listener<ServerService>,
        pace: &mut Pace,
        mut tick: bool,
    ) -> anyhow::Result<Option<Shutdown>> {
        let mut since_signal_check = Instant::now();
        loop {
            if tick || pace.last_liveness.elapsed() >= opts.liveness {
                tick = false;
                if self.check_liveness(node, opts, pace) {
                    return Ok(Some(Shutdown::Idle));
                }
            }
            self.serve_round();
            self.finish_jobs();
            let more = if self.rounds.has_carried() {
                true
            } else if self.jobs.pending.is_empty() {
                pace.spin.spin(|| self.server.has_requests().unwrap_or(false).then_some(())).is_some()
            } else {
                // a background step runs: poll for it and for requests, yielding the core to it
                std::thread::yield_now();
                true
            };
            if !more {
                // Consume the wake-ups, then look once more: a request sent after the last poll
                // whose notification was coalesced would otherwise wait for the next one.
                let _ = listener.try_wait(|_| {});
                if !self.server.has_requests().unwrap_or(false) {
                    return Ok(None);
                }
            }
            if since_signal_check.elapsed() >= Duration::from_millis(1) {
                since_signal_check = Instant::now();
                if signalled(waitset)? {
                    return Ok(Some(Shutdown::Signal));
                }
            }
        }
    }

    /// Reclaims the sessions of vanished clients; true when no client has been connected for
    /// the idle grace.
    fn check_liveness(&mut self, node: &Node<ServerService>, opts: &ServeOptions, pace: &mut Pace) -> bool {
        let clients = self.reclaim(node);
        pace.last_liveness = Instant::now();
        if clients > 0 {
            pace.idle_since = None;
            return false;
        }
        let since = *pace.idle_since.get_or_insert(pace.last_liveness);
        opts.idle_exit.is_some_and(|grace| since.elapsed() >= grace)
    }
}

/// True when SIGINT or SIGTERM arrived (a WaitSet call ended on one, or the sticky flag of
/// [`termination`] is set). An interrupted wait is any signal (SIGCONT after a SIGSTOP,
/// SIGTSTP, ...): only the termination signals end the server.
fn terminated(r: WaitSetRunResult) -> bool {
    termination::requested()
        || match r {
            WaitSetRunResult::TerminationRequest => true,
            WaitSetRunResult::Interrupt => SignalHandler::termination_requested(),
            _ => false,
        }
}

/// A sticky record of SIGINT/SIGTERM, chained in front of iceoryx2's own handlers.
///
/// Why: iceoryx2 keeps only the last signal in one slot, which a later signal (SIGCONT right
/// after a SIGTERM) overwrites and which it clears whenever it zeroes new shared memory (a new
/// client's connection); a termination signal that came while the server was busy serving
/// could then be lost, and the server ran on. The handler only sets an atomic flag and calls
/// the handler it replaced (iceoryx2's), so the WaitSet still sees the signal as before.
mod termination {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    use std::sync::Once;

    static REQUESTED: AtomicBool = AtomicBool::new(false);
    static PREVIOUS: [AtomicUsize; 2] = [AtomicUsize::new(0), AtomicUsize::new(0)];
    const SIGNALS: [libc::c_int; 2] = [libc::SIGINT, libc::SIGTERM];

    extern "C" fn handler(sig: libc::c_int) {
        REQUESTED.store(true, Ordering::SeqCst);
        let i = usize::from(sig == libc::SIGTERM);
        let prev = PREVIOUS[i].load(Ordering::SeqCst);
        if prev != libc::SIG_DFL && prev != libc::SIG_IGN && prev != handler as *const () as usize {
            // SAFETY: `prev` is the plain (non-SA_SIGINFO, checked at install) handler that was
            // installed for `sig`; calling it with the signal number is what the kernel would do.
            let f: extern "C" fn(libc::c_int) = unsafe { std::mem::transmute(prev) };
            f(sig);
        }
    }

    /// Installs the handler in front of the current ones (iceoryx2's), once per process.
    pub fn install() {
        static ONCE: Once = Once::new();
        ONCE.call_once(|| {
            for (i, sig) in SIGNALS.iter().enumerate() {
                // SAFETY: sigaction with a valid signal number and valid pointers only reads and
                // writes the given structs; a zeroed sigaction is valid.
                unsafe {
                    let mut old: libc::sigaction = std::mem::zeroed();
                    libc::sigaction(*sig, std::ptr::null(), &mut old);
                    if old.sa_flags & libc::SA_SIGINFO != 0 {
                        continue; // not a handler we can chain to; keep iceoryx2's alone
                    }
                    PREVIOUS[i].store(old.sa_sigaction, Ordering::SeqCst);
                    let mut new = old;
                    new.sa_sigaction = handler as *const () as usize;
                    libc::sigaction(*sig, &new, std::ptr::null_mut());
                }
            }
        });
    }

    /// True once SIGINT or SIGTERM arrived after [`install`].
    pub fn requested() -> bool {
        REQUESTED.load(Ordering::SeqCst)
    }
}

fn create_rpc_or_explain(
    node: &Node<ServerService>,
    names: &ServiceNames,
    limits: Limits,
    name: &str,
) -> anyhow::Result<(ipc::RpcService<ServerService>, RpcServer<ServerService>)> {
    let make_server = |rpc: &ipc::RpcService<ServerService>| {
        rpc.server_builder()
            .initial_max_slice_len(64 * 1024)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
    };
    let refused = || anyhow::Error::new(NameTaken { name: name.to_string(), service: names.rpc.to_string() });
    match ipc::create_rpc(node, names, limits) {
        Ok(rpc) => {
            let server = make_server(&rpc).map_err(|e| anyhow!("cannot create the server port: {e:?}"))?;
            Ok((rpc, server))
        }
        Err(RequestResponseCreateError::AlreadyExists)
        | Err(RequestResponseCreateError::IsBeingCreatedByAnotherInstance) => {
            // Either served, or still held by clients of a server that died (its own ports
            // were removed by the dead-node cleanup when our node was created). In the second
            // case take the service over; max_servers(1) makes a racing second server fail.
            let rpc = ipc::open_rpc(node, names)
                .map_err(|e| anyhow!("the service {} for '{name}' exists but cannot be opened: {e:?}", names.rpc))?;
            if rpc.dynamic_config().number_of_servers() > 0 {
                return Err(refused());
            }
            let server = make_server(&rpc).map_err(|_| refused())?;
            Ok((rpc, server))
        }
        Err(e) => bail!("cannot create the service {} for '{name}': {e:?}", names.rpc),
    }
}

impl Host {
    /// Closes sessions of client ports that are gone, after iceoryx2's dead-node cleanup;
    /// returns the number of clients still connected.
    fn reclaim(&mut self, node: &Node<ServerService>) -> usize {
        let _ = node.try_cleanup_dead_nodes();
        if self.last_sweep.elapsed() >= ipc::janitor::MIN_AGE / 2 {
            ipc::janitor::sweep::<ServerService>(node.config());
            self.last_sweep = Instant::now();
        }
        let mut alive: Vec<u128> = Vec::new();
        self.rpc.dynamic_config().list_clients(|c| {
            alive.push(c.client_id.value());
            CallbackProgression::Continue
        });
        let n = self.sessions.reclaim(|owner| alive.contains(&owner));
        let sessions = &self.sessions;
        self.step_cost.retain(|id, _| sessions.is_open(*id));
        self.listeners.retain(|id, _| alive.contains(id));
        if n > 0 {
            crate::log_line!(
                "wmr-server: reclaimed {n} session(s) of vanished clients; {} of {} env slots free",
                self.sessions.free_envs(),
                self.sessions.max_envs()
            );
        }
        alive.len()
    }

    /// Serves one round ([`ipc::round`]: one request per client before any client's second).
    fn serve_round(&mut self) {
        let mut rounds = std::mem::take(&mut self.rounds);
        rounds.serve(self);
        self.rounds = rounds;
    }

    /// Starts a big step or reset of a session on the worker pool ([`BACKGROUND_MIN_STEP`],
    /// [`BACKGROUND_MIN_RESET_BYTES`]) and keeps its request until [`Self::finish_jobs`]
    /// answers it; gives the request back for the usual path otherwise (any other request, a
    /// small batch, no other session open, or anything the usual path must refuse).
    fn in_background(&mut self, origin: u128, req: Request) -> Option<Request> {
        let h = *req.user_header();
        if self.sessions.len() < 2 || h.protocol != PROTOCOL_VERSION || h.fingerprint != LAYOUT_FINGERPRINT {
            return Some(req);
        }
        let job: Job = if h.kind == RequestKind::Step as u32 {
            let costly = |min: Duration| self.step_cost.get(&h.session).is_some_and(|c| *c >= min);
            if !self.background_min_step.is_some_and(costly) {
                return Some(req);
            }
            let n = h.n_envs as usize;
            let Some(flags) = StepFlags::from_u32(h.flags) else { return Some(req) };
            let Ok(input) = (StepLayout { n, obs_dim: 0, flags }).request(req.payload()) else { return Some(req) };
            let (actions, modes, seeds) = (input.actions.to_vec(), input.modes.to_vec(), input.seeds.to_vec());
            Box::new(move |taken: &mut Taken| {
                let (n, d) = taken.shape();
                let same = flags.autoreset == Autoreset::SameStep;
                let mut b = StepBuffers::with(n, d, same, flags.metrics);
                let input = StepIn { actions: &actions, modes: &modes, seeds: &seeds, autoreset: flags.autoreset };
                taken.step(input, |_, _| Ok(b.out()))?;
                Ok(JobOutput::Step(b))
            })
        } else if h.kind == RequestKind::Reset as u32 {
            let big_session =
                self.sessions.shape(origin, h.session).is_ok_and(|(n, _)| n >= crate::session::PARALLEL_MIN_ENVS);
            if self.background_min_step.is_none() || (req.payload().len() < BACKGROUND_MIN_RESET_BYTES && !big_session)
            {
                return Some(req);
            }
            let payload = req.payload().to_vec();
            Box::new(move |taken: &mut Taken| {
                let mut bytes = Vec::new();
                let (n, d) = run_reset(&payload, taken, &mut bytes)?;
                Ok(JobOutput::Reset { bytes, n, d })
            })
        } else {
            return Some(req);
        };
        let Ok(mut taken) = self.sessions.take(origin, h.session) else { return Some(req) };
        let id = self.jobs.next;
        self.jobs.next += 1;
        let tx = self.jobs.tx.clone();
        rayon::spawn(move || {
            let started = Instant::now();
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| job(&mut taken)))
                .map_err(|p| crate::session::panic_message(&*p));
            let _ = tx.send(JobDone { id, taken, result, took: started.elapsed() });
        });
        self.jobs.pending.insert(id, (req, h));
        None
    }

    /// Answers the background steps and resets that finished, and wakes their clients.
    fn finish_jobs(&mut self) {
        while let Ok(done) = self.jobs.rx.try_recv() {
            let Some((req, h)) = self.jobs.pending.remove(&done.id) else { continue };
            let origin = req.origin().value();
            let (n, d) = done.taken.shape();
            match done.result {
                Ok(Ok(out)) => {
                    self.sessions.put(done.taken);
                    let sent = match out {
                        JobOutput::Step(b) => {
                            self.step_cost.insert(h.session, done.took);
                            send_step(&req, &h, n, d, &b)
                        }
                        JobOutput::Reset { bytes, n, d } => send_bytes(&req, &h, &bytes, n, d),
                    };
                    if let Err(f) = sent {
                        crate::log_line!("wmr-server: {}", f.message);
                    }
                }
                Ok(Err(f)) => {
                    self.sessions.put(done.taken);
                    send_failure(&req, &h, &f);
                }
                Err(msg) => {
                    // back in the table, then closed as any session whose request panicked
                    self.sessions.put(done.taken);
                    let what = if h.kind == RequestKind::Reset as u32 { "a Reset request" } else { "a Step request" };
                    let f = self.sessions.close_panicked(origin, h.session, what, &msg);
                    crate::log_line!("wmr-server: {}", f.message);
                    send_failure(&req, &h, &f);
                }
            }
            if let Some(key) = self.listeners.get(&origin) {
                let _ = self.done.notify_single_listener(key);
            }
        }
    }

    /// Answers one request. A panic in its handling (a bug) closes the request's session, so
    /// one session's failure never takes the server and the other sessions down.
    fn respond(&mut self, origin: u128, req: Request) {
        let Some(req) = self.in_background(origin, req) else { return };
        let h = *req.user_header();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.handle(origin, &h, &req)));
        match r {
            Ok(Ok(())) => {}
            Ok(Err(f)) => send_failure(&req, &h, &f),
            Err(p) => {
                let kind =
                    RequestKind::from_u32(h.kind).map_or_else(|| format!("kind {}", h.kind), |k| format!("{k:?}"));
                let msg = crate::session::panic_message(&*p);
                let f = self.sessions.close_panicked(origin, h.session, &format!("a {kind} request"), &msg);
                crate::log_line!("wmr-server: {}", f.message);
                send_failure(&req, &h, &f);
            }
        }
    }

    fn handle(&mut self, origin: u128, h: &RequestHeader, req: &Request) -> Result<(), Failure> {
        if h.protocol != PROTOCOL_VERSION || h.fingerprint != LAYOUT_FINGERPRINT {
            return Err(Failure::new(
                Status::VersionMismatch,
                format!(
                    "protocol mismatch: client speaks version {} (layout {:#018x}), server speaks version {} (layout {:#018x}); rebuild the client against this server",
                    h.protocol, h.fingerprint, PROTOCOL_VERSION, LAYOUT_FINGERPRINT
                ),
            ));
        }
        let Some(kind) = RequestKind::from_u32(h.kind) else {
            return Err(Failure::new(Status::BadRequest, format!("unknown request kind {}", h.kind)));
        };
        match kind {
            RequestKind::Hello => self.hello(origin, h, req),
            RequestKind::Open => self.open(origin, h, req),
            RequestKind::Spec => self.spec(origin, h, req),
            RequestKind::Reset => self.reset(origin, h, req),
            RequestKind::Step => self.step(origin, h, req),
            RequestKind::Metrics => self.metrics(origin, h, req),
            RequestKind::State => self.state(origin, h, req),
            RequestKind::Info => self.info(origin, h, req),
            RequestKind::Close => {
                self.sessions.close(origin, h.session)?;
                send_bytes(req, h, &[], 0, 0)
            }
        }
    }

    /// Hello: remembers the client's wake-up listener, answers with the server's figures.
    fn hello(&mut self, origin: u128, h: &RequestHeader, req: &Request) -> Result<(), Failure> {
        let hello = HelloRequest::decode(req.payload()).map_err(bad_request)?;
        let schema = crate::wire::schema_fingerprint();
        if hello.schema != schema {
            return Err(Failure::new(
                Status::VersionMismatch,
                format!(
                    "the client's config and option fields (schema {:#018x}) differ from the server's ({schema:#018x}): they were built from different sources; rebuild the client against this server",
                    hello.schema
                ),
            ));
        }
        let mut key = None;
        self.done.for_each_listener(|m, d| {
            if d.listener_id.value() == hello.listener_id {
                key = Some(m.listener_key());
                CallbackProgression::Stop
            } else {
                CallbackProgression::Continue
            }
        });
        let Some(k) = key else {
            return Err(Failure::new(
                Status::BadRequest,
                "hello: no listener with that id on the answer event service",
            ));
        };
        self.listeners.insert(origin, k);
        let reply = HelloReply {
            server_version: env!("CARGO_PKG_VERSION").to_string(),
            protocol: PROTOCOL_VERSION,
            max_envs: self.sessions.max_envs(),
            free_envs: self.sessions.free_envs(),
            pid: std::process::id(),
        };
        reply_with(&mut self.scratch, req, h, &reply, 0, 0)
    }

    /// Open: a session of the request's config, its autoresets starting episodes with the
    /// request's reset options.
    fn open(&mut self, origin: u128, h: &RequestHeader, req: &Request) -> Result<(), Failure> {
        let open = OpenRequest::decode(req.payload()).map_err(bad_request)?;
        let o = self.sessions.open_with(origin, open.n_envs, open.config, open.reset_options)?;
        let spec = self.sessions.spec(origin, o.session)?.clone();
        let reply = OpenReply { session: o.session, n_envs: o.n_envs, obs_dim: o.obs_dim, spec };
        reply_with(&mut self.scratch, req, h, &reply, o.n_envs as u32, o.obs_dim as u32)
    }

    fn spec(&mut self, origin: u128, h: &RequestHeader, req: &Request) -> Result<(), Failure> {
        let spec = self.sessions.spec(origin, h.session)?;
        reply_with(&mut self.scratch, req, h, spec, 0, 0)
    }

    fn reset(&mut self, origin: u128, h: &RequestHeader, req: &Request) -> Result<(), Failure> {
        let mut target = InTable { sessions: &mut self.sessions, owner: origin, id: h.session };
        let (n, d) = run_reset(req.payload(), &mut target, &mut self.scratch)?;
        send_bytes(req, h, &self.scratch, n, d)
    }

    /// Step: the engine writes its results straight into the loaned response.
    fn step(&mut self, origin: u128, h: &RequestHeader, req: &Request) -> Result<(), Failure> {
        let n = h.n_envs as usize;
        let flags = StepFlags::from_u32(h.flags)
            .ok_or_else(|| Failure::new(Status::BadRequest, format!("unknown step flags {:#x}", h.flags)))?;
        let input = StepLayout { n, obs_dim: 0, flags }
            .request(req.payload())
            .map_err(|e| Failure::new(Status::BadRequest, e.to_string()))?;
        let mut resp = None;
        let slot = &mut resp;
        // a step's cost only matters while other sessions could wait behind it
        // (`in_background`): a lone session's step is not timed
        let started = (self.sessions.len() > 1).then(Instant::now);
        let stepped = self.sessions.step(origin, h.session, input, move |n, d| {
            let layout = StepLayout { n, obs_dim: d, flags };
            let r = slot.insert(
                req.loan_slice(layout.response_len())
                    .map_err(|e| Failure::new(Status::Internal, format!("cannot loan the response: {e:?}")))?,
            );
            *r.user_header_mut() = ok_header(h, n as u32, d as u32);
            layout.step_out(r.payload_mut()).map_err(|e| Failure::new(Status::Internal, e.to_string()))
        });
        let took = started.map(|t| t.elapsed());
        let sent = stepped.and_then(|()| {
            let resp = resp.expect("a step that succeeded loaned its response");
            resp.send().map_err(|e| Failure::new(Status::Internal, format!("cannot send the response: {e:?}")))
        });
        // bookkeeping after the answer is on its way
        if let Some(took) = took {
            self.step_cost.insert(h.session, took);
        }
        sent.map(drop)
    }

    fn metrics(&mut self, origin: u128, h: &RequestHeader, req: &Request) -> Result<(), Failure> {
        let m = envs_request(req.payload())?;
        let metrics = self.sessions.metrics(origin, h.session, m.envs.as_deref())?;
        let rows = crate::wire::query::metrics_rows(&metrics);
        send_bytes(req, h, bytemuck::cast_slice(&rows), metrics.len() as u32, 0)
    }

    fn state(&mut self, origin: u128, h: &RequestHeader, req: &Request) -> Result<(), Failure> {
        let (n, _) = self.sessions.shape(origin, h.session)?;
        let mut out = vec![0f64; n * crate::wire::STATE_COLUMNS.len()];
        self.sessions.state(origin, h.session, &mut out)?;
        send_bytes(req, h, bytemuck::cast_slice(&out), n as u32, 0)
    }

    fn info(&mut self, origin: u128, h: &RequestHeader, req: &Request) -> Result<(), Failure> {
        let i = envs_request(req.payload())?;
        let info = InfoReply(self.sessions.info(origin, h.session, i.envs.as_deref())?);
        reply_with(&mut self.scratch, req, h, &info, 0, 0)
    }
}

/// A metrics or info request; an empty payload asks for every env.
fn envs_request(payload: &[u8]) -> Result<EnvsRequest, Failure> {
    if payload.is_empty() {
        return Ok(EnvsRequest { envs: None });
    }
    EnvsRequest::decode(payload).map_err(bad_request)
}

/// A payload that does not decode: a malformed request.
fn bad_request(e: WireError) -> Failure {
    Failure::new(Status::BadRequest, e.0)
}

/// What a reset request resets: a session in the table, or one taken out of it to run on the
/// worker pool.
trait ResetTarget {
    fn reset(&mut self, batch: ResetBatch<'_>) -> Handled<Reset>;
}

/// Session `id` of `owner` in the table.
struct InTable<'a> {
    sessions: &'a mut Sessions,
    owner: u128,
    id: u64,
}

impl ResetTarget for InTable<'_> {
    fn reset(&mut self, batch: ResetBatch<'_>) -> Handled<Reset> {
        self.sessions.reset(self.owner, self.id, batch)
    }
}

impl ResetTarget for Taken {
    fn reset(&mut self, batch: ResetBatch<'_>) -> Handled<Reset> {
        Taken::reset(self, batch)
    }
}

/// Runs the reset request `payload` on `target` and writes its reply into `out` (the first
/// observations, then, with `with_info`, the reset info); returns the reply's number of
/// observations and their length.
fn run_reset(payload: &[u8], target: &mut impl ResetTarget, out: &mut Vec<u8>) -> Result<(u32, u32), Failure> {
    let r = ResetRequest::decode(payload).map_err(bad_request)?;
    let batch = ResetBatch { envs: r.envs.as_deref(), seeds: &r.seeds, options: &r.options, with_info: r.with_info };
    let reset = target.reset(batch)?;
    let d = reset.obs_dim;
    let info = r.with_info.then_some(ResetInfo(reset.info));
    crate::wire::reset::encode_reply(&reset.obs, info.as_ref(), out)
        .map_err(|e| Failure::new(Status::Internal, e.0))?;
    Ok(((reset.obs.len() / d.max(1)) as u32, d as u32))
}

/// Sends `value` as a reply, encoded into `scratch`, the host's reused buffer, passed apart
/// from the session table so that a reply can borrow from the table (the spec is encoded where
/// it lies, not cloned first).
fn reply_with<T: Message>(
    scratch: &mut Vec<u8>,
    req: &Request,
    h: &RequestHeader,
    value: &T,
    n: u32,
    d: u32,
) -> Result<(), Failure> {
    scratch.clear();
    value.encode_into(scratch).map_err(|e| Failure::new(Status::Internal, e.0))?;
    send_bytes(req, h, scratch, n, d)
}

fn ok_header(h: &RequestHeader, n: u32, d: u32) -> ResponseHeader {
    ResponseHeader {
        protocol: PROTOCOL_VERSION,
        status: Status::Ok as u32,
        fingerprint: LAYOUT_FINGERPRINT,
        seq: h.seq,
        n_envs: n,
        obs_dim: d,
    }
}

fn send_bytes(req: &Request, h: &RequestHeader, bytes: &[u8], n: u32, d: u32) -> Result<(), Failure> {
    let mut resp = req
        .loan_slice(bytes.len())
        .map_err(|e| Failure::new(Status::Internal, format!("cannot loan the response: {e:?}")))?;
    resp.payload_mut().copy_from_slice(bytes);
    *resp.user_header_mut() = ok_header(h, n, d);
    resp.send().map_err(|e| Failure::new(Status::Internal, format!("cannot send the response: {e:?}")))
}

/// Answers a step with results computed elsewhere ([`Host::finish_jobs`]).
fn send_step(req: &Request, h: &RequestHeader, n: usize, d: usize, b: &StepBuffers) -> Result<(), Failure> {
    let flags = StepFlags::from_u32(h.flags).unwrap_or_default();
    let layout = StepLayout { n, obs_dim: d, flags };
    let mut r = req
        .loan_slice(layout.response_len())
        .map_err(|e| Failure::new(Status::Internal, format!("cannot loan the response: {e:?}")))?;
    *r.user_header_mut() = ok_header(h, n as u32, d as u32);
    let out = layout.step_out(r.payload_mut()).map_err(|e| Failure::new(Status::Internal, e.to_string()))?;
    out.obs.copy_from_slice(&b.obs);
    out.reward.copy_from_slice(&b.reward);
    out.applied.copy_from_slice(&b.applied);
    out.terminated.copy_from_slice(&b.terminated);
    out.truncated.copy_from_slice(&b.truncated);
    out.success.copy_from_slice(&b.success);
    out.final_obs.copy_from_slice(&b.final_obs);
    out.metrics.copy_from_slice(&b.metrics);
    r.send().map_err(|e| Failure::new(Status::Internal, format!("cannot send the response: {e:?}")))
}

fn send_failure(req: &Request, h: &RequestHeader, f: &Failure) {
    let msg = f.message.as_bytes();
    match req.loan_slice(msg.len()) {
        Ok(mut resp) => {
            resp.payload_mut().copy_from_slice(msg);
            *resp.user_header_mut() = ResponseHeader { status: f.status as u32, ..ok_header(h, 0, 0) };
            if let Err(e) = resp.send() {
                crate::log_line!("wmr-server: cannot send an error response: {e:?}");
            }
        }
        Err(e) => crate::log_line!("wmr-server: cannot loan an error response: {e:?}"),
    }
}
