//! PI controller with integral action on the actuated coordinates, Proposition 3.2, eq. (6).

use super::{a_pair, command, ActuatorLimits, ControlInput};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// Gains k_p, k_i of (6); the paper's values (Sec. V) by default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PiGains {
    pub kp: f64,
    pub ki: f64,
}

impl Default for PiGains {
    fn default() -> Self {
        Self { kp: 1.5, ki: 1.5 }
    }
}

/// u = A^-1 (-k_p z~ + dz^d) - rho, drho/dt = k_i A^T z~  (6), rho integrated by forward Euler.
#[derive(Debug, Clone, PartialEq)]
pub struct PiController {
    pub gains: PiGains,
    pub limits: ActuatorLimits,
    /// Integral action rho of (6); converges to the disturbance in the beta-frame.
    pub rho: Vector2<f64>,
}

impl PiController {
    /// A controller with zero integral state.
    pub fn new(gains: PiGains, limits: ActuatorLimits) -> Self {
        Self { gains, limits, rho: Vector2::zeros() }
    }
    /// Clears rho.
    pub fn reset(&mut self) {
        self.rho = Vector2::zeros();
    }
    /// One control period of (6).
    #[inline]
    pub fn control(&mut self, input: &ControlInput) -> (f64, f64) {
        let e = input.error(); // (5)
        let (a, a_inv) = a_pair(input);
        let u = a_inv * (-self.gains.kp * e + input.zd_dot) - self.rho; // (6)
        self.rho += input.dt * self.gains.ki * (a.transpose() * e); // (6), forward Euler
        let (v, w) = command(u, input);
        self.limits.clamp(v, w)
    }
    /// Energy H_z of (8) for a given error and disturbance (in the beta-frame).
    pub fn energy(&self, e: &Vector2<f64>, d: &Vector2<f64>) -> f64 {
        0.5 * e.norm_squared() + 0.5 / self.gains.ki * (self.rho - d).norm_squared()
        // (8)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{integrate_arc, virtual_point, Direction, Pose};

    /// Regulating to a fixed point under constant d: H_z of (8) never increases beyond the
    /// discretisation error, and its rate matches -k_p |z~|^2 of (10).
    #[test]
    fn energy_decreases_as_eq10_says() {
        for dir in Direction::ALL {
            let mut c = PiController::new(PiGains::default(), ActuatorLimits::default());
            let mut pose = Pose::new(0.5, -0.3, 0.8);
            let d_phys = [0.1, -0.1];
            let d_beta = Vector2::new(dir.sign() * d_phys[0], d_phys[1]); // disturbance seen in (4)
            let zd = Vector2::new(0.0, 0.0);
            let dt = 1e-3;
            let mut prev: Option<(f64, Vector2<f64>)> = None;
            let h_start = c.energy(&(virtual_point(&pose, dir, 0.1) - zd), &d_beta);
            for k in 0..60000 {
                let inp = ControlInput {
                    pose,
                    direction: dir,
                    l: 0.1,
                    zd,
                    zd_dot: Vector2::zeros(),
                    dt,
                    feedforward: Vector2::zeros(),
                };
                let e = inp.error();
                let h = c.energy(&e, &d_beta);
                if let Some((h0, e0)) = prev {
                    let rate: f64 = (h - h0) / dt;
                    let predicted: f64 = -c.gains.kp * e0.norm_squared();
                    assert!(h <= h0 + 1e-9, "{dir:?} step {k}: H rose {h0} -> {h}");
                    assert!(
                        (rate - predicted).abs() < 1e-2 * (1.0 + predicted.abs()),
                        "{dir:?}: {rate} vs {predicted}"
                    );
                }
                let (v, w) = c.control(&inp);
                prev = Some((h, e));
                pose = integrate_arc(&pose, v + d_phys[0], w + d_phys[1], dt);
            }
            // The slow mode of (7) couples rho_2 through l: s^2 + k_p s + k_i l^2 = 0, rate ~ k_i l^2 / k_p
            // = 0.01 /s, so after 60 s the energy has fallen by well over a third, not to zero.
            let z = virtual_point(&pose, dir, 0.1);
            let h_end = c.energy(&(z - zd), &d_beta);
            assert!(z.norm() < 1e-2, "{dir:?} converged to {z}");
            assert!(h_end < 0.6 * h_start, "{dir:?}: H {h_start} -> {h_end}");
            assert!((c.rho.x - d_beta.x).abs() < 1e-3, "rho_1 -> d_1: {} vs {}", c.rho, d_beta);
        }
    }
}
