//! Algorithm 1 of the paper, generalised to every start and every theta^f in [0, 2pi).
//!
//! # Derivation
//! Write `w = z^i - z^f` (start relative to goal). Form (24) is a graph over z1 whose driving
//! coordinate runs monotonically from `w1` to 0, so the point arrives moving along
//! `-sign(w1) (1, tan th)`. The body heading at the goal is `theta^f` only if that arrival
//! direction is `theta^f` itself (forward, beta = 0) or `theta^f + pi` (backward, beta = pi):
//! **(24) forces forward iff `cos(th) * (-w1) > 0`**. Likewise **(22) forces forward iff
//! `sin(th) * (-w2) > 0`**. So for every start there are at most two candidates, each with its
//! direction fixed; (24) exists iff `w1 != 0` and `cos th != 0`, (22) iff `w2 != 0` and
//! `sin th != 0` (see `parabola.rs` for the regular form that removes the other singularities).
//!
//! Reading Algorithm 1 (first quadrant, `w1, w2 > 0`) against this:
//! - `0 <= th <= pi/2` (both candidates backward) and `pi < th <= 3pi/2` (both forward): it takes
//!   (24) iff `th < phi^i` (resp. `th - pi < phi^i`), i.e. iff `|tan th| < |w2 / w1|`. That is the
//!   candidate whose quadratic coefficient is >= 0, the one whose path stays monotone in both
//!   coordinates inside the box spanned by start and goal. `th = 0` (singular for (22)) gives (24).
//! - `pi/2 < th < pi` and `3pi/2 < th < 2pi` (the two candidates move in opposite directions):
//!   the printed `if ... then A; B; end if` lacks its `else`; read as `if c then A else B`, it
//!   takes (22) when the goal slope is steep (`|tan th| > 1`) and (24) when it is flat. At the
//!   boundaries the print gives (24) forward at 135 deg but (24) *backward* at 315 deg, which the
//!   text contradicts (Fig. 4: 315 deg is tracked forward). We resolve the tie `|tan th| = 1` in
//!   favour of the forward candidate, which keeps the printed 135 deg case and fixes 315 deg.
//! - `th = pi/2`, `pi`, `3pi/2`: one form is singular; the other one is taken, as printed.
//!
//! These rules use only `|tan th|`, `|w2/w1|` and the direction of motion, all invariant under
//! the reflections `z1 -> -z1`, `z2 -> -z2` that map the first quadrant onto the others (a
//! reflection maps the heading `th` to `pi - th` or `-th` and keeps forward forward). Applying
//! them unchanged in every quadrant is the "similar strategy for every quadrant" of Sec. IV.
//!
//! Because w depends on beta through (2) (the virtual point is ahead or behind), candidates are
//! built for each beta from its own `z^i`, and a candidate is kept only when the direction it
//! forces equals the beta it was built for. Where both betas offer the same form (a start within
//! l of an axis), the one needing the smaller initial rotation is kept.
//!
//! # On-axis starts
//! When neither form exists (start on the z1 axis with `th = +-pi/2`, on the z2 axis with
//! `th = 0, pi`, or the point exactly at the goal), the paper says the robot "should be moved
//! away from the initial condition to start inside a quadrant". We do exactly that inside the
//! same horizon: a straight leg moves the point by `delta = max(|w| / 2, 0.5 m)` along one of
//! the eight compass directions over the first part of tau (in proportion to the two legs'
//! lengths, within 15-40 % of tau), then the parabola chosen by the rules above runs from there
//! to the goal. Of the sixteen (direction, beta) combinations, those whose second leg exists and
//! forces the same beta are kept, and the one best aligned with the initial heading wins.

use super::line::Line;
use super::parabola::{Parabola, ParabolaKind, AXIS_EPS};
use super::time_law::CosineLaw;
use crate::robot::{virtual_point, Direction, Pose};
use nalgebra::Vector2;

/// A parabola from Algorithm 1 and the direction it is tracked in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Choice {
    pub parabola: Parabola,
    pub direction: Direction,
}

/// Result of the generalised Algorithm 1: one parabola, or an escape leg then a parabola.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperPlan {
    pub escape: Option<Line>,
    pub choice: Choice,
}

/// Cosine of the angle between the path's initial direction and the body axis theta + beta.
fn alignment(dir0: Vector2<f64>, heading: f64, dir: Direction) -> f64 {
    let a = heading + dir.beta();
    let n = dir0.norm();
    if n == 0.0 {
        return 0.0;
    }
    (dir0.x * a.cos() + dir0.y * a.sin()) / n
}

/// Initial direction of motion of a parabola (the driving coordinate decreases towards 0).
fn initial_direction(p: &Parabola) -> Vector2<f64> {
    let (wa, grad) = match p.kind {
        ParabolaKind::Eq24 => (p.w.x, p.slope + 2.0 * p.c * p.w.x),
        ParabolaKind::Eq22 => (p.w.y, p.slope + 2.0 * p.c * p.w.y),
    };
    let d = match p.kind {
        ParabolaKind::Eq24 => Vector2::new(1.0, grad),
        ParabolaKind::Eq22 => Vector2::new(grad, 1.0),
    };
    -wa.signum() * d
}

/// The selection rules above, applied to candidate start points per direction.
fn select(
    starts: &[(Direction, Vector2<f64>)],
    heading: f64,
    goal: Vector2<f64>,
    theta_f: f64,
    law: CosineLaw,
) -> Option<Choice> {
    let mut best: [Option<(Choice, f64)>; 2] = [None, None];
    for (slot, kind) in [ParabolaKind::Eq24, ParabolaKind::Eq22].into_iter().enumerate() {
        for &(dir, zi) in starts {
            let Some(p) = Parabola::new(kind, zi, goal, theta_f, law) else {
                continue;
            };
            if p.direction(theta_f) != dir {
                continue;
            }
            let score = alignment(initial_direction(&p), heading, dir);
            if best[slot].is_none_or(|(_, s)| score > s) {
                best[slot] = Some((Choice { parabola: p, direction: dir }, score));
            }
        }
    }
    match (best[0], best[1]) {
        (Some((c24, _)), Some((c22, _))) => {
            let (s, c) = theta_f.sin_cos();
            if c24.direction == c22.direction {
                // same direction: (24) iff |tan th| < |w2/w1| (Algorithm 1: th < phi^i)
                let w = c24.parabola.w;
                Some(if (s * w.x).abs() < (c * w.y).abs() { c24 } else { c22 })
            } else if (s.abs() - c.abs()).abs() <= AXIS_EPS {
                // tie |tan th| = 1: forward (keeps 135 deg as printed, fixes 315 deg per Fig. 4)
                Some(if c24.direction == Direction::Forward { c24 } else { c22 })
            } else if s.abs() > c.abs() {
                Some(c22) // steep goal slope: (22)
            } else {
                Some(c24) // flat goal slope: (24)
            }
        }
        (Some((c, _)), None) | (None, Some((c, _))) => Some(c),
        (None, None) => None,
    }
}

/// Generalised Algorithm 1 for the virtual point of `start` to reach `goal_point` with heading
/// `theta_f` at `tau`, with the axis escape for starts on an axis. None only if no escape works.
pub fn plan(start: &Pose, goal_point: Vector2<f64>, theta_f: f64, tau: f64, l: f64) -> Option<PaperPlan> {
    let law = CosineLaw { t0: 0.0, horizon: tau };
    let starts: Vec<_> = Direction::ALL.iter().map(|&d| (d, virtual_point(start, d, l))).collect();
    if let Some(choice) = select(&starts, start.theta, goal_point, theta_f, law) {
        return Some(PaperPlan { escape: None, choice });
    }
    let mut best: Option<(PaperPlan, f64)> = None;
    for &(dir, zi) in &starts {
        let w = zi - goal_point;
        let delta = (w.norm() / 2.0).max(0.5);
        for k in 0..8 {
            // the eight compass directions: off an axis, or from the goal into a quadrant
            let a = k as f64 * std::f64::consts::FRAC_PI_4;
            let n = Vector2::new(a.cos(), a.sin());
            let via = zi + delta * n;
            let leg2 = (via - goal_point).norm();
            let t1 = (tau * delta / (delta + leg2)).clamp(0.15 * tau, 0.4 * tau);
            let Some(choice) =
                select(&[(dir, via)], start.theta, goal_point, theta_f, CosineLaw { t0: t1, horizon: tau - t1 })
            else {
                continue;
            };
            let score = alignment(n, start.theta, dir);
            if best.as_ref().is_none_or(|(_, s)| score > *s) {
                let escape = Line { from: zi, to: via, law: CosineLaw { t0: 0.0, horizon: t1 } };
                best = Some((PaperPlan { escape: Some(escape), choice }, score));
            }
        }
    }
    best.map(|(p, _)| p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn choose(x: f64, y: f64, th_deg: f64, thf_deg: f64) -> (ParabolaKind, Direction, bool) {
        let p = plan(&Pose::new(x, y, th_deg.to_radians()), Vector2::zeros(), thf_deg.to_radians(), 30.0, 0.1).unwrap();
        (p.choice.parabola.kind, p.choice.direction, p.escape.is_some())
    }

    #[test]
    fn paper_stated_choices_hold() {
        use Direction::*;
        use ParabolaKind::*;
        // Fig. 4: start (3, 2, 180 deg)
        assert_eq!(choose(3.0, 2.0, 180.0, 0.0), (Eq24, Backward, false));
        assert_eq!(choose(3.0, 2.0, 180.0, 150.0).1, Forward);
        assert_eq!(choose(3.0, 2.0, 180.0, 220.0).1, Forward);
        assert_eq!(choose(3.0, 2.0, 180.0, 315.0), (Eq22, Forward, false));
        // Fig. 7: theta^f = 90 deg
        assert_eq!(choose(2.0, 3.0, 180.0, 90.0).1, Backward);
        assert_eq!(choose(-1.0, 4.0, 270.0, 90.0).1, Backward);
        assert_eq!(choose(-4.5, -3.0, 90.0, 90.0).1, Forward);
        assert_eq!(choose(2.5, -2.0, 90.0, 90.0).1, Forward);
    }

    #[test]
    fn printed_first_quadrant_branches() {
        use Direction::*;
        use ParabolaKind::*;
        // phi^i = atan(2/3) ~ 33.7 deg for the point (3, 2) (robot at (3.1, 2) facing 180 forward)
        assert_eq!(choose(3.1, 2.0, 180.0, 20.0), (Eq24, Backward, false)); // th < phi^i
        assert_eq!(choose(3.1, 2.0, 180.0, 60.0), (Eq22, Backward, false)); // th > phi^i
        assert_eq!(choose(3.1, 2.0, 180.0, 120.0), (Eq22, Backward, false)); // pi/2 < th < 3pi/4
        assert_eq!(choose(3.1, 2.0, 180.0, 160.0), (Eq24, Forward, false)); // 3pi/4 <= th <= pi
        assert_eq!(choose(3.1, 2.0, 180.0, 200.0), (Eq24, Forward, false)); // th - pi < phi^i
        assert_eq!(choose(3.1, 2.0, 180.0, 250.0), (Eq22, Forward, false)); // th - pi > phi^i
        assert_eq!(choose(3.1, 2.0, 180.0, 290.0), (Eq22, Forward, false)); // 3pi/2 < th < 7pi/4
        assert_eq!(choose(3.1, 2.0, 180.0, 340.0), (Eq24, Backward, false)); // th > 7pi/4
    }

    #[test]
    fn other_quadrants_mirror_the_first() {
        // reflecting z1 -> -z1 maps th -> pi - th and keeps the form and the direction
        for thf in (0..360).step_by(7) {
            let thf = thf as f64;
            let a = choose(3.0, 2.0, 180.0, thf);
            let b = choose(-3.0, 2.0, 0.0, 180.0 - thf);
            let c = choose(3.0, -2.0, 180.0, -thf);
            assert_eq!((a.0, a.1), (b.0, b.1), "z1 mirror at {thf}");
            assert_eq!((a.0, a.1), (c.0, c.1), "z2 mirror at {thf}");
        }
    }

    #[test]
    fn on_axis_starts_escape_and_never_fail() {
        for &(x, y) in &[(3.0, 0.0), (0.0, 3.0), (-2.0, 0.0), (0.0, -4.0), (0.0, 0.0)] {
            for k in 0..8 {
                let thf = k as f64 * PI / 4.0;
                for th0 in [0.0, PI / 2.0, PI, -PI / 2.0] {
                    // put the virtual point (not the centre) exactly on the axis
                    for dir in Direction::ALL {
                        let a = th0 + dir.beta();
                        let start = Pose::new(x - 0.1 * a.cos(), y - 0.1 * a.sin(), th0);
                        let p = plan(&start, Vector2::zeros(), thf, 30.0, 0.1)
                            .unwrap_or_else(|| panic!("no plan {x} {y} {thf} {th0} {dir:?}"));
                        for t in [0.0, 3.0, 7.5, 12.0, 29.0, 30.0] {
                            let (z, dz) = match p.escape {
                                Some(l) if t < l.law.horizon => l.eval(t),
                                _ => p.choice.parabola.eval(t),
                            };
                            assert!(z.iter().chain(dz.iter()).all(|v| v.is_finite()));
                        }
                        assert!(p.choice.parabola.eval(30.0).0.norm() < 1e-12);
                    }
                }
            }
        }
    }
}
