//! Acceptance: the paper's eight experiments (Sec. V) reproduced in both reference modes.

use wmr_envs::controller::{Controller, ControllerKind};
use wmr_envs::disturbance::PAPER_DISTURBANCE;
use wmr_envs::reference::ReferenceMode;
use wmr_envs::scenario::{paper_reported_error_deg, paper_stated_direction, paper_suite};
use wmr_envs::sim::{run, RunOptions};

const KINDS: [ControllerKind; 2] = [ControllerKind::Pi, ControllerKind::Stc];

#[test]
fn paper_mode_matches_the_papers_results() {
    for s in paper_suite() {
        for kind in KINDS {
            let o = run(&s, Controller::paper(kind), &RunOptions::default()).unwrap();
            let m = o.metrics;
            let tag = format!("{} {}", s.name, kind.name());
            assert!(m.point_error() < 0.01, "{tag}: point error {}", m.point_error());
            assert!(m.tracking_mse() < 10e-4, "{tag}: MSE {} m^2", m.tracking_mse());
            assert_eq!(Some(o.plan.direction), paper_stated_direction(&s.name), "{tag}: direction");
            let paper = paper_reported_error_deg(&s.name).unwrap();
            assert!(
                m.final_orientation_error_deg.abs() <= paper + 0.5,
                "{tag}: orientation {} vs paper {paper}",
                m.final_orientation_error_deg
            );
            assert!((m.settled_v + PAPER_DISTURBANCE[0]).abs() < 0.01, "{tag}: settled v {}", m.settled_v);
            assert!((m.settled_w + PAPER_DISTURBANCE[1]).abs() < 0.01, "{tag}: settled w {}", m.settled_w);
        }
    }
}

#[test]
fn centre_mode_reaches_the_pose_in_the_paper_cases() {
    for s in paper_suite() {
        for kind in KINDS {
            let opts = RunOptions { mode: ReferenceMode::Centre, ..Default::default() };
            let m = run(&s, Controller::paper(kind), &opts).unwrap().metrics;
            let tag = format!("{} {}", s.name, kind.name());
            assert!(m.final_centre_error_m < 0.01, "{tag}: centre error {}", m.final_centre_error_m);
            assert!(m.final_orientation_error_deg.abs() < 0.5, "{tag}: orientation {}", m.final_orientation_error_deg);
        }
    }
}
