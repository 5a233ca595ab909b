//! `wmr-server bench`: in one run, on private service names,
//!
//! 1. a bare iceoryx2 request/response echo (same services and service limits, payload sizes
//!    and wait strategy as the server, no env work): round-trip p50/p99 for a one-env-sized and
//!    a 1024-env-sized payload (and, printed last, the one-env echo with 4 client slots, to show
//!    what the server's 128 slots cost the transport);
//! 2. a one-env step through the real server (in-process server thread, real iceoryx2 client):
//!    round-trip p50/p99 and its ratio to (1);
//! 3. env-steps/s of 1024-env batched steps through the server, and of the same step done
//!    in-process on [`crate::session::Sessions`] (validation + step, no IPC), and their
//!    ratio, and of the in-process step on one thread (what the stepping threads add).
//!
//! Run it optimised: `cargo run --release -p wmr-server -- bench`.

use crate::client::{Client, ConnectOptions, SessionInfo};
use crate::host::{self, ServeOptions};
use crate::ipc::spin::AdaptiveSpin;
use crate::ipc::{self, Limits, ServiceNames};
use crate::session::{ResetBatch, Sessions, StepBuffers, StepIn};
use crate::task::TaskConfig;
use crate::wire::{RequestHeader, ResponseHeader, StepLayout};
use anyhow::anyhow;
use clap::Args;
use iceoryx2::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Arguments of `bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Round trips per latency measurement.
    #[arg(long, default_value_t = 20000)]
    pub iters: usize,
    /// Batched steps per throughput measurement.
    #[arg(long, default_value_t = 2000)]
    pub batch_iters: usize,
    /// Envs per batched step.
    #[arg(long, default_value_t = 1024)]
    pub batch: usize,
    /// Spin budget (microseconds) of server, echo and clients; 0 = block only.
    #[arg(long, default_value_t = 1000)]
    pub spin_us: u64,
    /// Stepping threads of the server and of the in-process reference; 0 = one per core.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Only the 1-env bare echo floors (the server's client slots, then 4), in about a second:
    /// for a benchmark that measures them between slices of a row it compares with them.
    #[arg(long)]
    pub echo_only: bool,
}

fn pct(sorted: &[Duration], p: f64) -> Duration {
    let i = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

fn l1_ns(d: Duration) -> f64 {
    d.as_secs_f64() * 1e9
}

fn us(d: Duration) -> f64 {
    d.as_secs_f64() * 1e6
}

#[derive(Debug, Clone, Copy)]
struct Lat {
    p50: Duration,
    p99: Duration,
}

fn latency(mut samples: Vec<Duration>) -> Lat {
    samples.sort();
    Lat { p50: pct(&samples, 0.5), p99: pct(&samples, 0.99) }
}

type S = iceoryx2::service::ipc::Service;
type CS = crate::client::ClientService;

/// Observation length of the default task, which the echo's payloads are sized for.
fn default_obs_dim() -> usize {
    crate::task::space_spec(&TaskConfig::default()).observation.len()
}

/// The bare echo server: answers every request with a zeroed step response for the header's
/// `n_envs` envs of the default task, waking the client through the same event pair and adaptive
/// spin as `wmr-server serve`.
fn echo_server(
    name: String,
    spin: Duration,
    max_clients: usize,
    stop: Arc<AtomicBool>,
    ready: std::sync::mpsc::Sender<()>,
) -> anyhow::Result<()> {
    let names = ServiceNames::new(&name)?;
    let limits = Limits { max_clients };
    let node = ipc::create_server_node::<S>("wmr-bench-echo", max_clients)?;
    let rpc = ipc::create_rpc(&node, &names, limits).map_err(|e| anyhow!("{e:?}"))?;
    let wake = ipc::event_service(&node, &names.wake, limits)?;
    let done_ev = ipc::event_service(&node, &names.done, limits)?;
    let server = rpc
        .server_builder()
        .initial_max_slice_len(64 * 1024)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        .create()
        .map_err(|e| anyhow!("{e:?}"))?;
    let listener = wake.listener_builder().create().map_err(|e| anyhow!("{e:?}"))?;
    let done = done_ev.notifier_builder().create().map_err(|e| anyhow!("{e:?}"))?;
    let _ = ready.send(());
    let mut s = AdaptiveSpin::new(Duration::from_micros(5), spin);
    let obs_dim = default_obs_dim();
    while !stop.load(Ordering::Relaxed) {
        let mut served = false;
        while let Ok(Some(req)) = server.receive() {
            let h: RequestHeader = *req.user_header();
            let len = StepLayout::plain(h.n_envs as usize, obs_dim).response_len();
            if let Ok(mut resp) = req.loan_slice(len) {
                *resp.user_header_mut() = ResponseHeader { seq: h.seq, ..Default::default() };
                let _ = resp.send();
            }
            let _ = done.notify();
            served = true;
        }
        if served {
            continue;
        }
        if s.spin(|| server.has_requests().unwrap_or(false).then_some(())).is_some() {
            continue;
        }
        let _ = listener.try_wait(|_| {});
        if server.has_requests().unwrap_or(false) {
            continue;
        }
        let t = Instant::now();
        let _ = listener.timed_wait(|_| {}, Duration::from_millis(50));
        s.blocked_for(t.elapsed());
    }
    Ok(())
}

/// Bare echo client: same spin-then-block wait as [`Client`].
struct EchoClient {
    _node: Node<CS>,
    _rpc: ipc::RpcService<CS>,
    port: ipc::RpcClient<CS>,
    wake: iceoryx2::port::notifier::Notifier<CS>,
    done: iceoryx2::port::listener::Listener<CS>,
    spin: AdaptiveSpin,
    seq: u64,
}

impl EchoClient {
    fn connect(name: &str, spin: Duration) -> anyhow::Result<Self> {
        let names = ServiceNames::new(name)?;
        let node = ipc::create_node::<CS>("wmr-bench-echo-client")?;
        let rpc = ipc::open_rpc(&node, &names).map_err(|e| anyhow!("{e:?}"))?;
        let port = rpc
            .client_builder()
            .initial_max_slice_len(4096)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| anyhow!("{e:?}"))?;
        let wake = ipc::open_event(&node, &names.wake)?.notifier_builder().create().map_err(|e| anyhow!("{e:?}"))?;
        let done = ipc::open_event(&node, &names.done)?.listener_builder().create().map_err(|e| anyhow!("{e:?}"))?;
        Ok(Self {
            _node: node,
            _rpc: rpc,
            port,
            wake,
            done,
            spin: AdaptiveSpin::new(Duration::from_micros(5), spin),
            seq: 0,
        })
    }

    /// One step-sized round trip of `l` (its `n` goes in the header, as in a real step).
    fn round_trip(&mut self, l: StepLayout) -> anyhow::Result<()> {
        self.seq += 1;
        let resp_len = l.response_len();
        let mut req = self.port.loan_slice(l.request_len()).map_err(|e| anyhow!("{e:?}"))?;
        *req.user_header_mut() = RequestHeader { seq: self.seq, n_envs: l.n as u32, ..Default::default() };
        let pending = req.send().map_err(|e| anyhow!("{e:?}"))?;
        self.wake.notify().map_err(|e| anyhow!("{e:?}"))?;
        let resp = match self.spin.spin(|| pending.receive().ok().flatten()) {
            Some(r) => r,
            None => {
                let t = Instant::now();
                loop {
                    let _ = self.done.try_wait(|_| {});
                    if let Some(r) = pending.receive().map_err(|e| anyhow!("{e:?}"))? {
                        break r;
                    }
                    let _ = self.done.timed_wait(|_| {}, Duration::from_millis(20));
                    if let Some(r) = pending.receive().map_err(|e| anyhow!("{e:?}"))? {
                        break r;
                    }
                    anyhow::ensure!(t.elapsed() < Duration::from_secs(5), "echo timed out");
                }
            }
        };
        anyhow::ensure!(resp.payload().len() == resp_len, "echo length");
        Ok(())
    }
}

fn step_rate(c: &mut Client, s: &SessionInfo, iters: usize) -> anyhow::Result<(f64, Vec<Duration>)> {
    let mut obs = vec![0.0; s.n_envs * s.obs_dim];
    let seeds: Vec<u64> = (0..s.n_envs as u64).collect();
    c.reset(s, None, &seeds, &[], &mut obs)?;
    let mut lat = Vec::with_capacity(iters);
    let start = Instant::now();
    let mut done_any = false;
    for k in 0..iters {
        let t = Instant::now();
        let ended = c.step_with(
            s,
            |r| {
                for (i, a) in r.actions.iter_mut().enumerate() {
                    *a = ((i + k) % 5) as f32 * 0.2 - 0.4;
                }
                r.modes.fill(0);
            },
            |v| v.terminated.iter().any(|&t| t != 0),
        )?;
        lat.push(t.elapsed());
        if ended {
            done_any = true;
            c.reset(s, None, &seeds, &[], &mut obs)?;
        }
    }
    let el = start.elapsed().as_secs_f64();
    let _ = done_any;
    Ok(((iters * s.n_envs) as f64 / el, lat))
}

/// A session of `n` default envs on an in-process engine, reset with seeds `0..n`.
fn engine(n: usize) -> anyhow::Result<(Sessions, u64, Vec<u64>)> {
    let mut t = Sessions::new(n);
    let open = t.open(1, n, TaskConfig::default()).map_err(|f| anyhow!(f.message))?;
    let seeds: Vec<u64> = (0..n as u64).collect();
    reset_all(&mut t, open.session, &seeds)?;
    Ok((t, open.session, seeds))
}

fn reset_all(t: &mut Sessions, id: u64, seeds: &[u64]) -> anyhow::Result<()> {
    let batch = ResetBatch { envs: None, seeds, options: &[], with_info: false };
    t.reset(1, id, batch).map(|_| ()).map_err(|f| anyhow!(f.message))
}

/// One in-process batch step of every env of session `id` (validation + step, no IPC);
/// returns whether an episode ended.
fn engine_step(
    t: &mut Sessions,
    id: u64,
    actions: &[f32],
    modes: &[u8],
    out: &mut StepBuffers,
) -> anyhow::Result<bool> {
    t.step(1, id, StepIn::new(actions, modes), |_, _| Ok(out.out())).map_err(|f| anyhow!(f.message))?;
    Ok(out.terminated.iter().any(|&v| v))
}

fn in_process_rate(n: usize, iters: usize, threads: usize) -> anyhow::Result<f64> {
    let (mut t, id, seeds) = engine(n)?;
    let (mut actions, modes) = (vec![0f32; 2 * n], vec![0u8; n]);
    let mut out = StepBuffers::new(n, default_obs_dim());
    // on a pool like the server's, so the rate is what the server's threads reach without IPC
    let pool = host::worker_pool(threads)?;
    pool.install(|| -> anyhow::Result<f64> {
        let start = Instant::now();
        for k in 0..iters {
            for (i, a) in actions.iter_mut().enumerate() {
                *a = ((i + k) % 5) as f32 * 0.2 - 0.4;
            }
            if engine_step(&mut t, id, &actions, &modes, &mut out)? {
                reset_all(&mut t, id, &seeds)?;
            }
        }
        Ok((iters * n) as f64 / start.elapsed().as_secs_f64())
    })
}

/// Per-step latency of a one-env step done in-process on [`Sessions`] (session lookup,
/// validation and the env step, as the server does them; no IPC): what the server adds to a
/// bare echo for the env work itself.
fn in_process_latency_1(iters: usize) -> anyhow::Result<Lat> {
    let (mut t, id, seeds) = engine(1)?;
    let mut out = StepBuffers::new(1, default_obs_dim());
    let mut lat = Vec::with_capacity(iters);
    for k in 0..iters {
        let a = [(k % 5) as f32 * 0.2 - 0.4, ((k + 1) % 5) as f32 * 0.2 - 0.4];
        let t0 = Instant::now();
        let ended = engine_step(&mut t, id, &a, &[0], &mut out)?;
        lat.push(t0.elapsed());
        if ended {
            reset_all(&mut t, id, &seeds)?;
        }
    }
    Ok(latency(lat))
}

/// Runs `bench`.
pub fn run(a: &BenchArgs) -> anyhow::Result<()> {
    let spin = Duration::from_micros(a.spin_us);
    let pid = std::process::id();
    if cfg!(debug_assertions) {
        println!("note: debug build; run `cargo run --release -p wmr-server -- bench` for real numbers");
    }

    // 1. bare echo, on the server's own service limits: iceoryx2 scans every client slot on
    // each poll, loan and send, so a floor with fewer slots than the server has would
    // understate the transport the server runs on (the 4-slot echo is printed for comparison)
    let one = StepLayout::plain(1, default_obs_dim());
    let big = StepLayout::plain(a.batch, default_obs_dim());
    let slots = ServeOptions::new("bench").max_clients;
    let runs: &[_] = if a.echo_only { &[(one, a.iters)] } else { &[(one, a.iters), (big, a.batch_iters)] };
    let echoed = echo_round_trips(&format!("bench-echo-{pid}"), spin, slots, runs)?;
    let few = echo_round_trips(&format!("bench-echo4-{pid}"), spin, 4, &[(one, a.iters)])?[0];
    let e1 = echoed[0];
    if a.echo_only {
        print_echo_1(one, e1);
        print_echo_4_slots(slots, few, "");
        return Ok(());
    }
    let eb = echoed[1];

    // 2./3. through the server
    let (l1, lb, ipc_rate) = through_server(a, spin, pid)?;
    let inproc = in_process_rate(a.batch, a.batch_iters, a.threads)?;
    let inproc1 = in_process_latency_1(a.iters)?;

    println!("wait strategy: adaptive spin up to {} us, then block on iceoryx2 events", a.spin_us);
    print_echo_1(one, e1);
    println!(
        "bare iceoryx2 echo, {}-env payload ({} B -> {} B): p50 {:.2} us  p99 {:.1} us",
        a.batch,
        big.request_len(),
        big.response_len(),
        us(eb.p50),
        us(eb.p99)
    );
    println!(
        "server step, 1 env: p50 {:.2} us  p99 {:.1} us  (p50 = {:.2}x bare echo; target <= 1.5x)",
        us(l1.p50),
        us(l1.p99),
        us(l1.p50) / us(e1.p50)
    );
    println!(
        "server step, {} envs: p50 {:.2} us  p99 {:.1} us  -> {:.3e} env-steps/s",
        a.batch,
        us(lb.p50),
        us(lb.p99),
        ipc_rate
    );
    println!(
        "in-process step, {} envs (no IPC): {:.3e} env-steps/s; IPC/in-process = {:.2}x (target >= 0.6x)",
        a.batch,
        inproc,
        ipc_rate / inproc
    );
    let one_thread = in_process_rate(a.batch, a.batch_iters, 1)?;
    println!(
        "in-process step, {} envs, one thread: {:.3e} env-steps/s; the server's threads step {:.2}x faster",
        a.batch,
        one_thread,
        inproc / one_thread
    );
    // after the 1024-env line: perf/floors.py takes the first in-process line it finds
    println!("in-process step, 1 env (no IPC): p50 {:.0} ns  p99 {:.0} ns", l1_ns(inproc1.p50), l1_ns(inproc1.p99));
    print_echo_4_slots(slots, few, &format!(" (server step = {:.2}x that)", us(l1.p50) / us(few.p50)));
    Ok(())
}

/// Steps a 1-env and an `a.batch`-env session on a server of this process: the 1-env and
/// batch latencies and the batch's env-steps/s.
fn through_server(a: &BenchArgs, spin: Duration, pid: u32) -> anyhow::Result<(Lat, Lat, f64)> {
    let name = format!("bench-server-{pid}");
    let stop = Arc::new(AtomicBool::new(false));
    let (tx, rx) = std::sync::mpsc::channel();
    let srv = {
        let opts = ServeOptions { spin, max_envs: a.batch + 16, threads: a.threads, ..ServeOptions::new(&name) };
        let st = stop.clone();
        std::thread::spawn(move || {
            host::serve_until(
                &opts,
                || {
                    let _ = tx.send(());
                },
                &st,
            )
        })
    };
    rx.recv_timeout(Duration::from_secs(10)).map_err(|_| anyhow!("server did not start"))?;
    let mut c = Client::connect_with(&name, ConnectOptions { spin, ..ConnectOptions::default() })?;
    let s1 = c.open(1, &crate::task::TaskConfig::default())?;
    let _ = step_rate(&mut c, &s1, a.iters / 10)?;
    let (_, lat1) = step_rate(&mut c, &s1, a.iters)?;
    let sb = c.open(a.batch, &crate::task::TaskConfig::default())?;
    let _ = step_rate(&mut c, &sb, a.batch_iters / 10)?;
    let (ipc_rate, latb) = step_rate(&mut c, &sb, a.batch_iters)?;
    drop(c);
    stop.store(true, Ordering::Relaxed);
    srv.join().map_err(|_| anyhow!("server thread panicked"))??;
    Ok((latency(lat1), latency(latb), ipc_rate))
}

/// The 1-env bare echo line (`perf/floors.py` reads its p50 as the round-trip floor).
fn print_echo_1(one: StepLayout, e1: Lat) {
    println!(
        "bare iceoryx2 echo, 1-env payload ({} B -> {} B): p50 {:.2} us  p99 {:.1} us",
        one.request_len(),
        one.response_len(),
        us(e1.p50),
        us(e1.p99)
    );
}

/// The 1-env echo line with 4 client slots (for comparison with the floor), then `tail`.
fn print_echo_4_slots(slots: usize, few: Lat, tail: &str) {
    println!(
        "the 1-env echo with 4 client slots instead of the server's {slots}: p50 {:.2} us  p99 {:.1} us{tail}",
        us(few.p50),
        us(few.p99)
    );
}

/// Round trips of a bare echo server with `max_clients` client slots, for each `(layout,
/// iterations)` (a tenth more first, to warm up).
fn echo_round_trips(
    name: &str,
    spin: Duration,
    max_clients: usize,
    runs: &[(StepLayout, usize)],
) -> anyhow::Result<Vec<Lat>> {
    let stop = Arc::new(AtomicBool::new(false));
    let (tx, rx) = std::sync::mpsc::channel();
    let echo = {
        let (n, st) = (name.to_string(), stop.clone());
        std::thread::spawn(move || echo_server(n, spin, max_clients, st, tx))
    };
    rx.recv_timeout(Duration::from_secs(10)).map_err(|_| anyhow!("echo server did not start"))?;
    let mut ec = EchoClient::connect(name, spin)?;
    let mut out = Vec::with_capacity(runs.len());
    for &(l, iters) in runs {
        for _ in 0..iters / 10 {
            ec.round_trip(l)?;
        }
        let mut v = Vec::with_capacity(iters);
        for _ in 0..iters {
            let t = Instant::now();
            ec.round_trip(l)?;
            v.push(t.elapsed());
        }
        out.push(latency(v));
    }
    drop(ec);
    stop.store(true, Ordering::Relaxed);
    echo.join().map_err(|_| anyhow!("echo thread panicked"))??;
    Ok(out)
}
