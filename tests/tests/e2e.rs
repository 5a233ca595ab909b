//! End-to-end tests: the real `wmr-server` binary driven over iceoryx2 by the Rust client.

use std::time::Duration;
use wmr_e2e::{test_name, ServerProcess};
use wmr_server::client::{Client, SessionInfo};
use wmr_server::session::{StepBuffers, StepOut};
use wmr_server::task::{ResetOptions, TaskConfig};
use wmr_server::wire::{Status, METRIC_COLUMNS, METRIC_LABELS, N_METRIC_COLUMNS, PROTOCOL_VERSION};

const T: Duration = Duration::from_secs(10);

/// A task config from its human (JSON) form, as a user writes it.
fn cfg(v: serde_json::Value) -> TaskConfig {
    serde_json::from_value(v).expect("a task config")
}

/// Reset options from their human (JSON) form.
fn opt(v: serde_json::Value) -> ResetOptions {
    serde_json::from_value(v).expect("reset options")
}

/// The defaults.
fn defaults() -> TaskConfig {
    TaskConfig::default()
}

/// A metrics row in the JSON form `baseline --json` prints: numbers, labels, `null` for NaN.
fn row_json(row: &[f64]) -> serde_json::Value {
    assert_eq!(row.len(), N_METRIC_COLUMNS);
    let value = |(name, v): (&&str, &f64)| {
        let label = METRIC_LABELS.iter().find(|(n, _)| **n == **name).map(|(_, labels)| labels);
        let v = match (v.is_nan(), label) {
            (true, _) => serde_json::Value::Null,
            (false, Some(labels)) => labels[*v as usize].into(),
            (false, None) => (*v).into(),
        };
        (name.to_string(), v)
    };
    serde_json::Value::Object(METRIC_COLUMNS.iter().zip(row).map(value).collect())
}

struct Out(StepBuffers);

impl Out {
    fn new(s: &SessionInfo) -> Self {
        Self(StepBuffers::new(s.n_envs, s.obs_dim))
    }
    fn bufs(&mut self) -> StepOut<'_> {
        self.0.out()
    }
}

impl std::ops::Deref for Out {
    type Target = StepBuffers;
    fn deref(&self) -> &StepBuffers {
        &self.0
    }
}

#[test]
fn ready_line_reset_step_round_trip_and_clean_shutdown() {
    let name = test_name("roundtrip");
    let srv = ServerProcess::start(&name, &[]).unwrap();
    assert_eq!(srv.ready_line, format!("ready {name} {PROTOCOL_VERSION}"));
    let mut c = Client::connect(&name, T).unwrap();
    assert_eq!(c.server_info().protocol, PROTOCOL_VERSION);
    let s = c.open(3, &defaults()).unwrap();
    assert_eq!(s.n_envs, 3);
    let spec = c.spec(&s).unwrap();
    assert_eq!(spec.observation.len(), s.obs_dim);
    assert_eq!(spec.action.len(), 2);
    let mut obs0 = vec![0.0; 3 * s.obs_dim];
    c.reset(&s, None, &[1, 2, 3], &[], &mut obs0).unwrap();
    let mut out = Out::new(&s);
    c.step(&s, &[0.5, 0.0, -0.5, 0.1, 0.0, 0.0], &[0, 1, 2], out.bufs()).unwrap();
    assert_eq!(&out.applied[..2], &[0.5, 0.0]);
    assert!(out.obs.iter().all(|v| v.is_finite()));
    assert_ne!(out.obs, obs0);
    // borrowed, zero-copy variant
    let r0 = c.step_with(&s, |r| r.actions.fill(0.0), |v| v.reward[0]).unwrap();
    assert!(r0.is_finite());
    c.close(s).unwrap();
    drop(c);
    let (st, err) = srv.terminate(T).unwrap();
    assert!(st.success(), "exit {st}: {err}");
    // the name is free again: a new server starts on it
    let again = ServerProcess::start(&name, &[]).unwrap();
    again.terminate(T).unwrap();
}

#[test]
fn second_server_on_a_served_name_is_refused() {
    let name = test_name("second");
    let _srv = ServerProcess::start(&name, &[]).unwrap();
    let e = ServerProcess::start(&name, &[]).err().expect("second server must fail");
    let msg = e.to_string();
    assert!(msg.contains("already serving") && msg.contains(&name), "{msg}");
    // typed for starters: a `taken` line instead of `ready`, and exit code 3
    assert!(msg.contains(&format!("saying 'taken {name} {PROTOCOL_VERSION}'")), "{msg}");
    assert!(msg.contains("exit status: 3"), "{msg}");
}

#[test]
fn bad_requests_get_named_errors_and_the_session_keeps_working() {
    let name = test_name("bad");
    let _srv = ServerProcess::start(&name, &[]).unwrap();
    let mut c = Client::connect(&name, T).unwrap();
    let s = c.open(2, &defaults()).unwrap();
    let mut out = Out::new(&s);
    // step before reset
    let e = c.step(&s, &[0.0; 4], &[0, 0], out.bufs()).unwrap_err();
    assert_eq!(e.status(), Some(Status::NotReset), "{e}");
    assert!(e.to_string().contains("before reset"), "{e}");
    let mut obs = vec![0.0; 2 * s.obs_dim];
    c.reset(&s, None, &[5, 6], &[], &mut obs).unwrap();
    // NaN and inf actions
    let e = c.step(&s, &[0.0, f32::NAN, 0.0, 0.0], &[0, 0], out.bufs()).unwrap_err();
    assert_eq!(e.status(), Some(Status::NonFinite), "{e}");
    assert!(e.to_string().contains("env 0"), "{e}");
    let e = c.step(&s, &[0.0, 0.0, f32::INFINITY, 0.0], &[0, 0], out.bufs()).unwrap_err();
    assert_eq!(e.status(), Some(Status::NonFinite), "{e}");
    assert!(e.to_string().contains("env 1"), "{e}");
    // unknown baseline mode
    let e = c.step(&s, &[0.0; 4], &[0, 7], out.bufs()).unwrap_err();
    assert_eq!(e.status(), Some(Status::BadRequest), "{e}");
    // wrong batch size (header says 3 envs for a session of 2)
    let (h, p) = c.raw_call(5, s.id, 3, &[0u8; 27]).unwrap();
    assert_eq!(Status::from_u32(h.status), Status::BatchSize);
    assert!(String::from_utf8_lossy(&p).contains("3 envs"));
    // right batch size, wrong payload length
    let (h, _) = c.raw_call(5, s.id, 2, &[0u8; 5]).unwrap();
    assert_eq!(Status::from_u32(h.status), Status::BadRequest);
    // unknown request kind, unknown session
    let (h, _) = c.raw_call(99, s.id, 0, &[]).unwrap();
    assert_eq!(Status::from_u32(h.status), Status::BadRequest);
    let e = c.step(&SessionInfo { id: 999, ..s }, &[0.0; 4], &[0, 0], out.bufs()).unwrap_err();
    assert_eq!(e.status(), Some(Status::UnknownSession), "{e}");
    // unknown reset option, unknown scenario, unknown config field
    let e = serde_json::from_value::<ResetOptions>(serde_json::json!({"bogus_option": 1})).unwrap_err();
    assert!(e.to_string().contains("bogus_option"), "{e}");
    let e = c.reset(&s, Some(&[0]), &[1], &[opt(serde_json::json!({"tau": -1.0}))], &mut obs[..s.obs_dim]).unwrap_err();
    assert_eq!(e.status(), Some(Status::BadOption), "{e}");
    assert!(e.to_string().contains("tau"), "{e}");
    let e = c
        .reset(&s, Some(&[1]), &[1], &[opt(serde_json::json!({"scenario": "no-such-case"}))], &mut obs[..s.obs_dim])
        .unwrap_err();
    assert_eq!(e.status(), Some(Status::BadOption), "{e}");
    assert!(e.to_string().contains("no-such-case"), "{e}");
    // an unknown config field or reset option is the client's to refuse, by name, before it
    // sends anything (the messages are typed)
    let e = serde_json::from_value::<TaskConfig>(serde_json::json!({"no_such_field": 2})).unwrap_err();
    assert!(e.to_string().contains("no_such_field"), "{e}");
    // a hello from a client built from other sources (other config fields) is refused
    let other = wmr_server::wire::HelloRequest { listener_id: 1, schema: 0 };
    let (h, p) = c.raw_call(1, 0, 0, &wmr_server::wire::Message::encode(&other).unwrap()).unwrap();
    assert_eq!(Status::from_u32(h.status), Status::VersionMismatch);
    assert!(String::from_utf8_lossy(&p).contains("rebuild the client"), "{}", String::from_utf8_lossy(&p));
    // a payload that is not a reset request
    let (h, _) = c.raw_call(4, s.id, 0, b"{not bincode").unwrap();
    assert_eq!(Status::from_u32(h.status), Status::BadRequest);
    // both envs had a reset refused: a step says so, and a good reset makes them step again
    let e = c.step(&s, &[0.1, 0.1, 0.1, 0.1], &[0, 0], out.bufs()).unwrap_err();
    assert_eq!(e.status(), Some(Status::NotReset), "{e}");
    assert!(e.to_string().contains("refused"), "{e}");
    c.reset(&s, None, &[9, 10], &[], &mut obs).unwrap();
    c.step(&s, &[0.1, 0.1, 0.1, 0.1], &[0, 0], out.bufs()).unwrap();
    assert_eq!(out.applied, vec![0.1, 0.1, 0.1, 0.1]);
}

#[test]
fn protocol_version_mismatch_is_refused_by_name() {
    let name = test_name("version");
    let _srv = ServerProcess::start(&name, &[]).unwrap();
    let opts = wmr_server::client::ConnectOptions { protocol: PROTOCOL_VERSION + 1, ..Default::default() };
    let e = Client::connect_with(&name, opts).unwrap_err();
    assert_eq!(e.status(), Some(Status::VersionMismatch), "{e}");
    let msg = e.to_string();
    assert!(msg.contains(&format!("version {}", PROTOCOL_VERSION + 1)), "{msg}");
    assert!(msg.contains(&format!("version {PROTOCOL_VERSION}")), "{msg}");
    // a well-versioned client is served normally
    Client::connect(&name, T).unwrap();
}

fn episode(c: &mut Client, s: &SessionInfo, seed: u64, steps: usize) -> Vec<f32> {
    let mut trace = vec![0.0; s.obs_dim];
    c.reset(s, None, &[seed], &[], &mut trace).unwrap();
    let mut out = Out::new(s);
    for k in 0..steps {
        let a = [((k % 7) as f32 / 7.0) - 0.5, 0.3];
        c.step(s, &a, &[0], out.bufs()).unwrap();
        trace.extend_from_slice(&out.obs);
        trace.push(out.reward[0]);
    }
    trace
}

#[test]
fn same_seed_same_episode_different_seed_different_episode() {
    let name = test_name("seeds");
    let _srv = ServerProcess::start(&name, &[]).unwrap();
    let mut c = Client::connect(&name, T).unwrap();
    let s1 = c.open(1, &defaults()).unwrap();
    let s2 = c.open(1, &defaults()).unwrap();
    let a = episode(&mut c, &s1, 42, 50);
    let b = episode(&mut c, &s2, 42, 50);
    let d = episode(&mut c, &s1, 43, 50);
    assert_eq!(
        a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        b.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        "same seed must give a bit-identical episode"
    );
    assert_ne!(a, d, "different seeds must give different episodes");
}

#[test]
fn sixty_four_concurrent_clients_are_all_served() {
    let name = test_name("many");
    let _srv = ServerProcess::start(&name, &["--max-clients", "80"]).unwrap();
    let threads: Vec<_> = (0..64)
        .map(|i| {
            let name = name.clone();
            std::thread::spawn(move || {
                let mut c = Client::connect(&name, T).unwrap();
                let s = c.open(2, &defaults()).unwrap();
                let mut obs = vec![0.0; 2 * s.obs_dim];
                c.reset(&s, None, &[i, i + 1000], &[], &mut obs).unwrap();
                let mut out = Out::new(&s);
                for k in 0..40 {
                    let a = [0.01 * k as f32, -0.5, 0.2, i as f32 / 64.0];
                    c.step(&s, &a, &[0, 0], out.bufs()).unwrap();
                    // each client gets its own answers back
                    assert_eq!(out.applied, a.to_vec());
                }
                c.close(s).unwrap();
            })
        })
        .collect();
    for t in threads {
        t.join().expect("client thread");
    }
    let c = Client::connect(&name, T).unwrap();
    assert_eq!(c.server_info().free_envs, c.server_info().max_envs);
}

/// Clients that step as fast as they can are all served over the real transport: none is
/// starved, even while the one whose request a round answers first sends its next request
/// while that round is still being received. The round-robin order itself is pinned by the
/// `ipc::round` unit tests: here the share of each client also depends on how the OS schedules
/// five busy threads on the cores a test run has (a ratio bound failed on a 2-core CI machine
/// running the other tests beside it, at [21720, 11060, 24600, 7460] steps).
#[test]
fn clients_stepping_flat_out_are_all_served() {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::{Arc, Barrier};
    let name = test_name("fair");
    let _srv = ServerProcess::start(&name, &[]).unwrap();
    let clients = 4;
    let start = Arc::new(Barrier::new(clients + 1));
    let stop = Arc::new(AtomicBool::new(false));
    let threads: Vec<_> = (0..clients)
        .map(|i| {
            let (name, start, stop) = (name.clone(), start.clone(), stop.clone());
            std::thread::spawn(move || {
                let mut c = Client::connect(&name, T).unwrap();
                let s = c.open(1, &defaults()).unwrap();
                let mut obs = vec![0.0; s.obs_dim];
                let mut out = Out::new(&s);
                start.wait();
                // only the steps answered while the others still step count: a starved client's
                // first step would be answered only after they stopped
                let mut steps = 0u64;
                'run: loop {
                    c.reset(&s, None, &[i as u64 + 10 * steps], &[], &mut obs).unwrap();
                    for _ in 0..20 {
                        c.step(&s, &[0.1, 0.0], &[0], out.bufs()).unwrap();
                        if stop.load(Ordering::Relaxed) {
                            break 'run;
                        }
                        steps += 1;
                    }
                }
                c.close(s).unwrap();
                steps
            })
        })
        .collect();
    start.wait();
    std::thread::sleep(Duration::from_millis(1500));
    stop.store(true, Ordering::Relaxed);
    let steps: Vec<u64> = threads.into_iter().map(|t| t.join().expect("client thread")).collect();
    assert!(steps.iter().all(|&n| n > 0), "steps answered per client in 1.5 s of stepping together: {steps:?}");
}

/// Polls `f` every 50 ms until it returns true; false if it never did within `limit`. Used
/// for eventually-consistent reclaiming (a bound, not a timing assertion).
fn eventually(limit: Duration, mut f: impl FnMut() -> bool) -> bool {
    let start = std::time::Instant::now();
    while start.elapsed() < limit {
        if f() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    false
}

#[test]
fn kill_9_of_a_client_frees_its_slots() {
    use std::io::BufRead;
    let name = test_name("killclient");
    let _srv = ServerProcess::start(&name, &["--max-envs", "8"]).unwrap();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_e2e-client"))
        .args([&name, "8"])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    assert!(line.starts_with("opened"), "{line:?}");
    let mut c = Client::connect(&name, T).unwrap();
    let e = c.open(1, &defaults()).unwrap_err();
    assert_eq!(e.status(), Some(Status::Capacity), "{e}");
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        eventually(Duration::from_secs(20), || c.open(8, &defaults()).is_ok()),
        "the killed client's 8 env slots were never reclaimed"
    );
}

#[test]
fn kill_9_of_the_server_is_reported_and_a_restart_serves_again() {
    let name = test_name("killserver");
    let srv = ServerProcess::start(&name, &[]).unwrap();
    let mut c = Client::connect(&name, T).unwrap();
    let s = c.open(1, &defaults()).unwrap();
    let mut obs = vec![0.0; s.obs_dim];
    c.reset(&s, None, &[1], &[], &mut obs).unwrap();
    srv.kill9();
    // the client does not hang: the next call fails with ServerGone
    let e = c.reset(&s, None, &[1], &[], &mut obs).unwrap_err();
    assert!(matches!(e, wmr_server::client::ClientError::ServerGone(_)), "{e}");
    // restart while the old client still holds the service, then after it is dropped
    let srv2 = ServerProcess::start(&name, &[]).unwrap();
    drop(c);
    let mut c = Client::connect(&name, T).unwrap();
    let s = c.open(1, &defaults()).unwrap();
    c.reset(&s, None, &[1], &[], &mut obs).unwrap();
    drop(c);
    srv2.kill9();
    let _srv3 = ServerProcess::start(&name, &[]).unwrap();
    let mut c = Client::connect(&name, T).unwrap();
    let s = c.open(1, &defaults()).unwrap();
    c.reset(&s, None, &[1], &[], &mut obs).unwrap();
}

#[test]
fn an_answer_that_comes_while_the_client_is_blocked_is_not_a_dead_server() {
    // The server disconnects a request right after answering it. A client that blocked (slow
    // answer) and looked for the answer just before that must not take it for a dead server:
    // a wait hook that sleeps between the client's look and its connection check lets a slow
    // step be answered exactly in that gap. (The root cause of the intermittent `ServerDied`
    // in `test_sb3_training`. With 64 plain envs, as first written, the step became too fast
    // for the gap once planning got cheaper, and the test passed without the fix; it fails
    // without it again with this one: "round 0: Err(ServerGone(..))".)
    let name = test_name("lateanswer");
    let _srv = ServerProcess::start(&name, &[]).unwrap();
    let opts = wmr_server::client::ConnectOptions {
        spin: Duration::ZERO,
        slice: Duration::from_micros(100),
        ..Default::default()
    };
    let mut c = Client::connect_with(&name, opts).unwrap();
    c.set_wait_hook(Some(Box::new(|| {
        std::thread::sleep(Duration::from_millis(50));
        Ok(())
    })));
    // 256 envs with 16 sinusoid terms: a step of about a millisecond or more, however fast
    // the planner gets
    let term = serde_json::json!({"amplitude": [0.01, 0.01], "frequency_hz": 0.5, "phase": 0.0});
    let config =
        serde_json::json!({"disturbance": {"kind": "sinusoids", "offset": [0.0, 0.0], "terms": vec![term; 16]}});
    let s = c.open(256, &cfg(config)).unwrap();
    let mut obs = vec![0.0; 256 * s.obs_dim];
    for round in 0..3 {
        let seeds: Vec<u64> = (0..256).map(|i| 1000 * round + i).collect();
        c.reset(&s, None, &seeds, &[], &mut obs).unwrap();
        let mut out = Out::new(&s);
        let r = c.step(&s, &vec![0.1; 512], &[0; 256], out.bufs());
        assert!(r.is_ok(), "round {round}: {r:?}");
        assert!(out.obs.iter().all(|v| v.is_finite()));
    }
}

#[test]
fn paper_scenarios_with_server_side_baselines_match_wmr_server_baseline_json() {
    use std::collections::HashMap;
    let out = std::process::Command::new(wmr_e2e::server_binary())
        .args(["baseline", "--suite", "paper", "--controller", "both", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mut offline: HashMap<(String, String), serde_json::Value> = HashMap::new();
    for line in String::from_utf8(out.stdout).unwrap().lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let key = (v["scenario"].as_str().unwrap().to_string(), v["controller"].as_str().unwrap().to_string());
        offline.insert(key, v);
    }
    assert_eq!(offline.len(), 16, "8 scenarios x 2 controllers");

    let name = test_name("baselines");
    let _srv = ServerProcess::start(&name, &[]).unwrap();
    let mut c = Client::connect(&name, T).unwrap();
    let cases: Vec<(String, &str, u8)> = offline
        .keys()
        .map(|(s, k)| (s.clone(), if k == "pi" { "pi" } else { "stc" }, if k == "pi" { 1 } else { 2 }))
        .collect();
    let s = c.open(cases.len(), &defaults()).unwrap();
    let opts: Vec<_> =
        cases.iter().map(|(sc, _, _)| opt(serde_json::json!({"scenario": sc, "reference": "paper"}))).collect();
    let mut obs = vec![0.0; s.n_envs * s.obs_dim];
    c.reset(&s, None, &vec![0; s.n_envs], &opts, &mut obs).unwrap();
    let modes: Vec<u8> = cases.iter().map(|c| c.2).collect();
    let actions = vec![0.0; 2 * s.n_envs];
    let mut o = Out::new(&s);
    let mut steps = 0;
    loop {
        c.step(&s, &actions, &modes, o.bufs()).unwrap();
        steps += 1;
        let ended = o.terminated.iter().filter(|&&t| t).count();
        if ended == s.n_envs {
            break;
        }
        assert_eq!(ended, 0, "all paper episodes end together at tau (step {steps})");
    }
    let metrics = c.metrics(&s, None).unwrap();
    let fields: Vec<&str> =
        wmr_envs::metrics::HorizonMetrics::NAMES.into_iter().chain(["direction", "trajectory"]).collect();
    for ((sc, k, _), row) in cases.iter().zip(metrics.chunks_exact(N_METRIC_COLUMNS)) {
        let m = row_json(row);
        let off = &offline[&(sc.clone(), k.to_string())];
        for &f in &fields {
            assert_eq!(m[f], off[f], "{sc} {k}: field {f}");
        }
    }
}

#[test]
fn state_info_and_the_resolved_config_are_served() {
    use wmr_server::wire::STATE_COLUMNS;
    let name = test_name("state");
    let _srv = ServerProcess::start(&name, &[]).unwrap();
    let mut c = Client::connect(&name, T).unwrap();
    let s =
        c.open(2, &cfg(serde_json::json!({"tau": 2.0, "control_period": 0.1, "reward": {"heading": 3.0}}))).unwrap();
    // the spec carries the resolved config: given fields and the defaults of the rest
    let spec = c.spec(&s).unwrap();
    assert_eq!((spec.config.tau, spec.config.control_period), (2.0, 0.1));
    assert_eq!(spec.config.reward.heading, 3.0);
    assert_eq!(spec.config.reward.shaping, wmr_server::task::RewardWeights::default().shaping);
    // before any reset: NaN state rows, no info
    let c8 = STATE_COLUMNS.len();
    let mut st = vec![0.0f64; 2 * c8];
    c.state(&s, &mut st).unwrap();
    assert!(st.iter().all(|v| v.is_nan()), "{st:?}");
    assert_eq!(c.info(&s, None).unwrap(), vec![None, None]);
    let mut obs = vec![0.0; 2 * s.obs_dim];
    let opts = [
        opt(serde_json::json!({"start": [1.0, -2.0, 30.0], "goal": [0.5, 0.5, 90.0], "disturbance": [0.1, -0.2]})),
        ResetOptions::default(),
    ];
    // the reset answers with the reset info in the same reply, equal to what info serves
    let in_reply = c.reset_with(&s, None, &[3, 4], &opts, true, &mut obs).unwrap();
    let info = c.info(&s, None).unwrap();
    assert_eq!(in_reply.len(), 2);
    assert_eq!(info, in_reply.into_iter().map(Some).collect::<Vec<_>>());
    let mut again = vec![0.0; s.obs_dim];
    assert!(c.reset_with(&s, Some(&[1]), &[4], &[], false, &mut again).unwrap().is_empty());
    assert_eq!(again, obs[s.obs_dim..], "same seed, same first observation");
    let i0 = info[0].as_ref().expect("info after reset");
    assert_eq!(i0.start, [1.0, -2.0, 30f64.to_radians()]);
    assert_eq!(i0.goal, [0.5, 0.5, 90f64.to_radians()]);
    assert_eq!(i0.disturbance_at_start, [0.1, -0.2]);
    assert_eq!((i0.tau, i0.control_period, i0.episode_steps), (2.0, 0.1, 20));
    // the state at t = 0 is the start pose; one step later t is one control period on
    c.state(&s, &mut st).unwrap();
    assert_eq!(&st[..4], &[0.0, 1.0, -2.0, 30f64.to_radians()]);
    let mut out = Out::new(&s);
    c.step(&s, &[1.0, 0.0, 0.0, 0.0], &[0, 0], out.bufs()).unwrap();
    c.state(&s, &mut st).unwrap();
    assert!((st[0] - 0.1).abs() < 1e-12, "t = {}", st[0]);
    assert_ne!(st[1], 1.0, "the robot moved");
    assert!(st[c8..].iter().all(|v| v.is_finite()));
    // selected envs, and a bad index named
    let only1 = c.info(&s, Some(&[1])).unwrap();
    assert_eq!(only1.len(), 1);
    assert_eq!(only1[0], info[1]);
    let e = c.info(&s, Some(&[2])).unwrap_err();
    assert!(e.to_string().contains("out of range"), "{e}");
    // the info is that of the reset, not of now
    assert_eq!(c.info(&s, Some(&[0])).unwrap()[0].as_ref().unwrap().start, i0.start);
}

/// Extreme values over the wire (huge bounds, amplitudes, frequencies): each is refused naming
/// its field while another client steps on undisturbed, and the refusing client's session
/// stays usable.
#[test]
fn extreme_values_are_refused_and_the_server_serves_on() {
    let name = test_name("extreme");
    let srv = ServerProcess::start(&name, &[]).unwrap();
    let mut other = Client::connect(&name, T).unwrap();
    let so = other.open(4, &defaults()).unwrap();
    let mut oo = vec![0.0; 4 * so.obs_dim];
    other.reset(&so, None, &[1, 2, 3, 4], &[], &mut oo).unwrap();
    let mut oout = Out::new(&so);
    let mut step_other = || other.step(&so, &[0.2; 8], &[0; 4], oout.bufs()).unwrap();

    let mut c = Client::connect(&name, T).unwrap();
    let huge_bounds = serde_json::json!({"kind": "random_constant", "low": [-1e308, -1e308], "high": [1e308, 1e308]});
    let sinus = |a: f64, f: f64| serde_json::json!({"kind": "sinusoids", "offset": [0, 0], "terms": [{"amplitude": [a, 0], "frequency_hz": f, "phase": 0}]});
    for (cfg, field) in [
        (serde_json::json!({"start_half_width": 1e308}), "start_half_width"),
        (serde_json::json!({"goal_half_width": 1e308}), "goal_half_width"),
        (serde_json::json!({"arena_radius": 1e308}), "arena_radius"),
        (serde_json::json!({"disturbance": huge_bounds}), "low[0]"),
        (serde_json::json!({"disturbance": sinus(1e308, 1.0)}), "amplitude"),
        (serde_json::json!({"disturbance": sinus(0.1, 1e308)}), "frequency_hz"),
    ] {
        let e = c.open(2, &self::cfg(cfg.clone())).unwrap_err();
        assert_eq!(e.status(), Some(Status::BadOption), "{cfg}: {e}");
        assert!(e.to_string().contains(field), "{cfg}: {e}");
        step_other();
    }
    let s = c.open(1, &defaults()).unwrap();
    let mut obs = vec![0.0; s.obs_dim];
    for (opt, field) in [
        (serde_json::json!({"start": [1e308, 0, 0]}), "start x"),
        (serde_json::json!({"disturbance": huge_bounds}), "low[0]"),
        (serde_json::json!({"disturbance": sinus(1e308, 1.0)}), "amplitude"),
        (serde_json::json!({"disturbance": sinus(0.1, 1e308)}), "frequency_hz"),
    ] {
        let e = c.reset(&s, None, &[0], &[self::opt(opt.clone())], &mut obs).unwrap_err();
        assert_eq!(e.status(), Some(Status::BadOption), "{opt}: {e}");
        assert!(e.to_string().contains(field), "{opt}: {e}");
        step_other();
    }
    // 100k sinusoid terms (3 MB of bincode): refused by size as a config, by count as an option
    let term = serde_json::json!({"amplitude": [0.01, 0.0], "frequency_hz": 0.5, "phase": 0.0});
    let many = serde_json::json!({"kind": "sinusoids", "offset": [0, 0], "terms": vec![term; 100_000]});
    let e = c.open(2, &cfg(serde_json::json!({"disturbance": many.clone()}))).unwrap_err();
    assert_eq!(e.status(), Some(Status::BadRequest), "{e}");
    assert!(e.to_string().contains("limit"), "{e}");
    let e = c.reset(&s, None, &[0], &[opt(serde_json::json!({"disturbance": many}))], &mut obs).unwrap_err();
    assert_eq!(e.status(), Some(Status::BadOption), "{e}");
    assert!(e.to_string().contains("100000 sinusoid terms"), "{e}");
    // the session is usable after a good reset, and the other client never noticed
    c.reset(&s, None, &[0], &[], &mut obs).unwrap();
    let mut out = Out::new(&s);
    c.step(&s, &[0.1, 0.1], &[0], out.bufs()).unwrap();
    step_other();
    assert!(oout.obs.iter().all(|v| v.is_finite()));
    drop((c, other));
    let (st, err) = srv.terminate(T).unwrap();
    assert!(st.success(), "exit {st}: {err}");
}

#[test]
fn sigstop_sigcont_and_sigtstp_do_not_stop_the_server() {
    let name = test_name("stopcont");
    let srv = ServerProcess::start(&name, &[]).unwrap();
    let mut c = Client::connect(&name, T).unwrap();
    let s = c.open(1, &defaults()).unwrap();
    let mut obs = vec![0.0; s.obs_dim];
    c.reset(&s, None, &[1], &[], &mut obs).unwrap();
    let mut out = Out::new(&s);
    // Ctrl-Z (TSTP), a stop and its continue (STOP, CONT: `kill -STOP`, then `fg`), a lone CONT
    for sigs in [&["TSTP"][..], &["STOP", "CONT"], &["CONT"], &["TSTP", "CONT"]] {
        for sig in sigs {
            srv.signal(sig);
            std::thread::sleep(Duration::from_millis(200));
        }
        c.step(&s, &[0.1, 0.1], &[0], out.bufs()).unwrap_or_else(|e| panic!("after SIG{sigs:?}: {e}"));
    }
    drop(c);
    let (st, err) = srv.terminate(T).unwrap();
    assert!(st.success() && err.contains("shut down on a signal"), "exit {st}: {err}");
    assert!(!err.contains("without clients"), "{err}");
}

#[test]
fn idle_exit_comes_after_the_last_client_and_its_grace_period() {
    let name = test_name("idle");
    let mut srv = ServerProcess::start(&name, &["--idle-exit-s", "1"]).unwrap();
    let mut c = Client::connect(&name, T).unwrap();
    let s = c.open(1, &defaults()).unwrap();
    let mut obs = vec![0.0; s.obs_dim];
    c.reset(&s, None, &[1], &[], &mut obs).unwrap();
    // a connected client, even an idle one, keeps it running past the grace period
    std::thread::sleep(Duration::from_millis(2500));
    let mut out = Out::new(&s);
    c.step(&s, &[0.1, 0.1], &[0], out.bufs()).unwrap();
    assert!(srv.child.try_wait().unwrap().is_none());
    drop(c);
    let gone = std::time::Instant::now();
    let st = loop {
        if let Some(st) = srv.child.try_wait().unwrap() {
            break st;
        }
        assert!(gone.elapsed() < Duration::from_secs(15), "the idle server did not exit");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(st.success(), "exit {st}");
    assert!(gone.elapsed() >= Duration::from_millis(700), "exited {:?} after the last client", gone.elapsed());
    let mut err = String::new();
    std::io::Read::read_to_string(&mut srv.child.stderr.take().unwrap(), &mut err).unwrap();
    assert!(err.contains("without clients"), "{err}");
}

#[test]
fn a_stopped_server_times_connect_and_requests_out_naming_its_pid() {
    use wmr_server::client::{ClientError, ConnectOptions};
    let name = test_name("stalled");
    let srv = ServerProcess::start(&name, &[]).unwrap();
    let pid = srv.child.id();
    let opts = ConnectOptions { request_timeout: Some(Duration::from_secs(1)), ..Default::default() };
    let mut c = Client::connect_with(&name, opts).unwrap();
    let s = c.open(1, &defaults()).unwrap();
    let mut obs = vec![0.0; s.obs_dim];
    c.reset(&s, None, &[1], &[], &mut obs).unwrap();
    srv.signal("STOP");
    std::thread::sleep(Duration::from_millis(200));
    let t0 = std::time::Instant::now();
    let mut out = Out::new(&s);
    let e = c.step(&s, &[0.1, 0.1], &[0], out.bufs()).unwrap_err();
    assert!(matches!(e, ClientError::Timeout { .. }), "{e}");
    assert!(e.to_string().contains(&format!("pid {pid}")) && e.to_string().contains(&name), "{e}");
    assert!(t0.elapsed() < Duration::from_secs(6), "{:?}", t0.elapsed());
    // a new client: the connect (hello included) is bounded by its timeout
    let t0 = std::time::Instant::now();
    let e = Client::connect(&name, Duration::from_secs(1)).unwrap_err();
    assert!(matches!(e, ClientError::Timeout { .. }), "{e}");
    assert!(e.to_string().contains(&format!("pid {pid}")), "{e}");
    assert!(t0.elapsed() < Duration::from_secs(6), "{:?}", t0.elapsed());
    // the wait hook runs in the connect too: it can end it at once
    let hook: wmr_server::client::WaitHook = Box::new(|| Err("stop".into()));
    let e = Client::connect_with_hook(&name, ConnectOptions::default(), Some(hook)).unwrap_err();
    assert!(matches!(e, ClientError::Interrupted(_)), "{e}");
    srv.signal("CONT");
    drop(c);
    let mut c = Client::connect(&name, T).unwrap();
    let s = c.open(1, &defaults()).unwrap();
    c.reset(&s, None, &[1], &[], &mut obs).unwrap();
}

#[test]
fn a_sigterm_sent_while_stopped_shuts_the_server_down_after_sigcont() {
    // TERM to a stopped server stays pending; CONT then delivers both, TERM first (the lower
    // number): iceoryx2 keeps only the last signal (CONT), so the TERM was lost and the server
    // ran on. The same with a client that tried to connect meanwhile.
    for round in 0..2 {
        let name = test_name(&format!("stopterm{round}"));
        let srv = ServerProcess::start(&name, &[]).unwrap();
        let mut c = Client::connect(&name, T).unwrap();
        let s = c.open(1, &defaults()).unwrap();
        srv.signal("STOP");
        std::thread::sleep(Duration::from_millis(200));
        if round == 1 {
            assert!(Client::connect(&name, Duration::from_millis(500)).is_err());
        }
        srv.signal("TERM");
        std::thread::sleep(Duration::from_millis(100));
        srv.signal("CONT");
        let (st, err) = srv.wait_exit(T).unwrap();
        assert!(st.success() && err.contains("shut down on a signal"), "round {round}: exit {st}: {err}");
        drop((s, c));
    }
}

/// A config that reads no plan over the wire (protocol 5): reset info and metrics carry `null`
/// for what is defined against the plan, the server serves them (they are absent, not
/// non-finite), and an env a baseline stepped from its first step has them all.
#[test]
fn a_config_without_a_plan_serves_null_plan_metrics() {
    let name = test_name("noplan");
    let _srv = ServerProcess::start(&name, &[]).unwrap();
    let mut c = Client::connect(&name, T).unwrap();
    let s = c.open(2, &cfg(serde_json::json!({"include_reference": false, "tau": 1.0}))).unwrap();
    let mut obs = vec![0.0; 2 * s.obs_dim];
    let info = c.reset_with(&s, None, &[5, 6], &[], true, &mut obs).unwrap();
    let info = serde_json::to_value(info).unwrap();
    for i in 0..2 {
        assert!(info[i]["direction"].is_null() && info[i]["trajectory"].is_null(), "{info}");
        assert!(info[i]["start"].is_array());
    }
    // env 0 the agent, env 1 the PI baseline from its first step
    let mut out = Out::new(&s);
    while !out.terminated[0] {
        c.step(&s, &[0.3, 0.1, 0.0, 0.0], &[0, 1], out.bufs()).unwrap();
    }
    assert!(out.terminated[1], "same tau");
    let rows = c.metrics(&s, None).unwrap();
    let (agent, pi) = (row_json(&rows[..N_METRIC_COLUMNS]), row_json(&rows[N_METRIC_COLUMNS..]));
    assert!(agent["final_point_error_m"].is_null() && agent["tracking_mse_m2"].is_null(), "{agent}");
    assert!(agent["direction"].is_null() && agent["trajectory"].is_null(), "{agent}");
    assert!(agent["final_centre_error_m"].is_f64() && agent["control_effort"].as_f64() > Some(0.0), "{agent}");
    assert!(pi["final_point_error_m"].is_f64() && pi["tracking_mse_m2"].is_f64(), "{pi}");
    assert!(pi["direction"].is_string() && pi["trajectory"].is_string(), "{pi}");
}
