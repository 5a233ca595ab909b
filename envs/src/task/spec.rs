//! The observation and action spaces, declared once here and served to clients as data, so
//! Python never restates a bound.

use super::config::TaskConfig;
use crate::estimator::ObserveEstimate;
use index as ix;
use serde::{Deserialize, Serialize};

/// One entry of a Box space.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpaceEntry {
    pub name: String,
    pub unit: String,
    pub low: f32,
    pub high: f32,
    pub description: String,
}

/// Observation and action spaces of a session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpaceSpec {
    pub observation: Vec<SpaceEntry>,
    pub action: Vec<SpaceEntry>,
    /// Episode length in steps, round(tau / control_period) for the session defaults.
    pub episode_steps: usize,
    pub control_period: f64,
    pub tau: f64,
    /// The resolved session configuration (defaults filled in), so clients read reward weights
    /// and limits from the server instead of restating them.
    #[serde(default)]
    pub config: TaskConfig,
    /// The success tolerance on the heading as the reward compares it: the heading distance
    /// `|(cos e, sin e) - (1, 0)|` of an error of `success.heading_deg` (see `reward.rs`).
    #[serde(default)]
    pub success_heading_distance: f32,
}

/// Clip bound for speeds of the reference in the observation, m/s.
pub const REF_SPEED_BOUND: f32 = 10.0;

/// Clip bound of the measured (odometry) velocities in the observation, in units of v_max and
/// w_max: room for the command and a disturbance as large again.
pub const ODOMETRY_BOUND: f32 = 2.0;

/// Clip bound of the estimated disturbance in the observation, in units of v_max and w_max.
pub const DISTURBANCE_ESTIMATE_BOUND: f32 = 2.0;

/// Index of the first estimate entry of the observation (after the reference entries), for a
/// config that observes the estimate.
pub fn estimate_index(cfg: &TaskConfig) -> usize {
    index::BASE_LEN + if cfg.include_reference { 4 } else { 0 }
}

/// Number of estimate entries of `cfg.observe_estimate`.
fn estimate_len(cfg: &TaskConfig) -> usize {
    match cfg.observe_estimate {
        ObserveEstimate::None => 0,
        ObserveEstimate::Instead => 2,
        ObserveEstimate::Beside => 6,
    }
}

/// Index of the first body-frame goal entry (after the estimate entries), for a config with
/// `include_body_goal`.
pub fn body_goal_index(cfg: &TaskConfig) -> usize {
    estimate_index(cfg) + estimate_len(cfg)
}

/// Indices of the observation entries (the names are those of [`space_spec`]).
pub mod index {
    /// Robot centre in the goal frame, m.
    pub const X_GOAL: usize = 0;
    pub const Y_GOAL: usize = 1;
    /// cos and sin of the heading error.
    pub const COS_HEADING: usize = 2;
    pub const SIN_HEADING: usize = 3;
    /// (tau - t) / tau.
    pub const TIME_TO_GO: usize = 4;
    /// Command applied over the last step / limits.
    pub const V_APPLIED: usize = 5;
    pub const W_APPLIED: usize = 6;
    /// Velocity measured over the last step (odometry) / limits.
    pub const V_MEASURED: usize = 7;
    pub const W_MEASURED: usize = 8;
    /// First of the four reference entries (with `include_reference`).
    pub const REFERENCE: usize = 9;
    /// Entries without the reference.
    pub const BASE_LEN: usize = 9;
}

fn entry(name: &str, unit: &str, low: f32, high: f32, description: &str) -> SpaceEntry {
    SpaceEntry { name: name.into(), unit: unit.into(), low, high, description: description.into() }
}

/// Appends `e` to `obs` as entry `i`, which must be the next one.
fn place(obs: &mut Vec<SpaceEntry>, i: usize, e: SpaceEntry) {
    assert_eq!(obs.len(), i, "observation entry {} is not at its index {i}", e.name);
    obs.push(e);
}

/// Position bound of the observation: twice the arena radius (values are clipped to it).
pub fn position_bound(cfg: &TaskConfig) -> f32 {
    (2.0 * cfg.arena_radius) as f32
}

/// Appends the estimate entries of `cfg.observe_estimate` at [`estimate_index`].
fn estimate_entries(cfg: &TaskConfig, observation: &mut Vec<SpaceEntry>) {
    let (p, db) = (position_bound(cfg), DISTURBANCE_ESTIMATE_BOUND);
    let e = estimate_index(cfg);
    let mut at = |i: usize, e: SpaceEntry| place(observation, i, e);
    let d_at = match cfg.observe_estimate {
        ObserveEstimate::None => return,
        ObserveEstimate::Instead => e,
        ObserveEstimate::Beside => {
            at(e, entry("est_x_goal", "m", -p, p, "estimated robot centre x in the goal frame"));
            at(e + 1, entry("est_y_goal", "m", -p, p, "estimated robot centre y in the goal frame"));
            at(e + 2, entry("est_cos_heading_error", "1", -1.0, 1.0, "cos of the estimated heading error"));
            at(e + 3, entry("est_sin_heading_error", "1", -1.0, 1.0, "sin of the estimated heading error"));
            e + 4
        }
    };
    at(d_at, entry("d1_estimate", "v_max", -db, db, "estimated disturbance d1 on v (1) / v_max"));
    at(d_at + 1, entry("d2_estimate", "w_max", -db, db, "estimated disturbance d2 on w (1) / w_max"));
}

/// The spaces for a configuration.
pub fn space_spec(cfg: &TaskConfig) -> SpaceSpec {
    let p = position_bound(cfg);
    // each entry is placed at its `index` constant: the names and the indices the env writes
    // are bound here, once (a mismatch panics on the first spec built, in every test)
    let mut observation = Vec::with_capacity(ix::REFERENCE + 10);
    let mut at = |i: usize, e: SpaceEntry| place(&mut observation, i, e);
    let which = if cfg.observe_estimate == ObserveEstimate::Instead { "estimated " } else { "" };
    at(
        ix::X_GOAL,
        entry(
            "x_goal",
            "m",
            -p,
            p,
            &format!("{which}robot centre x in the goal frame (goal at the origin, x along the goal heading)"),
        ),
    );
    at(ix::Y_GOAL, entry("y_goal", "m", -p, p, &format!("{which}robot centre y in the goal frame")));
    let heading = |f: &str| format!("{f}(theta - theta_goal){}", if which.is_empty() { "" } else { ", estimated" });
    at(ix::COS_HEADING, entry("cos_heading_error", "1", -1.0, 1.0, &heading("cos")));
    at(ix::SIN_HEADING, entry("sin_heading_error", "1", -1.0, 1.0, &heading("sin")));
    at(ix::TIME_TO_GO, entry("time_to_go", "1", 0.0, 1.0, "(tau - t) / tau"));
    at(ix::V_APPLIED, entry("v_applied", "1", -1.0, 1.0, "translational velocity applied over the last step / v_max"));
    at(ix::W_APPLIED, entry("w_applied", "1", -1.0, 1.0, "rotational velocity applied over the last step / w_max"));
    let (ob, desc) = (ODOMETRY_BOUND, "velocity measured over the last step (odometry");
    at(ix::V_MEASURED, entry("v_measured", "1", -ob, ob, &format!("translational {desc}, v + d1) / v_max")));
    at(ix::W_MEASURED, entry("w_measured", "1", -ob, ob, &format!("rotational {desc}, w + d2) / w_max")));
    assert_eq!(observation.len(), ix::BASE_LEN);
    if cfg.include_reference {
        let (r, vb) = (ix::REFERENCE, REF_SPEED_BOUND);
        let mut at = |i: usize, e: SpaceEntry| place(&mut observation, i, e);
        at(r, entry("ref_dx_goal", "m", -p, p, "baseline reference z^d(t) minus the virtual point z, goal frame x"));
        at(
            r + 1,
            entry("ref_dy_goal", "m", -p, p, "baseline reference z^d(t) minus the virtual point z, goal frame y"),
        );
        at(r + 2, entry("ref_vx_goal", "m/s", -vb, vb, "dz^d/dt, goal frame x"));
        at(r + 3, entry("ref_vy_goal", "m/s", -vb, vb, "dz^d/dt, goal frame y"));
    }
    estimate_entries(cfg, &mut observation);
    if cfg.include_body_goal {
        let b = body_goal_index(cfg);
        let mut at = |i: usize, e: SpaceEntry| place(&mut observation, i, e);
        let seen = if which.is_empty() { "" } else { " (estimated pose)" };
        at(b, entry("goal_x_body", "m", -p, p, &format!("goal position ahead of the robot, body frame{seen}")));
        at(b + 1, entry("goal_y_body", "m", -p, p, &format!("goal position to the robot's left, body frame{seen}")));
        at(b + 2, entry("goal_distance", "m", 0.0, p, &format!("distance of the robot centre to the goal{seen}")));
    }
    let action = vec![
        entry("v", "v_max", -1.0, 1.0, "translational velocity command, scaled by v_max (m/s)"),
        entry("w", "w_max", -1.0, 1.0, "rotational velocity command, scaled by w_max (rad/s)"),
    ];
    SpaceSpec {
        observation,
        action,
        episode_steps: crate::episode::step_count(cfg.tau, cfg.control_period),
        control_period: cfg.control_period,
        tau: cfg.tau,
        config: cfg.clone(),
        success_heading_distance: super::reward::heading_tolerance(&cfg.success),
    }
}
