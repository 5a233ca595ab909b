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
//! towards the goal.

use super::time_law::CosineLaw;
use crate::robot::{Direction, Pose};
use nalgebra::Vector2;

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

/// Figures of one candidate.
#[derive(Debug, Clone, Copy)]
struct Figures {
    feasible: bool,
    excess: f64,
    cost: f64,
}

/// Midpoint samples of the path parameter u in (0, 1) and sqrt(u (1 - u)) at each (the shape of
/// du/dt under the cosine law), computed once per plan instead of once per candidate.
struct Grid {
    h: f64,
    u: Vec<f64>,
    root: Vec<f64>,
    /// Sample indices [`assess`] checks the limits at first.
    probes: [usize; 3],
}

impl Grid {
    fn new(samples: usize) -> Self {
        let h = 1.0 / samples as f64;
        let u: Vec<f64> = (0..samples).map(|k| (k as f64 + 0.5) * h).collect();
        let root = u.iter().map(|&u| (u * (1.0 - u)).sqrt()).collect();
        Self { h, u, root, probes: [samples / 2, samples / 4, 3 * samples / 4] }
    }
}

/// True when the reference at `u` (with `root` = sqrt(u (1 - u))) breaks a limit [`assess`]
/// checks: the same expressions, so it agrees with [`assess`] sample by sample.
fn breaks_limits(path: &QuinticPath, u: f64, root: f64, limits: &PlanLimits) -> bool {
    let (_, d1, d2) = path.at_u(u);
    let s = d1.norm();
    let kappa = (d1.x * d2.y - d1.y * d2.x) / (s * s * s).max(1e-300);
    let v = s * (std::f64::consts::PI / path.law.horizon * root);
    let w = (kappa * v).abs();
    v > limits.v_max || w > limits.w_max || path.l * kappa.abs() > 0.5
}

/// Samples a candidate on a grid of the path parameter u; du/dt follows from the cosine law
/// analytically, du/dt = (pi / T) sqrt(u (1 - u)), so limits are checked where they peak.
///
/// `bound` is the cost to beat, finite only once a feasible rival is known: sampling stops as
/// soon as this one's partial cost (which only grows) exceeds it, or it breaks a limit, since it
/// can then no longer win (it comes back as infeasible with infinite cost).
fn assess(path: &QuinticPath, scale: f64, limits: &PlanLimits, bound: f64, grid: &Grid) -> Figures {
    let horizon = path.law.horizon;
    let (mut length, mut bend, mut excess) = (0.0, 0.0, 0.0);
    let mut min_speed_u = f64::INFINITY;
    let mut peak_goal_curv: f64 = 0.0;
    let h = grid.h;
    // limits tend to break mid-path, where du/dt peaks: probe there first, so most losing
    // candidates cost a few samples instead of the whole grid
    if bound.is_finite() && grid.probes.iter().any(|&k| breaks_limits(path, grid.u[k], grid.root[k], limits)) {
        return Figures { feasible: false, excess: f64::INFINITY, cost: f64::INFINITY };
    }
    for (&u, &root) in grid.u.iter().zip(&grid.root) {
        let (_, d1, d2) = path.at_u(u);
        let s = d1.norm();
        min_speed_u = min_speed_u.min(s);
        let kappa = (d1.x * d2.y - d1.y * d2.x) / (s * s * s).max(1e-300);
        let du = std::f64::consts::PI / horizon * root;
        length += s * h;
        bend += kappa * kappa * s * h * (0.25 + u * u);
        if u > 0.8 {
            peak_goal_curv = peak_goal_curv.max(kappa.abs());
        }
        let v = s * du;
        let w = (kappa * v).abs();
        // only a broken limit adds (and divides): adding the zero terms would change nothing
        if v > limits.v_max || w > limits.w_max {
            excess += (v - limits.v_max).max(0.0) / limits.v_max + (w - limits.w_max).max(0.0) / limits.w_max;
        }
        excess += (path.l * kappa.abs() - 0.5).max(0.0);
        // with a finite bound a feasible rival exists, so breaking a limit loses as surely
        if bound.is_finite() && (excess > 0.0 || length + path.l * scale * bend > bound) {
            return Figures { feasible: false, excess: f64::INFINITY, cost: f64::INFINITY };
        }
    }
    if min_speed_u.is_nan() || min_speed_u <= 2e-2 * scale || !excess.is_finite() {
        excess = f64::INFINITY; // a cusp: the tangent, and so the heading, is undefined
    }
    let cost = length + path.l * scale * bend + 2.0 * scale * path.l * peak_goal_curv;
    Figures { feasible: excess == 0.0, excess, cost }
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

/// Samples per candidate in the coarse pass, and in the fine pass over the best few.
const COARSE_SAMPLES: usize = 16;
const FINE_SAMPLES: usize = 128;
const FINE_CANDIDATES: usize = 8;

/// Feasible before infeasible; then lower cost (feasible) or lower excess (infeasible).
fn rank(a: &Figures, b: &Figures) -> std::cmp::Ordering {
    match (a.feasible, b.feasible) {
        (true, false) => std::cmp::Ordering::Less,
        (false, true) => std::cmp::Ordering::Greater,
        (true, true) => a.cost.total_cmp(&b.cost),
        (false, false) => a.excess.total_cmp(&b.excess).then(a.cost.total_cmp(&b.cost)),
    }
}

/// The [`FINE_CANDIDATES`] lowest costs of feasible coarse candidates so far, ascending.
///
/// Why: a candidate whose partial cost already exceeds the last of them cannot make the fine
/// pass (feasible candidates rank first, and partial costs only grow), so the coarse pass stops
/// sampling it early. The candidates that do make it, and their order, are exactly those of an
/// exhaustive coarse pass, so plans are unchanged; only the work is less.
#[derive(Default)]
struct TopCosts {
    costs: [f64; FINE_CANDIDATES],
    len: usize,
}

impl TopCosts {
    fn insert(&mut self, cost: f64) {
        let n = self.len;
        if n == FINE_CANDIDATES && cost >= self.costs[n - 1] {
            return;
        }
        let mut i = n.min(FINE_CANDIDATES - 1);
        while i > 0 && self.costs[i - 1] > cost {
            self.costs[i] = self.costs[i - 1];
            i -= 1;
        }
        self.costs[i] = cost;
        self.len = (n + 1).min(FINE_CANDIDATES);
    }

    /// The partial-cost bound for a candidate whose turn costs `tc`: infinite until the list is
    /// full; a relative margin keeps rounding from pruning a candidate that ties the last one.
    fn bound(&self, tc: f64) -> f64 {
        if self.len < FINE_CANDIDATES {
            return f64::INFINITY;
        }
        let last = self.costs[FINE_CANDIDATES - 1];
        last - tc + 1e-9 * (last.abs() + tc.abs() + 1.0)
    }
}

/// Cost of turning on the spot first, in the units of path length.
fn turn_cost(turn: Option<Turn>, dist: f64, tau: f64) -> f64 {
    turn.map_or(0.0, |t| 2.0 * dist * t.duration / tau)
}

/// Smallest scale of the end tangents, m.
const MIN_REACH: f64 = 1.0;

/// Peak turn rate of a turn on the spot before the path, rad/s.
const TURN_RATE: f64 = 1.0;

/// Plans the centre from `start` to `goal` (pose of the centre, heading included) over `tau`.
///
/// Candidates: both directions; initial tangent either the current body axis (no turn) or, after
/// a turn on the spot, the chord to the goal, the chord +-30 deg, or the mirror of the goal
/// tangent about the chord (the most circle-like arc); end-tangent lengths on a grid. Feasible
/// candidates (within `limits`, no cusp) are ranked by cost (length, bending weighted towards the
/// goal, peak curvature near the goal, time spent turning); otherwise the least infeasible wins.
pub fn plan(start: &Pose, goal: &Pose, tau: f64, l: f64, limits: &PlanLimits) -> CentrePlan {
    let p0 = start.position();
    let p1 = goal.position();
    let chord = p1 - p0;
    let dist = chord.norm();
    if dist < 1e-6 {
        return CentrePlan::Rotate {
            from: start.theta,
            to: start.theta + crate::angle::wrap(goal.theta - start.theta),
        };
    }
    let chord_angle = chord.y.atan2(chord.x);
    // tangent lengths scale with the distance, but never below MIN_REACH: near the goal a
    // wider loop keeps the curvature, and so the heading lag, small
    let reach = dist.max(MIN_REACH);
    const GAINS: [f64; 6] = [0.2, 0.35, 0.55, 0.8, 1.1, 1.5];
    // coarse pass over every candidate, then a fine pass over the most promising ones
    let (coarse_grid, fine_grid) = (Grid::new(COARSE_SAMPLES), Grid::new(FINE_SAMPLES));
    let mut coarse: Vec<(Option<Turn>, QuinticPath, Direction)> = Vec::with_capacity(2 * 5 * GAINS.len() * GAINS.len());
    let mut heads_of: Vec<usize> = Vec::with_capacity(coarse.capacity());
    let mut top = TopCosts::default();
    for dir in Direction::ALL {
        let axis0 = start.theta + dir.beta();
        let a1 = goal.theta + dir.beta();
        let mirror = 2.0 * chord_angle - a1;
        let heads = [
            axis0,
            chord_angle,
            chord_angle + std::f64::consts::FRAC_PI_6,
            chord_angle - std::f64::consts::FRAC_PI_6,
            mirror,
        ];
        for (hi, &a0) in heads.iter().enumerate() {
            let turn_angle = crate::angle::wrap(a0 - axis0);
            let turn = if hi == 0 || turn_angle.abs() < 1e-9 {
                None
            } else {
                let duration = (std::f64::consts::PI * turn_angle.abs() / (2.0 * TURN_RATE)).min(0.25 * tau);
                Some(Turn { from: axis0, to: axis0 + turn_angle, duration })
            };
            let t0 = turn.map_or(0.0, |t| t.duration);
            let law = CosineLaw { t0, horizon: tau - t0 };
            let e0 = Vector2::new(a0.cos(), a0.sin());
            let e1 = Vector2::new(a1.cos(), a1.sin());
            for ga in GAINS {
                for gb in GAINS {
                    let path = QuinticPath::new(p0, ga * reach * e0, p1, gb * reach * e1, l, law);
                    coarse.push((turn, path, dir));
                    heads_of.push(hi);
                }
            }
        }
    }
    // Assessed heading towards the goal first, so the bound tightens early; stored in grid order.
    let mut figures = vec![Figures { feasible: false, excess: f64::INFINITY, cost: f64::INFINITY }; coarse.len()];
    for hi in [1, 4, 2, 3, 0] {
        for (i, (turn, path, _)) in coarse.iter().enumerate() {
            if heads_of[i] != hi {
                continue;
            }
            let tc = turn_cost(*turn, dist, tau);
            let mut f = assess(path, reach, limits, top.bound(tc), &coarse_grid);
            f.cost += tc;
            if f.feasible {
                top.insert(f.cost);
            }
            figures[i] = f;
        }
    }
    // the best few in the order a stable sort of the candidates would give (ties by index)
    let mut order: Vec<usize> = (0..coarse.len()).collect();
    let by_rank = |a: &usize, b: &usize| rank(&figures[*a], &figures[*b]).then(a.cmp(b));
    if order.len() > FINE_CANDIDATES {
        order.select_nth_unstable_by(FINE_CANDIDATES - 1, by_rank);
        order.truncate(FINE_CANDIDATES);
    }
    order.sort_unstable_by(by_rank);
    let mut best: Option<(Option<Turn>, QuinticPath, Direction, Figures)> = None;
    for &i in order.iter().take(FINE_CANDIDATES) {
        let (turn, path, dir) = coarse[i];
        let tc = turn_cost(turn, dist, tau);
        let bound = match &best {
            Some((_, _, _, b)) if b.feasible => b.cost - tc,
            _ => f64::INFINITY,
        };
        let mut f = assess(&path, reach, limits, bound, &fine_grid);
        f.cost += tc;
        if best.as_ref().is_none_or(|b| rank(&f, &b.3) == std::cmp::Ordering::Less) {
            best = Some((turn, path, dir, f));
        }
    }
    let (turn, path, direction, _) = best.expect("the grid is not empty");
    CentrePlan::Path { turn, path, direction }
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
