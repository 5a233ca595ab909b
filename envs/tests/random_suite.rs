//! Acceptance: a seeded suite of random starts, centre mode against paper mode, and no NaN in
//! the degenerate geometries (starts on an axis, theta^f on a multiple of 90 deg, start at goal).

use std::f64::consts::FRAC_PI_2;
use wmr_envs::controller::{Controller, ControllerKind};
use wmr_envs::reference::ReferenceMode;
use wmr_envs::robot::Pose;
use wmr_envs::scenario::{random_suite, Scenario};
use wmr_envs::sim::{run, RunOptions};

fn success_rate(suite: &[Scenario], kind: ControllerKind, mode: ReferenceMode) -> (f64, usize) {
    let mut ok = 0;
    let mut over_limits = 0;
    for s in suite {
        let m = run(s, Controller::paper(kind), &RunOptions { mode, ..Default::default() }).unwrap().metrics;
        assert!(m.is_finite(), "{}: {m:?}", s.name);
        let err = if mode == ReferenceMode::Paper { m.point_error() } else { m.final_centre_error_m };
        if err < 0.01 && m.final_orientation_error_deg.abs() < 1.0 {
            ok += 1;
        }
        if m.peak_v > 1.0 || m.peak_w > 3.0 {
            over_limits += 1;
        }
    }
    (ok as f64 / suite.len() as f64, over_limits)
}

#[test]
fn centre_mode_succeeds_on_99_percent_of_random_starts() {
    let suite = random_suite(1000, 2026, 5.0);
    for kind in [ControllerKind::Pi, ControllerKind::Stc] {
        let (rate, over) = success_rate(&suite, kind, ReferenceMode::Centre);
        let (paper_rate, _) = success_rate(&suite, kind, ReferenceMode::Paper);
        println!(
            "{}: centre mode {:.1} % within 1 cm / 1 deg, paper mode {:.1} %",
            kind.name(),
            rate * 100.0,
            paper_rate * 100.0
        );
        assert!(rate >= 0.99, "{}: {rate}", kind.name());
        assert_eq!(over, 0, "{}: runs over the speed limits", kind.name());
        assert!(paper_rate < rate);
    }
}

#[test]
fn degenerate_geometries_never_give_nan() {
    let mut cases = Vec::new();
    let starts = [(3.0, 0.0), (0.0, 3.0), (-2.5, 0.0), (0.0, -4.0), (0.0, 0.0), (0.1, 0.0), (0.0, -0.1)];
    for (i, &(x, y)) in starts.iter().enumerate() {
        for k in 0..4 {
            for h in 0..4 {
                let start = Pose::new(x, y, h as f64 * FRAC_PI_2);
                let goal = Pose::new(0.0, 0.0, k as f64 * FRAC_PI_2);
                cases.push(Scenario::with_paper_defaults(&format!("axis-{i}-{k}-{h}"), start, goal));
            }
        }
    }
    for s in &cases {
        for mode in [ReferenceMode::Paper, ReferenceMode::Centre] {
            for kind in [ControllerKind::Pi, ControllerKind::Stc] {
                let o = run(s, Controller::paper(kind), &RunOptions { mode, record_trace: true, ..Default::default() })
                    .unwrap();
                assert!(o.metrics.is_finite(), "{} {}: {:?}", s.name, mode.name(), o.metrics);
                let trace = o.trace.unwrap();
                assert!(
                    trace[..trace.len() - 1]
                        .iter()
                        .all(|r| [r.x, r.y, r.theta, r.zd_x, r.zd_y, r.v, r.w].iter().all(|v| v.is_finite())),
                    "{}",
                    s.name
                );
            }
        }
    }
    // A start at the goal is a valid plan (hold, or turn on the spot) in both modes. While the
    // point is held the heading is the free zero dynamics (9)/(15), so under d2 it drifts a few
    // degrees until the integral term catches up; only the position is regulated there.
    for th0 in [0.0, 2.0] {
        let s = Scenario::with_paper_defaults("at-goal", Pose::new(0.0, 0.0, th0), Pose::new(0.0, 0.0, 0.0));
        for kind in [ControllerKind::Pi, ControllerKind::Stc] {
            let m = run(&s, Controller::paper(kind), &RunOptions { mode: ReferenceMode::Centre, ..Default::default() })
                .unwrap()
                .metrics;
            assert!(m.is_finite() && m.final_centre_error_m < 0.01, "{m:?}");
        }
    }
}
