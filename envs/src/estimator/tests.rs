use super::*;
use crate::disturbance::{Disturbance, Sinusoid};
use crate::plant::Plant;
use crate::robot::Pose;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const DT: f64 = 0.05;

/// Runs the plant under a slowly varying command with the filter beside it; returns the true
/// plant and the filter after `steps` periods.
fn run(
    d: Disturbance,
    noise: PoseNoise,
    params: &EstimatorParams,
    model: &DisturbanceModel,
    steps: usize,
    seed: u64,
) -> (Plant, Ekf) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut plant = Plant::new(Pose::new(1.0, -2.0, 0.4), d);
    let tuning = Tuning::for_episode(params, &noise, model, DT);
    let mut ekf = Ekf::new(&tuning, &noise.measure(&plant.pose, &mut rng));
    for k in 0..steps {
        let t = k as f64 * DT;
        let (v, w) = (0.3 * (0.2 * t).sin(), 0.5 * (0.13 * t).cos());
        plant.step(v, w, DT);
        ekf.step(v, w, &noise.measure(&plant.pose, &mut rng));
    }
    (plant, ekf)
}

#[test]
fn estimated_d_converges_to_a_constant_d_without_noise() {
    let d = [0.12, -0.08];
    let model = DisturbanceModel::Constant { d };
    let (plant, ekf) = run(Disturbance::Constant(d), PoseNoise::default(), &EstimatorParams::default(), &model, 400, 0);
    let e = ekf.disturbance();
    assert!((e[0] - d[0]).abs() < 1e-3 && (e[1] - d[1]).abs() < 1e-3, "d^ = {e:?}, d = {d:?}");
    let p = ekf.pose();
    assert!((p.position() - plant.pose.position()).norm() < 1e-4, "{p:?} vs {:?}", plant.pose);
}

#[test]
fn with_noise_the_estimate_beats_the_measurement() {
    let d = [-0.1, 0.1];
    let noise = PoseNoise { position_std: 0.01, heading_std: 1f64.to_radians() };
    let model = DisturbanceModel::RandomConstant { low: [-0.15, -0.15], high: [0.15, 0.15] };
    let mut worst_pos: f64 = 0.0;
    let mut worst_head: f64 = 0.0;
    for seed in 0..20 {
        let (plant, ekf) = run(Disturbance::Constant(d), noise, &EstimatorParams::default(), &model, 600, seed);
        worst_pos = worst_pos.max((ekf.pose().position() - plant.pose.position()).norm());
        worst_head = worst_head.max(crate::angle::wrap(ekf.pose().theta - plant.pose.theta).abs());
        let e = ekf.disturbance();
        assert!((e[0] - d[0]).abs() < 0.02 && (e[1] - d[1]).abs() < 0.02, "seed {seed}: d^ = {e:?}");
    }
    // one measurement is off by ~1.4 cm and 1 deg (one sigma); the filter is far closer
    assert!(worst_pos < 4e-3, "worst position error {worst_pos}");
    assert!(worst_head < 0.4f64.to_radians(), "worst heading error {}", worst_head.to_degrees());
}

#[test]
fn a_drifting_d_is_followed_with_the_rate_derived_from_its_model() {
    let terms = vec![Sinusoid { amplitude: [0.1, 0.1], frequency_hz: 0.2, phase: 0.0 }];
    let model = DisturbanceModel::Sinusoids { offset: [0.1, -0.1], terms: terms.clone() };
    let d = Disturbance::Sinusoids { offset: [0.1, -0.1], terms };
    let (plant, ekf) = run(d.clone(), PoseNoise::default(), &EstimatorParams::default(), &model, 500, 0);
    let (e, truth) = (ekf.disturbance(), d.at(plant.t));
    assert!((e[0] - truth[0]).abs() < 0.01 && (e[1] - truth[1]).abs() < 0.01, "d^ = {e:?}, d = {truth:?}");
    // told d is constant, the filter lags far behind the same drift
    let still = EstimatorParams { disturbance_rate: Some([0.0, 0.0]), ..EstimatorParams::default() };
    let (_, slow) = run(d, PoseNoise::default(), &still, &model, 500, 0);
    let lag = (slow.disturbance()[1] - truth[1]).abs();
    assert!(lag > 3.0 * (e[1] - truth[1]).abs(), "constant-d filter error {lag} vs {}", (e[1] - truth[1]).abs());
}

#[test]
fn the_filter_is_deterministic() {
    let noise = PoseNoise { position_std: 0.01, heading_std: 0.02 };
    let model = DisturbanceModel::Constant { d: [0.1, -0.1] };
    let a = run(Disturbance::Constant([0.1, -0.1]), noise, &EstimatorParams::default(), &model, 100, 3).1;
    let b = run(Disturbance::Constant([0.1, -0.1]), noise, &EstimatorParams::default(), &model, 100, 3).1;
    assert_eq!(a, b);
}

#[test]
fn tuning_derives_from_the_models_and_params_override() {
    let noise = PoseNoise { position_std: 0.02, heading_std: 0.0 };
    let t = Tuning::for_episode(&EstimatorParams::default(), &noise, &DisturbanceModel::default(), DT);
    assert_eq!(t.measurement_std, [0.02, 0.02, MIN_HEADING_STD]);
    let sin = DisturbanceModel::Sinusoids {
        offset: [0.0, 0.0],
        terms: vec![
            Sinusoid { amplitude: [0.1, -0.2], frequency_hz: 0.5, phase: 0.0 },
            Sinusoid { amplitude: [0.05, 0.0], frequency_hz: 1.0, phase: 1.0 },
        ],
    };
    let r = drift_rate(&sin);
    assert!((r[0] - 2.0 * PI * (0.05 + 0.05)).abs() < 1e-12 && (r[1] - 2.0 * PI * 0.1).abs() < 1e-12, "{r:?}");
    let set = EstimatorParams { position_std: Some(0.5), disturbance_rate: Some([0.0, 0.0]), ..Default::default() };
    let t = Tuning::for_episode(&set, &noise, &sin, DT);
    assert_eq!(t.measurement_std[0], 0.5);
    assert!((t.disturbance_step_std[0] - 1e-4 * DT.sqrt()).abs() < 1e-15);
}

#[test]
fn parameters_out_of_range_are_refused_by_name() {
    let bad = |p: EstimatorParams, name: &str| {
        let e = p.validate().unwrap_err();
        assert!(e.contains(name), "{e}");
    };
    let d = EstimatorParams::default();
    d.validate().unwrap();
    bad(EstimatorParams { position_std: Some(0.0), ..d }, "estimator_params.position_std");
    bad(EstimatorParams { heading_std: Some(f64::NAN), ..d }, "estimator_params.heading_std");
    bad(EstimatorParams { disturbance_rate: Some([0.1, -1.0]), ..d }, "estimator_params.disturbance_rate[1]");
    bad(EstimatorParams { disturbance_walk: f64::INFINITY, ..d }, "estimator_params.disturbance_walk");
    bad(EstimatorParams { initial_disturbance_std: 0.0, ..d }, "estimator_params.initial_disturbance_std");
    bad(EstimatorParams { pose_process_std: 1e9, ..d }, "estimator_params.pose_process_std");
}
