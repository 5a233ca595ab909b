//! The parabolic references (22) and (24) in a regular form.
//!
//! Printed, (24) is `z2 - k = (z1 - h)^2 / 4p` with `p = w1^2 / (4 (w2 - w1 tan th))`,
//! `k = -p tan^2 th`, `h = -2p tan th`, where `w = z^i - z^f`. Substituting h and k gives, in
//! goal-relative coordinates `r = z - z^f`,
//!
//! `r2 = tan(th) r1 + c r1^2`, with `c = 1 / 4p = (w2 - w1 tan th) / w1^2`,
//!
//! which is the same curve, finite on the straight line (`c = 0`, where p is infinite) and
//! regular whenever `w1 != 0` and `cos th != 0`. Likewise (22), `z1 - h = (z2 - k)^2 / 4p` with
//! `k = -2p / tan th`, `h = -p / tan^2 th`, becomes `r1 = cot(th) r2 + c r2^2` with
//! `c = (w1 - w2 cot th) / w2^2`, regular whenever `w2 != 0` and `sin th != 0`.
//! In both, the driving coordinate follows the cosine law: `r_i(t) = w_i lambda(t)`.

use super::time_law::CosineLaw;
use crate::robot::Direction;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// Which of the paper's two parabolas: (22), axis parallel to z1 (driven by z2), or (24),
/// axis parallel to z2 (driven by z1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ParabolaKind {
    #[serde(rename = "22")]
    Eq22,
    #[serde(rename = "24")]
    Eq24,
}

impl ParabolaKind {
    /// The equation number as printed in the paper.
    pub fn label(self) -> &'static str {
        match self {
            ParabolaKind::Eq22 => "22",
            ParabolaKind::Eq24 => "24",
        }
    }
}

/// Tolerance below which a coordinate or a trigonometric factor counts as zero (on an axis,
/// or theta^f a multiple of 90 deg): the form is then singular and not offered.
pub const AXIS_EPS: f64 = 1e-9;

/// A parabola (22) or (24) from a start `z^i` to a goal `z^f` with slope tan(theta^f) at the goal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parabola {
    pub kind: ParabolaKind,
    /// Goal of the virtual point, z^f.
    pub goal: Vector2<f64>,
    /// Start relative to the goal, w = z^i - z^f.
    pub w: Vector2<f64>,
    /// Slope of the graph at the goal: tan(theta^f) for (24), cot(theta^f) for (22).
    pub slope: f64,
    /// Quadratic coefficient c = 1 / (4p).
    pub c: f64,
    pub law: CosineLaw,
}

impl Parabola {
    /// Builds (24) or (22); None where that form is singular for this start and theta^f.
    pub fn new(
        kind: ParabolaKind,
        start: Vector2<f64>,
        goal: Vector2<f64>,
        theta_f: f64,
        law: CosineLaw,
    ) -> Option<Self> {
        let w = start - goal;
        let (s, c) = theta_f.sin_cos();
        // (a: driving coordinate, b: driven coordinate, slope b over a)
        let (wa, wb, num, den) = match kind {
            ParabolaKind::Eq24 => (w.x, w.y, s, c),
            ParabolaKind::Eq22 => (w.y, w.x, c, s),
        };
        if wa.abs() <= AXIS_EPS || den.abs() <= AXIS_EPS {
            return None;
        }
        let slope = num / den; // tan th for (24), cot th for (22)
        let q = (wb - wa * slope) / (wa * wa); // 1/(4p) with p of (22)/(24)
        Some(Self { kind, goal, w, slope, c: q, law })
    }

    /// The direction of motion this parabola forces: its driving coordinate runs monotonically
    /// from w_a to 0, so the point arrives moving along +-(1, slope); the body heading at the goal
    /// is theta^f only if that is forward along theta^f (beta = 0) or backward (beta = pi).
    pub fn direction(&self, theta_f: f64) -> Direction {
        let (s, c) = theta_f.sin_cos();
        let along = match self.kind {
            ParabolaKind::Eq24 => -self.w.x * c,
            ParabolaKind::Eq22 => -self.w.y * s,
        };
        if along > 0.0 {
            Direction::Forward
        } else {
            Direction::Backward
        }
    }

    /// z^d(t) and its time derivative, (22)/(24), held at z^f after the horizon.
    pub fn eval(&self, t: f64) -> (Vector2<f64>, Vector2<f64>) {
        let (lam, dlam) = self.law.eval(t);
        let (wa, _) = self.driving();
        let a = wa * lam; // driving coordinate: cosine law of (22)/(24)
        let da = wa * dlam;
        let b = self.slope * a + self.c * a * a; // regular form of (22)/(24)
        let db = (self.slope + 2.0 * self.c * a) * da;
        match self.kind {
            ParabolaKind::Eq24 => (self.goal + Vector2::new(a, b), Vector2::new(da, db)),
            ParabolaKind::Eq22 => (self.goal + Vector2::new(b, a), Vector2::new(db, da)),
        }
    }

    fn driving(&self) -> (f64, f64) {
        match self.kind {
            ParabolaKind::Eq24 => (self.w.x, self.w.y),
            ParabolaKind::Eq22 => (self.w.y, self.w.x),
        }
    }

    /// Curvature of the path at the goal, 2c / (1 + slope^2)^(3/2): it sets the paper mode's
    /// final heading lag, about asin(l * curvature).
    pub fn goal_curvature(&self) -> f64 {
        2.0 * self.c / (1.0 + self.slope * self.slope).powf(1.5)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law() -> CosineLaw {
        CosineLaw { t0: 0.0, horizon: 30.0 }
    }

    #[test]
    fn passes_start_and_goal_with_goal_slope() {
        let zf = Vector2::new(0.5, -0.25);
        for &(kind, th) in &[
            (ParabolaKind::Eq24, 0.3),
            (ParabolaKind::Eq24, 2.6),
            (ParabolaKind::Eq22, 1.2),
            (ParabolaKind::Eq22, 4.0),
        ] {
            let zi = Vector2::new(3.0, 2.0);
            let p = Parabola::new(kind, zi, zf, th, law()).unwrap();
            assert!((p.eval(0.0).0 - zi).norm() < 1e-12);
            assert!((p.eval(30.0).0 - zf).norm() < 1e-12);
            assert!((p.eval(99.0).0 - zf).norm() < 1e-12);
            // slope of the velocity just before the goal equals tan(theta^f)
            let (_, dz) = p.eval(30.0 - 1e-3);
            assert!((dz.y.atan2(dz.x).tan() - th.tan()).abs() < 1e-3 * (1.0 + th.tan().powi(2)), "{kind:?} {th}");
            // velocity is the derivative of position
            let h = 1e-6;
            for k in 1..30 {
                let t = k as f64;
                let fd = (p.eval(t + h).0 - p.eval(t - h).0) / (2.0 * h);
                assert!((fd - p.eval(t).1).norm() < 1e-6);
            }
        }
    }

    #[test]
    fn regular_form_equals_printed_form_and_survives_straight_line() {
        // printed (24): z2 = (z1 - h)^2 / 4p + k with h, k, p of (24), goal at the origin
        let (zi, th) = (Vector2::new(3.0, 2.0), 0.4f64);
        let p = Parabola::new(ParabolaKind::Eq24, zi, Vector2::zeros(), th, law()).unwrap();
        let pp = zi.x * zi.x / (4.0 * (zi.y - zi.x * th.tan()));
        let (k, h) = (-pp * th.tan().powi(2), -2.0 * pp * th.tan());
        for t in [3.0, 10.0, 17.0, 25.0] {
            let (z, _) = p.eval(t);
            assert!(((z.x - h).powi(2) / (4.0 * pp) + k - z.y).abs() < 1e-12);
        }
        // printed (22) likewise: z1 = (z2 - k)^2 / 4p + h with k = -2p/tan, h = -p/tan^2
        let th = 1.1f64;
        let p = Parabola::new(ParabolaKind::Eq22, zi, Vector2::zeros(), th, law()).unwrap();
        let pp = zi.y * zi.y / (4.0 * (zi.x - zi.y / th.tan()));
        let (k, h) = (-2.0 * pp / th.tan(), -pp / th.tan().powi(2));
        for t in [3.0, 10.0, 17.0, 25.0] {
            let (z, _) = p.eval(t);
            assert!(((z.y - k).powi(2) / (4.0 * pp) + h - z.x).abs() < 1e-12);
        }
        // straight line: theta^f = atan(2/3) makes p infinite in print, c = 0 here
        let th = (2.0f64).atan2(3.0);
        let p = Parabola::new(ParabolaKind::Eq24, zi, Vector2::zeros(), th, law()).unwrap();
        assert!(p.c.abs() < 1e-12);
        let (z, dz) = p.eval(12.0);
        assert!(z.iter().chain(dz.iter()).all(|v| v.is_finite()));
        assert!((z.y - z.x * 2.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn singular_forms_are_refused() {
        let zf = Vector2::zeros();
        assert!(Parabola::new(ParabolaKind::Eq24, Vector2::new(0.0, 2.0), zf, 0.3, law()).is_none());
        assert!(
            Parabola::new(ParabolaKind::Eq24, Vector2::new(1.0, 2.0), zf, std::f64::consts::FRAC_PI_2, law()).is_none()
        );
        assert!(Parabola::new(ParabolaKind::Eq22, Vector2::new(1.0, 0.0), zf, 0.3, law()).is_none());
        assert!(Parabola::new(ParabolaKind::Eq22, Vector2::new(1.0, 2.0), zf, std::f64::consts::PI, law()).is_none());
    }
}
