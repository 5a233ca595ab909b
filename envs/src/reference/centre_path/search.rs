//! The centre planner's search, defined once: the candidate curves, the sample grids, how a
//! candidate's figures rank, and the reference assessment of one candidate. The planner
//! ([`super::plan`]) and its exhaustive reference ([`super::exhaustive`]) both build on it.

use super::{PlanLimits, QuinticPath, Turn};
use crate::reference::time_law::CosineLaw;
use crate::robot::{Direction, Pose};
use nalgebra::Vector2;
use std::cmp::Ordering;
use std::f64::consts::{FRAC_PI_6, PI};
use std::sync::OnceLock;

/// End-tangent lengths tried, as fractions of the reach (both ends, every pair).
pub(super) const GAINS: [f64; 6] = [0.2, 0.35, 0.55, 0.8, 1.1, 1.5];
/// Initial tangents tried per direction (see [`candidates`]).
pub(super) const HEADS: usize = 5;
/// Candidates per (direction, initial tangent): every pair of gains.
pub(super) const GROUP: usize = GAINS.len() * GAINS.len();

/// Samples per candidate in the coarse pass, and in the fine pass over the best few.
pub(super) const COARSE_SAMPLES: usize = 16;
pub(super) const FINE_SAMPLES: usize = 128;
pub(super) const FINE_CANDIDATES: usize = 8;

/// Smallest scale of the end tangents, m.
const MIN_REACH: f64 = 1.0;

/// Peak turn rate of a turn on the spot before the path, rad/s.
const TURN_RATE: f64 = 1.0;

/// One candidate: an optional turn on the spot, then a quintic for the centre, tracked in `dir`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Candidate {
    pub turn: Option<Turn>,
    pub path: QuinticPath,
    pub dir: Direction,
    /// Cost of the turn, in the units of path length (added to the path's cost).
    pub turn_cost: f64,
}

/// Groups of candidates: per (direction, initial tangent).
pub(super) const GROUPS: usize = 2 * HEADS;

/// One (direction, initial tangent) group of candidates: they share the turn, the time law and
/// the end directions; their end tangents are `ga * reach * e0` and `gb * reach * e1`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Group {
    pub turn: Option<Turn>,
    pub law: CosineLaw,
    pub dir: Direction,
    pub turn_cost: f64,
    pub e0: Vector2<f64>,
    pub e1: Vector2<f64>,
}

/// What every candidate of one problem is built from: the groups, in grid order, and the ends.
pub(super) struct Search {
    pub p0: Vector2<f64>,
    pub p1: Vector2<f64>,
    /// The scale of the end tangents.
    pub reach: f64,
    pub l: f64,
    pub groups: [Group; GROUPS],
}

impl Search {
    /// The search from `start` to `goal`; None when the start position is the goal position.
    ///
    /// Candidates: both directions; initial tangent either the current body axis (no turn) or,
    /// after a turn on the spot, the chord to the goal, the chord +-30 deg, or the mirror of the
    /// goal tangent about the chord (the most circle-like arc); end-tangent lengths on a grid.
    pub fn new(start: &Pose, goal: &Pose, tau: f64, l: f64) -> Option<Self> {
        let p0 = start.position();
        let p1 = goal.position();
        let chord = p1 - p0;
        let dist = chord.norm();
        if dist < 1e-6 {
            return None;
        }
        let chord_angle = chord.y.atan2(chord.x);
        // tangent lengths scale with the distance, but never below MIN_REACH: near the goal a
        // wider loop keeps the curvature, and so the heading lag, small
        let reach = dist.max(MIN_REACH);
        let mut groups = [None; GROUPS];
        for (di, dir) in Direction::ALL.into_iter().enumerate() {
            let axis0 = start.theta + dir.beta();
            let a1 = goal.theta + dir.beta();
            let mirror = 2.0 * chord_angle - a1;
            let heads: [f64; HEADS] = [axis0, chord_angle, chord_angle + FRAC_PI_6, chord_angle - FRAC_PI_6, mirror];
            for (hi, &a0) in heads.iter().enumerate() {
                let turn_angle = crate::angle::wrap(a0 - axis0);
                let turn = if hi == 0 || turn_angle.abs() < 1e-9 {
                    None
                } else {
                    let duration = (PI * turn_angle.abs() / (2.0 * TURN_RATE)).min(0.25 * tau);
                    Some(Turn { from: axis0, to: axis0 + turn_angle, duration })
                };
                let t0 = turn.map_or(0.0, |t| t.duration);
                let law = CosineLaw { t0, horizon: tau - t0 };
                let turn_cost = turn.map_or(0.0, |t| 2.0 * dist * t.duration / tau);
                let e0 = Vector2::new(a0.cos(), a0.sin());
                let e1 = Vector2::new(a1.cos(), a1.sin());
                groups[di * HEADS + hi] = Some(Group { turn, law, dir, turn_cost, e0, e1 });
            }
        }
        Some(Self { p0, p1, reach, l, groups: groups.map(|g| g.expect("every group is built")) })
    }

    /// The number of candidates.
    pub fn len(&self) -> usize {
        GROUPS * GROUP
    }

    /// The end tangents of candidate `i` (grid order: group, gain of the start tangent, gain of
    /// the goal tangent).
    pub fn tangents(&self, i: usize) -> (Vector2<f64>, Vector2<f64>) {
        let g = &self.groups[i / GROUP];
        let (ga, gb) = (GAINS[i % GROUP / GAINS.len()], GAINS[i % GAINS.len()]);
        (ga * self.reach * g.e0, gb * self.reach * g.e1)
    }

    /// Candidate `i`.
    pub fn candidate(&self, i: usize) -> Candidate {
        let g = &self.groups[i / GROUP];
        let (v0, v1) = self.tangents(i);
        let path = QuinticPath::new(self.p0, v0, self.p1, v1, self.l, g.law);
        Candidate { turn: g.turn, path, dir: g.dir, turn_cost: g.turn_cost }
    }
}

/// Every candidate from `start` to `goal` (see [`Search::new`]), in grid order (direction,
/// initial tangent, gain of the start tangent, gain of the goal tangent), which also breaks ties
/// between equal figures; and the scale of the tangents. None when the start position is the
/// goal position.
pub(super) fn candidates(start: &Pose, goal: &Pose, tau: f64, l: f64) -> Option<(Vec<Candidate>, f64)> {
    let s = Search::new(start, goal, tau, l)?;
    Some(((0..s.len()).map(|i| s.candidate(i)).collect(), s.reach))
}

/// Figures of one candidate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Figures {
    pub feasible: bool,
    pub excess: f64,
    pub cost: f64,
}

impl Figures {
    /// A candidate dropped because it can no longer win.
    pub const LOST: Self = Self { feasible: false, excess: f64::INFINITY, cost: f64::INFINITY };
}

/// Feasible before infeasible; then lower cost (feasible) or lower excess (infeasible).
pub(super) fn rank(a: &Figures, b: &Figures) -> Ordering {
    match (a.feasible, b.feasible) {
        (true, false) => Ordering::Less,
        (false, true) => Ordering::Greater,
        (true, true) => a.cost.total_cmp(&b.cost),
        (false, false) => a.excess.total_cmp(&b.excess).then(a.cost.total_cmp(&b.cost)),
    }
}

/// The [`FINE_CANDIDATES`] best of `figures` in rank order, ties by index (the order a stable
/// sort of the candidates would give).
pub(super) fn best_few(figures: &[Figures]) -> Vec<usize> {
    let before = |a: usize, b: usize| rank(&figures[a], &figures[b]).then(a.cmp(&b)) == Ordering::Less;
    let mut best: Vec<usize> = Vec::with_capacity(FINE_CANDIDATES + 1);
    for i in 0..figures.len() {
        if best.len() == FINE_CANDIDATES && !before(i, best[FINE_CANDIDATES - 1]) {
            continue;
        }
        let at = best.iter().position(|&b| before(i, b)).unwrap_or(best.len());
        best.insert(at, i);
        best.truncate(FINE_CANDIDATES);
    }
    best
}

/// Midpoint samples of the path parameter u in (0, 1), with what the assessment needs at each:
/// sqrt(u (1 - u)) (the shape of du/dt under the cosine law) and the bending weight.
pub(super) struct Grid {
    pub h: f64,
    pub u: Vec<f64>,
    pub root: Vec<f64>,
    /// 0.25 + u^2: bending counts more towards the goal.
    pub weight: Vec<f64>,
    /// Sums of u^2, u^3 and u^4 over the samples: with them the sum of c'(u) over the grid
    /// is a closed form in the coefficients (c'(u) = c_1 + 3 c_3 u^2 + 4 c_4 u^3 + 5 c_5 u^4).
    pub moments: [f64; 3],
}

impl Grid {
    fn new(samples: usize) -> Self {
        let h = 1.0 / samples as f64;
        let u: Vec<f64> = (0..samples).map(|k| (k as f64 + 0.5) * h).collect();
        let root = u.iter().map(|&u| (u * (1.0 - u)).sqrt()).collect();
        let weight = u.iter().map(|&u| 0.25 + u * u).collect();
        let moments = [2, 3, 4].map(|p| u.iter().map(|&u| u.powi(p)).sum());
        Self { h, u, root, weight, moments }
    }

    /// The coarse grid, built once per process.
    pub fn coarse() -> &'static Grid {
        static G: OnceLock<Grid> = OnceLock::new();
        G.get_or_init(|| Grid::new(COARSE_SAMPLES))
    }

    /// The fine grid, built once per process.
    pub fn fine() -> &'static Grid {
        static G: OnceLock<Grid> = OnceLock::new();
        G.get_or_init(|| Grid::new(FINE_SAMPLES))
    }
}

/// Samples a candidate's path on `grid`; du/dt follows from the cosine law analytically,
/// du/dt = (pi / T) sqrt(u (1 - u)), so limits are checked where they peak. This is the
/// definition of a candidate's figures: the planner computes the same expressions in the same
/// order (see `lanes.rs`), so both agree bit for bit.
///
/// Cost: length, plus bending weighted towards the goal, plus peak curvature near the goal (all
/// scaled by l and `scale`, the tangents' scale). Infeasible: a speed or turn-rate limit broken,
/// curvature over 0.5 / l, or a cusp (the tangent, and so the heading, undefined).
pub(super) fn assess(path: &QuinticPath, scale: f64, limits: &PlanLimits, grid: &Grid) -> Figures {
    let horizon = path.law.horizon;
    let (mut length, mut bend, mut excess) = (0.0, 0.0, 0.0);
    let mut min_speed_u = f64::INFINITY;
    let mut peak_goal_curv: f64 = 0.0;
    let h = grid.h;
    for k in 0..grid.u.len() {
        let (u, root) = (grid.u[k], grid.root[k]);
        let (_, d1, d2) = path.at_u(u);
        let s = d1.norm();
        min_speed_u = min_speed_u.min(s);
        let kappa = (d1.x * d2.y - d1.y * d2.x) / (s * s * s).max(1e-300);
        let du = PI / horizon * root;
        length += s * h;
        bend += kappa * kappa * s * h * grid.weight[k];
        if u > 0.8 {
            peak_goal_curv = peak_goal_curv.max(kappa.abs());
        }
        let v = s * du;
        let w = (kappa * v).abs();
        if v > limits.v_max || w > limits.w_max {
            excess += (v - limits.v_max).max(0.0) / limits.v_max + (w - limits.w_max).max(0.0) / limits.w_max;
        }
        excess += (path.l * kappa.abs() - 0.5).max(0.0);
    }
    if min_speed_u.is_nan() || min_speed_u <= 2e-2 * scale || !excess.is_finite() {
        excess = f64::INFINITY; // a cusp: the tangent, and so the heading, is undefined
    }
    let cost = length + path.l * scale * bend + 2.0 * scale * path.l * peak_goal_curv;
    Figures { feasible: excess == 0.0, excess, cost }
}
