use super::*;
use crate::task::Phase;

fn cfg(json: &str) -> TaskConfig {
    serde_json::from_str(json).unwrap()
}

fn opts(json: &str) -> ResetOptions {
    serde_json::from_str(json).unwrap()
}

fn reset(
    t: &mut Sessions,
    owner: u128,
    id: u64,
    envs: Option<&[u32]>,
    seeds: &[u64],
    options: &[ResetOptions],
) -> Handled<Reset> {
    t.reset(owner, id, ResetBatch { envs, seeds, options, with_info: false })
}

/// One batch step into `out`.
fn step(t: &mut Sessions, owner: u128, id: u64, actions: &[f32], modes: &[u8], out: &mut StepBuffers) -> Handled<()> {
    t.step(owner, id, StepIn::new(actions, modes), |_, _| Ok(out.out()))
}

/// Opens, resets and steps a session of `n` envs on a pool of `threads`, with a baseline on
/// every third env; returns the reset observations and every step's outputs.
fn run_on_pool(n: usize, threads: usize, steps: usize) -> (Vec<f32>, Vec<StepBuffers>) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut t = Sessions::new(n);
        let r = t.open(1, n, TaskConfig::default()).unwrap();
        let seeds: Vec<u64> = (0..n as u64).map(|i| 1000 + 7 * i).collect();
        let first = reset(&mut t, 1, r.session, None, &seeds, &[]).unwrap().obs;
        let mut out = Vec::new();
        let (mut a, mut m) = (vec![0f32; 2 * n], vec![0u8; n]);
        for k in 0..steps {
            for i in 0..n {
                a[2 * i] = ((i + k) % 7) as f32 / 3.0 - 1.0;
                a[2 * i + 1] = ((i * k) % 5) as f32 / 2.0 - 1.0;
                m[i] = if i % 3 == 2 { 1 + (i % 2) as u8 } else { 0 };
            }
            let mut b = StepBuffers::new(n, r.obs_dim);
            step(&mut t, 1, r.session, &a, &m, &mut b).unwrap();
            out.push(b);
        }
        (first, out)
    })
}

#[test]
fn parallel_batches_match_one_thread() {
    let n = PARALLEL_MIN_ENVS + 37; // uneven parts
    let one = run_on_pool(n, 1, 40);
    let three = run_on_pool(n, 3, 40);
    assert!(one.0 == three.0, "reset observations differ between 1 and 3 threads");
    assert_eq!(one.1.len(), three.1.len());
    for (k, (a, b)) in one.1.iter().zip(&three.1).enumerate() {
        assert!(a == b, "step {k} differs between 1 and 3 stepping threads");
    }
    // and the rewards are not all equal (the comparison has something to compare)
    let rewards = &one.1[0].reward;
    assert!(rewards.iter().any(|&r| r != rewards[0]), "{rewards:?}");
}

#[test]
fn lifecycle_and_errors() {
    let mut t = Sessions::new(5);
    let r = t.open(7, 2, TaskConfig::default()).unwrap();
    assert_eq!(t.free_envs(), 3);
    let e = t.open(7, 4, TaskConfig::default()).unwrap_err();
    assert_eq!(e.status, Status::Capacity);
    let mut b = StepBuffers::new(2, r.obs_dim);
    let ok = [0.0f32; 4];
    let e = step(&mut t, 8, r.session, &ok, &[0, 0], &mut b).unwrap_err();
    assert_eq!(e.status, Status::UnknownSession);
    let e = step(&mut t, 7, r.session, &[0.0; 6], &[0, 0, 0], &mut b).unwrap_err();
    assert_eq!(e.status, Status::BatchSize);
    assert!(e.message.contains("3 envs"), "{}", e.message);
    let e = step(&mut t, 7, r.session, &ok, &[0, 0], &mut b).unwrap_err();
    assert_eq!(e.status, Status::NotReset);
    assert!(e.message.contains("env 0") && e.message.contains("before reset"), "{}", e.message);
    let res = reset(&mut t, 7, r.session, None, &[1, 2], &[]).unwrap();
    assert_eq!(res.obs.len(), res.obs_dim * 2);
    assert!(res.info.is_empty());
    let e = reset(&mut t, 7, r.session, Some(&[0]), &[1], &[opts(r#"{"scenario": "no-such"}"#)]).unwrap_err();
    assert_eq!(e.status, Status::BadOption);
    assert!(e.message.contains("no-such"), "{}", e.message);
    // env 0's reset was refused: it needs a new one
    assert_eq!(step(&mut t, 7, r.session, &ok, &[0, 0], &mut b).unwrap_err().status, Status::NotReset);
    let res =
        t.reset(7, r.session, ResetBatch { envs: Some(&[0]), seeds: &[1], options: &[], with_info: true }).unwrap();
    assert_eq!(res.info.len(), 1);
    assert_eq!(res.info[0], t.info(7, r.session, Some(&[0])).unwrap()[0].clone().unwrap());
    step(&mut t, 7, r.session, &ok, &[0, 0], &mut b).unwrap();
    let e = step(&mut t, 7, r.session, &[0.0, f32::NAN, 0.0, 0.0], &[0, 0], &mut b).unwrap_err();
    assert_eq!(e.status, Status::NonFinite);
    assert!(e.message.contains("env 0") && e.message.contains("not finite"), "{}", e.message);
    // a baseline ignores the (bad) action
    step(&mut t, 7, r.session, &[0.0, f32::NAN, 0.0, 0.0], &[2, 0], &mut b).unwrap();
    let e = step(&mut t, 7, r.session, &ok, &[2, 9], &mut b).unwrap_err();
    assert_eq!(e.status, Status::BadRequest);
    assert!(e.message.contains("env 1") && e.message.contains("mode 9"), "{}", e.message);
    // a refused batch stepped nothing: env 0 is where the last good step left it
    let before = b.clone();
    let mut st = vec![0f64; 2 * STATE_COLUMNS.len()];
    t.state(7, r.session, &mut st).unwrap();
    assert!(st.iter().all(|v| v.is_finite()) && st[0] > 0.0, "{st:?}");
    step(&mut t, 7, r.session, &ok, &[2, 1], &mut b).unwrap();
    assert_ne!(b, before);
    assert_eq!(t.state(7, r.session, &mut [0.0; 3]).unwrap_err().status, Status::Internal);
    let info = t.info(7, r.session, Some(&[1])).unwrap();
    assert_eq!(info.len(), 1);
    assert!(info[0].as_ref().unwrap().episode_steps > 0);
    let e = t.info(7, r.session, Some(&[2])).unwrap_err();
    assert!(e.message.contains("out of range"), "{}", e.message);
    let e = t.metrics(7, r.session, Some(&[1, 1])).unwrap_err();
    assert!(e.message.contains("twice"), "{}", e.message);
    assert_eq!(t.metrics(7, r.session, None).unwrap(), vec![None, None]);
    assert_eq!(t.reclaim(|o| o != 7), 1);
    assert_eq!(t.free_envs(), 5);
    assert!(t.is_empty());
}

#[test]
fn an_episode_that_ended_refuses_steps_until_reset_and_serves_its_metrics() {
    let mut t = Sessions::new(1);
    let r = t.open(1, 1, cfg(r#"{"tau": 0.05, "control_period": 0.01}"#)).unwrap();
    reset(&mut t, 1, r.session, None, &[3], &[]).unwrap();
    let mut b = StepBuffers::new(1, r.obs_dim);
    let mut steps = 0;
    while !b.terminated[0] {
        step(&mut t, 1, r.session, &[0.1, 0.1], &[0], &mut b).unwrap();
        steps += 1;
        assert!(steps <= 5, "the episode of 5 steps did not end");
    }
    assert_eq!(steps, 5);
    let m = t.metrics(1, r.session, None).unwrap();
    assert_eq!(m[0].as_ref().unwrap().steps, 5);
    let e = step(&mut t, 1, r.session, &[0.1, 0.1], &[0], &mut b).unwrap_err();
    assert_eq!(e.status, Status::NotReset);
    assert!(e.message.contains("ended"), "{}", e.message);
}

#[test]
fn refused_resets_leave_their_envs_needing_a_reset() {
    let mut t = Sessions::new(4);
    let r = t.open(1, 2, TaskConfig::default()).unwrap();
    reset(&mut t, 1, r.session, None, &[1, 2], &[]).unwrap();
    let mut b = StepBuffers::new(2, r.obs_dim);
    let ok = [0.0f32; 4];
    step(&mut t, 1, r.session, &ok, &[0, 0], &mut b).unwrap();
    for (seeds, options, status) in [
        (&[3u64][..], vec![opts(r#"{"scenario": "no-such"}"#)], Status::BadOption),
        (&[3], vec![opts(r#"{"start": [1e308, 0, 0]}"#)], Status::BadOption),
        (&[3, 4], vec![], Status::BatchSize),
        (&[3], vec![ResetOptions::default(); 2], Status::BatchSize),
    ] {
        let e = reset(&mut t, 1, r.session, Some(&[1]), seeds, &options).unwrap_err();
        assert_eq!(e.status, status, "{}", e.message);
        // the old episode of env 1 does not go on; env 0 was not asked about
        let e = step(&mut t, 1, r.session, &ok, &[0, 0], &mut b).unwrap_err();
        assert_eq!(e.status, Status::NotReset);
        assert!(e.message.contains("env 1") && e.message.contains("refused"), "{}", e.message);
        reset(&mut t, 1, r.session, Some(&[1]), &[5], &[]).unwrap();
        step(&mut t, 1, r.session, &ok, &[0, 0], &mut b).unwrap();
    }
    // a front-end that could not decode the options marks them the same way
    t.refuse_reset(1, r.session, Some(&[0])).unwrap();
    let e = step(&mut t, 1, r.session, &ok, &[0, 0], &mut b).unwrap_err();
    assert!(e.message.contains("env 0") && e.message.contains("refused"), "{}", e.message);
    // a selection naming an env out of range or twice changes nothing
    reset(&mut t, 1, r.session, Some(&[0]), &[5], &[]).unwrap();
    assert_eq!(reset(&mut t, 1, r.session, Some(&[0, 0]), &[1, 2], &[]).unwrap_err().status, Status::BadRequest);
    assert_eq!(reset(&mut t, 1, r.session, Some(&[2]), &[1], &[]).unwrap_err().status, Status::BadRequest);
    assert_eq!(t.refuse_reset(1, r.session, Some(&[9])).unwrap_err().status, Status::BadRequest);
    step(&mut t, 1, r.session, &ok, &[0, 0], &mut b).unwrap();
}

#[test]
fn the_env_owns_its_lifecycle() {
    let mut t = Sessions::new(1);
    let r = t.open(1, 1, TaskConfig::default()).unwrap();
    let phase = |t: &mut Sessions| t.map.get(&r.session).unwrap().envs[0].phase();
    assert_eq!(phase(&mut t), Phase::Fresh);
    reset(&mut t, 1, r.session, None, &[1], &[]).unwrap();
    assert_eq!(phase(&mut t), Phase::Running);
    reset(&mut t, 1, r.session, None, &[1], &[opts(r#"{"tau": -1}"#)]).unwrap_err();
    assert_eq!(phase(&mut t), Phase::Refused);
}

#[test]
fn a_panic_closes_its_session_only() {
    let mut t = Sessions::new(4);
    let a = t.open(1, 2, TaskConfig::default()).unwrap();
    let b = t.open(2, 2, TaskConfig::default()).unwrap();
    let e = t
        .guarded(1, a.session, "a test request", |_| -> Handled<()> { std::panic::panic_any("boom".to_string()) })
        .unwrap_err();
    assert_eq!(e.status, Status::SessionClosed);
    assert!(e.message.contains("boom") && e.message.contains(&format!("session {} was closed", a.session)));
    assert_eq!(t.free_envs(), 2);
    assert_eq!(t.spec(1, a.session).unwrap_err().status, Status::UnknownSession);
    reset(&mut t, 2, b.session, None, &[1, 2], &[]).unwrap();
    // a request of no session: refused, nothing closed
    let e = t.guarded(2, 0, "an open request", |_| -> Handled<()> { std::panic::panic_any(7u8) }).unwrap_err();
    assert_eq!(e.status, Status::Internal);
    assert_eq!(t.len(), 1);
}

#[test]
fn too_costly_configs_are_refused_by_name() {
    let mut t = Sessions::new(4);
    let term = r#"{"amplitude": [0.01, 0.0], "frequency_hz": 0.5, "phase": 0.0}"#;
    let sines = |n: usize| {
        cfg(&format!(
            r#"{{"disturbance": {{"kind": "sinusoids", "offset": [0, 0], "terms": [{}]}}}}"#,
            vec![term; n].join(",")
        ))
    };
    let e = t.open(1, 1, sines(1000)).unwrap_err();
    assert_eq!(e.status, Status::BadOption);
    assert!(e.message.contains("1000 sinusoid terms"), "{}", e.message);
    assert!(t.is_empty() && t.free_envs() == 4);
    t.open(1, 1, sines(wmr_envs::limits::MAX_SINUSOID_TERMS)).unwrap();
    assert_eq!(t.open(1, 0, TaskConfig::default()).unwrap_err().status, Status::BadRequest);
}

#[test]
fn a_large_batch_names_its_first_bad_env_and_steps_none() {
    // checked on the pool (PARALLEL_MIN_ENVS and more): still the first bad env in env order
    let n = 4 * PARALLEL_MIN_ENVS;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
    pool.install(|| {
        let mut t = Sessions::new(n);
        let r = t.open(1, n, TaskConfig::default()).unwrap();
        let seeds: Vec<u64> = (0..n as u64).collect();
        reset(&mut t, 1, r.session, None, &seeds, &[]).unwrap();
        let mut before = vec![0f64; n * STATE_COLUMNS.len()];
        t.state(1, r.session, &mut before).unwrap();
        let mut b = StepBuffers::new(n, r.obs_dim);
        for (bad_mode, bad_action) in [(n - 3, 300), (200, n - 1), (7, 9)] {
            let (mut a, mut m) = (vec![0.1f32; 2 * n], vec![0u8; n]);
            m[bad_mode] = 9;
            a[2 * bad_action + 1] = f32::INFINITY;
            let e = step(&mut t, 1, r.session, &a, &m, &mut b).unwrap_err();
            let first = bad_mode.min(bad_action);
            assert!(e.message.starts_with(&format!("env {first} ")), "{first}: {}", e.message);
            let mut now = vec![0f64; n * STATE_COLUMNS.len()];
            t.state(1, r.session, &mut now).unwrap();
            assert!(now == before, "a refused batch moved an env");
        }
    });
}
