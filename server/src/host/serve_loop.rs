//! The event loop of [`super::serve`]: one WaitSet for the wake-ups, the liveness interval and
//! the signals; the busy phase of rounds and spinning after a wake-up; the liveness check.

use super::signals;
use super::{Host, NameTaken, Request, ServeOptions, ServerService, Shutdown};
use crate::ipc::round::RoundIo;
use crate::ipc::spin::AdaptiveSpin;
use crate::ipc::{self, Limits, RpcServer, ServiceNames};
use anyhow::{anyhow, bail};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::request_response::RequestResponseCreateError;
use iceoryx2::waitset::WaitSetRunResult;
use iceoryx2_bb_posix::signal::SignalHandler;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

pub(super) fn serve_loop(opts: &ServeOptions, ready: impl FnOnce(), stop: &AtomicBool) -> anyhow::Result<Shutdown> {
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

    let mut host = Host::new(opts, server, done, rpc);
    let mut pace = Pace {
        spin: AdaptiveSpin::new(Duration::from_micros(5), opts.spin),
        last_liveness: Instant::now(),
        idle_since: None,
    };
    // iceoryx2 installs its SIGINT/SIGTERM handlers on the first WaitSet call: make one before
    // announcing readiness, so a signal sent right after `ready` also shuts down cleanly.
    let first = signalled(&waitset)?;
    signals::install();
    if first || signals::requested() {
        return Ok(Shutdown::Signal);
    }
    ready();
    // with an idle exit: idle since the start, so a server nobody connects to exits too
    pace.idle_since = Some(Instant::now());

    loop {
        if signals::requested() {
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

    /// Serves one round ([`ipc::round`]: one request per client before any client's second).
    fn serve_round(&mut self) {
        let mut rounds = std::mem::take(&mut self.rounds);
        rounds.serve(self);
        self.rounds = rounds;
    }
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

/// True when SIGINT or SIGTERM arrived (a WaitSet call ended on one, or the sticky flag of
/// [`signals`] is set). An interrupted wait is any signal (SIGCONT after a SIGSTOP,
/// SIGTSTP, ...): only the termination signals end the server.
fn terminated(r: WaitSetRunResult) -> bool {
    signals::requested()
        || match r {
            WaitSetRunResult::TerminationRequest => true,
            WaitSetRunResult::Interrupt => SignalHandler::termination_requested(),
            _ => false,
        }
}
