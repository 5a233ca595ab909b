//! The engine's autoreset against the same episodes run with explicit resets.

use super::*;
use crate::task::{Phase, N_METRIC_COLUMNS};

const C: usize = N_METRIC_COLUMNS;

/// Short episodes (20 steps), so that a run has several ends.
fn short() -> TaskConfig {
    serde_json::from_str(r#"{"tau": 1.0, "control_period": 0.05, "reference": "centre", "start_half_width": 1.0}"#)
        .unwrap()
}

/// The seed of env `i`'s episode `e`.
fn seed(i: usize, e: usize) -> u64 {
    1000 * i as u64 + 17 * e as u64 + 3
}

/// The action of env `i` at its own step `c`.
fn action(i: usize, c: usize) -> [f32; 2] {
    [((i + c) % 7) as f32 / 3.5 - 1.0, ((3 * i + c) % 5) as f32 / 2.5 - 1.0]
}

/// What env `i` saw at one of its steps: obs, reward, terminated, success, and at an end the
/// final obs and the metrics row.
type Seen = (Vec<f32>, f32, bool, bool, Option<Vec<f64>>);

/// Steps `n` envs `steps` times with explicit resets of the envs that end (the reference).
fn explicit(n: usize, steps: usize) -> (Vec<Vec<f32>>, Vec<Vec<Seen>>) {
    let mut t = Sessions::new(n);
    let r = t.open(1, n, short()).unwrap();
    let d = r.obs_dim;
    let seeds: Vec<u64> = (0..n).map(|i| seed(i, 0)).collect();
    let first = t.reset(1, r.session, ResetBatch { envs: None, seeds: &seeds, options: &[], with_info: false });
    let mut resets: Vec<Vec<f32>> = first.unwrap().obs.chunks(d).map(<[f32]>::to_vec).collect();
    let (mut seen, mut episode, mut count) = (vec![Vec::new(); n], vec![0; n], vec![0; n]);
    for _ in 0..steps {
        let a: Vec<f32> = (0..n).flat_map(|i| action(i, count[i])).collect();
        let mut b = StepBuffers::new(n, d);
        t.step(1, r.session, StepIn::new(&a, &vec![0; n]), |_, _| Ok(b.out())).unwrap();
        let metrics = t.metrics(1, r.session, None).unwrap();
        let mut rows: Vec<Option<Vec<f64>>> = vec![None; n];
        for (i, m) in metrics.iter().enumerate() {
            if let (true, Some(m)) = (b.terminated[i], m) {
                let mut row = vec![0.0; C];
                m.write_columns(&mut row);
                rows[i] = Some(row);
            }
        }
        for i in 0..n {
            count[i] += 1;
            let obs = b.obs[i * d..(i + 1) * d].to_vec();
            seen[i].push((obs, b.reward[i], b.terminated[i], b.success[i], rows[i].take()));
            if b.terminated[i] {
                episode[i] += 1;
                let batch = ResetBatch {
                    envs: Some(&[i as u32]),
                    seeds: &[seed(i, episode[i])],
                    options: &[],
                    with_info: false,
                };
                resets.push(t.reset(1, r.session, batch).unwrap().obs);
            }
        }
    }
    (resets, seen)
}

#[test]
#[allow(clippy::needless_range_loop)] // env i at step k, across two runs
fn same_step_autoreset_is_the_explicit_resets_in_one_call() {
    let (n, steps) = (3, 70);
    let (resets, want) = explicit(n, steps);
    let mut t = Sessions::new(n);
    let r = t.open(1, n, short()).unwrap();
    let d = r.obs_dim;
    let seeds: Vec<u64> = (0..n).map(|i| seed(i, 0)).collect();
    t.reset(1, r.session, ResetBatch { envs: None, seeds: &seeds, options: &[], with_info: false }).unwrap();
    let (mut episode, mut ends, mut next_reset) = (vec![0; n], 0, n);
    for k in 0..steps {
        let a: Vec<f32> = (0..n).flat_map(|i| action(i, k)).collect();
        let next: Vec<u64> = (0..n).map(|i| seed(i, episode[i] + 1)).collect();
        let input = StepIn { actions: &a, modes: &vec![0; n], seeds: &next, autoreset: Autoreset::SameStep };
        let mut b = StepBuffers::with(n, d, true, true);
        t.step(1, r.session, input, |_, _| Ok(b.out())).unwrap();
        for i in 0..n {
            let (obs, reward, term, success, metrics) = &want[i][k];
            assert_eq!((b.reward[i], b.terminated[i], b.success[i]), (*reward, *term, *success), "env {i} step {k}");
            let row = |v: &[f32]| v[i * d..(i + 1) * d].to_vec();
            if *term {
                ends += 1;
                episode[i] += 1;
                assert_eq!(row(&b.final_obs), *obs, "final obs of env {i} at step {k}");
                let m = &b.metrics[i * C..(i + 1) * C];
                assert!(m.iter().zip(metrics.as_ref().unwrap()).all(|(x, y)| x.to_bits() == y.to_bits()));
                assert_eq!(row(&b.obs), resets[next_reset], "reset obs of env {i} at step {k}");
                next_reset += 1;
            } else {
                assert_eq!(row(&b.obs), *obs, "env {i} step {k}");
            }
        }
    }
    assert!(ends >= 2 * n, "{ends} ends: the run must cross episode ends");
}

#[test]
fn next_step_autoreset_resets_an_ended_env_instead_of_stepping_it() {
    let (n, steps) = (2, 50);
    let (resets, want) = explicit(n, steps);
    let mut t = Sessions::new(n);
    let r = t.open(1, n, short()).unwrap();
    let d = r.obs_dim;
    let seeds: Vec<u64> = (0..n).map(|i| seed(i, 0)).collect();
    t.reset(1, r.session, ResetBatch { envs: None, seeds: &seeds, options: &[], with_info: false }).unwrap();
    let (mut episode, mut count, mut reset_steps, mut next_reset) = (vec![0; n], vec![0; n], 0, n);
    let mut ended = vec![false; n];
    for _ in 0..steps + 3 {
        let a: Vec<f32> = (0..n).flat_map(|i| action(i, count[i])).collect();
        let next: Vec<u64> = (0..n).map(|i| seed(i, episode[i])).collect();
        let input = StepIn { actions: &a, modes: &vec![0; n], seeds: &next, autoreset: Autoreset::NextStep };
        let mut b = StepBuffers::with(n, d, false, true);
        t.step(1, r.session, input, |_, _| Ok(b.out())).unwrap();
        for i in 0..n {
            let row = b.obs[i * d..(i + 1) * d].to_vec();
            if std::mem::take(&mut ended[i]) {
                assert_eq!((b.reward[i], b.terminated[i], b.success[i]), (0.0, false, false));
                assert_eq!(&b.applied[2 * i..2 * i + 2], &[0.0, 0.0]);
                assert_eq!(row, resets[next_reset], "the reset step of env {i}");
                next_reset += 1;
                reset_steps += 1;
                continue;
            }
            let Some((obs, reward, term, _, metrics)) = want[i].get(count[i]) else { continue };
            assert_eq!((row, b.reward[i], b.terminated[i]), (obs.clone(), *reward, *term), "env {i} step {}", count[i]);
            if *term {
                let m = &b.metrics[i * C..(i + 1) * C];
                assert!(m.iter().zip(metrics.as_ref().unwrap()).all(|(x, y)| x.to_bits() == y.to_bits()));
                episode[i] += 1;
                ended[i] = true;
            }
            count[i] += 1;
        }
    }
    assert!(reset_steps >= n, "{reset_steps} reset steps");
}

#[test]
fn an_ended_env_steps_again_only_through_a_reset_and_bad_seeds_are_refused() {
    let mut t = Sessions::new(2);
    let r = t.open(1, 2, short()).unwrap();
    let d = r.obs_dim;
    t.reset(1, r.session, ResetBatch { envs: None, seeds: &[1, 2], options: &[], with_info: false }).unwrap();
    let a = [0.0f32; 4];
    let mut b = StepBuffers::with(2, d, true, true);
    let input = StepIn { actions: &a, modes: &[0, 0], seeds: &[5], autoreset: Autoreset::SameStep };
    let e = t.step(1, r.session, input, |_, _| Ok(b.out())).unwrap_err();
    assert_eq!(e.status, Status::BatchSize, "{}", e.message);
    for _ in 0..20 {
        let mut b = StepBuffers::new(2, d);
        t.step(1, r.session, StepIn::new(&a, &[0, 0]), |_, _| Ok(b.out())).unwrap();
    }
    let phases =
        |t: &mut Sessions| t.session(1, r.session).unwrap().envs.iter().map(PoseEnv::phase).collect::<Vec<_>>();
    assert_eq!(phases(&mut t), [Phase::Ended, Phase::Ended]);
    // without autoreset an ended env refuses to step, and a same-step autoreset does not
    // reset it either (its episode ended before this step)
    for autoreset in [Autoreset::Off, Autoreset::SameStep] {
        let seeds: &[u64] = if autoreset == Autoreset::Off { &[] } else { &[4, 9] };
        let mut b = StepBuffers::with(2, d, true, true);
        let e = t.step(1, r.session, StepIn { actions: &a, modes: &[0, 0], seeds, autoreset }, |_, _| Ok(b.out()));
        assert_eq!(e.unwrap_err().status, Status::NotReset);
    }
    let input = StepIn { actions: &a, modes: &[0, 0], seeds: &[4, 9], autoreset: Autoreset::NextStep };
    let mut b = StepBuffers::with(2, d, false, true);
    t.step(1, r.session, input, |_, _| Ok(b.out())).unwrap();
    assert_eq!(phases(&mut t), [Phase::Running, Phase::Running]);
}

#[test]
fn autoreset_options_start_every_new_episode() {
    let mut t = Sessions::new(1);
    let opts: ResetOptions = serde_json::from_str(r#"{"start": [0.5, 0.5, 0.0], "goal": [0.0, 0.0, 0.0]}"#).unwrap();
    let r = t.open_with(1, 1, short(), opts.clone()).unwrap();
    let d = r.obs_dim;
    let batch = ResetBatch { envs: None, seeds: &[3], options: std::slice::from_ref(&opts), with_info: false };
    let first = t.reset(1, r.session, batch).unwrap().obs;
    let a = [0.0f32; 2];
    for _ in 0..20 {
        let input = StepIn { actions: &a, modes: &[0], seeds: &[3], autoreset: Autoreset::SameStep };
        let mut b = StepBuffers::with(1, d, true, true);
        t.step(1, r.session, input, |_, _| Ok(b.out())).unwrap();
        if b.terminated[0] {
            assert_eq!(b.obs, first, "the new episode starts where the options say");
            return;
        }
    }
    panic!("the episode never ended");
}
