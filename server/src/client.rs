//! The Rust client of `wmr-server serve`, used by the end-to-end tests and by the Python module.
//!
//! It never blocks forever: after sending a request it spins briefly (adaptive budget, see
//! [`crate::ipc::spin`]), then waits on its wake-up event in bounded slices
//! ([`ConnectOptions::slice`], 20 ms by default). Between slices it calls the optional
//! [`WaitHook`] (Python checks Ctrl-C there) and, every [`ConnectOptions::liveness_every`],
//! checks that the server is still alive, so a dead server is reported within
//! ~`liveness_every` + one slice (< 1 s with the defaults) as [`ClientError::ServerGone`].
//!
//! Every wait is bounded: finding the server, creating the ports and the hello exchange
//! together by [`ConnectOptions::connect_timeout`]; every later request by
//! [`ConnectOptions::request_timeout`] ([`DEFAULT_REQUEST_TIMEOUT`], 10 s, by default), after
//! which it fails with [`ClientError::Timeout`] naming the server and its pid (a server that is
//! alive but does not answer: stopped with SIGSTOP, or overloaded). The wait hook runs in every
//! wait, the connect included.
//! Liveness: the server port's connection state (a clean shutdown removes it), then the
//! server's process (pid from the hello reply, `/proc/<pid>/stat`, one file read), and where
//! `/proc` cannot tell, iceoryx2's node state (a walk over all nodes, which costs milliseconds
//! once there are dozens of clients, so it is only the fallback).
//!
//! Ports use `ipc_threadsafe::Service`, so a [`Client`] is `Send` and the Python module can
//! release the GIL while it waits.

use crate::ipc::spin::AdaptiveSpin;
use crate::ipc::{self, Liveness, RpcClient, RpcService, ServiceNames};
use crate::session::{Autoreset, StepIn, StepOut};
use crate::task::{EpisodeInfo, ResetOptions, SpaceSpec, TaskConfig, N_METRIC_COLUMNS};
use crate::wire::{
    pod, EnvsRequest, HelloReply, HelloRequest, InfoReply, Message, OpenReply, OpenRequest, RequestHeader, RequestKind,
    ResetRequest, ResponseHeader, Status, StepFlags, StepLayout, StepRequestMut, StepResponseView, WireError,
    LAYOUT_FINGERPRINT, PROTOCOL_VERSION,
};
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::request_response::RequestResponseOpenError;
use std::time::{Duration, Instant};

/// Service type of the client's ports (thread-safe, so the client is `Send`).
pub type ClientService = iceoryx2::service::ipc_threadsafe::Service;

/// A request on its way, and its answer.
type Pending = iceoryx2::pending_response::PendingResponse<ClientService, [u8], RequestHeader, [u8], ResponseHeader>;
type Answer = iceoryx2::response::Response<ClientService, [u8], ResponseHeader>;

/// Called between wait slices; an `Err` aborts the wait with [`ClientError::Interrupted`].
pub type WaitHook = Box<dyn FnMut() -> Result<(), String> + Send>;

/// Called once in a call whose answer has not come within [`QUICK_POLLS`] polls, before the
/// rest of its wait (see [`Client::set_slow_hook`]).
pub type SlowHook = Box<dyn FnMut() + Send>;

/// Polls of an answer (each one yield of the CPU, ~0.2 us) after which a call counts as slow
/// for the [`SlowHook`]: a one-env step answers within ~15 polls on an idle server.
pub const QUICK_POLLS: u32 = 32;

/// Errors of the client.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// The server answered with an error status.
    #[error("{message}")]
    Server {
        /// The status code.
        status: Status,
        /// The server's message naming the problem.
        message: String,
    },
    /// No server serves the name.
    #[error("no wmr-server is serving '{name}' (waited {waited:?}); start one with `wmr-server serve --name {name}`")]
    NoServer {
        /// The server name.
        name: String,
        /// How long connect waited.
        waited: Duration,
    },
    /// The server runs as another user: the client never talks to it.
    #[error(
        "the wmr-server serving '{name}' (pid {pid}) runs as uid {server_uid}, not as this user (uid {uid}): \
         refusing to attach; use a server name of your own (server_name=... or $WMR_GYM_SERVER) or a private \
         iceoryx2 namespace ($WMR_GYM_IPC_ROOT, $WMR_GYM_IPC_PREFIX)"
    )]
    ForeignServer {
        /// The server name.
        name: String,
        /// The server's process id.
        pid: u32,
        /// The uid the server runs as.
        server_uid: u32,
        /// This process's uid.
        uid: u32,
    },
    /// The server died or shut down while the client was connected.
    #[error("the wmr-server serving '{0}' is gone (it died or shut down)")]
    ServerGone(String),
    /// No answer within the request timeout (or, in the hello exchange, the connect timeout).
    #[error("no answer from the wmr-server serving '{name}' (pid {pid}) within {after:?}: {why}")]
    Timeout {
        /// The server name.
        name: String,
        /// The server's process id (0 when unknown).
        pid: u32,
        /// The timeout.
        after: Duration,
        /// What the server's process state says ([`silence_cause`]).
        why: &'static str,
    },
    /// The wait hook asked to stop (e.g. Ctrl-C in Python).
    #[error("interrupted: {0}")]
    Interrupted(String),
    /// iceoryx2 failed.
    #[error("iceoryx2: {0}")]
    Transport(String),
    /// The answer did not have the expected shape.
    #[error("protocol: {0}")]
    Protocol(String),
}

impl ClientError {
    /// The server's status, if this is an error response.
    pub fn status(&self) -> Option<Status> {
        match self {
            ClientError::Server { status, .. } => Some(*status),
            _ => None,
        }
    }
}

/// Result of client calls.
pub type ClientResult<T> = Result<T, ClientError>;

fn transport<E: std::fmt::Debug>(what: &str) -> impl FnOnce(E) -> ClientError + '_ {
    move |e| ClientError::Transport(format!("{what}: {e:?}"))
}

/// Copies a raw answer region into the caller's buffer of the same length.
fn copy_exact<T: Copy>(what: &str, got: Result<&[T], WireError>, out: &mut [T]) -> ClientResult<()> {
    let got = got.map_err(|e| ClientError::Protocol(e.0))?;
    if got.len() != out.len() {
        return Err(ClientError::Protocol(format!(
            "{what} answer has {} values, the buffer holds {}",
            got.len(),
            out.len()
        )));
    }
    out.copy_from_slice(got);
    Ok(())
}

/// A payload that does not read as its kind says: the server broke the protocol.
fn protocol(e: WireError) -> ClientError {
    ClientError::Protocol(e.0)
}

/// Default [`ConnectOptions::request_timeout`]: far above any request's duration (the largest,
/// a reset of 4096 envs, takes well under a second), low enough that a stalled server is
/// reported while someone still looks.
pub const DEFAULT_REQUEST_TIMEOUT: Duration = Duration::from_secs(10);

/// Settings of a connection.
#[derive(Debug, Clone)]
pub struct ConnectOptions {
    /// How long [`Client::connect`] may take in all: waiting for a server to appear, opening
    /// the ports and the hello exchange.
    pub connect_timeout: Duration,
    /// Longest wait for one answer after the connect; `None` waits as long as the server lives.
    pub request_timeout: Option<Duration>,
    /// Length of one blocking wait slice.
    pub slice: Duration,
    /// Interval of the server liveness check while waiting.
    pub liveness_every: Duration,
    /// Upper bound of the adaptive spin before blocking; 0 disables spinning.
    pub spin: Duration,
    /// Protocol version put in request headers; only tests change it (to check the server's
    /// refusal).
    pub protocol: u32,
    /// Layout fingerprint put in request headers; only tests change it.
    pub fingerprint: u64,
}

impl Default for ConnectOptions {
    fn default() -> Self {
        Self {
            connect_timeout: Duration::from_secs(5),
            request_timeout: Some(DEFAULT_REQUEST_TIMEOUT),
            slice: Duration::from_millis(20),
            liveness_every: Duration::from_millis(200),
            spin: Duration::from_micros(1000),
            protocol: PROTOCOL_VERSION,
            fingerprint: LAYOUT_FINGERPRINT,
        }
    }
}

/// An open session: K envs on the server, addressed by `id`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SessionInfo {
    /// Session id.
    pub id: u64,
    /// Number of envs.
    pub n_envs: usize,
    /// Observation length per env.
    pub obs_dim: usize,
}

/// A connection to one server.
pub struct Client {
    name: String,
    node: Node<ClientService>,
    _rpc: RpcService<ClientService>,
    port: RpcClient<ClientService>,
    wake: Notifier<ClientService>,
    done: Listener<ClientService>,
    server_node: u128,
    opts: ConnectOptions,
    seq: u64,
    spin: AdaptiveSpin,
    hook: Option<WaitHook>,
    slow: Option<SlowHook>,
    hello: HelloReply,
}

impl std::fmt::Debug for Client {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Client").field("name", &self.name).field("hello", &self.hello).finish_non_exhaustive()
    }
}

impl Client {
    /// Connects to the server `name` with default options, waiting up to `timeout` for it.
    pub fn connect(name: &str, timeout: Duration) -> ClientResult<Self> {
        Self::connect_with(name, ConnectOptions { connect_timeout: timeout, ..ConnectOptions::default() })
    }

    /// Connects with explicit options and checks the protocol version (hello).
    pub fn connect_with(name: &str, opts: ConnectOptions) -> ClientResult<Self> {
        Self::connect_with_hook(name, opts, None)
    }

    /// [`Self::connect_with`] with a wait hook (see [`Self::set_wait_hook`]) that already runs
    /// while the connect waits, so a Ctrl-C interrupts it too.
    pub fn connect_with_hook(name: &str, opts: ConnectOptions, mut hook: Option<WaitHook>) -> ClientResult<Self> {
        let names = ServiceNames::new(name).map_err(|e| ClientError::Protocol(e.to_string()))?;
        let start = Instant::now();
        let node =
            ipc::create_node::<ClientService>("wmr-client").map_err(|e| ClientError::Transport(format!("{e:#}")))?;
        let (rpc, server_node) = find_server(&node, &names, name, &opts, start, &mut hook)?;
        check_same_user(name, ipc::node_pid(server_node))?;
        let port = rpc
            .client_builder()
            .initial_max_slice_len(4096)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| ClientError::Server {
                status: Status::Capacity,
                message: format!("cannot connect to '{name}': {e:?} (all client slots taken? see --max-clients)"),
            })?;
        let wake = ipc::open_event(&node, &names.wake)
            .and_then(|ev| ev.notifier_builder().create().map_err(|e| anyhow::anyhow!("wake-up notifier: {e:?}")))
            .map_err(|e| ClientError::Transport(format!("{e:#}")))?;
        let done = ipc::open_event(&node, &names.done)
            .and_then(|ev| ev.listener_builder().create().map_err(|e| anyhow::anyhow!("answer listener: {e:?}")))
            .map_err(|e| ClientError::Transport(format!("{e:#}")))?;
        let spin = AdaptiveSpin::new(Duration::from_micros(5), opts.spin);
        let request_timeout = opts.request_timeout;
        let mut client = Self {
            name: name.to_string(),
            node,
            _rpc: rpc,
            port,
            wake,
            done,
            server_node,
            opts,
            seq: 0,
            spin,
            hook,
            slow: None,
            // the pid until the hello tells: the one in the server's node id
            hello: HelloReply {
                server_version: String::new(),
                protocol: 0,
                max_envs: 0,
                free_envs: 0,
                pid: ipc::node_pid(server_node),
            },
        };
        let hello = HelloRequest { listener_id: client.done.id().value(), schema: crate::wire::schema_fingerprint() };
        let req = hello.encode().map_err(protocol)?;
        // the hello gets what is left of the connect timeout, and at least one fair try: a
        // client stopped (SIGSTOP, a debugger) past its deadline must not blame a live server
        let left = client.opts.connect_timeout.saturating_sub(start.elapsed()).max(MIN_HELLO_WAIT);
        client.opts.request_timeout = Some(request_timeout.map_or(left, |t| t.min(left)));
        client.hello = client.message_call(RequestKind::Hello, 0, &req)?;
        client.opts.request_timeout = request_timeout;
        Ok(client)
    }

    /// The server's process id (from its hello, or from its node id before the hello).
    pub fn server_pid(&self) -> u32 {
        self.hello.pid
    }

    /// The server's hello reply (version, capacity, pid).
    pub fn server_info(&self) -> &HelloReply {
        &self.hello
    }

    /// The server name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Installs (or removes) the hook called between wait slices.
    pub fn set_wait_hook(&mut self, hook: Option<WaitHook>) {
        self.hook = hook;
    }

    /// Installs (or removes) the hook called once per call that is slow to be answered (not
    /// within [`QUICK_POLLS`] polls), before it waits on: the Python module keeps the GIL
    /// through a quick one-env step and lets it go there (`client-py/src/gil.rs`).
    pub fn set_slow_hook(&mut self, hook: Option<SlowHook>) {
        self.slow = hook;
    }

    /// Opens a session of `n_envs` envs of the task `config`.
    pub fn open(&mut self, n_envs: usize, config: &TaskConfig) -> ClientResult<SessionInfo> {
        Ok(self.open_with(n_envs, config, &ResetOptions::default())?.0)
    }

    /// [`Self::open`], the episodes the session's autoresets start having `reset_options`;
    /// also returns the session's spec, from the same reply.
    pub fn open_with(
        &mut self,
        n_envs: usize,
        config: &TaskConfig,
        reset_options: &ResetOptions,
    ) -> ClientResult<(SessionInfo, SpaceSpec)> {
        let open = OpenRequest { n_envs, config: config.clone(), reset_options: reset_options.clone() };
        let r: OpenReply = self.message_call(RequestKind::Open, 0, &open.encode().map_err(protocol)?)?;
        Ok((SessionInfo { id: r.session, n_envs: r.n_envs, obs_dim: r.obs_dim }, r.spec))
    }

    /// The observation and action spaces of a session.
    pub fn spec(&mut self, s: &SessionInfo) -> ClientResult<SpaceSpec> {
        self.message_call(RequestKind::Spec, s.id, &[])
    }

    /// Resets envs (`envs = None`: all, in order) with one seed each and either no options or
    /// one per env; copies their observations into `obs` (`len(envs) * obs_dim`).
    pub fn reset(
        &mut self,
        s: &SessionInfo,
        envs: Option<&[u32]>,
        seeds: &[u64],
        options: &[ResetOptions],
        obs: &mut [f32],
    ) -> ClientResult<()> {
        self.reset_with(s, envs, seeds, options, false, obs).map(drop)
    }

    /// [`Self::reset`] that, with `with_info`, also returns the reset info of the envs from the
    /// same answer (empty without). One round trip either way.
    pub fn reset_with(
        &mut self,
        s: &SessionInfo,
        envs: Option<&[u32]>,
        seeds: &[u64],
        options: &[ResetOptions],
        with_info: bool,
        obs: &mut [f32],
    ) -> ClientResult<Vec<EpisodeInfo>> {
        let req = ResetRequest {
            envs: envs.map(<[u32]>::to_vec),
            seeds: seeds.to_vec(),
            options: options.to_vec(),
            with_info,
        };
        let req = req.encode().map_err(protocol)?;
        let d = s.obs_dim;
        self.call(
            RequestKind::Reset,
            s.id,
            0,
            req.len(),
            |p| p.copy_from_slice(&req),
            |h, payload| {
                if h.obs_dim as usize != d {
                    return Err(ClientError::Protocol(format!(
                        "reset answer has observations of {}, not {d}",
                        h.obs_dim
                    )));
                }
                let info = crate::wire::reset::decode_reply(payload, h.n_envs as usize, d, with_info, obs);
                Ok(info.map_err(protocol)?.map_or_else(Vec::new, |i| i.0))
            },
        )
    }

    /// Steps every env of the session: `fill` writes actions and baseline modes in place into
    /// the request's shared memory, `read` gets borrowed views of the response's shared memory.
    /// Zero-copy both ways.
    pub fn step_with<R>(
        &mut self,
        s: &SessionInfo,
        fill: impl FnOnce(StepRequestMut<'_>),
        read: impl FnOnce(StepResponseView<'_>) -> R,
    ) -> ClientResult<R> {
        let layout = StepLayout::plain(s.n_envs, s.obs_dim);
        self.call(
            RequestKind::Step,
            s.id,
            s.n_envs as u32,
            layout.request_len(),
            |p| {
                if let Ok(v) = layout.request_mut(p) {
                    fill(v)
                }
            },
            |_, payload| {
                let v = layout.response(payload).map_err(|e| ClientError::Protocol(e.0))?;
                Ok(read(v))
            },
        )
    }

    /// Steps every env with `actions` (`2 * n_envs`, normalised) and `modes` (one
    /// [`crate::wire::Mode`] byte per env), copying the results into `out`.
    pub fn step(&mut self, s: &SessionInfo, actions: &[f32], modes: &[u8], out: StepOut<'_>) -> ClientResult<()> {
        self.step_in(s, StepIn::new(actions, modes), out)
    }

    /// Steps every env with `input` (its autoreset and seeds included), copying the results
    /// into `out`; the metrics of the episodes that end are asked for when `out` has room for
    /// them.
    pub fn step_in(&mut self, s: &SessionInfo, input: StepIn<'_>, out: StepOut<'_>) -> ClientResult<()> {
        let n = s.n_envs;
        if input.actions.len() != 2 * n || input.modes.len() != n {
            return Err(ClientError::Protocol(format!(
                "step of {n} envs needs {} actions and {n} modes, got {} and {}",
                2 * n,
                input.actions.len(),
                input.modes.len()
            )));
        }
        let autoreset = input.autoreset != Autoreset::Off;
        if autoreset && input.seeds.len() != n {
            return Err(ClientError::Protocol(format!("autoreset step of {n} envs needs {n} seeds")));
        }
        let same = input.autoreset == Autoreset::SameStep;
        if out.envs(s.obs_dim) != Some(n) || (same && out.final_obs.is_empty()) {
            return Err(ClientError::Protocol(format!(
                "step output buffers do not match {n} envs of obs_dim {}",
                s.obs_dim
            )));
        }
        let flags = StepFlags { autoreset: input.autoreset, metrics: !out.metrics.is_empty() };
        let layout = StepLayout { n, obs_dim: s.obs_dim, flags };
        self.call_flagged(
            RequestKind::Step,
            s.id,
            (n as u32, flags.to_u32()),
            layout.request_len(),
            |p| {
                if let Ok(req) = layout.request_mut(p) {
                    req.actions.copy_from_slice(input.actions);
                    req.seeds.copy_from_slice(input.seeds);
                    req.modes.copy_from_slice(input.modes);
                }
            },
            |_, payload| layout.copy_response(payload, out).map_err(|e| ClientError::Protocol(e.0)),
        )
    }

    /// Metrics rows ([`crate::wire::METRIC_COLUMNS`]) of the envs' finished episodes, one
    /// per asked env (all of them for `None`), all NaN for an env whose episode runs.
    pub fn metrics(&mut self, s: &SessionInfo, envs: Option<&[u32]>) -> ClientResult<Vec<f64>> {
        let req = EnvsRequest { envs: envs.map(<[u32]>::to_vec) }.encode().map_err(protocol)?;
        let rows = envs.map_or(s.n_envs, <[u32]>::len);
        let mut out = vec![0f64; rows * N_METRIC_COLUMNS];
        let fill = |p: &mut [u8]| p.copy_from_slice(&req);
        self.call(RequestKind::Metrics, s.id, 0, req.len(), fill, |_, p| copy_exact("metrics", pod(p), &mut out))?;
        Ok(out)
    }

    /// True state of every env of the session, copied into `out` (`n_envs *
    /// STATE_COLUMNS.len()` f64, env-major, NaN rows for envs never reset).
    pub fn state(&mut self, s: &SessionInfo, out: &mut [f64]) -> ClientResult<()> {
        self.call(RequestKind::State, s.id, 0, 0, |_| {}, |_, payload| copy_exact("state", pod(payload), out))
    }

    /// What the last reset of each env drew and planned (`None` for an env never reset).
    pub fn info(&mut self, s: &SessionInfo, envs: Option<&[u32]>) -> ClientResult<Vec<Option<EpisodeInfo>>> {
        let req = EnvsRequest { envs: envs.map(<[u32]>::to_vec) }.encode().map_err(protocol)?;
        self.message_call::<InfoReply>(RequestKind::Info, s.id, &req).map(|r| r.0)
    }

    /// Closes a session and frees its env slots.
    pub fn close(&mut self, s: SessionInfo) -> ClientResult<()> {
        self.call(RequestKind::Close, s.id, 0, 0, |_| {}, |_, _| Ok(()))
    }

    /// Sends an arbitrary request and returns the raw answer (header and payload) without
    /// interpreting its status: for tests and diagnostics of the server's input checks.
    pub fn raw_call(
        &mut self,
        kind: u32,
        session: u64,
        n_envs: u32,
        payload: &[u8],
    ) -> ClientResult<(ResponseHeader, Vec<u8>)> {
        let fill = |p: &mut [u8]| p.copy_from_slice(payload);
        self.exchange(kind, session, (n_envs, 0), payload.len(), fill, |h, p| Ok((*h, p.to_vec())))
    }

    /// A request of payload `req` whose reply is the message `T`.
    fn message_call<T: Message>(&mut self, kind: RequestKind, session: u64, req: &[u8]) -> ClientResult<T> {
        self.call(kind, session, 0, req.len(), |p| p.copy_from_slice(req), |_, p| T::decode(p).map_err(protocol))
    }

    /// One request/response; maps error statuses to [`ClientError::Server`].
    fn call<R>(
        &mut self,
        kind: RequestKind,
        session: u64,
        n_envs: u32,
        len: usize,
        fill: impl FnOnce(&mut [u8]),
        read: impl FnOnce(&ResponseHeader, &[u8]) -> ClientResult<R>,
    ) -> ClientResult<R> {
        self.call_flagged(kind, session, (n_envs, 0), len, fill, read)
    }

    /// [`Self::call`] with the header's `n_envs` and `flags`.
    fn call_flagged<R>(
        &mut self,
        kind: RequestKind,
        session: u64,
        (n_envs, flags): (u32, u32),
        len: usize,
        fill: impl FnOnce(&mut [u8]),
        read: impl FnOnce(&ResponseHeader, &[u8]) -> ClientResult<R>,
    ) -> ClientResult<R> {
        self.exchange(kind as u32, session, (n_envs, flags), len, fill, |h, p| {
            let status = Status::from_u32(h.status);
            if status != Status::Ok {
                return Err(ClientError::Server { status, message: String::from_utf8_lossy(p).into_owned() });
            }
            read(h, p)
        })
    }

    fn exchange<R>(
        &mut self,
        kind: u32,
        session: u64,
        (n_envs, flags): (u32, u32),
        len: usize,
        fill: impl FnOnce(&mut [u8]),
        read: impl FnOnce(&ResponseHeader, &[u8]) -> ClientResult<R>,
    ) -> ClientResult<R> {
        self.seq += 1;
        let seq = self.seq;
        let mut req = self.port.loan_slice(len).map_err(transport("loan a request"))?;
        *req.user_header_mut() = RequestHeader {
            protocol: self.opts.protocol,
            kind,
            fingerprint: self.opts.fingerprint,
            session,
            seq,
            n_envs,
            flags,
        };
        fill(req.payload_mut());
        let pending = req.send().map_err(transport("send a request"))?;
        self.wake.notify().map_err(transport("wake the server"))?;

        let receive = || pending.receive();
        // the slow hook runs once: at the last quick poll, or when the spin ends (or is off) first
        let mut slow = self.slow.as_mut();
        let mut polls = 0u32;
        let first = self.spin.spin(|| {
            let r = receive().ok().flatten();
            polls += 1;
            if r.is_none() && polls == QUICK_POLLS {
                if let Some(h) = slow.as_mut() {
                    h();
                }
            }
            r
        });
        if first.is_none() && polls < QUICK_POLLS {
            if let Some(h) = slow {
                h();
            }
        }
        let resp = match first {
            Some(r) => r,
            None => self.wait_blocking(&pending)?,
        };
        let h = *resp.user_header();
        if h.seq != seq {
            return Err(ClientError::Protocol(format!("answer to request {} received for request {seq}", h.seq)));
        }
        read(&h, resp.payload())
    }

    /// Waits for the answer to `pending` in slices of the wait timeout, between which the
    /// wait hook runs and the server's liveness and the request timeout are checked.
    fn wait_blocking(&mut self, pending: &Pending) -> ClientResult<Answer> {
        let start = Instant::now();
        let mut last_liveness = Instant::now();
        let answered = |spin: &mut AdaptiveSpin| -> ClientResult<Option<Answer>> {
            let r = pending.receive().map_err(transport("receive"))?;
            if r.is_some() {
                spin.blocked_for(start.elapsed());
            }
            Ok(r)
        };
        loop {
            // Consume stale wake-ups first, then look: an answer that arrives after the look
            // re-arms the event, so the wait below cannot miss it.
            let _ = self.done.try_wait(|_| {});
            if let Some(r) = answered(&mut self.spin)? {
                return Ok(r);
            }
            match self.done.timed_wait(|_| {}, self.opts.slice) {
                // A signal cut the wait short (EINTR, e.g. Ctrl-C): not a failure; the wait
                // hook below decides whether it ends the call.
                Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                Err(e) => return Err(transport("wait for the answer")(e)),
            }
            if let Some(r) = answered(&mut self.spin)? {
                return Ok(r);
            }
            if let Some(h) = self.hook.as_mut() {
                h().map_err(ClientError::Interrupted)?;
            }
            if !pending.is_connected() {
                // The server also disconnects a request right after answering it: an answer
                // that came since the look above is not a dead server.
                if let Some(r) = answered(&mut self.spin)? {
                    return Ok(r);
                }
                return Err(ClientError::ServerGone(self.name.clone()));
            }
            if last_liveness.elapsed() >= self.opts.liveness_every {
                last_liveness = Instant::now();
                if self.server_gone() {
                    return Err(ClientError::ServerGone(self.name.clone()));
                }
            }
            if let Some(t) = self.opts.request_timeout {
                if start.elapsed() >= t {
                    let (name, pid) = (self.name.clone(), self.hello.pid);
                    return Err(ClientError::Timeout { name, pid, after: t, why: silence_cause(pid) });
                }
            }
        }
    }

    /// True when the server's process (or, before the hello named its pid, its node) is gone.
    fn server_gone(&self) -> bool {
        // pid 0: unknown (not from the node id, hello not answered yet)
        let by_pid = match self.hello.pid {
            0 => Liveness::Unknown,
            pid => ipc::process_liveness(pid),
        };
        let alive = match by_pid {
            Liveness::Unknown => ipc::node_liveness::<ClientService>(self.node.config(), self.server_node),
            l => l,
        };
        alive == Liveness::Gone
    }
}

/// Opens the server's request/response service `names.rpc` and the node id of the server on
/// it, retrying every 10 ms (the wait hook between tries) until the connect timeout.
fn find_server(
    node: &Node<ClientService>,
    names: &ServiceNames,
    name: &str,
    opts: &ConnectOptions,
    start: Instant,
    hook: &mut Option<WaitHook>,
) -> ClientResult<(RpcService<ClientService>, u128)> {
    loop {
        match ipc::open_rpc(node, names) {
            Ok(rpc) => {
                let mut server = None;
                rpc.dynamic_config().list_servers(|s| {
                    server = Some(s.node_id.value());
                    CallbackProgression::Stop
                });
                if let Some(s) = server {
                    return Ok((rpc, s));
                }
            }
            Err(RequestResponseOpenError::DoesNotExist)
            | Err(RequestResponseOpenError::IsMarkedForDestruction)
            | Err(RequestResponseOpenError::InsufficientPermissions)
            | Err(RequestResponseOpenError::ServiceInCorruptedState)
            | Err(RequestResponseOpenError::HangsInCreation) => {}
            Err(RequestResponseOpenError::IncompatibleRequestOrResponseType)
            | Err(RequestResponseOpenError::VersionMismatch)
            | Err(RequestResponseOpenError::IncompatibleAttributes)
            | Err(RequestResponseOpenError::IncompatibleMessagingPattern) => {
                return Err(ClientError::Server {
                    status: Status::VersionMismatch,
                    message: format!(
                        "the server '{name}' uses wire types incompatible with this client (protocol {PROTOCOL_VERSION}); rebuild the client against the server"
                    ),
                })
            }
            Err(e) => return Err(ClientError::Transport(format!("open {}: {e:?}", names.rpc))),
        }
        if start.elapsed() >= opts.connect_timeout {
            return Err(ClientError::NoServer { name: name.to_string(), waited: opts.connect_timeout });
        }
        if let Some(h) = hook.as_mut() {
            h().map_err(ClientError::Interrupted)?;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Shortest wait for the hello's answer, whatever is left of the connect timeout.
pub const MIN_HELLO_WAIT: Duration = Duration::from_secs(1);

/// Why a live server may not have answered, from its process state (`/proc/<pid>/stat`).
fn silence_cause(pid: u32) -> &'static str {
    match ipc::process_state(pid) {
        Some('T') | Some('t') => "its process is stopped (SIGSTOP, Ctrl-Z or a debugger); SIGCONT resumes it",
        Some(_) => "it is alive and running but did not answer in time (overloaded?)",
        None => "it is alive but does not answer (stopped, or overloaded)",
    }
}

/// Refuses a server whose process runs as another real uid than this process's effective
/// one. Where `/proc` does not tell (another pid namespace, `hidepid`), the check is
/// skipped: the per-user namespace (a 0700 root folder) already keeps other users out.
fn check_same_user(name: &str, pid: u32) -> ClientResult<()> {
    let (Some(server_uid), Some(uid)) = (ipc::diagnose::process_uid(pid), ipc::diagnose::effective_uid()) else {
        return Ok(());
    };
    if server_uid == uid {
        return Ok(());
    }
    Err(ClientError::ForeignServer { name: name.to_string(), pid, server_uid, uid })
}

#[cfg(test)]
mod tests {
    /// The Python module releases the GIL while a call waits, which needs a `Send` client.
    #[test]
    fn client_is_send() {
        fn assert_send<T: Send>() {}
        assert_send::<super::Client>();
    }
}
