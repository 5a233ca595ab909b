//! Super-twisting controller, Proposition 3.4, eq. (13).

use super::{a_pair, command, ActuatorLimits, ControlInput};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// Gains k_1, k_2 of (13); the paper's values (Sec. V) by default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StcGains {
    pub k1: f64,
    pub k2: f64,
}

impl Default for StcGains {
    fn default() -> Self {
        Self { k1: 0.6, k2: 0.03 }
    }
}

#[inline]
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// u = A^-1 (-k_1 S sign(z~) + dz^d + sigma), dsigma/dt = -k_2 sign(z~)  (13), forward Euler.
#[derive(Debug, Clone, PartialEq)]
pub struct StcController {
    pub gains: StcGains,
    pub limits: ActuatorLimits,
    /// Super-twisting term sigma of (13); converges to -A d.
    pub sigma: Vector2<f64>,
}

impl StcController {
    /// A controller with zero sigma.
    pub fn new(gains: StcGains, limits: ActuatorLimits) -> Self {
        Self { gains, limits, sigma: Vector2::zeros() }
    }
    /// Clears sigma.
    pub fn reset(&mut self) {
        self.sigma = Vector2::zeros();
    }
    /// One control period of (13).
    #[inline]
    pub fn control(&mut self, input: &ControlInput) -> (f64, f64) {
        let e = input.error(); // (5)
        let (_, a_inv) = a_pair(input);
        let sgn = Vector2::new(sign(e.x), sign(e.y));
        let s_sign = Vector2::new(e.x.abs().sqrt() * sgn.x, e.y.abs().sqrt() * sgn.y); // S sign(z~) of (13)
        let u = a_inv * (-self.gains.k1 * s_sign + input.zd_dot + self.sigma); // (13)
        self.sigma += input.dt * (-self.gains.k2 * sgn); // (13), forward Euler
        let (v, w) = command(u, input);
        self.limits.clamp(v, w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{integrate_arc, virtual_point, Direction, Pose};

    #[test]
    fn stc_regulates_under_constant_disturbance() {
        for dir in Direction::ALL {
            let mut c = StcController::new(StcGains::default(), ActuatorLimits::default());
            let mut pose = Pose::new(0.2, -0.1, 2.0);
            let dt = 0.005;
            for _ in 0..(60.0 / dt) as usize {
                let inp = ControlInput {
                    pose,
                    direction: dir,
                    l: 0.1,
                    zd: Vector2::zeros(),
                    zd_dot: Vector2::zeros(),
                    dt,
                    feedforward: Vector2::zeros(),
                };
                let (v, w) = c.control(&inp);
                pose = integrate_arc(&pose, v + 0.1, w - 0.1, dt);
            }
            let z = virtual_point(&pose, dir, 0.1);
            assert!(z.norm() < 2e-3, "{dir:?}: {z}");
        }
    }

    #[test]
    fn sign_of_zero_is_zero() {
        assert_eq!(sign(0.0), 0.0);
        assert_eq!(sign(-2.0), -1.0);
    }
}
