//! [`search::assess`](super::search::assess) with early exits, for many candidates at once: the
//! planner's inner loop.
//!
//! Why: planning assesses hundreds of candidates on 16 or 128 samples each, and most of them
//! cannot win. Here the samples of a candidate are taken goal end first, where the cost grows
//! fastest (bending is weighted towards the goal, and the peak curvature counts there alone),
//! a few at a time; after each group a lower bound on its final cost (the terms so far plus
//! the chord of the samples still to come) is checked against the cost to beat, and most losers
//! stop after one or two groups. Several candidates run side by side, so one round computes
//! 16 independent samples with the same instructions (vector code, and no waiting
//! on one long chain of square roots and divisions); a slot whose candidate is done takes the
//! next one.
//!
//! Exactness: every lane computes exactly the expressions of `assess` (no fused multiply-adds,
//! which would round differently), the terms are stored, and a candidate that runs to the end
//! sums them in sample order, as `assess` does: its figures equal `assess`'s bit for bit.

use super::search::{Figures, Grid, FINE_SAMPLES};
use super::{PlanLimits, QuinticPath};
use std::f64::consts::PI;

/// Lanes per round: `slots * lanes`, the candidates side by side times the samples of each.
const W: usize = 16;

/// Where candidates come from and their results go.
pub(super) trait Sink {
    /// The cost to beat for candidate `id`, less its turn's cost (infinite: none yet). Asked
    /// again every round, so it may tighten while the candidate runs.
    fn bound(&self, id: usize) -> f64;
    /// The figures of candidate `id` (less its turn's cost), or [`Figures::LOST`] when it was
    /// dropped: it broke a limit (while a bound was finite, or with `drop_infeasible`) or passed
    /// its bound.
    fn done(&mut self, id: usize, figures: Figures);
}

/// A candidate in a slot.
#[derive(Clone, Copy)]
struct Job {
    id: usize,
    /// Groups of samples still to compute; the next is `chunks - 1`.
    chunks: usize,
    /// For the bound: the terms so far, and the sum of c'(u) over the samples still to come.
    partial: f64,
    rest: [f64; 2],
    min_speed: f64,
    peak: f64,
    /// Some excess term so far is not 0.
    excess: bool,
}

/// c'(u) and c''(u) of each lane's candidate, in the Horner form of `QuinticPath::at_u` with
/// the factors it multiplies the coefficients by folded in (the same products), per axis: c_1,
/// 3 c_3, 4 c_4, 6 c_3, 12 c_4, c_5 (2 c_2 is 0: zero curvature at the start).
struct Coefficients {
    c1: [[f64; W]; 2],
    c3x3: [[f64; W]; 2],
    c4x4: [[f64; W]; 2],
    c3x6: [[f64; W]; 2],
    c4x12: [[f64; W]; 2],
    c5: [[f64; W]; 2],
    /// pi / T of the cosine law (du/dt = pi / T sqrt(u (1 - u))).
    rate: [f64; W],
}

/// What one round computes per lane.
struct Round {
    u: [f64; W],
    root: [f64; W],
    weight: [f64; W],
    speed: [f64; W],
    v: [f64; W],
    w: [f64; W],
    /// `assess`'s length, bending and curvature-excess terms.
    length: [f64; W],
    bend: [f64; W],
    curvature: [f64; W],
    /// A speed or turn-rate limit is broken.
    broken: [bool; W],
    /// |curvature| where it counts for the peak (u > 0.8), else 0.
    peak: [f64; W],
    /// The terms' share of the bound.
    partial: [f64; W],
    d1: [[f64; W]; 2],
}

/// The terms `assess` sums, per sample of the grid (one per slot).
struct Terms {
    length: Vec<f64>,
    bend: Vec<f64>,
    /// The speed and turn-rate excess where a limit is broken, else 0 (adding 0 changes
    /// nothing, as `assess` adding nothing).
    over: Vec<f64>,
    curvature: Vec<f64>,
}

/// Assesses candidates several at a time on one grid.
pub(super) struct Engine<const LANES: usize> {
    grid: &'static Grid,
    scale: f64,
    l: f64,
    limits: PlanLimits,
    coef: Coefficients,
    round: Round,
    jobs: [Option<Job>; W],
    terms: Vec<Terms>,
    /// Drop a candidate that breaks a limit even without a bound (the caller reassesses the
    /// dropped ones if fewer than enough turn out feasible).
    pub drop_infeasible: bool,
}

impl<const LANES: usize> Engine<LANES> {
    /// Candidates side by side.
    const SLOTS: usize = W / LANES;

    /// An engine for candidates with virtual-point offset `l` and tangent scale `scale`, taking
    /// `LANES` samples of each per round (a divisor of 16 and of the grid's sample count).
    pub fn new(grid: &'static Grid, scale: f64, l: f64, limits: PlanLimits) -> Box<Self> {
        let n = grid.u.len();
        assert!(W.is_multiple_of(LANES) && n.is_multiple_of(LANES) && n <= FINE_SAMPLES, "{LANES} lanes, {n} samples");
        let zero = [0.0; W];
        let terms = || Terms { length: vec![0.0; n], bend: vec![0.0; n], over: vec![0.0; n], curvature: vec![0.0; n] };
        Box::new(Self {
            grid,
            scale,
            l,
            limits,
            coef: Coefficients {
                c1: [zero; 2],
                c3x3: [zero; 2],
                c4x4: [zero; 2],
                c3x6: [zero; 2],
                c4x12: [zero; 2],
                c5: [zero; 2],
                rate: zero,
            },
            round: Round {
                u: zero,
                root: zero,
                weight: zero,
                speed: zero,
                v: zero,
                w: zero,
                length: zero,
                bend: zero,
                curvature: zero,
                broken: [false; W],
                peak: zero,
                partial: zero,
                d1: [zero; 2],
            },
            jobs: [None; W],
            terms: (0..Self::SLOTS).map(|_| terms()).collect(),
            drop_infeasible: false,
        })
    }

    /// Assesses every candidate of `queue` (`path(id)` is its path; all share this engine's l)
    /// and reports each to `sink`, in the order they finish.
    pub fn run<'a>(
        &mut self,
        mut queue: impl Iterator<Item = usize>,
        path: impl Fn(usize) -> &'a QuinticPath,
        sink: &mut impl Sink,
    ) {
        loop {
            for slot in 0..Self::SLOTS {
                if self.jobs[slot].is_none() {
                    if let Some(id) = queue.next() {
                        self.load(slot, id, path(id));
                    }
                }
            }
            if self.jobs.iter().all(Option::is_none) {
                return;
            }
            self.compute();
            for slot in 0..Self::SLOTS {
                if let Some(job) = self.jobs[slot] {
                    if let Some(f) = self.account(slot, job, sink.bound(job.id)) {
                        self.jobs[slot] = None;
                        sink.done(job.id, f);
                    }
                }
            }
        }
    }

    /// Puts candidate `id` into `slot`.
    #[allow(clippy::needless_range_loop)]
    fn load(&mut self, slot: usize, id: usize, path: &QuinticPath) {
        debug_assert_eq!(path.l, self.l);
        let c = path.coefficients();
        let lanes = slot * LANES..(slot + 1) * LANES;
        let k = &mut self.coef;
        for a in 0..2 {
            k.c1[a][lanes.clone()].fill(c[1][a]);
            k.c3x3[a][lanes.clone()].fill(3.0 * c[3][a]);
            k.c4x4[a][lanes.clone()].fill(4.0 * c[4][a]);
            k.c3x6[a][lanes.clone()].fill(6.0 * c[3][a]);
            k.c4x12[a][lanes.clone()].fill(12.0 * c[4][a]);
            k.c5[a][lanes.clone()].fill(c[5][a]);
        }
        k.rate[lanes].fill(PI / path.law.horizon);
        // the sum of c'(u) = c_1 + 3 c_3 u^2 + 4 c_4 u^3 + 5 c_5 u^4 over the grid, closed form
        let g = self.grid;
        let [m2, m3, m4] = g.moments;
        let n = g.u.len() as f64;
        let rest = [0, 1].map(|a| n * c[1][a] + 3.0 * c[3][a] * m2 + 4.0 * c[4][a] * m3 + 5.0 * c[5][a] * m4);
        let chunks = g.u.len() / LANES;
        self.jobs[slot] =
            Some(Job { id, chunks, partial: 0.0, rest, min_speed: f64::INFINITY, peak: 0.0, excess: false });
    }

    /// One round: the next group of samples of every slot (an empty slot repeats whatever it
    /// held; its results are ignored).
    fn compute(&mut self) {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above.
            return unsafe { self.compute_avx2() };
        }
        self.compute_lanes();
    }

    /// [`Self::compute`] in 4-wide vector instructions. AVX2 has the same IEEE operations, one
    /// rounding each (no fused multiply-add is enabled), so the results are the same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn compute_avx2(&mut self) {
        self.compute_lanes();
    }

    // indexed loops over fixed-size arrays: the form the compiler vectorises
    #[allow(clippy::needless_range_loop)]
    #[inline(always)]
    fn compute_lanes(&mut self) {
        let g = self.grid;
        let r = &mut self.round;
        for (slot, job) in self.jobs.iter().enumerate() {
            let Some(job) = job else { continue };
            let (first, lanes) = ((job.chunks - 1) * LANES, slot * LANES..(slot + 1) * LANES);
            r.u[lanes.clone()].copy_from_slice(&g.u[first..first + LANES]);
            r.root[lanes.clone()].copy_from_slice(&g.root[first..first + LANES]);
            r.weight[lanes].copy_from_slice(&g.weight[first..first + LANES]);
        }
        let k = &self.coef;
        let (h, l, lim) = (g.h, self.l, self.limits);
        let ls = l * self.scale;
        // stage by stage over all lanes, so each stage's lanes are independent work (the
        // square roots and divisions overlap instead of waiting on one another)
        let mut cross = [0.0; W];
        for i in 0..W {
            let u = r.u[i];
            let (u5, u20) = (u * 5.0, u * 20.0);
            let d1x = k.c1[0][i] + u * (0.0 + u * (k.c3x3[0][i] + u * (k.c4x4[0][i] + u5 * k.c5[0][i])));
            let d1y = k.c1[1][i] + u * (0.0 + u * (k.c3x3[1][i] + u * (k.c4x4[1][i] + u5 * k.c5[1][i])));
            let d2x = 0.0 + u * (k.c3x6[0][i] + u * (k.c4x12[0][i] + u20 * k.c5[0][i]));
            let d2y = 0.0 + u * (k.c3x6[1][i] + u * (k.c4x12[1][i] + u20 * k.c5[1][i]));
            r.d1[0][i] = d1x;
            r.d1[1][i] = d1y;
            cross[i] = d1x * d2y - d1y * d2x;
        }
        for i in 0..W {
            // `assess`'s expressions from here on
            r.speed[i] = (0.0 + (r.d1[0][i] * r.d1[0][i] + r.d1[1][i] * r.d1[1][i])).sqrt();
            // nalgebra's norm
        }
        for i in 0..W {
            let s = r.speed[i];
            let kappa = cross[i] / (s * s * s).max(1e-300);
            let v = s * (k.rate[i] * r.root[i]);
            let w = (kappa * v).abs();
            let (length, bend) = (s * h, kappa * kappa * s * h * r.weight[i]);
            r.v[i] = v;
            r.w[i] = w;
            r.length[i] = length;
            r.bend[i] = bend;
            r.curvature[i] = (l * kappa.abs() - 0.5).max(0.0);
            r.broken[i] = v > lim.v_max || w > lim.w_max;
            r.peak[i] = if r.u[i] > 0.8 { kappa.abs() } else { 0.0 };
            r.partial[i] = length + ls * bend;
        }
    }

    /// Books the round's samples of `slot` and decides: Some(figures) when the candidate is
    /// done (or lost, with a finite `bound`), None while it runs on.
    fn account(&mut self, slot: usize, mut job: Job, bound: f64) -> Option<Figures> {
        let (h, l, scale, lim) = (self.grid.h, self.l, self.scale, self.limits);
        let r = &self.round;
        let t = &mut self.terms[slot];
        let (first, lanes) = ((job.chunks - 1) * LANES, slot * LANES..(slot + 1) * LANES);
        let samples = first..first + LANES;
        t.length[samples.clone()].copy_from_slice(&r.length[lanes.clone()]);
        t.bend[samples.clone()].copy_from_slice(&r.bend[lanes.clone()]);
        t.curvature[samples.clone()].copy_from_slice(&r.curvature[lanes.clone()]);
        let mut lost = false;
        for q in 0..LANES {
            let (i, k) = (slot * LANES + q, first + q);
            // only a broken limit adds (and divides), as in `assess`
            t.over[k] = if r.broken[i] {
                (r.v[i] - lim.v_max).max(0.0) / lim.v_max + (r.w[i] - lim.w_max).max(0.0) / lim.w_max
            } else {
                0.0
            };
            job.min_speed = job.min_speed.min(r.speed[i]);
            job.peak = job.peak.max(r.peak[i]);
            // with a finite bound a feasible rival exists, so breaking a limit loses
            lost |= r.broken[i] || r.curvature[i] > 0.0;
            job.partial += r.partial[i];
            job.rest = [job.rest[0] - r.d1[0][i], job.rest[1] - r.d1[1][i]];
        }
        job.chunks -= 1;
        job.excess |= lost;
        if lost && self.drop_infeasible {
            return Some(Figures::LOST);
        }
        if bound.is_finite() {
            // |c'| summed over the samples to come is at least the norm of their sum
            let to_come =
                if job.chunks == 0 { 0.0 } else { (job.rest[0] * job.rest[0] + job.rest[1] * job.rest[1]).sqrt() * h };
            if lost || job.partial + 2.0 * scale * l * job.peak + to_come > bound {
                return Some(Figures::LOST);
            }
        }
        if job.chunks > 0 {
            self.jobs[slot] = Some(job);
            return None;
        }
        let n = self.grid.u.len();
        let (mut length, mut bend, mut excess) = (0.0, 0.0, 0.0);
        for k in 0..n {
            length += t.length[k];
            bend += t.bend[k];
        }
        if job.excess {
            for k in 0..n {
                excess += t.over[k];
                excess += t.curvature[k];
            }
        } // else every term is +0, and so is their sum
        if job.min_speed.is_nan() || job.min_speed <= 2e-2 * scale || !excess.is_finite() {
            excess = f64::INFINITY; // a cusp, as in `assess`
        }
        let cost = length + l * scale * bend + 2.0 * scale * l * job.peak;
        Some(Figures { feasible: excess == 0.0, excess, cost })
    }
}
