//! The true robot: the perturbed unicycle (1) advanced over one control period with the
//! command held (zero-order hold), exactly when d is constant, by RK4 substeps otherwise.

use crate::disturbance::Disturbance;
use crate::robot::{integrate_arc_sc, integrate_rk4, Pose};

/// Number of RK4 substeps per control period for a time-varying disturbance.
pub const RK4_SUBSTEPS: usize = 4;

/// State of the simulated robot and its disturbance realisation. `pose` changes only by
/// [`Plant::step`], which keeps the sine and cosine of its heading with it.
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    pub pose: Pose,
    pub t: f64,
    pub disturbance: Disturbance,
    /// `pose.theta.sin_cos()`, to within an ulp or two (see [`integrate_arc_sc`]).
    heading_sc: (f64, f64),
}

impl Plant {
    /// A robot at `pose` at t = 0.
    pub fn new(pose: Pose, disturbance: Disturbance) -> Self {
        Self { pose, t: 0.0, disturbance, heading_sc: pose.theta.sin_cos() }
    }

    /// Sine and cosine of the heading (for the virtual point (2) and the goal frame).
    #[inline]
    pub fn heading_sc(&self) -> (f64, f64) {
        self.heading_sc
    }

    /// Applies the physical command (v, w) for `dt`; the disturbance adds to it as in (1).
    #[inline]
    pub fn step(&mut self, v: f64, w: f64, dt: f64) {
        if self.disturbance.is_constant() {
            let d = self.disturbance.at(self.t);
            (self.pose, self.heading_sc) = integrate_arc_sc(&self.pose, v + d[0], w + d[1], dt);
        // (1), exact arc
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
            self.heading_sc = self.pose.theta.sin_cos();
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

    #[test]
    fn kept_heading_sine_and_cosine_stay_those_of_the_heading() {
        // long runs with turns of every size (tiny ones take the sinc series), both integrators
        let sinus = Disturbance::Sinusoids {
            offset: [0.0, 0.05],
            terms: vec![Sinusoid { amplitude: [0.1, 0.4], frequency_hz: 0.7, phase: 0.2 }],
        };
        for dist in [Disturbance::Constant([0.02, -0.3]), sinus] {
            let mut p = Plant::new(Pose::new(1.0, -2.0, 2.5), dist);
            let mut worst: f64 = 0.0;
            for k in 0..20_000 {
                let w = [3.0, 2.5, 1e-7, 0.0, -0.8][k % 5] * (1.0 + (k as f64 * 0.37).sin());
                p.step(0.6, w, 0.05);
                let (s, c) = p.pose.theta.sin_cos();
                let (ks, kc) = p.heading_sc();
                // the heading itself is only known to its rounding, an ulp of theta
                let ulps = ((ks - s).abs().max((kc - c).abs())) / (f64::EPSILON * (1.0 + p.pose.theta.abs()));
                worst = worst.max(ulps);
            }
            assert!(p.pose.theta.abs() > 100.0, "the heading wound up: {}", p.pose.theta);
            assert!(worst < 4.0, "sine/cosine off by {worst} ulps of the heading");
        }
    }
}
