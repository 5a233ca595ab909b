//! The `centre` reference mode (beyond the paper): plan the path of the robot *centre* and feed
//! its heading forward into the virtual point's reference.
//!
//! The paper steers the virtual point along a parabola; under perfect tracking the body then lags
//! the path tangent by about asin(l * curvature), which sets the final heading error. Here the
//! centre follows a quintic Hermite curve `c(u)` from the start pose to the goal pose, with the
//! start and goal headings as end tangents and zero curvature at both ends, and the reference of
//! the virtual point is `z^d = c(u) + l (cos psi, sin psi)` with `psi` the tangent angle: exactly
//! the virtual point (2) of a unicycle that follows `c` with `theta + beta = psi`. The heading error
//! `e = theta + beta - psi` of the zero dynamics then obeys `de/ds = -sin(e)/l + ...`, stable
//! while the point leads (forward speed along the path), so the body arrives with the goal
//! heading. `u(t) = 1 - lambda(t)` is the paper's cosine time law.
//!
//! Both directions and a grid of end-tangent lengths are tried; candidates that break the speed
//! limits or cusp are dropped, and the cost prefers short paths with low curvature, weighted
//! towards the goal (`search.rs` defines the search, `exhaustive.rs` its brute-force reference).

mod approx;
mod choose;
pub mod exhaustive;
mod lanes;
mod search;
mod simd;

use super::time_law::CosineLaw;
use crate::robot::{Direction, Pose};
use lanes::Bound;
use nalgebra::Vector2;
use search::{best_few, rank, Figures, Grid, Search, FINE_CANDIDATES, GROUP, HEADS};

/// Limits the centre planner keeps the reference within (peak centre speed, peak turn rate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanLimits {
    pub v_max: f64,
    pub w_max: f64,
}

impl Default for PlanLimits {
    /// Headroom under 1 m/s and 3 rad/s for disturbance rejection and transients.
    fn default() -> Self {
        Self { v_max: 0.8, w_max: 2.0 }
    }
}

/// A quintic Hermite curve for the centre, in monomial form per coordinate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuinticPath {
    coef: [Vector2<f64>; 6],
    pub l: f64,
    pub law: CosineLaw,
}

impl QuinticPath {
    /// Curve from `p0` with tangent `v0` to `p1` with tangent `v1`, zero second derivative at both.
    pub fn new(p0: Vector2<f64>, v0: Vector2<f64>, p1: Vector2<f64>, v1: Vector2<f64>, l: f64, law: CosineLaw) -> Self {
        let d = p1 - p0;
        let coef = [
            p0,
            v0,
            Vector2::zeros(),
            10.0 * d - 6.0 * v0 - 4.0 * v1,
            -15.0 * d + 8.0 * v0 + 7.0 * v1,
            6.0 * d - 3.0 * v0 - 3.0 * v1,
        ];
        Self { coef, l, law }
    }

    /// The monomial coefficients c_0..c_5 of c(u) = sum c_i u^i.
    pub fn coefficients(&self) -> &[Vector2<f64>; 6] {
        &self.coef
    }

    /// c(u), c'(u), c''(u).
    pub fn at_u(&self, u: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        let c = &self.coef;
        let p = c[0] + u * (c[1] + u * (c[2] + u * (c[3] + u * (c[4] + u * c[5]))));
        let d1 = c[1] + u * (2.0 * c[2] + u * (3.0 * c[3] + u * (4.0 * c[4] + u * 5.0 * c[5])));
        let d2 = 2.0 * c[2] + u * (6.0 * c[3] + u * (12.0 * c[4] + u * 20.0 * c[5]));
        (p, d1, d2)
    }

    /// Path parameter u and du/dt at time t (cosine law of (22)/(24)).
    pub fn u_of_t(&self, t: f64) -> (f64, f64) {
        let (lam, dlam) = self.law.eval(t);
        (1.0 - lam, -dlam)
    }

    /// z^d(t) = c + l (cos psi, sin psi) and its time derivative (virtual point (2) of the
    /// unicycle that follows c).
    pub fn eval(&self, t: f64) -> (Vector2<f64>, Vector2<f64>) {
        let (u, du) = self.u_of_t(t);
        let (p, d1, d2) = self.at_u(u);
        let n2 = d1.norm_squared();
        let n = n2.sqrt();
        let tangent = d1 / n;
        let dpsi_du = (d1.x * d2.y - d1.y * d2.x) / n2;
        let normal = Vector2::new(-tangent.y, tangent.x);
        (p + self.l * tangent, du * (d1 + self.l * dpsi_du * normal)) // (2) with theta + beta = psi
    }
}

/// A turn on the spot before the path: the point's angle theta + beta runs from `from` to `to`
/// over [0, duration].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Turn {
    pub from: f64,
    pub to: f64,
    pub duration: f64,
}

/// Centre-mode plan: the chosen curve and direction (after an optional turn on the spot), or a
/// turn on the spot alone when the start position is the goal position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CentrePlan {
    Path { turn: Option<Turn>, path: QuinticPath, direction: Direction },
    Rotate { from: f64, to: f64 },
}

impl CentrePlan {
    /// The turn on the spot from the start heading to the goal heading, the short way round.
    fn rotate_to(start: &Pose, goal: &Pose) -> Self {
        CentrePlan::Rotate { from: start.theta, to: start.theta + crate::angle::wrap(goal.theta - start.theta) }
    }
}

/// The [`FINE_CANDIDATES`] lowest costs of feasible coarse candidates so far, ascending.
///
/// Why: a candidate whose partial cost already exceeds the last of them cannot make the fine
/// pass (feasible candidates rank first, and partial costs only grow), so the coarse pass stops
/// sampling it early. The candidates that do make it, and their order, are exactly those of an
/// exhaustive coarse pass, so plans are unchanged; only the work is less.
struct TopCosts {
    /// The costs, ascending; infinite past `len`.
    costs: [f64; FINE_CANDIDATES],
    len: usize,
}

impl Default for TopCosts {
    fn default() -> Self {
        Self { costs: [f64::INFINITY; FINE_CANDIDATES], len: 0 }
    }
}

impl TopCosts {
    /// `cost` into the list (the largest falls out when it is full).
    ///
    /// Without branches: with c the list (ascending, c[-1] = -inf), the new list is
    /// min(c[k], max(c[k - 1], cost)) at every k: c[k] below the insertion point, `cost` at
    /// it, c[k - 1] above. Why: the feasible looks' costs arrive in no useful order, and an
    /// insertion loop mispredicted on most of them (a fifth of the bookkeeping's time). The
    /// costs are never NaN (finite, or infinite at worst), so min and max are exact, and plain
    /// selects (`f64::min` and `max` would add the NaN cases' instructions).
    #[inline(always)]
    fn insert(&mut self, cost: f64) {
        let c = self.costs;
        let (min, max) = (|a: f64, b: f64| if a < b { a } else { b }, |a: f64, b: f64| if a > b { a } else { b });
        self.costs = std::array::from_fn(|k| {
            let below = if k == 0 { f64::NEG_INFINITY } else { c[k - 1] };
            min(c[k], max(below, cost))
        });
        self.len = (self.len + 1).min(FINE_CANDIDATES);
    }

    /// The partial-cost bound for a candidate whose turn costs `tc`: infinite until the list is
    /// full.
    fn bound(&self, tc: f64) -> f64 {
        if self.len < FINE_CANDIDATES {
            return f64::INFINITY;
        }
        margin(self.costs[FINE_CANDIDATES - 1], tc)
    }
}

/// `cost - tc` raised by a relative margin, so that rounding never prunes a candidate that ties.
fn margin(cost: f64, tc: f64) -> f64 {
    cost - tc + 1e-9 * (cost.abs() + tc.abs() + 1.0)
}

/// The caps on the excess of the fallback's rounds before the last (see [`pruned`]): with one
/// round capped at 0.5, the benchmark's plans take ~1 % fewer instructions than with none
/// (caps 1 and 3 about as many; 0.1, 1, 10 in three rounds 2 % more).
const EXCESS_CAPS: [f64; 1] = [0.5];

/// Order in which the coarse pass visits the (direction, initial tangent) groups: the initial
/// tangents that win most often first (the mirror of the goal tangent, the chord +-30 deg),
/// so that the bound tightens early. The order changes the work only, never the plan.
const HEAD_ORDER: [usize; HEADS] = [4, 2, 3, 0, 1];

/// Plans the centre from `start` to `goal` (pose of the centre, heading included) over `tau`.
///
/// Feasible candidates (within `limits`, no cusp) are ranked by cost (length, bending weighted
/// towards the goal, peak curvature near the goal, time spent turning); otherwise the least
/// infeasible wins. The choice is [`exhaustive::plan`]'s: a conservative f32 look at all
/// candidates decides most of it (`choose.rs`), exact assessments the rest.
pub fn plan(start: &Pose, goal: &Pose, tau: f64, l: f64, limits: &PlanLimits) -> CentrePlan {
    let Some(search) = Search::new(start, goal, tau, l) else {
        return CentrePlan::rotate_to(start, goal);
    };
    let i = choose::choose(&search, limits).unwrap_or_else(|| pruned(&search, limits));
    let c = search.candidate(i);
    CentrePlan::Path { turn: c.turn, path: c.path, direction: c.dir }
}

/// The exhaustive reference's choice by exact assessments alone, with candidates that can no
/// longer win dropped early: what the fast path falls back to where its f32 look cannot decide
/// (fewer than eight surely feasible candidates). The candidates are built as needed, not
/// collected first.
fn pruned(search: &Search, limits: &PlanLimits) -> usize {
    let reach = search.reach;
    // coarse pass over every candidate, then a fine pass over the most promising ones
    let mut figures = vec![Figures::LOST; search.len()];
    let mut terms = lanes::Terms::default();
    let mut top = TopCosts::default();
    let coarse = |i: usize, drop_infeasible: bool, excess: f64, top: &TopCosts, terms: &mut lanes::Terms| {
        let c = search.candidate(i);
        let bound = Bound { cost: top.bound(c.turn_cost), drop_infeasible, excess };
        let mut f = lanes::assess(&c.path, reach, limits, bound, Grid::coarse(), terms);
        f.cost += c.turn_cost;
        f
    };
    let groups = search.len() / GROUP;
    for g in HEAD_ORDER.into_iter().flat_map(|hi| (hi..groups).step_by(HEADS)) {
        for (i, fig) in figures.iter_mut().enumerate().skip(g * GROUP).take(GROUP) {
            *fig = coarse(i, true, f64::INFINITY, &top, &mut terms);
            if fig.feasible {
                top.insert(fig.cost);
            }
        }
    }
    if top.len < FINE_CANDIDATES {
        // too few feasible: the best few include infeasible ones, ranked by their excess, so
        // the dropped ones are assessed in full (no bound was ever finite, so every dropped one
        // broke a limit); but one whose excess surely passes that of `need` infeasible ones
        // assessed in full (`low`, the lowest excesses so far) ranks after at least eight
        // candidates and stays dropped
        let need = FINE_CANDIDATES - top.len;
        let mut low = TopCosts::default();
        let full = |f: &Figures| !f.feasible && *f != Figures::LOST;
        for f in figures.iter().filter(|f| full(f)) {
            low.insert(f.excess);
        }
        //
        // in rounds with a rising cap on the excess, so that the bound is tight from the start
        // (in index order it stayed loose until `need` had been assessed in full): each round
        // reassesses every candidate still dropped, with the cap or the bound if lower. A
        // candidate dropped in the last round surely passes the cap or the bound of its moment;
        // the rounds end only once the final bound is at most the cap (or the cap is infinite),
        // so every candidate left dropped surely passes the final bound
        for cap in EXCESS_CAPS.into_iter().chain([f64::INFINITY]) {
            for (i, fig) in figures.iter_mut().enumerate() {
                if *fig == Figures::LOST {
                    let bound = if low.len >= need { low.costs[need - 1] } else { f64::INFINITY };
                    *fig = coarse(i, false, bound.min(cap), &top, &mut terms);
                    if full(fig) {
                        low.insert(fig.excess);
                    }
                }
            }
            if low.len >= need && low.costs[need - 1] <= cap {
                break;
            }
        }
    }
    let mut best: Option<(usize, Figures)> = None;
    for i in best_few(&figures) {
        let c = search.candidate(i);
        let cost = match best {
            Some((_, b)) if b.feasible => margin(b.cost, c.turn_cost),
            _ => f64::INFINITY,
        };
        let bound = Bound { cost, drop_infeasible: false, excess: f64::INFINITY };
        let mut f = lanes::assess(&c.path, reach, limits, bound, Grid::fine(), &mut terms);
        f.cost += c.turn_cost;
        if best.as_ref().is_none_or(|(_, b)| rank(&f, b) == std::cmp::Ordering::Less) {
            best = Some((i, f));
        }
    }
    best.expect("the grid is not empty").0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quintic_meets_end_conditions() {
        let law = CosineLaw { t0: 0.0, horizon: 30.0 };
        let (p0, v0, p1, v1) =
            (Vector2::new(1.0, 2.0), Vector2::new(0.0, 3.0), Vector2::new(-1.0, 0.5), Vector2::new(2.0, -1.0));
        let q = QuinticPath::new(p0, v0, p1, v1, 0.1, law);
        let (a, da, dda) = q.at_u(0.0);
        let (b, db, ddb) = q.at_u(1.0);
        assert!((a - p0).norm() < 1e-12 && (da - v0).norm() < 1e-12 && dda.norm() < 1e-12);
        assert!((b - p1).norm() < 1e-12 && (db - v1).norm() < 1e-12 && ddb.norm() < 1e-12);
        let h = 1e-6;
        for k in 1..30 {
            let t = k as f64;
            let fd = (q.eval(t + h).0 - q.eval(t - h).0) / (2.0 * h);
            assert!((fd - q.eval(t).1).norm() < 1e-6);
        }
    }

    #[test]
    fn plan_starts_on_the_robots_own_virtual_point() {
        use crate::reference::{plan, ReferenceMode};
        for (th0, thf) in [(std::f64::consts::PI, 0.0), (0.0, 0.0), (1.0, 4.0)] {
            let start = Pose::new(3.0, 2.0, th0);
            let goal = Pose::new(0.0, 0.0, thf);
            let p = plan(&start, &goal, 30.0, 0.1, ReferenceMode::Centre, &PlanLimits::default()).unwrap();
            let z0 = crate::robot::virtual_point(&start, p.direction, 0.1);
            assert!((p.eval(0.0).0 - z0).norm() < 1e-12);
            assert!(p.eval(0.0).1.norm() < 1e-12, "starts at rest");
            let zf = crate::robot::virtual_point(&goal, p.direction, 0.1);
            assert!((p.eval(30.0).0 - zf).norm() < 1e-12);
            assert!((p.expected_final_centre() - goal.position()).norm() < 1e-12);
        }
    }
}
