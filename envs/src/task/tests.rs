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
        let (measured, goal) = (ep.measured, ep.goal);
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
        let err = (ep.point().unwrap() - ep.reference().unwrap().0).norm();
        assert!(
            err > 0.0 && (f64::from(a.reward - b.reward) - 2.0 * err).abs() < 1e-4,
            "{} {} {err}",
            a.reward,
            b.reward
        );
    }
}

/// FNV-1a over the bits of every observation, reward, flag and applied command of a set of
/// episodes, and of their reset info and metrics as JSON.
fn golden_digest() -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for b in bytes {
            h = (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3);
        }
    };
    let noise = crate::disturbance::PoseNoise { position_std: 0.01, heading_std: 0.01 };
    let configs = [
        TaskConfig::default(),
        TaskConfig { residual: Some(ControllerKind::Pi), ..TaskConfig::default() },
        TaskConfig { reward: RewardWeights { tracking: 1.0, ..RewardWeights::default() }, ..TaskConfig::default() },
        TaskConfig { noise, ..TaskConfig::default() },
    ];
    let paper = ResetOptions { reference: Some(crate::reference::ReferenceMode::Paper), ..Default::default() };
    for cfg in configs {
        for (seed, opts) in [(1u64, ResetOptions::default()), (2, ResetOptions::default()), (3, paper.clone())] {
            let (mut e, mut obs) = env(cfg.clone());
            e.reset(seed, &opts, &mut obs).unwrap();
            eat(serde_json::to_string(&e.episode_info()).unwrap().as_bytes());
            for k in 0..700usize {
                let a = match k % 5 {
                    0 | 1 => Action::Agent([((k as f32) * 0.21).sin(), ((k as f32) * 0.07).cos()]),
                    2 => Action::Baseline(ControllerKind::Pi),
                    _ => Action::Baseline(ControllerKind::Stc),
                };
                let r = e.step(a, &mut obs).unwrap();
                obs.iter().for_each(|v| eat(&v.to_bits().to_le_bytes()));
                eat(&r.reward.to_bits().to_le_bytes());
                eat(&[u8::from(r.terminated), u8::from(r.success)]);
                r.applied.iter().for_each(|v| eat(&v.to_bits().to_le_bytes()));
                if r.terminated {
                    break;
                }
            }
            // without an estimator its metrics are null; the digest is of the fields before them
            let metrics = serde_json::to_string(&e.episode_metrics()).unwrap();
            let no_estimate = ",\"estimate_position_rms_m\":null,\"estimate_heading_rms_deg\":null,\"estimate_d1_rms\":null,\"estimate_d2_rms\":null";
            assert!(metrics.contains(no_estimate), "{metrics}");
            eat(metrics.replace(no_estimate, "").as_bytes());
        }
    }
    h
}

/// The configs that need the plan behave bit for bit as before lazy planning: the digest was
/// taken at main `e0260a8` (before it), over the default config, a residual one, a tracking
/// reward, sensor noise, centre and paper mode, agent and baseline steps. (At `aefb8e6`, before
/// the plant kept its heading's sine and cosine, both gave 0xc1e8_2677_57a7_e0c4.)
#[test]
fn configs_that_read_the_plan_are_unchanged_by_lazy_planning() {
    assert_eq!(golden_digest(), 0x74f4_1150_623c_4bed);
}

fn no_reference() -> TaskConfig {
    TaskConfig { include_reference: false, ..TaskConfig::default() }
}

fn agent(k: usize) -> Action {
    Action::Agent([((k as f32) * 0.37).sin(), ((k as f32) * 0.11).cos()])
}

#[test]
fn which_configs_need_the_plan() {
    assert!(config_needs_plan(&TaskConfig::default()));
    assert!(!config_needs_plan(&no_reference()));
    assert!(config_needs_plan(&TaskConfig { residual: Some(ControllerKind::Stc), ..no_reference() }));
    let tracking = RewardWeights { tracking: 0.5, ..RewardWeights::default() };
    assert!(config_needs_plan(&TaskConfig { reward: tracking, ..no_reference() }));
    for cfg in [TaskConfig::default(), TaskConfig { residual: Some(ControllerKind::Pi), ..no_reference() }] {
        let (mut e, mut obs) = env(cfg);
        e.reset(0, &ResetOptions::default(), &mut obs).unwrap();
        assert!(e.plan_pending());
        e.step(Action::Agent([0.0, 0.0]), &mut obs).unwrap();
        assert!(!e.plan_pending() && e.episode().unwrap().plan().is_some());
    }
}

/// Without the reference entries (and no residual, no tracking reward, no baseline step) no
/// episode plans; its plan-free metrics, observations and rewards are those of the default
/// config's episode, and the plan-derived ones are absent.
#[test]
fn a_config_that_reads_no_plan_makes_none_and_its_plan_metrics_are_absent() {
    for seed in [0u64, 7, 19] {
        let (mut lazy, mut lo) = env(no_reference());
        let (mut full, mut fo) = env(TaskConfig::default());
        lazy.reset(seed, &ResetOptions::default(), &mut lo).unwrap();
        full.reset(seed, &ResetOptions::default(), &mut fo).unwrap();
        assert!(!lazy.plan_pending() && !lazy.plans_on_step(Mode::Agent as u8));
        assert!(lazy.plans_on_step(Mode::Pi as u8) && lazy.plans_on_step(Mode::Stc as u8));
        let info = lazy.episode_info().unwrap();
        assert_eq!((info.direction.as_deref(), info.trajectory.as_deref()), (None, None), "info plans nothing");
        let planned_info = full.episode_info().unwrap();
        assert!(planned_info.direction.is_some() && planned_info.trajectory.is_some());
        assert_eq!(EpisodeInfo { direction: None, trajectory: None, ..planned_info }, info);
        assert_eq!(lo[..], fo[..spec::index::BASE_LEN]);
        for k in 0..700 {
            let a = lazy.step(agent(k), &mut lo).unwrap();
            let b = full.step(agent(k), &mut fo).unwrap();
            assert!(lazy.episode().unwrap().plan().is_none(), "seed {seed} step {k}: planned");
            assert_eq!(a, b);
            assert_eq!(lo[..], fo[..spec::index::BASE_LEN], "seed {seed} step {k}");
            if a.terminated {
                break;
            }
        }
        let (m, f) = (lazy.episode_metrics().unwrap(), full.episode_metrics().unwrap());
        assert_eq!((m.run.final_point_error_m, m.run.tracking_mse_m2), (None, None));
        assert_eq!((m.direction.as_deref(), m.trajectory.as_deref()), (None, None));
        let expect = EpisodeMetrics {
            run: HorizonMetrics { final_point_error_m: None, tracking_mse_m2: None, ..f.run },
            direction: None,
            trajectory: None,
            ..f.clone()
        };
        assert_eq!(*m, expect, "the plan-free metrics are the planned episode's");
        let json = serde_json::to_value(m).unwrap();
        assert!(json["final_point_error_m"].is_null() && json["direction"].is_null(), "{json}");
    }
}

/// A baseline step in a config that reads no plan plans then, from the start pose: from that
/// step on the episode is bit for bit the one planned at reset, with the same point error,
/// direction and trajectory; the tracking MSE is there only when the plan came at t = 0.
#[test]
fn a_baseline_joining_mid_episode_plans_and_then_matches_the_episode_planned_at_reset() {
    for (seed, join, kind) in [
        (3u64, 0usize, ControllerKind::Pi),
        (3, 1, ControllerKind::Stc),
        (5, 40, ControllerKind::Pi),
        (8, 333, ControllerKind::Stc),
    ] {
        let (mut lazy, mut lo) = env(no_reference());
        let (mut eager, mut eo) = env(no_reference());
        let (mut full, mut fo) = env(TaskConfig::default());
        lazy.reset(seed, &ResetOptions::default(), &mut lo).unwrap();
        eager.reset(seed, &ResetOptions::default(), &mut eo).unwrap();
        eager.ensure_plan(); // planned at reset
        full.reset(seed, &ResetOptions::default(), &mut fo).unwrap();
        for k in 0..700 {
            let action = if k < join { agent(k) } else { Action::Baseline(kind) };
            assert_eq!(lazy.episode().unwrap().plan().is_some(), k > join, "seed {seed} step {k}");
            let a = lazy.step(action, &mut lo).unwrap();
            let b = eager.step(action, &mut eo).unwrap();
            let c = full.step(action, &mut fo).unwrap();
            assert_eq!(a, b, "seed {seed} step {k}");
            assert_eq!(a, c);
            assert_eq!(
                lo.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                eo.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            );
            assert_eq!(lo[..], fo[..spec::index::BASE_LEN]);
            if a.terminated {
                break;
            }
        }
        let (m, e, f) =
            (lazy.episode_metrics().unwrap(), eager.episode_metrics().unwrap(), full.episode_metrics().unwrap());
        assert_eq!(e, f, "planned at reset: every metric of the default config");
        assert!(e.run.tracking_mse_m2.is_some() && e.direction.is_some());
        let mse = if join == 0 { e.run.tracking_mse_m2 } else { None };
        let expect = EpisodeMetrics { run: HorizonMetrics { tracking_mse_m2: mse, ..e.run }, ..e.clone() };
        assert_eq!(*m, expect, "seed {seed}, joined at step {join}");
        assert_eq!(lazy.episode().unwrap().plan(), eager.episode().unwrap().plan(), "the reset's plan");
    }
}

/// A state row plans an unplanned episode (its z and z^d columns need the plan) and changes
/// nothing of it; asked at t = 0, as a rendered env does right after its reset, the episode has
/// every metric.
#[test]
fn a_state_row_plans_without_changing_the_episode() {
    for ask_at in [0usize, 25] {
        let (mut asked, mut ao) = env(no_reference());
        let (mut plain, mut po) = env(no_reference());
        let (mut full, mut fo) = env(TaskConfig::default());
        for (e, o) in [(&mut asked, &mut ao), (&mut plain, &mut po), (&mut full, &mut fo)] {
            e.reset(12, &ResetOptions::default(), o).unwrap();
        }
        for k in 0..700 {
            if k == ask_at {
                let row = asked.state_row().unwrap();
                assert!(row.iter().all(|v| v.is_finite()), "{row:?}");
                assert_eq!(row, full.state_row().unwrap(), "step {k}: the planned episode's state");
                assert!(asked.episode().unwrap().plan().is_some());
            }
            let a = asked.step(agent(k), &mut ao).unwrap();
            let b = plain.step(agent(k), &mut po).unwrap();
            full.step(agent(k), &mut fo).unwrap();
            assert_eq!((a, &ao), (b, &po), "step {k}");
            if a.terminated {
                break;
            }
        }
        assert!(plain.episode().unwrap().plan().is_none());
        let (m, f) = (asked.episode_metrics().unwrap(), full.episode_metrics().unwrap());
        assert_eq!(m.run.final_point_error_m, f.run.final_point_error_m);
        assert_eq!(m.direction, f.direction);
        let mse = if ask_at == 0 { f.run.tracking_mse_m2 } else { None };
        assert_eq!(m.run.tracking_mse_m2, mse, "asked at step {ask_at}");
    }
}

/// With sensor noise a config that reads no plan plans nothing either (its first observation
/// needs no reference); a paper-mode reset plans at once (its planning can fail), and then
/// reports everything.
#[test]
fn noise_and_paper_mode_in_a_config_that_reads_no_plan() {
    let noise = crate::disturbance::PoseNoise { position_std: 0.01, heading_std: 0.01 };
    let (mut e, mut obs) = env(TaskConfig { noise, ..no_reference() });
    let (mut f, mut fo) = env(TaskConfig { noise, ..TaskConfig::default() });
    e.reset(4, &ResetOptions::default(), &mut obs).unwrap();
    f.reset(4, &ResetOptions::default(), &mut fo).unwrap();
    assert!(e.episode().unwrap().plan().is_none());
    assert_eq!(obs[..], fo[..spec::index::BASE_LEN], "the noisy first observation");
    for k in 0..10 {
        assert_eq!(e.step(agent(k), &mut obs).unwrap(), f.step(agent(k), &mut fo).unwrap());
        assert_eq!(obs[..], fo[..spec::index::BASE_LEN]);
    }
    let paper = ResetOptions { reference: Some(crate::reference::ReferenceMode::Paper), ..Default::default() };
    let (mut e, mut obs) = env(no_reference());
    e.reset(4, &paper, &mut obs).unwrap();
    assert!(e.episode().unwrap().plan().is_some());
    while !e.step(agent(0), &mut obs).unwrap().terminated {}
    let m = e.episode_metrics().unwrap();
    assert!(m.run.final_point_error_m.is_some() && m.run.tracking_mse_m2.is_some() && m.direction.is_some());
}

fn noisy(extra: &str) -> TaskConfig {
    let c = format!(
        r#"{{"noise": {{"position_std": 0.01, "heading_std": 0.017}}, "disturbance": {{"kind": "constant", "d": [0.1, -0.1]}}{extra}}}"#
    );
    TaskConfig::from_json(&c).unwrap()
}

#[test]
fn estimator_options_are_refused_by_name_without_an_estimator_or_out_of_range() {
    for (json, name) in [
        (r#"{"feedforward": true}"#, "'feedforward' needs an estimator"),
        (r#"{"observe_estimate": "beside"}"#, "'observe_estimate' needs an estimator"),
        (r#"{"estimator": "kalman"}"#, "unknown variant `kalman`"),
        (r#"{"estimator": "ekf", "estimator_params": {"position_std": -1}}"#, "estimator_params.position_std"),
        (r#"{"estimator": "ekf", "estimator_params": {"gain": 1}}"#, "unknown field `gain`"),
    ] {
        let e = TaskConfig::from_json(json).unwrap_err();
        assert!(e.contains(name), "{json}: {e}");
    }
}

#[test]
fn the_observed_estimate_is_the_filters_and_its_entries_are_in_the_spec() {
    for mode in ["beside", "instead"] {
        let cfg = noisy(&format!(r#", "estimator": "ekf", "observe_estimate": "{mode}""#));
        let spec = space_spec(&cfg);
        let names: Vec<&str> = spec.observation.iter().map(|e| e.name.as_str()).collect();
        let at = spec::estimate_index(&cfg);
        let extra = if mode == "beside" { 6 } else { 2 };
        assert_eq!(names.len(), at + extra, "{names:?}");
        assert_eq!(&names[names.len() - 2..], ["d1_estimate", "d2_estimate"]);
        let (mut e, mut obs) = env(cfg.clone());
        e.reset(5, &ResetOptions::default(), &mut obs).unwrap();
        for k in 0..200 {
            e.step(if k % 2 == 0 { Action::Baseline(ControllerKind::Stc) } else { agent(k) }, &mut obs).unwrap();
        }
        let ep = e.episode().unwrap().clone();
        let est = ep.estimator().unwrap();
        let d = est.disturbance();
        let n = obs.len();
        assert_eq!(obs[n - 2], (d[0] / cfg.v_max) as f32);
        assert_eq!(obs[n - 1], (d[1] / cfg.w_max) as f32);
        let pose = e.goal_frame(&est.pose(), &ep.goal);
        let seen = if mode == "beside" { &obs[at..at + 4] } else { &obs[..4] };
        assert_eq!(seen, pose, "{mode}");
        if mode == "beside" {
            let measured = e.goal_frame(&ep.measured, &ep.goal);
            assert_eq!(&obs[..4], measured);
        }
    }
}

#[test]
fn baselines_on_the_estimate_end_closer_under_noise_and_none_is_unchanged() {
    let run = |cfg: &TaskConfig, seed: u64| {
        let (mut e, mut obs) = env(cfg.clone());
        e.reset(seed, &ResetOptions::default(), &mut obs).unwrap();
        while !e.step(Action::Baseline(ControllerKind::Stc), &mut obs).unwrap().terminated {}
        e.episode_metrics().unwrap().clone()
    };
    let (plain, ekf) = (noisy(""), noisy(r#", "estimator": "ekf", "feedforward": true"#));
    let (mut worse, mut better) = (0.0, 0.0);
    for seed in 0..8 {
        let (a, b) = (run(&plain, seed), run(&ekf, seed));
        assert!(a.run.estimate_position_rms_m.is_none() && b.run.estimate_position_rms_m.unwrap() < 0.01);
        assert!(b.run.control_effort < a.run.control_effort, "seed {seed}: STC chatters less on the estimate");
        worse += a.run.final_orientation_error_deg.abs();
        better += b.run.final_orientation_error_deg.abs();
    }
    assert!(better < 0.5 * worse, "mean |heading error| {better} vs {worse} over 8 episodes");
    // an estimator with nothing set is "none"'s default: the default config has none
    assert_eq!(TaskConfig::default().estimator, crate::estimator::EstimatorKind::None);
}

#[test]
fn the_body_frame_goal_is_the_goal_seen_from_the_robot_and_comes_last() {
    let cfg = TaskConfig { include_body_goal: true, ..TaskConfig::default() };
    let spec = space_spec(&cfg);
    let names: Vec<&str> = spec.observation.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(&names[spec::body_goal_index(&cfg)..], ["goal_x_body", "goal_y_body", "goal_distance"]);
    assert_eq!(names.len(), space_spec(&TaskConfig::default()).observation.len() + 3);
    // goal at (1, 2) heading 90 deg; robot at (1, 0) facing +y: the goal is 2 m straight ahead
    let (mut e, mut obs) = env(cfg.clone());
    let opts = ResetOptions {
        start: Some([1.0, 0.0, 90.0]),
        goal: Some([1.0, 2.0, 90.0]),
        disturbance: Some(DisturbanceOption::Constant([0.0, 0.0])),
        ..Default::default()
    };
    e.reset(0, &opts, &mut obs).unwrap();
    let b = spec::body_goal_index(&cfg);
    let near = |got: &[f32], want: [f32; 3]| got.iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-5);
    assert!(near(&obs[b..], [2.0, 0.0, 2.0]), "{:?}", &obs[b..]);
    // a quarter turn to the left in place puts the goal on the robot's right
    let opts = ResetOptions { start: Some([1.0, 0.0, 180.0]), ..opts };
    e.reset(0, &opts, &mut obs).unwrap();
    assert!(near(&obs[b..], [0.0, -2.0, 2.0]), "{:?}", &obs[b..]);
    // after steps, the entries follow the pose entries and the other entries are unchanged
    let (mut plain, mut plain_obs) = env(TaskConfig::default());
    plain.reset(3, &ResetOptions::default(), &mut plain_obs).unwrap();
    e.reset(3, &ResetOptions::default(), &mut obs).unwrap();
    for k in 0..50 {
        plain.step(agent(k), &mut plain_obs).unwrap();
        e.step(agent(k), &mut obs).unwrap();
    }
    assert_eq!(&obs[..b], &plain_obs[..]);
    let [x, y, c, s] = [obs[0], obs[1], obs[2], obs[3]].map(f64::from);
    let want = [-(c * x + s * y), s * x - c * y, x.hypot(y)].map(|v| v as f32);
    assert!(near(&obs[b..], want), "{:?} vs {want:?}", &obs[b..]);
}
