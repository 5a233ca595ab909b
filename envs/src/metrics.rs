//! Metrics of a closed-loop run, accumulated step by step so runs need no stored trace.

use crate::angle::wrap;
use crate::reference::Plan;
use crate::robot::{virtual_point, Pose};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// The metrics of a run over its horizon [0, tau]: what every run reports, the env's
/// episodes included (`task::EpisodeMetrics` flattens them).
///
/// Two of them are defined against the reference plan: the virtual point z (2) sits ahead of
/// or behind the centre by the plan's direction, and the tracking error is |z - z^d|. An env
/// episode in a config that never needs the plan never makes one (see `task::PoseEnv`), so
/// they are `Option`s: absent (`null` in JSON, `None` in Python), never NaN nor a made-up
/// number. An offline run (`sim::run`, `wmr-server baseline`) always plans: both are present.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HorizonMetrics {
    /// |z(tau) - z^f|, m; None if the episode never planned.
    pub final_point_error_m: Option<f64>,
    /// |centre(tau) - goal position|, m.
    pub final_centre_error_m: f64,
    /// wrap(theta(tau) - theta^f), degrees, signed.
    pub final_orientation_error_deg: f64,
    /// Mean of |z - z^d|^2 over the control instants of [0, tau], m^2; None unless the
    /// episode was planned before its first step (the error before a later plan was never
    /// measured).
    pub tracking_mse_m2: Option<f64>,
    /// Peak |v| (m/s) and |w| (rad/s) of the applied command over [0, tau].
    pub peak_v: f64,
    pub peak_w: f64,
    /// Integral of v^2 + w^2 over [0, tau], m^2/s + rad^2/s.
    pub control_effort: f64,
    /// RMS over the control instants of [0, tau] of the estimator's errors against the true
    /// state: centre position (m), heading (degrees), d1 (m/s) and d2 (rad/s); None without
    /// an estimator.
    pub estimate_position_rms_m: Option<f64>,
    pub estimate_heading_rms_deg: Option<f64>,
    pub estimate_d1_rms: Option<f64>,
    pub estimate_d2_rms: Option<f64>,
}

/// The metrics of one offline run: those over [0, tau] (flattened: top-level fields, which
/// [`std::ops::Deref`] reads directly) and the settling second after tau, which only an
/// offline run (`sim::run`) simulates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunMetrics {
    #[serde(flatten)]
    pub horizon: HorizonMetrics,
    /// Applied command averaged over the settling second after tau, the reference held at
    /// the goal (it settles at -d).
    pub settled_v: f64,
    pub settled_w: f64,
}

impl std::ops::Deref for RunMetrics {
    type Target = HorizonMetrics;
    fn deref(&self) -> &HorizonMetrics {
        &self.horizon
    }
}

/// Step-by-step accumulator for [`RunMetrics`].
#[derive(Debug, Clone, Default)]
pub struct MetricsAccumulator {
    sq_sum: f64,
    samples: usize,
    peak_v: f64,
    peak_w: f64,
    settle_sum: [f64; 2],
    settle_n: usize,
    effort: f64,
    /// Sums of squared estimate errors (position, heading, d1, d2) and their count.
    estimate_sq: [f64; 4],
    estimate_n: usize,
}

impl MetricsAccumulator {
    /// Records the tracking error at a control instant.
    #[inline]
    pub fn track(&mut self, z: &Vector2<f64>, zd: &Vector2<f64>) {
        self.sq_sum += (z - zd).norm_squared();
        self.samples += 1;
    }
    /// Records the estimator's errors at a control instant: `est` and `d_est` against the
    /// true pose and d.
    pub fn estimate(&mut self, est: &Pose, truth: &Pose, d_est: [f64; 2], d: [f64; 2]) {
        let sq = [
            (est.position() - truth.position()).norm_squared(),
            wrap(est.theta - truth.theta).powi(2),
            (d_est[0] - d[0]).powi(2),
            (d_est[1] - d[1]).powi(2),
        ];
        for (acc, e) in self.estimate_sq.iter_mut().zip(sq) {
            *acc += e;
        }
        self.estimate_n += 1;
    }
    /// Records the command applied over [t, t + dt]; `in_task` marks [0, tau] (peaks, effort),
    /// `settling` the settling second after it.
    #[inline]
    pub fn command(&mut self, v: f64, w: f64, dt: f64, in_task: bool, settling: bool) {
        if in_task {
            self.peak_v = self.peak_v.max(v.abs());
            self.peak_w = self.peak_w.max(w.abs());
            self.effort += (v * v + w * w) * dt;
        }
        if settling {
            self.settle_sum[0] += v;
            self.settle_sum[1] += w;
            self.settle_n += 1;
        }
    }
    /// Final metrics from the true pose at tau and the task's `goal`: the point error only
    /// with a `plan`, the tracking MSE only when `tracked` (recorded from t = 0 on).
    pub fn finish(&self, final_pose: &Pose, goal: &Pose, plan: Option<&Plan>, tracked: bool) -> RunMetrics {
        let n = self.settle_n.max(1) as f64;
        let point_error = |p: &Plan| (virtual_point(final_pose, p.direction, p.l) - p.goal_point).norm(); // (2)
        let rms = |i: usize| (self.estimate_n > 0).then(|| (self.estimate_sq[i] / self.estimate_n as f64).sqrt());
        RunMetrics {
            horizon: HorizonMetrics {
                final_point_error_m: plan.map(point_error),
                final_centre_error_m: (final_pose.position() - goal.position()).norm(),
                final_orientation_error_deg: wrap(final_pose.theta - goal.theta).to_degrees(),
                tracking_mse_m2: (tracked && plan.is_some()).then(|| self.sq_sum / self.samples.max(1) as f64),
                peak_v: self.peak_v,
                peak_w: self.peak_w,
                control_effort: self.effort,
                estimate_position_rms_m: rms(0),
                estimate_heading_rms_deg: rms(1).map(f64::to_degrees),
                estimate_d1_rms: rms(2),
                estimate_d2_rms: rms(3),
            },
            settled_v: self.settle_sum[0] / n,
            settled_w: self.settle_sum[1] / n,
        }
    }
}

impl HorizonMetrics {
    /// The field names, in declaration order: what `baseline --json`, the env's metrics and the
    /// Python package (`wmr_gym.METRIC_NAMES`) call them.
    pub const NAMES: [&'static str; 11] = [
        "final_point_error_m",
        "final_centre_error_m",
        "final_orientation_error_deg",
        "tracking_mse_m2",
        "peak_v",
        "peak_w",
        "control_effort",
        "estimate_position_rms_m",
        "estimate_heading_rms_deg",
        "estimate_d1_rms",
        "estimate_d2_rms",
    ];

    /// The figures in the order of [`Self::NAMES`] (None: absent, see the type's doc).
    pub fn values(&self) -> [Option<f64>; 11] {
        [
            self.final_point_error_m,
            Some(self.final_centre_error_m),
            Some(self.final_orientation_error_deg),
            self.tracking_mse_m2,
            Some(self.peak_v),
            Some(self.peak_w),
            Some(self.control_effort),
            self.estimate_position_rms_m,
            self.estimate_heading_rms_deg,
            self.estimate_d1_rms,
            self.estimate_d2_rms,
        ]
    }

    /// |z(tau) - z^f| of a run that planned (every offline run does), m.
    pub fn point_error(&self) -> f64 {
        self.final_point_error_m.expect("a planned run has a point error")
    }

    /// Tracking MSE of a run planned from t = 0 (every offline run is), m^2.
    pub fn tracking_mse(&self) -> f64 {
        self.tracking_mse_m2.expect("a run planned from t = 0 has a tracking MSE")
    }
}

impl RunMetrics {
    /// True when every figure present is finite (an absent one, see [`HorizonMetrics`], is
    /// not a number to check).
    pub fn is_finite(&self) -> bool {
        self.horizon.values().iter().flatten().chain(&[self.settled_v, self.settled_w]).all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod names_tests {
    use super::HorizonMetrics;

    /// `NAMES` and `values` follow the serialised fields exactly: a field added, removed or
    /// renamed fails here.
    #[test]
    fn names_and_values_are_the_serialised_fields() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0];
        let m = HorizonMetrics {
            final_point_error_m: Some(v[0]),
            final_centre_error_m: v[1],
            final_orientation_error_deg: v[2],
            tracking_mse_m2: Some(v[3]),
            peak_v: v[4],
            peak_w: v[5],
            control_effort: v[6],
            estimate_position_rms_m: Some(v[7]),
            estimate_heading_rms_deg: Some(v[8]),
            estimate_d1_rms: Some(v[9]),
            estimate_d2_rms: Some(v[10]),
        };
        assert_eq!(m.values(), v.map(Some));
        let json = serde_json::to_value(m).unwrap();
        let obj = json.as_object().unwrap();
        assert_eq!(obj.len(), HorizonMetrics::NAMES.len());
        for (name, value) in HorizonMetrics::NAMES.iter().zip(v) {
            assert_eq!(obj[*name].as_f64(), Some(value), "{name}");
        }
        // absent plan-derived figures are JSON nulls (the key stays), and read back as None
        let absent = HorizonMetrics { final_point_error_m: None, tracking_mse_m2: None, ..m };
        let json = serde_json::to_value(absent).unwrap();
        assert!(json["final_point_error_m"].is_null() && json["tracking_mse_m2"].is_null(), "{json}");
        assert_eq!(json.as_object().unwrap().len(), HorizonMetrics::NAMES.len());
        assert_eq!(serde_json::from_value::<HorizonMetrics>(json).unwrap(), absent);
    }
}
