//! The perturbed unicycle (1), the virtual control point (2) and its input matrix A of (3)/(4).

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Pose of the robot centre in the world frame W: position in metres, heading in radians.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

impl Pose {
    pub fn new(x: f64, y: f64, theta: f64) -> Self {
        Self { x, y, theta }
    }
    /// The centre position as a vector.
    pub fn position(&self) -> Vector2<f64> {
        Vector2::new(self.x, self.y)
    }
    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }
}

/// Direction of motion of Remark 3.5: forward (beta = 0, v = +u1) or backward (beta = pi, v = -u1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    Forward,
    Backward,
}

impl Direction {
    /// beta of (1): 0 forward, pi backward.
    pub fn beta(self) -> f64 {
        match self {
            Direction::Forward => 0.0,
            Direction::Backward => PI,
        }
    }
    /// Sign relating the physical translational velocity to u1: v = sign * u1 (Remark 3.5).
    pub fn sign(self) -> f64 {
        match self {
            Direction::Forward => 1.0,
            Direction::Backward => -1.0,
        }
    }
    /// Lower-case name used in tables and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Direction::Forward => "forward",
            Direction::Backward => "backward",
        }
    }
    /// Both directions, forward first.
    pub const ALL: [Direction; 2] = [Direction::Forward, Direction::Backward];
}

/// Virtual control point z = (x_l, y_l) at distance l along the axis theta + beta: eq. (2).
pub fn virtual_point(pose: &Pose, dir: Direction, l: f64) -> Vector2<f64> {
    virtual_point_sc(pose, pose.theta.sin_cos(), dir, l)
}

/// [`virtual_point`] from the sine and cosine of the heading, `sc = theta.sin_cos()`, when
/// they are known already (the plant keeps them: see [`integrate_arc_sc`]).
#[inline]
pub fn virtual_point_sc(pose: &Pose, (s, c): (f64, f64), dir: Direction, l: f64) -> Vector2<f64> {
    let k = dir.sign() * l; // cos(theta + pi) = -cos(theta), sin(theta + pi) = -sin(theta)
    Vector2::new(pose.x + k * c, pose.y + k * s) // (2)
}

/// Robot centre that puts the virtual point at z with heading theta: the inverse of (2).
pub fn centre_from_point(z: &Vector2<f64>, theta: f64, dir: Direction, l: f64) -> Vector2<f64> {
    let a = theta + dir.beta();
    Vector2::new(z.x - l * a.cos(), z.y - l * a.sin()) // (2) solved for (x, y)
}

/// Input matrix A(theta + beta) of (4), mapping u + d to the virtual point's velocity.
pub fn a_matrix(theta: f64, dir: Direction, l: f64) -> Matrix2<f64> {
    let (s, c) = (theta + dir.beta()).sin_cos();
    Matrix2::new(c, -l * s, s, l * c) // A of (4)
}

/// Closed-form inverse of A(theta + beta) (det A = l > 0, so A is always full rank).
pub fn a_inverse(theta: f64, dir: Direction, l: f64) -> Matrix2<f64> {
    let (s, c) = (theta + dir.beta()).sin_cos();
    Matrix2::new(c, s, -s / l, c / l) // A^-1 of (4)
}

/// Right-hand side of (1) in physical terms: the body moves along theta with v + d1 and turns
/// with w + d2. In the beta-frame of (1) this is u1 = sign * v and a disturbance sign * d1.
pub fn unicycle_rhs(theta: f64, v_eff: f64, w_eff: f64) -> [f64; 3] {
    [v_eff * theta.cos(), v_eff * theta.sin(), w_eff] // (1)
}

/// Exact solution of (1) over `dt` with the effective inputs (v + d1, w + d2) held constant:
/// the robot moves along a circular arc (a straight segment when the turn rate vanishes).
pub fn integrate_arc(pose: &Pose, v_eff: f64, w_eff: f64, dt: f64) -> Pose {
    integrate_arc_sc(pose, v_eff, w_eff, dt).0
}

/// [`integrate_arc`], also returning the sine and cosine of the new heading.
///
/// Why: the virtual point (2) and the goal-frame observation need them every step; here they
/// come from the angle-sum rule on the sines and cosines the arc needs anyway (two `sin_cos`
/// in all instead of four trigonometric calls), equal to `theta.sin_cos()` to within an ulp
/// or two. The pose is computed exactly as before.
#[inline]
pub fn integrate_arc_sc(pose: &Pose, v_eff: f64, w_eff: f64, dt: f64) -> (Pose, (f64, f64)) {
    let dth = w_eff * dt;
    // sin(th+dth) - sin(th) = 2 cos(th + dth/2) sin(dth/2); a series keeps small dth exact.
    let half = 0.5 * dth;
    let (sh, ch) = half.sin_cos();
    let sinc = if half.abs() < 1e-4 { 1.0 - half * half / 6.0 } else { sh / half };
    let (sm, cm) = (pose.theta + half).sin_cos();
    let dist = v_eff * dt * sinc;
    let next = Pose {
        x: pose.x + dist * cm, // (1) integrated exactly under a zero-order hold
        y: pose.y + dist * sm,
        theta: pose.theta + dth,
    };
    // theta + dth = (theta + dth/2) + dth/2
    (next, (sm * ch + cm * sh, cm * ch - sm * sh))
}

/// Classical RK4 step of (1) over `dt` for inputs that vary within the step
/// (time-varying disturbance): `inputs(t)` returns the effective (v, w) at time t.
pub fn integrate_rk4(pose: &Pose, t0: f64, dt: f64, inputs: &dyn Fn(f64) -> (f64, f64)) -> Pose {
    let f = |p: [f64; 3], t: f64| {
        let (v, w) = inputs(t);
        unicycle_rhs(p[2], v, w) // (1)
    };
    let p0 = [pose.x, pose.y, pose.theta];
    let add = |p: [f64; 3], k: [f64; 3], h: f64| [p[0] + h * k[0], p[1] + h * k[1], p[2] + h * k[2]];
    let k1 = f(p0, t0);
    let k2 = f(add(p0, k1, dt / 2.0), t0 + dt / 2.0);
    let k3 = f(add(p0, k2, dt / 2.0), t0 + dt / 2.0);
    let k4 = f(add(p0, k3, dt), t0 + dt);
    let mut out = [0.0; 3];
    for i in 0..3 {
        out[i] = p0[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    Pose::new(out[0], out[1], out[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_times_inverse_is_identity() {
        for dir in Direction::ALL {
            for k in 0..37 {
                let th = -3.0 + k as f64 * 0.17;
                let m = a_matrix(th, dir, 0.1) * a_inverse(th, dir, 0.1);
                assert!((m - Matrix2::identity()).norm() < 1e-12, "{th}");
                assert!((a_matrix(th, dir, 0.1).determinant() - 0.1).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn eq3_is_time_derivative_of_eq2_along_eq1() {
        // dz/dt by finite differences of (2) along (1) equals A(theta+beta)(u + d) of (3).
        for dir in Direction::ALL {
            let p = Pose::new(0.7, -1.2, 2.3);
            let (u1, w, d1, d2) = (0.4, -0.8, 0.1, -0.1);
            let v_eff = dir.sign() * u1 + d1; // physical v = sign*u1, disturbance on v
            let h = 1e-6;
            let p2 = integrate_arc(&p, v_eff, w + d2, h);
            let p0 = integrate_arc(&p, v_eff, w + d2, -h);
            let fd = (virtual_point(&p2, dir, 0.1) - virtual_point(&p0, dir, 0.1)) / (2.0 * h);
            let ud = Vector2::new(u1 + dir.sign() * d1, w + d2);
            let an = a_matrix(p.theta, dir, 0.1) * ud;
            assert!((fd - an).norm() < 1e-7, "{dir:?}: {fd} vs {an}");
        }
    }

    #[test]
    fn arc_matches_rk4_and_is_exact_for_circles() {
        let p = Pose::new(1.0, 2.0, 0.3);
        let arc = integrate_arc(&p, 0.5, 1.3, 0.005);
        let mut q = p;
        for i in 0..100 {
            q = integrate_rk4(&q, i as f64 * 5e-5, 5e-5, &|_| (0.5, 1.3));
        }
        assert!((arc.x - q.x).abs() < 1e-12 && (arc.y - q.y).abs() < 1e-12);
        // a full circle returns to the start
        let mut c = p;
        let w = 2.0 * PI / 1000.0 / 0.005;
        for _ in 0..1000 {
            c = integrate_arc(&c, 0.3, w, 0.005);
        }
        assert!((c.x - p.x).abs() < 1e-9 && (c.y - p.y).abs() < 1e-9);
        // straight motion with w = 0
        let s = integrate_arc(&p, 1.0, 0.0, 2.0);
        assert!((s.x - (1.0 + 2.0 * 0.3f64.cos())).abs() < 1e-12);
    }

    #[test]
    fn centre_from_point_inverts_eq2() {
        let p = Pose::new(-0.4, 3.0, 1.1);
        for dir in Direction::ALL {
            let z = virtual_point(&p, dir, 0.1);
            let c = centre_from_point(&z, p.theta, dir, 0.1);
            assert!((c - p.position()).norm() < 1e-14);
        }
    }
}
