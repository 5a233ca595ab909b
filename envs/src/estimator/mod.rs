//! State and disturbance estimation for noisy pose measurements.
//!
//! The paper's controllers (6) and (13) read the pose exactly. With sensor noise on the pose
//! they act on the noise itself: the super-twisting term of (13) chatters, and the final pose
//! is only as good as one noisy sample. An estimator fuses the commanded velocities, through
//! the perturbed unicycle (1), with the noisy measured pose, and estimates the matched
//! disturbance d = (d1, d2) of (1) as part of its state. The baselines can then run on the
//! estimated pose and cancel the estimated d before their robust term has to (feed-forward),
//! and the observation can report the estimate to a memoryless policy.
//!
//! [`EstimatorKind::Ekf`] is an extended Kalman filter over (x, y, theta, d1, d2) ([`ekf`]);
//! its noise levels are derived from the episode's noise and disturbance models unless set
//! ([`EstimatorParams`], resolved per episode by [`Tuning::for_episode`]).

pub mod ekf;

pub use ekf::Ekf;

use crate::disturbance::{DisturbanceModel, PoseNoise};
use crate::limits::{self, check_range};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Which estimator runs beside the plant (`"none"`: the paper's exact-measurement loop).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum EstimatorKind {
    /// No estimator: the baselines and the observation read the measured pose.
    #[default]
    None,
    /// Extended Kalman filter over (x, y, theta, d1, d2), see [`ekf`].
    Ekf,
}

impl EstimatorKind {
    /// Name used in configs and tables.
    pub fn name(self) -> &'static str {
        match self {
            EstimatorKind::None => "none",
            EstimatorKind::Ekf => "ekf",
        }
    }
}

/// What the observation reports of the estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ObserveEstimate {
    /// Nothing: the observation is the measurement's.
    #[default]
    None,
    /// The estimated pose (goal frame, as the pose entries) and d appended after the others.
    Beside,
    /// The pose entries (and the reference entries' z) read the estimated pose instead of the
    /// measured one; d appended after the others.
    Instead,
}

/// Smallest measurement standard deviations the filter assumes, m and rad: an exact
/// measurement (no sensor noise) is trusted to this level, which keeps the filter's
/// innovation covariance invertible.
pub const MIN_POSITION_STD: f64 = 1e-4;
pub const MIN_HEADING_STD: f64 = 1e-4;
/// Largest prior standard deviation of d, and largest drift rate of d, in m/s (rad/s) and
/// m/s^2 (rad/s^2).
pub const MAX_DISTURBANCE_STD: f64 = limits::MAX_DISTURBANCE;
pub const MAX_DISTURBANCE_RATE: f64 = 1000.0;
/// Largest process noise density of the pose, m/sqrt(s) (rad/sqrt(s) for the heading).
pub const MAX_POSE_PROCESS_STD: f64 = 10.0;

/// Parameters of the estimator, with documented defaults; a `None` is derived per episode
/// from its noise and disturbance models (see [`Tuning::for_episode`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EstimatorParams {
    /// Standard deviation of the measured position the filter assumes, m, in
    /// [1e-4, 100]. Default: the episode's `noise.position_std` (at least 1e-4).
    pub position_std: Option<f64>,
    /// Standard deviation of the measured heading, rad, in [1e-4, 10]. Default: the
    /// episode's `noise.heading_std` (at least 1e-4).
    pub heading_std: Option<f64>,
    /// How fast d may drift, (m/s)/s for d1 and (rad/s)/s for d2, in [0, 1000]: the filter
    /// lets d move by about `rate * dt` per control period. Default: the fastest drift the
    /// episode's disturbance model can make (sum over its sinusoids of amplitude * 2 pi f;
    /// 0 for a constant d).
    pub disturbance_rate: Option<[f64; 2]>,
    /// Slowest random walk the filter allows d, per sqrt(s), in [0, 100]: a constant d is
    /// still tracked if it changes (default 1e-4).
    pub disturbance_walk: f64,
    /// Prior standard deviation of d at the start of an episode (its mean is 0), m/s and
    /// rad/s, in (0, 100] (default 0.3: twice the task's default range).
    pub initial_disturbance_std: f64,
    /// Process noise density of the pose beyond d, m/sqrt(s) and rad/sqrt(s), in [0, 10]
    /// (default 1e-4: the prediction through (1) is exact for a constant d).
    pub pose_process_std: f64,
}

impl Default for EstimatorParams {
    fn default() -> Self {
        Self {
            position_std: None,
            heading_std: None,
            disturbance_rate: None,
            disturbance_walk: 1e-4,
            initial_disturbance_std: 0.3,
            pose_process_std: 1e-4,
        }
    }
}

impl EstimatorParams {
    /// Checks every parameter against its range; the message names the parameter.
    pub fn validate(&self) -> Result<(), String> {
        let name = |p: &str| format!("'estimator_params.{p}'");
        if let Some(s) = self.position_std {
            check_range(name("position_std"), s, MIN_POSITION_STD, limits::MAX_POSITION_STD)?;
        }
        if let Some(s) = self.heading_std {
            check_range(name("heading_std"), s, MIN_HEADING_STD, limits::MAX_HEADING_STD)?;
        }
        if let Some(r) = self.disturbance_rate {
            for (i, v) in r.iter().enumerate() {
                check_range(name(&format!("disturbance_rate[{i}]")), *v, 0.0, MAX_DISTURBANCE_RATE)?;
            }
        }
        check_range(name("disturbance_walk"), self.disturbance_walk, 0.0, limits::MAX_DISTURBANCE)?;
        check_range(name("initial_disturbance_std"), self.initial_disturbance_std, 0.0, MAX_DISTURBANCE_STD)?;
        if self.initial_disturbance_std == 0.0 {
            return Err(format!("{} must be > 0 (got 0)", name("initial_disturbance_std")));
        }
        check_range(name("pose_process_std"), self.pose_process_std, 0.0, MAX_POSE_PROCESS_STD)
    }
}

/// The filter's noise levels for one episode: [`EstimatorParams`] with the `None`s derived
/// from the episode's models.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tuning {
    /// Measurement standard deviations (x, y, theta), m and rad.
    pub measurement_std: [f64; 3],
    /// Standard deviation of the change of (d1, d2) over one control period.
    pub disturbance_step_std: [f64; 2],
    /// Standard deviation of the change of (x, y, theta) over one control period beyond the
    /// prediction.
    pub pose_step_std: [f64; 3],
    /// Prior standard deviation of d.
    pub initial_disturbance_std: f64,
    /// Control period, s.
    pub dt: f64,
}

impl Tuning {
    /// The tuning of an episode with these models and control period.
    pub fn for_episode(p: &EstimatorParams, noise: &PoseNoise, disturbance: &DisturbanceModel, dt: f64) -> Self {
        let pos = p.position_std.unwrap_or(noise.position_std).max(MIN_POSITION_STD);
        let head = p.heading_std.unwrap_or(noise.heading_std).max(MIN_HEADING_STD);
        let rate = p.disturbance_rate.unwrap_or_else(|| drift_rate(disturbance));
        let walk = p.disturbance_walk * dt.sqrt();
        // a drift of `rate` moves d by rate * dt in a period; the walk adds in quadrature
        let step = |r: f64| (r * dt).hypot(walk);
        // within a period a drifting d moves the pose by about rate * dt^2 / 2 beyond the
        // prediction, which holds d over the period
        let pose_walk = p.pose_process_std * dt.sqrt();
        let pose = |r: f64| (0.5 * r * dt * dt).hypot(pose_walk);
        Self {
            measurement_std: [pos, pos, head],
            disturbance_step_std: [step(rate[0]), step(rate[1])],
            pose_step_std: [pose(rate[0]), pose(rate[0]), pose(rate[1])],
            initial_disturbance_std: p.initial_disturbance_std,
            dt,
        }
    }
}

/// The fastest drift |dd/dt| a disturbance model can make, per component: a sum of
/// sinusoids a sin(2 pi f t + phase) drifts at most at sum |a| 2 pi f; a constant d not at all.
pub fn drift_rate(model: &DisturbanceModel) -> [f64; 2] {
    match model {
        DisturbanceModel::Constant { .. } | DisturbanceModel::RandomConstant { .. } => [0.0, 0.0],
        DisturbanceModel::Sinusoids { terms, .. } => terms.iter().fold([0.0, 0.0], |acc, s| {
            let k = 2.0 * PI * s.frequency_hz;
            [acc[0] + s.amplitude[0].abs() * k, acc[1] + s.amplitude[1].abs() * k]
        }),
        DisturbanceModel::RandomSinusoids { terms, amplitude, frequency_hz, .. } => {
            let k = *terms as f64 * 2.0 * PI * frequency_hz[1];
            [amplitude[0].abs() * k, amplitude[1].abs() * k]
        }
    }
}

#[cfg(test)]
mod tests;
