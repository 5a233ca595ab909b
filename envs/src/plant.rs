//! The true robot: the perturbed unicycle (1) advanced over one control period with the
//! command held (zero-order hold), exactly when d is constant, by RK4 substeps otherwise.

use crate::disturbance::Disturbance;
use crate::robot::{integrate_arc, integrate_rk4, Pose};

/// Number of RK4 substeps per control period for a time-varying disturbance.
pub const RK4_SUBSTEPS: usize = 4;

/// State of the simulated robot and its disturbance realisation.
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    pub pose: Pose,
    pub t: f64,
    pub disturbance: Disturbance,
}

impl Plant {
    /// A robot at `pose` at t = 0.
    pub fn new(pose: Pose, disturbance: Disturbance) -> Self {
        Self { pose, t: 0.0, disturbance }
    }

    /// Applies the physical command (v, w) for `dt`; the disturbance adds to it as in (1).
    #[inline]
    pub fn step(&mut self, v: f64, w: f64, dt: f64) {
        if self.disturbance.is_constant() {
            let d = self.disturbance.at(self.t);
            self.pose = integrate_arc(&self.pose, v + d[0], w + d[1], dt); // (1), exact arc
        } else {
            let h = dt / RK4_SUBSTEPS as f64;
            for i in 0..RK4_SUBSTEPS {
                let t0 = self.t + i as f64 * h;
                let dist = &self.disturbance;
                self.pose = integrate_rk4(&self.pose, t0, h, &|t| {
                    let d = dist.at(t);
                    (v + d[0], w + d[1]) // (1) with u + d(t)
                });
            }
        }
        self.t += dt;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::disturbance::Sinusoid;

    #[test]
    fn result_does_not_depend_on_the_control_period_beyond_the_hold() {
        // constant command: one 1 s step equals 200 steps of 5 ms
        let mut a = Plant::new(Pose::new(0.0, 0.0, 0.3), Disturbance::Constant([0.1, -0.1]));
        let mut b = a.clone();
        a.step(0.5, 0.4, 1.0);
        for _ in 0..200 {
            b.step(0.5, 0.4, 0.005);
        }
        assert!(
            (a.pose.x - b.pose.x).abs() < 1e-12
                && (a.pose.y - b.pose.y).abs() < 1e-12
                && (a.pose.theta - b.pose.theta).abs() < 1e-12
        );
        // time-varying: 50 ms steps agree with 1 ms steps to RK4 accuracy
        let dist = Disturbance::Sinusoids {
            offset: [0.0, 0.0],
            terms: vec![Sinusoid { amplitude: [0.1, 0.2], frequency_hz: 0.3, phase: 0.1 }],
        };
        let mut c = Plant::new(Pose::new(0.0, 0.0, 0.3), dist.clone());
        let mut d = Plant::new(Pose::new(0.0, 0.0, 0.3), dist);
        for _ in 0..20 {
            c.step(0.5, 0.4, 0.05);
        }
        for _ in 0..1000 {
            d.step(0.5, 0.4, 0.001);
        }
        assert!((c.pose.x - d.pose.x).abs() < 1e-9 && (c.pose.theta - d.pose.theta).abs() < 1e-9);
    }
}
