//! Turning on the spot: the virtual point moves on the circle of radius l around a fixed centre,
//! so (6)/(13) command a pure rotation. Used by the centre mode when the start is at the goal.

use super::time_law::CosineLaw;
use nalgebra::Vector2;

/// z^d(t) = c + l (cos phi(t), sin phi(t)), phi running from phi0 to phi1 under the cosine law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotation {
    pub centre: Vector2<f64>,
    pub phi0: f64,
    pub phi1: f64,
    pub l: f64,
    pub law: CosineLaw,
}

impl Rotation {
    /// z^d(t) and its time derivative.
    pub fn eval(&self, t: f64) -> (Vector2<f64>, Vector2<f64>) {
        let (lam, dlam) = self.law.eval(t);
        let phi = self.phi1 + (self.phi0 - self.phi1) * lam;
        let dphi = (self.phi0 - self.phi1) * dlam;
        let (s, c) = phi.sin_cos();
        (self.centre + self.l * Vector2::new(c, s), self.l * dphi * Vector2::new(-s, c))
        // (2) on a circle
    }
}
