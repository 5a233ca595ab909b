//! [`search::assess`](super::search::assess) with early exits: the planner's inner loop.
//!
//! Why: planning assesses hundreds of candidates on 16 or 128 samples each, and most of them
//! cannot win. Here the samples are taken goal end first, where the cost grows fastest (bending
//! is weighted towards the goal, and the peak curvature counts there alone), [`LANES`] at a time
//! with the same instructions on every lane (vector code). After each group a lower bound on the
//! final cost, the terms so far plus the chord of the samples still to come, is checked against
//! the cost to beat; most losers stop after one or two groups.
//!
//! Exactness: every lane computes exactly the expressions of `assess` (no fused multiply-adds,
//! which would round differently), the terms are stored, and a candidate that runs to the end
//! sums them in sample order, as `assess` does: its figures equal `assess`'s bit for bit.

use super::search::{Figures, Grid};
use super::simd::{or, F4, LANES};
use super::{PlanLimits, QuinticPath};
use std::f64::consts::PI;

/// Largest grid [`assess`] takes.
const MAX_SAMPLES: usize = super::search::FINE_SAMPLES;

/// c'(u) and c''(u) of one candidate, in the Horner form of `QuinticPath::at_u`, with the
/// factors it multiplies the coefficients by folded in (the same products), per axis.
struct Derivatives {
    /// c_1, 3 c_3, 4 c_4, 6 c_3, 12 c_4, c_5; 2 c_2 is 0 (zero curvature at the start).
    c1: [f64; 2],
    c3x3: [f64; 2],
    c4x4: [f64; 2],
    c3x6: [f64; 2],
    c4x12: [f64; 2],
    c5: [f64; 2],
}

impl Derivatives {
    fn new(path: &QuinticPath) -> Self {
        let c = path.coefficients();
        Self {
            c1: [c[1].x, c[1].y],
            c3x3: [3.0 * c[3].x, 3.0 * c[3].y],
            c4x4: [4.0 * c[4].x, 4.0 * c[4].y],
            c3x6: [6.0 * c[3].x, 6.0 * c[3].y],
            c4x12: [12.0 * c[4].x, 12.0 * c[4].y],
            c5: [c[5].x, c[5].y],
        }
    }

    /// The sum of c'(u) over `grid`'s samples, in closed form.
    fn sum_over(&self, grid: &Grid) -> [f64; 2] {
        let n = grid.u.len() as f64;
        let [m2, m3, m4] = grid.moments;
        // c'(u) = c_1 + 3 c_3 u^2 + 4 c_4 u^3 + 5 c_5 u^4
        std::array::from_fn(|a| n * self.c1[a] + self.c3x3[a] * m2 + self.c4x4[a] * m3 + 5.0 * self.c5[a] * m4)
    }

    /// c'(u) and c''(u) per lane: `at_u`'s Horner steps.
    #[inline(always)]
    fn at(&self, u: F4) -> ([F4; 2], [F4; 2]) {
        let (u5, u20) = (u * F4::splat(5.0), u * F4::splat(20.0));
        let s = F4::splat;
        let zero = s(0.0);
        let d1 =
            |a: usize| s(self.c1[a]) + u * (zero + u * (s(self.c3x3[a]) + u * (s(self.c4x4[a]) + u5 * s(self.c5[a]))));
        let d2 = |a: usize| zero + u * (s(self.c3x6[a]) + u * (s(self.c4x12[a]) + u20 * s(self.c5[a])));
        ([d1(0), d1(1)], [d2(0), d2(1)])
    }
}

/// When a candidate may stop early: past `cost` (the cost to beat less the turn's, infinite
/// while no feasible rival is known), and on breaking a limit if `drop_infeasible` (the caller
/// then reassesses the dropped ones should too few turn out feasible).
#[derive(Debug, Clone, Copy)]
pub(super) struct Bound {
    pub cost: f64,
    pub drop_infeasible: bool,
    /// Past this excess (infinite: never) the candidate is lost too: where enough rivals are
    /// known with less excess, it cannot make the best few.
    pub excess: f64,
}

/// The terms `assess` sums, per sample, [`LANES`] at a time: reused from candidate to
/// candidate (each assessment writes every slot it reads).
pub(super) struct Terms {
    length: Vec<F4>,
    bend: Vec<F4>,
    /// The speed and turn-rate excess where a limit is broken, else 0 (adding 0 changes
    /// nothing, as `assess` adding nothing).
    over: Vec<F4>,
    curvature: Vec<F4>,
}

impl Default for Terms {
    fn default() -> Self {
        let chunks = vec![F4::splat(0.0); MAX_SAMPLES / LANES];
        Self { length: chunks.clone(), bend: chunks.clone(), over: chunks.clone(), curvature: chunks }
    }
}

/// The figures of `path` on `grid`, as `assess` gives them; but a candidate that can no longer
/// win by `bound` comes back [`Figures::LOST`]: one whose final cost is sure to pass the bound's
/// cost, or that breaks a limit while that cost is finite (a feasible rival with it is known) or
/// with `drop_infeasible`.
pub(super) fn assess(
    path: &QuinticPath,
    scale: f64,
    limits: &PlanLimits,
    bound: Bound,
    grid: &Grid,
    t: &mut Terms,
) -> Figures {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") && !portable_only() {
        // SAFETY: the CPU has AVX2, checked just above.
        return unsafe { assess_avx2(path, scale, limits, bound, grid, t) };
    }
    assess_lanes(path, scale, limits, bound, grid, t)
}

/// [`assess`] in 4-wide vector instructions. AVX2 has the same IEEE operations, one rounding
/// each (no fused multiply-add is enabled), so the results are the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn assess_avx2(
    path: &QuinticPath,
    scale: f64,
    limits: &PlanLimits,
    bound: Bound,
    grid: &Grid,
    t: &mut Terms,
) -> Figures {
    assess_lanes(path, scale, limits, bound, grid, t)
}

/// Tests set it to run the portable code even where the CPU has AVX2 (both must agree).
#[cfg(test)]
pub(super) static PORTABLE_ONLY: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

#[cfg(test)]
pub(super) fn portable_only() -> bool {
    PORTABLE_ONLY.load(std::sync::atomic::Ordering::Relaxed)
}

#[cfg(not(test))]
#[inline(always)]
pub(super) fn portable_only() -> bool {
    false
}

#[inline(always)]
fn assess_lanes(
    path: &QuinticPath,
    scale: f64,
    limits: &PlanLimits,
    bound: Bound,
    grid: &Grid,
    t: &mut Terms,
) -> Figures {
    let n = grid.u.len();
    assert!(n.is_multiple_of(LANES) && n <= MAX_SAMPLES, "grid of {n} samples");
    let p = Derivatives::new(path);
    let Bound { cost: bound, drop_infeasible, excess: excess_bound } = bound;
    // the excess so far, summed in another order than `assess`'s: within 1e-13 of its part of
    // the final sum (at most 256 non-negative terms), far inside the margin
    let excess_cut = excess_bound + 1e-9 * (excess_bound.abs() + 1.0);
    let mut excess_so_far = 0.0;
    let pruning = bound.is_finite();
    let (h, l) = (grid.h, path.l);
    let splat = F4::splat;
    let zero = splat(0.0);
    let rate = splat(PI / path.law.horizon); // du/dt = pi / T sqrt(u (1 - u)), cosine law of (22)/(24)
    let (v_max, w_max) = (splat(limits.v_max), splat(limits.w_max));
    let (mut min_speed, mut peak) = (splat(f64::INFINITY), zero);
    // for the bound: the terms so far, and the sum of c'(u) over the samples still to come
    let (mut partial, mut done) = (zero, [zero; 2]);
    let mut any_excess = false;
    let total = if pruning { p.sum_over(grid) } else { [0.0; 2] };
    for c in (0..n / LANES).rev() {
        let at = |v: &[f64]| F4(v[c * LANES..(c + 1) * LANES].try_into().expect("LANES samples"));
        let u = at(&grid.u);
        let (d1, d2) = p.at(u);
        let s = (zero + (d1[0] * d1[0] + d1[1] * d1[1])).sqrt(); // nalgebra's norm
        let kappa = (d1[0] * d2[1] - d1[1] * d2[0]) / (s * s * s).max(splat(1e-300));
        let v = s * (rate * at(&grid.root));
        let w = (kappa * v).abs();
        let length = s * splat(h);
        let bend = kappa * kappa * s * splat(h) * at(&grid.weight);
        let broken = or(v.gt(v_max), w.gt(w_max));
        // rare: divide only then
        let over = if broken.iter().any(|&b| b) {
            F4::select(broken, (v - v_max).max(zero) / v_max + (w - w_max).max(zero) / w_max, zero)
        } else {
            zero
        };
        let curvature = (splat(l) * kappa.abs() - splat(0.5)).max(zero);
        (t.length[c], t.bend[c], t.over[c], t.curvature[c]) = (length, bend, over, curvature);
        min_speed = min_speed.min(s);
        peak = peak.max(F4::select(u.gt(splat(0.8)), kappa.abs(), zero));
        let infeasible = or(over.gt(zero), curvature.gt(zero)).iter().any(|&b| b);
        any_excess |= infeasible;
        // with a finite bound a feasible rival exists, so breaking a limit loses
        if infeasible && (pruning || drop_infeasible) {
            return Figures::LOST;
        }
        if infeasible && excess_cut.is_finite() {
            excess_so_far += (over + curvature).sum();
            if excess_so_far > excess_cut {
                return Figures::LOST;
            }
        }
        if pruning {
            partial = partial + (length + splat(l * scale) * bend);
            done = [done[0] + d1[0], done[1] + d1[1]];
            // |c'| summed over the samples to come is at least the norm of their sum
            let rest = [total[0] - done[0].sum(), total[1] - done[1].sum()];
            let to_come = if c == 0 { 0.0 } else { (rest[0] * rest[0] + rest[1] * rest[1]).sqrt() * h };
            let peak_now = peak.0.iter().fold(0.0f64, |m, &x| m.max(x));
            if partial.sum() + 2.0 * scale * l * peak_now + to_come > bound {
                return Figures::LOST;
            }
        }
    }
    let (mut length, mut bend, mut excess) = (0.0, 0.0, 0.0);
    for c in 0..n / LANES {
        for j in 0..LANES {
            length += t.length[c].0[j];
            bend += t.bend[c].0[j];
        }
    }
    if any_excess {
        for c in 0..n / LANES {
            for j in 0..LANES {
                excess += t.over[c].0[j];
                excess += t.curvature[c].0[j];
            }
        }
    } // else every term is +0, and so is their sum
    let min_speed = min_speed.0.iter().fold(f64::INFINITY, |m, &x| m.min(x));
    let peak = peak.0.iter().fold(0.0f64, |m, &x| m.max(x));
    if min_speed.is_nan() || min_speed <= 2e-2 * scale || !excess.is_finite() {
        excess = f64::INFINITY; // a cusp, as in `assess`
    }
    let cost = length + l * scale * bend + 2.0 * scale * l * peak;
    Figures { feasible: excess == 0.0, excess, cost }
}
