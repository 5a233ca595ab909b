//! A cheap, conservative look at candidates: their figures in f32, eight candidates at a time
//! (one per lane), each with a rigorous bound on how far it can be from what
//! [`search::assess`](super::search::assess) computes in f64.
//!
//! Why: most candidates are clearly infeasible or clearly not among the best; deciding that in
//! f32, eight lanes per vector and with no exits to mispredict, costs a fraction of the exact
//! f64 assessment. Only the candidates this look cannot decide are assessed exactly, so the plan
//! stays the exhaustive reference's bit for bit.
//!
//! How: c'(u) = A(u) d + B(u) v0 + C(u) v1 and c''(u) = A2(u) d + B2(u) v0 + C2(u) v1 (the
//! quintic's Hermite basis; d = p1 - p0, v0 and v1 the end tangents), with the basis values per
//! sample precomputed; per lane only v0 and v1 (and the time law) differ.
//!
//! Error bounds (u = 2^-24, the unit roundoff of f32). Every f32 input is the f64 value rounded
//! once. Per sample, each component of c' computed in f32 is within
//! `delta1 = 8 u m1 + ETA M` of the reference's f64 Horner value, where
//! `m1 = |A| |d|inf + 1.5 reach (|B| + |C|)` bounds the sum of the terms' magnitudes (gains are
//! at most 1.5, the unit vectors' components at most 1) and `ETA M` covers the f64 side (its
//! coefficients and Horner steps, all of magnitude below 800 M, M = |d|inf + 3 reach); likewise
//! c'' with `delta2`. Then:
//! - speed: |s - S| <= 1.42 delta1 + 4 u s (the norm is 1-Lipschitz; sqrt and squares round),
//!   so S = s (1 +- r) with r = delta_s / s + 4 u, r_bar its largest value over the samples;
//! - cross product: |c - C| <= dc = 2 ((m1 + delta1) delta2 + (m2 + delta2) delta1)
//!   + 4.1 u (m1 + delta1) (m2 + delta2);
//! - curvature: with r <= 0.01, 1/S^3 = (1/s^3)(1 +- 3.1 r), so
//!   | |k| - |K| | <= 1.04 e1 + |k| (3.1 r + 6 u), e1 = dc / s^3;
//! - bending term k^2 s: off by at most 2.3 e1 (2 |k| + e1) s + k^2 s (7.9 r + 25 u), which
//!   is at most 4.8 e1' (|k| s + e1' s) + k^2 s (7.9 r + 25 u) with e1' = 1.05 e1, the value
//!   the code computes (it stores 1.05 dc);
//! - limits: where r <= RG for every sample (a "well-conditioned" candidate), the speed is
//!   known to within a factor 1 +- (RG + 10 u) and the curvature within the bound above, so
//!   a limit is surely broken, or surely kept, unless it is met within those margins.
//!
//! Sums of up to 16 f32 terms (all non-negative) are exact to 15 u of their value; longer sums
//! go through f64. Anything non-finite leaves the candidate undecided.

use super::search::{Grid, COARSE_SAMPLES, FINE_SAMPLES};
use super::PlanLimits;
use std::f64::consts::PI;
use std::sync::OnceLock;

/// Candidates per vector.
pub(super) const W: usize = 8;

/// The unit roundoff of f32.
const U: f64 = f32::EPSILON as f64 / 2.0;
/// The f64 side's error per unit of M (far above its real size, ~1e-13).
const ETA: f64 = 1.0 / (1u64 << 36) as f64;
/// Largest relative error of the speed for which the limits are judged (else undecided).
const RG: f64 = 1.0 / 2048.0;
/// Slack of the final comparisons of the limit scores against 1 (covers their f32 rounding).
const SLACK: f32 = 1.0 / 65536.0;
/// Samples per f32 partial sum (then added into f64), and blocks of the fine grid.
const BLOCK: usize = 16;
const BLOCKS: usize = FINE_SAMPLES / BLOCK;

/// Eight f32 lanes, element-wise IEEE arithmetic.
#[derive(Debug, Clone, Copy)]
pub(super) struct F8(pub [f32; W]);

impl F8 {
    #[inline(always)]
    fn splat(x: f32) -> Self {
        F8([x; W])
    }
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f32, f32) -> f32) -> Self {
        // a plain loop, not `array::from_fn`: that is only `#[inline]`, and where the compiler
        // kept it out of line (it did, depending on unrelated code) the kernels ran scalar
        let mut r = [0.0; W];
        #[allow(clippy::needless_range_loop)] // the plainest loop for the vectorizer
        for j in 0..W {
            r[j] = f(self.0[j], o.0[j]);
        }
        F8(r)
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f32) -> f32) -> Self {
        let mut r = [0.0; W];
        #[allow(clippy::needless_range_loop)] // the plainest loop for the vectorizer
        for j in 0..W {
            r[j] = f(self.0[j]);
        }
        F8(r)
    }
    /// The larger, as the vector max instruction (NaNs are caught through the sums instead).
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        self.zip(o, |a, b| if a > b { a } else { b })
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        self.zip(o, |a, b| if a < b { a } else { b })
    }
}

macro_rules! op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl std::ops::$tr for F8 {
            type Output = F8;
            #[inline(always)]
            fn $f(self, o: F8) -> F8 {
                self.zip(o, |a, b| a $op b)
            }
        }
    };
}
op!(Add, add, +);
op!(Sub, sub, -);
op!(Mul, mul, *);
op!(Div, div, /);

/// One sample's constants for the f32 look that do not depend on the problem: the basis values
/// of v0 and v1, du/dt's shape sqrt(u (1 - u)), the bending weight.
#[derive(Debug, Clone, Copy)]
struct Sample {
    b: f32,
    c: f32,
    b2: f32,
    c2: f32,
    root: f32,
    weight: f32,
}

/// Basis values of a grid's samples, goal end first (the order of the lanes code), in f64, and
/// the per-problem-independent part of the f32 samples.
struct Basis {
    h: f64,
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    a2: Vec<f64>,
    template: Vec<Sample>,
    /// |A|, |B| + |C|, |A2|, |B2| + |C2|: the magnitudes in the error bounds.
    abs_a: Vec<f64>,
    abs_bc: Vec<f64>,
    abs_a2: Vec<f64>,
    abs_bc2: Vec<f64>,
    /// The leading samples with u > 0.8 (where the peak curvature counts).
    goal: usize,
}

impl Basis {
    fn new(grid: &Grid) -> Self {
        let order: Vec<usize> = (0..grid.u.len()).rev().collect();
        let col = |f: &dyn Fn(f64) -> f64| order.iter().map(|&k| f(grid.u[k])).collect::<Vec<f64>>();
        let a = col(&|u| 30.0 * u * u * (1.0 - u) * (1.0 - u));
        let b = col(&|u| 1.0 - 18.0 * u * u + 32.0 * u * u * u - 15.0 * u * u * u * u);
        let c = col(&|u| -12.0 * u * u + 28.0 * u * u * u - 15.0 * u * u * u * u);
        let a2 = col(&|u| 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u));
        let b2 = col(&|u| -36.0 * u + 96.0 * u * u - 60.0 * u * u * u);
        let c2 = col(&|u| -24.0 * u + 84.0 * u * u - 60.0 * u * u * u);
        let template = (0..order.len())
            .map(|n| Sample {
                b: b[n] as f32,
                c: c[n] as f32,
                b2: b2[n] as f32,
                c2: c2[n] as f32,
                root: grid.root[order[n]] as f32,
                weight: grid.weight[order[n]] as f32,
            })
            .collect();
        let goal = order.iter().take_while(|&&k| grid.u[k] > 0.8).count();
        let abs_a = a.iter().map(|x| x.abs()).collect();
        let abs_bc = b.iter().zip(&c).map(|(x, y)| x.abs() + y.abs()).collect();
        let abs_a2 = a2.iter().map(|x| x.abs()).collect();
        let abs_bc2 = b2.iter().zip(&c2).map(|(x, y)| x.abs() + y.abs()).collect();
        Self { h: grid.h, a, b, c, a2, template, abs_a, abs_bc, abs_a2, abs_bc2, goal }
    }

    fn coarse() -> &'static Basis {
        static B: OnceLock<Basis> = OnceLock::new();
        B.get_or_init(|| Basis::new(Grid::coarse()))
    }

    fn fine() -> &'static Basis {
        static B: OnceLock<Basis> = OnceLock::new();
        B.get_or_init(|| Basis::new(Grid::fine()))
    }
}

/// One problem's per-sample constants on one grid (in the grid's order, goal end first) and
/// the error bounds of the module doc.
pub(super) struct Table {
    basis: &'static Basis,
    n: usize,
    /// The d parts of c' and c'' per sample, and dc (the error bound of the cross product).
    px: [f32; FINE_SAMPLES],
    py: [f32; FINE_SAMPLES],
    qx: [f32; FINE_SAMPLES],
    qy: [f32; FINE_SAMPLES],
    dc: [f32; FINE_SAMPLES],
    /// Sums of delta_s over the screened samples and over all, and its largest value.
    ds_screened: f64,
    ds_all: f64,
    ds_max: f64,
    /// The largest `dc` (as stored, f32): with the least speed it bounds every sample's e1
    /// (see [`Limits`]).
    dc_max: f64,
    /// Bound of the f32 error of the closed-form sum of c' over the samples after the screened
    /// ones (see [`Table::rest_sum`]), and the d part of it.
    rest_err: f64,
    rest_d: [f64; 2],
    rest_b: f64,
    rest_c: f64,
    /// Constants of the limit tests.
    test: Tests,
}

#[derive(Clone, Copy)]
struct Tests {
    /// The screening's (lower bounds only): (1 - nu) / v_max with rounding, nu the speed's
    /// relative error bound;
    v_lo: f32,
    /// v_max / w_max and 1 / curvature limit (2 l).
    lambda: f32,
    mu: f32,
    /// 1 - (3.1 RG + 10 u): the curvature's relative error bound.
    k_lo: f32,
    /// The same in f64 for the full looks' scores ([`Limits::scores`]), unrounded:
    /// (1 +- nu) (1 +- 4 u) / v_max and / w_max, 1 +- (3.1 RG + 10 u), 2 l.
    v_hi64: f64,
    v_lo64: f64,
    w_hi64: f64,
    w_lo64: f64,
    k_hi64: f64,
    k_lo64: f64,
    mu64: f64,
}

/// Samples screened before the rest (goal end first) in the coarse pass.
pub(super) const SCREENED: usize = 4;

impl Table {
    /// The table of `grid` (coarse or fine) for the problem with chord `d` and tangent scale
    /// `reach`.
    #[inline(always)]
    pub fn new(fine: bool, d: [f64; 2], reach: f64, l: f64, limits: &PlanLimits) -> Self {
        let basis = if fine { Basis::fine() } else { Basis::coarse() };
        let n = basis.a.len();
        let dn = d[0].abs().max(d[1].abs());
        let big_m = dn + 3.0 * reach;
        let g = 1.5 * reach;
        let mut t = Table {
            basis,
            n,
            px: [0.0; FINE_SAMPLES],
            py: [0.0; FINE_SAMPLES],
            qx: [0.0; FINE_SAMPLES],
            qy: [0.0; FINE_SAMPLES],
            dc: [0.0; FINE_SAMPLES],
            ds_screened: 0.0,
            ds_all: 0.0,
            ds_max: 0.0,
            dc_max: 0.0,
            rest_err: 0.0,
            rest_d: [0.0; 2],
            rest_b: 0.0,
            rest_c: 0.0,
            test: Tests::new(l, limits),
        };
        // in simple loops over arrays, so that they run as vector code
        let mut ds = [0.0f64; FINE_SAMPLES];
        let (abs_a, abs_bc, abs_a2, abs_bc2) =
            (&basis.abs_a[..n], &basis.abs_bc[..n], &basis.abs_a2[..n], &basis.abs_bc2[..n]);
        for k in 0..n {
            let m1 = abs_a[k] * dn + g * abs_bc[k];
            let m2 = abs_a2[k] * dn + g * abs_bc2[k];
            let d1 = 8.0 * U * m1 + ETA * big_m;
            let d2 = 8.0 * U * m2 + ETA * big_m;
            let (m1, m2) = (m1 + d1, m2 + d2);
            t.dc[k] = (1.05 * (2.0 * (m1 * d2 + m2 * d1) + 4.1 * U * m1 * m2) * (1.0 + 4.0 * U)) as f32;
            ds[k] = 1.42 * d1;
        }
        let (a, a2) = (&basis.a[..n], &basis.a2[..n]);
        for k in 0..n {
            t.px[k] = (a[k] * d[0]) as f32;
            t.py[k] = (a[k] * d[1]) as f32;
            t.qx[k] = (a2[k] * d[0]) as f32;
            t.qy[k] = (a2[k] * d[1]) as f32;
        }
        // sums and maximum in eight lanes (not one long chain of dependent additions); the
        // sums rounded up by far more than their rounding
        let (mut sum, mut max) = ([0.0f64; 8], [0.0f64; 8]);
        for chunk in ds[..n].chunks(8) {
            for (j, &x) in chunk.iter().enumerate() {
                sum[j] += x;
                max[j] = if x > max[j] { x } else { max[j] };
            }
        }
        t.ds_screened = ds[..SCREENED.min(n)].iter().sum::<f64>() * (1.0 + 1e-12);
        t.ds_all = sum.iter().sum::<f64>() * (1.0 + 1e-12);
        t.ds_max = max.iter().fold(0.0, |m, &x| if x > m { x } else { m });
        t.dc_max = t.dc[..n].iter().fold(0.0f32, |m, &x| if x > m { x } else { m }) as f64;
        if !fine {
            let rest = SCREENED..n;
            let sa: f64 = rest.clone().map(|k| basis.a[k]).sum();
            t.rest_b = rest.clone().map(|k| basis.b[k]).sum();
            t.rest_c = rest.clone().map(|k| basis.c[k]).sum();
            t.rest_d = [sa * d[0], sa * d[1]];
            t.rest_err =
                8.0 * U * (sa.abs() * dn + g * (t.rest_b.abs() + t.rest_c.abs())) + (n - SCREENED) as f64 * ETA * big_m;
        }
        t
    }

    /// The samples of the grid.
    pub fn len(&self) -> usize {
        self.n
    }
}

impl Tests {
    fn new(l: f64, limits: &PlanLimits) -> Self {
        let nu = RG + 10.0 * U;
        let q = 3.1 * RG + 10.0 * U;
        let (hi, lo) = ((1.0 + nu) * (1.0 + 4.0 * U), (1.0 - nu) * (1.0 - 4.0 * U));
        Tests {
            v_lo: (lo / limits.v_max) as f32,
            lambda: (limits.v_max / limits.w_max) as f32,
            mu: (2.0 * l) as f32,
            k_lo: (1.0 - q) as f32,
            v_hi64: hi / limits.v_max,
            v_lo64: lo / limits.v_max,
            w_hi64: hi / limits.w_max,
            w_lo64: lo / limits.w_max,
            k_hi64: 1.0 + q,
            k_lo64: 1.0 - q,
            mu64: 2.0 * l,
        }
    }
}

/// The lanes' candidates: end tangents and the time law's rate pi / T.
#[derive(Clone, Copy)]
pub(super) struct Lanes {
    pub v0x: F8,
    pub v0y: F8,
    pub v1x: F8,
    pub v1y: F8,
    pub rate: F8,
}

/// Running sums and extremes per lane.
#[derive(Clone, Copy)]
pub(super) struct Acc {
    /// Sums of the speed, of the bending terms, and of e1 (2 |k| + e1) s w (the bending's
    /// error from the cross product), per lane and block of samples (f32; added in f64 by
    /// [`approx`], block by block: f64 conversions in the samples' loop made the compiler
    /// split its sums into half vectors).
    len: [F8; BLOCKS],
    bend: [F8; BLOCKS],
    eb: [F8; BLOCKS],
    blocks: usize,
    /// Largest |k| and e1 over the goal samples.
    peak: F8,
    e1g: F8,
    smin: F8,
    /// What the limit scores are taken from ([`Limits`]).
    lim: Limits,
    done: usize,
}

impl Default for Acc {
    fn default() -> Self {
        let z = F8::splat(0.0);
        Acc {
            len: [z; BLOCKS],
            bend: [z; BLOCKS],
            eb: [z; BLOCKS],
            blocks: 0,
            peak: z,
            e1g: z,
            smin: F8::splat(f32::INFINITY),
            lim: Limits { q: z, kq: z, k: z },
            done: 0,
        }
    }
}

/// Per lane, the largest of three per-sample figures (f32, as computed): q = s sqrt(u (1 - u))
/// (the speed is q times the time law's rate pi / T, du/dt of (22)/(24)), |k| q (the turn
/// rate over the rate), and |k| over the samples after the goal ones (`Acc::peak` has those).
///
/// Why: the limits are judged from these three maxima after the samples instead of a pair of
/// scores per sample (5 vector operations per sample instead of 16 in the full looks).
///
/// Bounds (module doc; S, K the reference's speed and curvature, e1_k the sample's error part).
/// With r <= RG at every sample (the scores are used only then), the reference's speed is
/// V = S rate root with S in s (1 +- r): the roundings of root, rate and q take 3 u, so
/// V is within q rate (1 +- nu) (nu = RG + 10 u: 7 u to spare, one more of it for the rounding
/// of |k| q). |K| is within |k| (1 +- (3.1 RG + 10 u)) +- E, where E bounds every sample's
/// e1: e1_k = fl(dc_k fl(1 / fl(s2_k s_k))) <= dc_max (1 + 6 u) / s_min^3 (s2_k >= s_k^2 /
/// (1 + u)^2 and s_k >= s_min), so E = dc_max / s_min^3 (1 + 1e-6) (f64; no f32 subnormal
/// either: r <= RG needs s_min >= 1.42 ETA M / RG > 1e-7). Hence at every sample
/// - speed V / v_max <= q_max rate (1 + nu) / v_max, and >= q rate (1 - nu) / v_max;
/// - turn rate |K| V / w_max <= (k_hi kq_max + E q_max) rate (1 + nu) (1 + u) / w_max, and at
///   the sample of kq_max >= (k_lo kq_max - E q_max) rate (1 - nu) / ((1 + u) w_max);
/// - curvature 2 l |K| <= 2 l (k_hi k_max + E), and at the sample of k_max >= 2 l (k_lo k_max - E).
///
/// The largest over these is above (below) the largest true score. The f64 arithmetic after
/// the samples adds at most ~1e-15 relative error where the terms are positive; the one
/// difference (the lower bounds) is of a lowered and a raised operand (by 1e-12, far over
/// their rounding), so its own rounding is relative to the true difference. SLACK covers the
/// rest.
#[derive(Clone, Copy)]
struct Limits {
    q: F8,
    kq: F8,
    k: F8,
}

impl Limits {
    /// The largest limit score of lane `j`, bounded above and below (a limit is broken where it
    /// passes 1); `peak` the largest |k| over the goal samples, `rate` the lane's pi / T (f32).
    #[inline(always)]
    fn scores(&self, j: usize, te: &Tests, dc_max: f64, smin: f64, peak: f32, rate: f32) -> (f64, f64) {
        let (q, kq, rate) = (self.q.0[j] as f64, self.kq.0[j] as f64, rate as f64);
        let k = (if peak > self.k.0[j] { peak } else { self.k.0[j] }) as f64;
        let e = dc_max / (smin * smin * smin) * (1.0 + 1e-6);
        let (up, down) = (1.0 + 1e-12, 1.0 - 1e-12);
        let max3 = |a: f64, b: f64, c: f64| a.max(b).max(c);
        let hi = max3(q * rate * te.v_hi64, (kq * te.k_hi64 + e * q) * rate * te.w_hi64, (k * te.k_hi64 + e) * te.mu64);
        let lo = max3(
            q * rate * te.v_lo64,
            (kq * te.k_lo64 * down - e * q * up) * rate * te.w_lo64,
            (k * te.k_lo64 * down - e * up) * te.mu64,
        );
        (hi, lo)
    }
}

/// Samples `from..to` of `t` (in its order) for the lanes `p`, into `acc`.
pub(super) fn run(t: &Table, p: &Lanes, from: usize, to: usize, acc: &mut Acc) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") && !super::lanes::portable_only() {
        // SAFETY: the CPU has AVX2 and FMA, checked just above.
        return unsafe { run_avx2(t, p, from, to, acc) };
    }
    run_lanes::<false>(t, p, from, to, acc)
}

/// [`run`] in AVX2, with fused multiply-adds (one rounding instead of two: within the same
/// error bounds, so both decide alike).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_avx2(t: &Table, p: &Lanes, from: usize, to: usize, acc: &mut Acc) {
    run_lanes::<true>(t, p, from, to, acc)
}

/// `a * b + c`, fused where `FMA`.
#[inline(always)]
fn madd<const FMA: bool>(a: F8, b: F8, c: F8) -> F8 {
    if FMA {
        let mut r = [0.0; W];
        #[allow(clippy::needless_range_loop)] // the plainest loop for the vectorizer
        for j in 0..W {
            r[j] = a.0[j].mul_add(b.0[j], c.0[j]);
        }
        F8(r)
    } else {
        a * b + c
    }
}

#[inline(always)]
fn run_lanes<const FMA: bool>(t: &Table, p: &Lanes, from: usize, to: usize, acc: &mut Acc) {
    let goal = t.basis.goal;
    let p = *p;
    assert!(to <= t.n && t.n <= FINE_SAMPLES && t.basis.template.len() == t.n);
    let mut k = from;
    while k < to {
        let end = to.min(k + BLOCK);
        // the goal samples (u > 0.8, a prefix) also track the peak curvature
        let split = end.min(goal).max(k);
        let mut a = Sums::new(acc);
        for k in k..split {
            full_step::<FMA, true>(t, k, &p, &mut a);
        }
        for k in split..end {
            full_step::<FMA, false>(t, k, &p, &mut a);
        }
        a.store(acc);
        k = end;
    }
    acc.done = to;
}

/// The running values of one block of samples, held in registers.
#[derive(Clone, Copy)]
struct Sums {
    len: F8,
    bend: F8,
    eb: F8,
    smin: F8,
    peak: F8,
    e1g: F8,
    lim: Limits,
    /// The screening's lower limit score (the full looks take theirs from `lim`).
    lo: F8,
}

impl Sums {
    #[inline(always)]
    fn new(acc: &Acc) -> Self {
        let z = F8::splat(0.0);
        Sums { len: z, bend: z, eb: z, smin: acc.smin, peak: acc.peak, e1g: acc.e1g, lim: acc.lim, lo: z }
    }

    /// Into `acc`: the block's sums, and the extremes.
    #[inline(always)]
    fn store(self, acc: &mut Acc) {
        let b = acc.blocks;
        (acc.len[b], acc.bend[b], acc.eb[b], acc.blocks) = (self.len, self.bend, self.eb, b + 1);
        (acc.smin, acc.peak, acc.e1g, acc.lim) = (self.smin, self.peak, self.e1g, self.lim);
    }
}

/// One sample for every lane: the sums and the minimum speed into `acc`, and where `GOAL` (a
/// goal sample) the peak |k| and e1; returns the speed s, |curvature| k and its error part e1.
#[inline(always)]
fn step<const FMA: bool, const GOAL: bool>(t: &Table, i: usize, p: &Lanes, acc: &mut Sums) -> (F8, F8, F8) {
    let s = F8::splat;
    let k = &t.basis.template[i];
    let (b, c, b2, c2) = (s(k.b), s(k.c), s(k.b2), s(k.c2));
    let x = madd::<FMA>(c, p.v1x, madd::<FMA>(b, p.v0x, s(t.px[i])));
    let y = madd::<FMA>(c, p.v1y, madd::<FMA>(b, p.v0y, s(t.py[i])));
    let x2 = madd::<FMA>(c2, p.v1x, madd::<FMA>(b2, p.v0x, s(t.qx[i])));
    let y2 = madd::<FMA>(c2, p.v1y, madd::<FMA>(b2, p.v0y, s(t.qy[i])));
    let s2 = madd::<FMA>(y, y, x * x);
    let sp = s2.map(f32::sqrt);
    let cr = madd::<FMA>(x, y2, (y * x2).map(|v| -v)).map(f32::abs);
    let inv3 = s(1.0) / (s2 * sp);
    let ak = cr * inv3;
    let sw = sp * s(k.weight);
    let tb = ak * sw;
    let e1 = s(t.dc[i]) * inv3;
    acc.len = acc.len + sp;
    acc.bend = madd::<FMA>(tb, ak, acc.bend);
    acc.eb = madd::<FMA>(e1, madd::<FMA>(e1, sw, tb), acc.eb);
    acc.smin = acc.smin.min(sp);
    if GOAL {
        acc.peak = acc.peak.max(ak);
        acc.e1g = acc.e1g.max(e1);
    }
    (sp, ak, e1)
}

/// [`step`] of a full look: the maxima of [`Limits`] too.
#[inline(always)]
fn full_step<const FMA: bool, const GOAL: bool>(t: &Table, i: usize, p: &Lanes, acc: &mut Sums) {
    let (sp, ak, _) = step::<FMA, GOAL>(t, i, p, acc);
    let q = sp * F8::splat(t.basis.template[i].root);
    acc.lim.q = acc.lim.q.max(q);
    acc.lim.kq = acc.lim.kq.max(ak * q);
    if !GOAL {
        acc.lim.k = acc.lim.k.max(ak);
    }
}

/// [`step`] of the screening: the lower limit score of the sample into `acc.lo` (speed / v_max,
/// and curvature * max(speed / w_max, 2 l), the turn rate and the curvature limit; four samples
/// do not repay [`Limits`]' work after them).
#[inline(always)]
fn screen_step<const FMA: bool, const GOAL: bool>(t: &Table, i: usize, p: &Lanes, acc: &mut Sums) {
    let s = F8::splat;
    let te = &t.test;
    let (sp, ak, e1) = step::<FMA, GOAL>(t, i, p, acc);
    let v_lo = sp * (p.rate * s(t.basis.template[i].root)) * s(te.v_lo);
    let k_lo = madd::<FMA>(ak, s(te.k_lo), e1.map(|v| -v));
    let lo = v_lo.max(k_lo * (v_lo * s(te.lambda)).max(s(te.mu)));
    acc.lo = acc.lo.max(lo);
}
/// Per-candidate lane parameters of a whole problem, candidate by candidate.
pub(super) struct AllLanes<'a> {
    pub v0x: &'a [f32],
    pub v0y: &'a [f32],
    pub v1x: &'a [f32],
    pub v1y: &'a [f32],
    pub rate: &'a [f32],
    pub turn_cost: &'a [f32],
}

/// The screening look at every candidate of `all` (a multiple of [`W`]): samples
/// `0..SCREENED` of the coarse table `t`; per candidate into `bound` a lower bound on the cost
/// (the terms so far less their error bounds, plus the chord of the samples to come, all in
/// f32 and lowered by 2^-18 of their sum to cover its rounding; minus infinity where the look is
/// not well-conditioned), or NaN where a limit is surely broken (no comparison passes NaN).
pub(super) fn screen(t: &Table, all: &AllLanes, scale: f64, l: f64, bound: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") && !super::lanes::portable_only() {
        // SAFETY: the CPU has AVX2 and FMA, checked just above.
        return unsafe { screen_avx2(t, all, scale, l, bound) };
    }
    screen_lanes::<false>(t, all, scale, l, bound)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn screen_avx2(t: &Table, all: &AllLanes, scale: f64, l: f64, bound: &mut [f32]) {
    screen_lanes::<true>(t, all, scale, l, bound)
}

#[inline(always)]
fn screen_lanes<const FMA: bool>(t: &Table, all: &AllLanes, scale: f64, l: f64, out: &mut [f32]) {
    const DOWN: f32 = 1.0 - 1.0 / (1 << 18) as f32;
    const UP: f32 = 1.0 + 1.0 / (1 << 18) as f32;
    let vectors = all.v0x.len() / W;
    assert!(SCREENED <= BLOCK && SCREENED <= t.n && t.basis.template.len() == t.n);
    let s = F8::splat;
    let load = |v: &[f32], i: usize| F8(v[i * W..(i + 1) * W].try_into().expect("W lanes"));
    let h = s(t.basis.h as f32);
    let (ls, ds_max) = (s((l * scale) as f32), s(t.ds_max as f32 * UP));
    let cusp_at = (2e-2 * scale) as f32 * DOWN;
    for i in 0..vectors {
        let p = Lanes {
            v0x: load(all.v0x, i),
            v0y: load(all.v0y, i),
            v1x: load(all.v1x, i),
            v1y: load(all.v1y, i),
            rate: load(all.rate, i),
        };
        let mut a = Sums::new(&Acc::default());
        let goal = SCREENED.min(t.basis.goal);
        for k in 0..goal {
            screen_step::<FMA, true>(t, k, &p, &mut a);
        }
        for k in goal..SCREENED {
            screen_step::<FMA, false>(t, k, &p, &mut a);
        }
        let [cx, cy] = t.rest_sum(&p);
        let norm = madd::<FMA>(cx, cx, cy * cy).map(f32::sqrt);
        let Sums { len, bend, eb, smin, lo, peak, e1g, .. } = a;
        let tc = load(all.turn_cost, i);
        let r_bar = ds_max / smin + s((5.0 * U) as f32);
        let chord = ((norm * s(DOWN)) - s((1.42 * t.rest_err) as f32 * UP)).max(s(0.0)) * h;
        let main = len * h + ls * (bend * h) + s(2.0) * ls * peak + tc + chord;
        let e_len = h * (s(t.ds_screened as f32 * UP) + s((25.0 * U) as f32) * len);
        let e_bend = h * (s(4.8) * eb + bend * (s(7.9) * r_bar + s((45.0 * U) as f32)));
        let e_peak = e1g + (s(3.1) * r_bar + s((8.0 * U) as f32)) * peak;
        let err = (e_len + ls * e_bend + s(2.0) * ls * e_peak) * s(UP);
        let bound = main - err - main * s(1.0 - DOWN);
        let sums = len + bend + eb + peak + e1g + smin + main + err;
        for j in 0..W {
            let finite = sums.0[j].is_finite();
            let known = finite & (smin.0[j] > 0.0) & (r_bar.0[j] <= (RG as f32) * DOWN);
            let surely_cusp = finite & ((smin.0[j] * UP + ds_max.0[j]) * UP <= cusp_at);
            let broken = surely_cusp | (known & (lo.0[j] > 1.0 + SLACK));
            let lb = if known { bound.0[j] } else { f32::NEG_INFINITY };
            out[i * W + j] = if broken { f32::NAN } else { lb };
        }
    }
}

/// What the f32 look says of a candidate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Class {
    Feasible,
    Infeasible,
    Unknown,
}

/// A candidate's class and an interval holding its exact cost (turn included).
#[derive(Debug, Clone, Copy)]
pub(super) struct Approx {
    pub class: Class,
    pub lo: f64,
    pub hi: f64,
}

/// The figures of every lane `p` after a full look (every sample of `t`); `turn_cost` per lane.
pub(super) fn approx(t: &Table, acc: &Acc, p: &Lanes, scale: f64, l: f64, turn_cost: &[f64; W]) -> [Approx; W] {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") && !super::lanes::portable_only() {
        // SAFETY: the CPU has AVX2, checked just above.
        return unsafe { approx_avx2(t, acc, p, scale, l, turn_cost) };
    }
    approx_lanes(t, acc, p, scale, l, turn_cost)
}

/// [`approx`] in AVX2 (the same f64 operations).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn approx_avx2(t: &Table, acc: &Acc, p: &Lanes, scale: f64, l: f64, turn_cost: &[f64; W]) -> [Approx; W] {
    approx_lanes(t, acc, p, scale, l, turn_cost)
}

/// [`approx`], lane by lane without branches (so that it runs as vector code).
#[inline(always)]
fn approx_lanes(t: &Table, acc: &Acc, p: &Lanes, scale: f64, l: f64, turn_cost: &[f64; W]) -> [Approx; W] {
    assert_eq!(acc.done, t.len(), "a full look");
    let h = t.basis.h;
    // the cusp test of `assess`: min speed <= 2e-2 scale
    let cusp_at = 2e-2 * scale;
    let (mut lo, mut hi, mut class) = ([0.0f64; W], [0.0f64; W], [0u8; W]);
    // the blocks' sums in f64, in sample order, all lanes at once
    let (mut len64, mut bend64, mut eb64) = ([0.0f64; W], [0.0f64; W], [0.0f64; W]);
    for b in 0..acc.blocks {
        for j in 0..W {
            len64[j] += acc.len[b].0[j] as f64;
            bend64[j] += acc.bend[b].0[j] as f64;
            eb64[j] += acc.eb[b].0[j] as f64;
        }
    }
    for j in 0..W {
        let (len, bend, eb) = (len64[j], bend64[j], eb64[j]);
        let (peak, e1g, smin) = (acc.peak.0[j] as f64, acc.e1g.0[j] as f64, acc.smin.0[j] as f64);
        let (score_hi, score_lo) = acc.lim.scores(j, &t.test, t.dc_max, smin, acc.peak.0[j], p.rate.0[j]);
        let finite = (len + bend + eb + peak + e1g + smin + score_hi).is_finite();
        let (s_lo, s_hi) = (smin * (1.0 - 4.0 * U) - t.ds_max, smin * (1.0 + 4.0 * U) + t.ds_max);
        let surely_cusp = finite & (s_hi <= cusp_at * (1.0 - 1e-12));
        let maybe_cusp = s_lo <= cusp_at * (1.0 + 1e-12);
        let r_bar = t.ds_max / smin + 4.0 * U;
        let known = finite & (smin > 0.0) & (r_bar <= RG);
        let broken = known & (score_lo > 1.0 + SLACK as f64);
        let kept = known & (score_hi < 1.0 - SLACK as f64) & !maybe_cusp;
        class[j] = if surely_cusp | broken {
            1
        } else if kept {
            0
        } else {
            2
        };
        let e_len = h * (t.ds_all + 25.0 * U * len);
        let e_bend = h * (4.8 * eb + bend * (7.9 * r_bar + 45.0 * U));
        let e_peak = e1g + (3.1 * r_bar + 8.0 * U) * peak;
        let tc = turn_cost[j];
        let cost = len * h + l * scale * (bend * h) + 2.0 * scale * l * peak + tc;
        let err = e_len + l * scale * e_bend + 2.0 * scale * l * e_peak + 1e-12 * (cost.abs() + tc.abs() + 1.0);
        lo[j] = if known { cost - err } else { f64::NEG_INFINITY };
        hi[j] = if known { cost + err } else { f64::INFINITY };
    }
    std::array::from_fn(|j| Approx {
        class: [Class::Feasible, Class::Infeasible, Class::Unknown][class[j] as usize],
        lo: lo[j],
        hi: hi[j],
    })
}

impl Table {
    /// The closed-form sum of c' over the samples after the screened ones, per lane, in f32:
    /// within `rest_err` of the reference's per component (the basis is linear).
    #[inline(always)]
    pub fn rest_sum(&self, p: &Lanes) -> [F8; 2] {
        let s = |x: f64| F8::splat(x as f32);
        let (b, c) = (s(self.rest_b), s(self.rest_c));
        [s(self.rest_d[0]) + b * p.v0x + c * p.v1x, s(self.rest_d[1]) + b * p.v0y + c * p.v1y]
    }
}

/// The time law's rate pi / T of a horizon T, in f32.
pub(super) fn rate(horizon: f64) -> f32 {
    (PI / horizon) as f32
}

#[allow(dead_code)]
const _: () = assert!(COARSE_SAMPLES <= BLOCK, "coarse sums stay in f32 blocks");
