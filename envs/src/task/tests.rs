use super::*;
use crate::sim::{run, RunOptions};

fn env(cfg: TaskConfig) -> (PoseEnv, Vec<f32>) {
    let e = PoseEnv::new(cfg).unwrap();
    let n = e.obs_dim();
    (e, vec![0.0; n])
}

fn rollout(seed: u64, opts: &ResetOptions, steps: usize) -> Vec<f32> {
    let (mut e, mut obs) = env(TaskConfig::default());
    e.reset(seed, opts, &mut obs).unwrap();
    let mut out = obs.clone();
    for k in 0..steps {
        let a = [((k as f32) * 0.37).sin(), ((k as f32) * 0.11).cos()];
        let r = e.step(Action::Agent(a), &mut obs).unwrap();
        out.extend_from_slice(&obs);
        out.push(r.reward);
        if r.terminated {
            break;
        }
    }
    out
}

#[test]
fn same_seed_same_episode_other_seed_other_episode() {
    let o = ResetOptions::default();
    let a = rollout(3, &o, 200);
    let b = rollout(3, &o, 200);
    let c = rollout(4, &o, 200);
    assert_eq!(a.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), b.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
    assert_ne!(a, c);
}

#[test]
fn baseline_through_the_task_equals_the_offline_run() {
    for name in crate::scenario::PAPER_NAMES {
        for (kind, mode) in [
            (ControllerKind::Pi, crate::reference::ReferenceMode::Paper),
            (ControllerKind::Stc, crate::reference::ReferenceMode::Centre),
        ] {
            let (mut e, mut obs) = env(TaskConfig::default());
            let opts = ResetOptions { scenario: Some(name.into()), reference: Some(mode), ..Default::default() };
            e.reset(0, &opts, &mut obs).unwrap();
            let mut steps = 0;
            loop {
                steps += 1;
                if e.step(Action::Baseline(kind), &mut obs).unwrap().terminated {
                    break;
                }
            }
            assert_eq!(steps, 6000);
            let m = e.episode_metrics().unwrap();
            let s = crate::scenario::by_name(name).unwrap();
            // the task saturates baselines to v_max, w_max; the paper runs stay well inside them
            let off = run(&s, Controller::paper(kind), &RunOptions { mode, ..Default::default() }).unwrap().metrics;
            let m = &m.run;
            assert_eq!(m.final_point_error_m, off.final_point_error_m, "{name}");
            assert_eq!(m.final_centre_error_m, off.final_centre_error_m);
            assert_eq!(m.final_orientation_error_deg, off.final_orientation_error_deg);
            assert_eq!(m.tracking_mse_m2, off.tracking_mse_m2);
            assert_eq!((m.peak_v, m.peak_w, m.control_effort), (off.peak_v, off.peak_w, off.control_effort));
            assert!(matches!(e.step(Action::Baseline(kind), &mut obs), Err(TaskError::EpisodeOver)));
        }
    }
}

#[test]
fn observations_stay_in_the_declared_space() {
    let cfg = TaskConfig { arena_radius: 6.0, ..Default::default() };
    let spec = space_spec(&cfg);
    let (mut e, mut obs) = env(cfg);
    let mut exits = 0;
    for seed in 0..30 {
        e.reset(seed, &ResetOptions::default(), &mut obs).unwrap();
        for k in 0..700 {
            let a = if seed % 2 == 0 { [1.0, ((k + seed as usize) as f32 * 0.05).sin()] } else { [-0.3, 2.0] };
            let r = e.step(Action::Agent(a), &mut obs).unwrap();
            for (x, s) in obs.iter().zip(&spec.observation) {
                assert!(*x >= s.low && *x <= s.high, "{} = {x} outside [{}, {}]", s.name, s.low, s.high);
            }
            assert!(r.reward.is_finite());
            if r.terminated {
                exits += usize::from(e.episode_metrics().unwrap().left_arena);
                break;
            }
        }
    }
    assert!(exits > 0, "some episodes leave the small arena");
}

#[test]
fn bad_input_is_refused_by_name() {
    let (mut e, mut obs) = env(TaskConfig::default());
    assert_eq!(e.step(Action::Agent([0.0, 0.0]), &mut obs), Err(TaskError::NotReset));
    e.reset(0, &ResetOptions::default(), &mut obs).unwrap();
    let err = e.step(Action::Agent([f32::NAN, 0.0]), &mut obs).unwrap_err();
    assert!(err.to_string().contains("not finite"), "{err}");
    assert!(e.step(Action::Agent([0.0, f32::INFINITY]), &mut obs).is_err());
    assert!(e.step(Action::Agent([0.0, 0.0]), &mut obs).is_ok(), "a refused step leaves the env usable");
    let err = e.reset(0, &ResetOptions { scenario: Some("nope".into()), ..Default::default() }, &mut obs).unwrap_err();
    assert!(err.to_string().contains("nope"));
    let err = ResetOptions::from_json(r#"{"senario": "fig7-p1"}"#).unwrap_err();
    assert!(err.contains("senario"), "{err}");
    assert!(TaskConfig::from_json(r#"{"tau": -1}"#).unwrap_err().contains("tau"));
    assert!(e.reset(0, &ResetOptions { tau: Some(f64::NAN), ..Default::default() }, &mut obs).is_err());
    let mut short = vec![0.0; 3];
    assert!(matches!(e.step(Action::Agent([0.0, 0.0]), &mut short), Err(TaskError::BadBuffer { .. })));
    let o =
        ResetOptions::from_json(r#"{"scenario": "fig7-p1", "disturbance": [0.0, 0.05], "goal": [1, 1, 45]}"#).unwrap();
    let s = e.scenario_for(0, &o).unwrap();
    assert_eq!(s.disturbance, crate::disturbance::DisturbanceModel::Constant { d: [0.0, 0.05] });
    assert_eq!(s.goal.x, 1.0);
}

#[test]
fn random_episodes_follow_the_documented_ranges() {
    let (e, _) = env(TaskConfig::default());
    for seed in 0..200 {
        let s = e.scenario_for(seed, &ResetOptions::default()).unwrap();
        assert!(s.start.x.abs() <= 5.0 && s.start.y.abs() <= 5.0);
        assert_eq!((s.goal.x, s.goal.y), (0.0, 0.0));
        assert!((0.0..2.0 * PI).contains(&s.goal.theta));
        assert_eq!(s.dt, 0.05);
    }
}

#[test]
fn deferred_planning_gives_the_observation_and_episode_of_planning_at_reset() {
    let opts = ResetOptions::default();
    for seed in 0..20 {
        let (mut e, mut obs) = env(TaskConfig::default());
        e.reset(seed, &opts, &mut obs).unwrap();
        assert!(e.plan_pending(), "centre mode without noise defers planning");
        // what the planned episode writes at t = 0
        let ep = e.episode().unwrap();
        let (measured, goal) = (ep.measured, ep.plan.goal);
        let mut planned = vec![0.0; obs.len()];
        e.write_obs(&mut planned, e.goal_frame(&measured, &goal));
        let n = spec::index::BASE_LEN;
        assert_eq!(obs[..n], planned[..n], "seed {seed}");
        for (a, b) in obs[n..].iter().zip(&planned[n..]) {
            assert!((a - b).abs() < 1e-9, "seed {seed}: reference entry {a} vs planned {b}");
        }
        // planning before the first step (as info or state requests do) changes nothing after
        let (mut lazy, mut lazy_obs) = env(TaskConfig::default());
        lazy.reset(seed, &opts, &mut lazy_obs).unwrap();
        for k in 0..50 {
            let a = Action::Agent([(k as f32 * 0.3).sin(), 0.5]);
            let r1 = e.step(a, &mut obs).unwrap();
            let r2 = lazy.step(a, &mut lazy_obs).unwrap();
            assert_eq!(r1, r2);
            assert_eq!(obs, lazy_obs, "seed {seed} step {k}");
        }
        assert!(!lazy.plan_pending());
    }
    // with sensor noise the first observation needs the plan's direction: planned at reset
    let cfg = TaskConfig {
        noise: crate::disturbance::PoseNoise { position_std: 0.01, heading_std: 0.01 },
        ..TaskConfig::default()
    };
    let (mut e, mut obs) = env(cfg);
    e.reset(1, &opts, &mut obs).unwrap();
    assert!(!e.plan_pending());
    let paper = ResetOptions { reference: Some(crate::reference::ReferenceMode::Paper), ..Default::default() };
    let (mut e, mut obs) = env(TaskConfig::default());
    e.reset(1, &paper, &mut obs).unwrap();
    assert!(!e.plan_pending(), "paper-mode planning can fail, so it stays at reset");
}

#[test]
fn odometry_shows_the_constant_disturbance_exactly() {
    use spec::index as ix;
    let cfg = TaskConfig::default();
    let (v_max, w_max) = (cfg.v_max, cfg.w_max);
    let (mut e, mut obs) = env(cfg);
    let d = [0.07, -0.12];
    let opts = ResetOptions { disturbance: Some(DisturbanceOption::Constant(d)), ..Default::default() };
    e.reset(5, &opts, &mut obs).unwrap();
    assert_eq!(obs[ix::V_MEASURED..=ix::W_MEASURED], [0.0, 0.0], "at rest before the first step");
    for k in 0..40 {
        let a = [(k as f32 * 0.2).sin(), (k as f32 * 0.13).cos()];
        e.step(Action::Agent(a), &mut obs).unwrap();
        let dv = f64::from(obs[ix::V_MEASURED] - obs[ix::V_APPLIED]) * v_max;
        let dw = f64::from(obs[ix::W_MEASURED] - obs[ix::W_APPLIED]) * w_max;
        assert!((dv - d[0]).abs() < 1e-5 && (dw - d[1]).abs() < 1e-5, "step {k}: ({dv}, {dw}) vs {d:?}");
    }
}

#[test]
fn residual_mode_with_zero_action_is_the_baseline() {
    for kind in [ControllerKind::Pi, ControllerKind::Stc] {
        let (mut base, mut ob) = env(TaskConfig::default());
        let (mut res, mut or) = env(TaskConfig { residual: Some(kind), ..TaskConfig::default() });
        base.reset(11, &ResetOptions::default(), &mut ob).unwrap();
        res.reset(11, &ResetOptions::default(), &mut or).unwrap();
        loop {
            let a = base.step(Action::Baseline(kind), &mut ob).unwrap();
            let b = res.step(Action::Agent([0.0, 0.0]), &mut or).unwrap();
            assert_eq!(a, b);
            assert_eq!(ob, or);
            if a.terminated {
                break;
            }
        }
        assert_eq!(base.episode_metrics(), res.episode_metrics());
        assert!(base.episode_metrics().unwrap().run.final_centre_error_m < 0.01, "{kind:?} reaches the goal");
    }
    // a correction changes the command by at most residual_scale of the limits
    let cfg = TaskConfig { residual: Some(ControllerKind::Stc), residual_scale: 0.1, ..TaskConfig::default() };
    let (mut base, mut ob) = env(TaskConfig::default());
    let (mut res, mut or) = env(cfg);
    base.reset(3, &ResetOptions::default(), &mut ob).unwrap();
    res.reset(3, &ResetOptions::default(), &mut or).unwrap();
    let a = base.step(Action::Baseline(ControllerKind::Stc), &mut ob).unwrap();
    let b = res.step(Action::Agent([1.0, -1.0]), &mut or).unwrap();
    let (dv, dw) = (b.applied[0] - a.applied[0], b.applied[1] - a.applied[1]);
    assert!(dv <= 0.1 + 1e-6 && dw >= -0.1 - 1e-6 && (dv > 0.0 || a.applied[0] == 1.0), "{a:?} {b:?}");
}

#[test]
fn success_flags_the_true_pose_within_tolerance_and_the_bonus_pays_for_it() {
    let (mut e, mut obs) = env(TaskConfig::default());
    e.reset(2, &ResetOptions::default(), &mut obs).unwrap();
    let mut bonus_steps = 0;
    let last = loop {
        let o = e.step(Action::Baseline(ControllerKind::Stc), &mut obs).unwrap();
        bonus_steps += usize::from(o.success);
        let expect = {
            let m = [obs[0], obs[1], obs[2], obs[3]];
            reward::within(&m, &reward::ORIGIN, &SuccessTolerance::default(), e.heading_tol)
        };
        assert_eq!(o.success, expect, "is_success is the observed (exact) pose within 5 cm / 5 deg");
        if o.terminated {
            break o;
        }
    };
    let m = e.episode_metrics().unwrap();
    assert!(last.success && m.run.final_centre_error_m < 0.05 && m.run.final_orientation_error_deg.abs() < 5.0);
    assert!((1..600).contains(&bonus_steps), "{bonus_steps}");
    // a tighter tolerance than the final error is not a success
    let tight =
        TaskConfig { success: SuccessTolerance { position_m: 1e-9, heading_deg: 1e-9 }, ..TaskConfig::default() };
    let (mut e, mut obs) = env(tight);
    e.reset(2, &ResetOptions::default(), &mut obs).unwrap();
    loop {
        let o = e.step(Action::Baseline(ControllerKind::Stc), &mut obs).unwrap();
        assert!(!o.success);
        if o.terminated {
            break;
        }
    }
}

#[test]
fn the_shaping_term_telescopes_to_the_change_of_potential() {
    let w = RewardWeights { gamma: 1.0, success: 0.0, effort: 0.0, exit: 0.0, ..RewardWeights::default() };
    let (mut e, mut obs) = env(TaskConfig { reward: w, ..TaskConfig::default() });
    e.reset(9, &ResetOptions::default(), &mut obs).unwrap();
    let first = [obs[0], obs[1], obs[2], obs[3]];
    let mut total = 0.0f64;
    loop {
        let o = e.step(Action::Agent([0.6, 0.2]), &mut obs).unwrap();
        total += f64::from(o.reward);
        if o.terminated {
            break;
        }
    }
    let last = [obs[0], obs[1], obs[2], obs[3]];
    let expect = w.shaping
        * f64::from(reward::potential(&w, &last, &reward::ORIGIN) - reward::potential(&w, &first, &reward::ORIGIN));
    assert!((total - expect).abs() < 1e-3 * expect.abs().max(1.0), "{total} vs {expect}");
}

#[test]
fn the_correction_penalty_charges_the_residual_action_only() {
    let res = |correction: f64| TaskConfig {
        residual: Some(ControllerKind::Stc),
        reward: RewardWeights { correction, ..RewardWeights::default() },
        ..TaskConfig::default()
    };
    let (mut free, mut o1) = env(res(0.0));
    let (mut paid, mut o2) = env(res(0.5));
    free.reset(4, &ResetOptions::default(), &mut o1).unwrap();
    paid.reset(4, &ResetOptions::default(), &mut o2).unwrap();
    let a = free.step(Action::Agent([2.0, -0.5]), &mut o1).unwrap(); // clipped to [1, -0.5]
    let b = paid.step(Action::Agent([2.0, -0.5]), &mut o2).unwrap();
    assert_eq!(o1, o2);
    assert!((a.reward - b.reward - 0.5 * 1.25).abs() < 1e-5, "{} {}", a.reward, b.reward);
    // a baseline step and the plain task pay no correction
    let c = paid.step(Action::Baseline(ControllerKind::Stc), &mut o2).unwrap();
    let d = free.step(Action::Baseline(ControllerKind::Stc), &mut o1).unwrap();
    assert_eq!(c.reward, d.reward);
}

#[test]
fn the_tracking_term_charges_the_baselines_tracking_error() {
    let cfg = |tracking: f64| TaskConfig {
        reward: RewardWeights { tracking, ..RewardWeights::default() },
        ..TaskConfig::default()
    };
    let (mut free, mut o1) = env(cfg(0.0));
    let (mut paid, mut o2) = env(cfg(2.0));
    free.reset(6, &ResetOptions::default(), &mut o1).unwrap();
    paid.reset(6, &ResetOptions::default(), &mut o2).unwrap();
    for _ in 0..5 {
        let a = free.step(Action::Agent([1.0, 0.5]), &mut o1).unwrap();
        let b = paid.step(Action::Agent([1.0, 0.5]), &mut o2).unwrap();
        let ep = paid.episode().unwrap();
        let err = (ep.point() - ep.reference().0).norm();
        assert!(
            err > 0.0 && (f64::from(a.reward - b.reward) - 2.0 * err).abs() < 1e-4,
            "{} {} {err}",
            a.reward,
            b.reward
        );
    }
}
