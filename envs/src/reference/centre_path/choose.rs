//! The planner's fast path: the exhaustive reference's choice, decided from the f32 look of
//! `approx.rs` wherever its intervals decide it, and from exact assessments of the few
//! candidates they leave open.
//!
//! Steps (coarse grid): every candidate is screened on its goal-end samples
//! (`approx::SCREENED`: a lower bound on its cost, or a limit it surely breaks); once eight
//! candidates are surely feasible the eighth lowest upper bound among them is `T` (infinite
//! before), and every candidate whose bound is at most `T` is looked at in full, the lowest
//! bounds first (passes with rising cuts, [`CUTS`], so that `T` is tight early). A candidate
//! is out if it surely breaks a limit or its cost is surely above `T` (eight feasible ones
//! surely beat it); in if at most seven others could beat it; the rest ("undecided") are
//! assessed exactly and the best of them fill the places left. The eight are then looked at
//! on the fine grid: if one of them is surely feasible and surely cheaper than every other
//! that may be feasible, it ranks first whatever the order, and wins.
//! Anything else goes to exact assessments: with fewer than eight surely feasible candidates,
//! None (the caller runs the exact planner); where the fine look cannot name the winner, the
//! exact fine pass over the candidates it cannot rule out.

use super::approx::{approx, rate, run, screen, Acc, AllLanes, Approx, Class, Lanes, Table, F8, W};
use super::lanes::{self, Bound};
use super::search::{rank, Figures, Grid, Search, FINE_CANDIDATES, GAINS, GROUP, GROUPS};
use super::{margin, PlanLimits, TopCosts};
use std::cmp::Ordering;

/// Every candidate's lane parameters (the f64 tangents rounded once), its turn cost, and
/// what the looks found so far.
struct Book {
    v0x: [f32; N],
    v0y: [f32; N],
    v1x: [f32; N],
    v1y: [f32; N],
    rate: [f32; GROUPS],
    turn_cost: [f64; GROUPS],
    /// The rate and turn cost per candidate.
    rates: [f32; N],
    turn_costs: [f32; N],
    /// The full coarse looks, in the order taken.
    looks: Vec<(usize, Approx)>,
}

/// The cuts of the passes over the screening bounds before the last, as multiples of the
/// lowest bound: on the benchmark's problems they leave ~57 full looks per plan instead of
/// ~77 in one pass (54 have a bound below the final threshold).
const CUTS: [f64; 3] = [1.1, 1.2, 1.3];

/// Candidates per problem.
const N: usize = GROUPS * GROUP;

impl Book {
    /// The book of the candidates of `s`, nothing looked at yet.
    #[cfg(test)]
    fn new(s: &Search) -> Self {
        let mut book = Book::empty();
        book.fill(s);
        book
    }

    /// A book to [`Book::fill`] (apart, so that the caller's book is filled where it is: a
    /// book returned filled was copied, 10 KB per plan).
    #[inline(always)]
    fn empty() -> Self {
        Book {
            v0x: [0.0; N],
            v0y: [0.0; N],
            v1x: [0.0; N],
            v1y: [0.0; N],
            rate: [0.0; GROUPS],
            turn_cost: [0.0; GROUPS],
            rates: [0.0; N],
            turn_costs: [0.0; N],
            looks: Vec::with_capacity(128),
        }
    }

    /// The lane parameters and turn costs of the candidates of `s`.
    #[inline(always)]
    fn fill(&mut self, s: &Search) {
        let book = self;
        // the tangents of `Search::tangents`, (gain * reach) * unit vector, group by group: the
        // start tangent follows the first gain, the goal tangent the second
        let scaled = GAINS.map(|g| g * s.reach);
        for (g, group) in s.groups.iter().enumerate() {
            let v1x = scaled.map(|k| (k * group.e1.x) as f32);
            let v1y = scaled.map(|k| (k * group.e1.y) as f32);
            for (a, &k) in scaled.iter().enumerate() {
                let at = g * GROUP + a * GAINS.len();
                let run = at..at + GAINS.len();
                book.v0x[run.clone()].fill((k * group.e0.x) as f32);
                book.v0y[run.clone()].fill((k * group.e0.y) as f32);
                book.v1x[run.clone()].copy_from_slice(&v1x);
                book.v1y[run].copy_from_slice(&v1y);
            }
        }
        for (g, group) in s.groups.iter().enumerate() {
            book.rate[g] = rate(group.law.horizon);
            book.turn_cost[g] = group.turn_cost;
            book.rates[g * GROUP..(g + 1) * GROUP].fill(book.rate[g]);
            book.turn_costs[g * GROUP..(g + 1) * GROUP].fill(group.turn_cost as f32);
        }
    }

    /// The lanes of candidates `ids` (the last repeated to fill a vector), and their turn costs.
    fn lanes(&self, ids: &[usize]) -> (Lanes, [f64; W]) {
        let z = F8([0.0; W]);
        let mut p = Lanes { v0x: z, v0y: z, v1x: z, v1y: z, rate: z };
        let mut tc = [0.0; W];
        for j in 0..W {
            let i = ids[j.min(ids.len() - 1)];
            (p.v0x.0[j], p.v0y.0[j], p.v1x.0[j], p.v1y.0[j]) = (self.v0x[i], self.v0y[i], self.v1x[i], self.v1y[i]);
            p.rate.0[j] = self.rate[i / GROUP];
            tc[j] = self.turn_cost[i / GROUP];
        }
        (p, tc)
    }

    /// The full coarse look at candidates `ids` (at most [`W`]); the surely feasible ones' upper
    /// bounds into `top`.
    fn look(&mut self, s: &Search, t: &Table, ids: &[usize], top: &mut TopCosts) {
        if ids.is_empty() {
            return;
        }
        let (p, tc) = self.lanes(ids);
        let mut acc = Acc::default();
        run(t, &p, 0, t.len(), &mut acc);
        let a = approx(t, &acc, &p, s.reach, s.l, &tc);
        for (j, &i) in ids.iter().enumerate() {
            self.looks.push((i, a[j]));
            if a[j].class == Class::Feasible {
                top.insert(a[j].hi);
            }
        }
    }
}

/// Bit j set where `chunk[j] <= t` (a NaN never passes), for the [`W`] values of `chunk`.
///
/// In SSE, part of every x86_64 CPU: the compiler assembled the bits of the plain loop one by
/// one (a fifth of the bookkeeping's time).
#[inline(always)]
fn passing(chunk: &[f32], t: f32) -> u32 {
    assert_eq!(chunk.len(), W);
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_cmple_ps, _mm_loadu_ps, _mm_movemask_ps, _mm_set1_ps};
        // SAFETY: SSE is part of x86_64, and the loads read the chunk's 8 values
        unsafe {
            let t = _mm_set1_ps(t);
            let lo = _mm_movemask_ps(_mm_cmple_ps(_mm_loadu_ps(chunk.as_ptr()), t));
            let hi = _mm_movemask_ps(_mm_cmple_ps(_mm_loadu_ps(chunk.as_ptr().add(4)), t));
            (lo | hi << 4) as u32
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    chunk.iter().enumerate().fold(0u32, |m, (j, &b)| m | (u32::from(b <= t) << j))
}

/// The exact figures of candidate `i` on `grid`, as `assess` gives them (turn included).
fn exact(s: &Search, i: usize, limits: &PlanLimits, grid: &Grid, terms: &mut lanes::Terms) -> Figures {
    let c = s.candidate(i);
    let bound = Bound { cost: f64::INFINITY, drop_infeasible: false, excess: f64::INFINITY };
    let mut f = lanes::assess(&c.path, s.reach, limits, bound, grid, terms);
    f.cost += c.turn_cost;
    f
}

/// The reference's choice among the candidates, or None where it takes the exact planner.
pub(super) fn choose(s: &Search, limits: &PlanLimits) -> Option<usize> {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") && !lanes::portable_only() {
        // SAFETY: the CPU has AVX2, checked just above.
        return unsafe { choose_avx2(s, limits) };
    }
    choose_portable(s, limits)
}

/// [`choose`] compiled for AVX2: the bookkeeping (the per-problem tables, the lane
/// parameters, the passes over the bounds) inlined into it runs four f64 or eight f32 lanes
/// wide instead of SSE2's two or four. No fused multiply-add is enabled (and Rust never fuses
/// on its own), so every figure is the same bits as the portable code's.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn choose_avx2(s: &Search, limits: &PlanLimits) -> Option<usize> {
    choose_portable(s, limits)
}

#[inline(always)]
fn choose_portable(s: &Search, limits: &PlanLimits) -> Option<usize> {
    let d = s.p1 - s.p0;
    let coarse = Table::new(false, [d.x, d.y], s.reach, s.l, limits);
    let mut book = Book::empty();
    book.fill(s);
    // screening: the goal-end samples of every candidate
    let all = AllLanes {
        v0x: &book.v0x,
        v0y: &book.v0y,
        v1x: &book.v1x,
        v1y: &book.v1y,
        rate: &book.rates,
        turn_cost: &book.turn_costs,
    };
    // every candidate's bound, NaN where a limit is surely broken or once looked at in full
    // (no test passes NaN): no list of the candidates left, whose test is unpredictable
    let mut bound = [0.0f32; N];
    screen(&coarse, &all, s.reach, s.l, &mut bound);
    // the candidates that may still make the eight in full, lowest bounds first (should
    // fewer than eight be surely feasible, all until eight are)
    let mut top = TopCosts::default();
    let mut batch = [0usize; W];
    // the lowest bound (NaNs left out: no comparison passes them), eight lanes at a time
    let mut mins = [f32::INFINITY; W];
    for chunk in bound.chunks_exact(W) {
        for (m, &b) in mins.iter_mut().zip(chunk) {
            *m = if b < *m { b } else { *m };
        }
    }
    let lowest_bound = mins.iter().fold(f32::INFINITY, |m, &b| if b < m { b } else { m }) as f64;
    let threshold =
        |top: &TopCosts| if top.len < FINE_CANDIDATES { f64::INFINITY } else { top.costs[FINE_CANDIDATES - 1] };
    // the screening bounds are compared eight at a time into a mask whose set bits are the
    // batch's next candidates, in order; when a batch is looked at the threshold changes, and
    // the rest of the mask is tested again against the new one (the same tests, candidate by
    // candidate, as one pass with the threshold of the moment). In f32: an f32 bound is at
    // most the f64 threshold t exactly where it is at most the largest f32 not above t
    let below = |t: f64| {
        let t32 = t as f32;
        if t32 as f64 > t {
            t32.next_down()
        } else {
            t32
        }
    };
    // the passes look at the lowest bounds first: each takes only the bounds up to its cut
    // (a multiple of the lowest bound) as well as the threshold, so that the threshold is
    // tight before most candidates are tested against it; the last, with no cut, leaves out
    // only candidates whose bound passes the threshold (which only falls), as one pass would
    let mut len = 0;
    for cut in CUTS.map(|c| lowest_bound * c).into_iter().chain([f64::INFINITY]) {
        let mut t = below(threshold(&top).min(cut));
        for (c, chunk) in bound.chunks_exact_mut(W).enumerate() {
            let mut mask = passing(chunk, t);
            while mask != 0 {
                let j = mask.trailing_zeros() as usize;
                batch[len] = c * W + j;
                chunk[j] = f32::NAN;
                len += 1;
                mask &= mask - 1;
                if len == W {
                    book.look(s, &coarse, &batch, &mut top);
                    len = 0;
                    t = below(threshold(&top).min(cut));
                    mask &= passing(chunk, t);
                }
            }
        }
    }
    book.look(s, &coarse, &batch[..len], &mut top);
    if top.len < FINE_CANDIDATES {
        return None;
    }
    let t = threshold(&top);
    // the candidates that may make the eight, and those surely in
    // (filtered in place: no allocation)
    book.looks.retain(|(_, a)| a.class != Class::Infeasible && a.lo <= t);
    let maybe = &book.looks;
    let mut eight = Vec::with_capacity(FINE_CANDIDATES);
    let mut undecided = Vec::new();
    for &(i, a) in maybe {
        let rivals = maybe.iter().filter(|(j, b)| *j != i && b.lo <= a.hi).count();
        if a.class == Class::Feasible && a.hi <= t && rivals < FINE_CANDIDATES {
            eight.push(i);
        } else {
            undecided.push(i);
        }
    }
    if eight.len() < FINE_CANDIDATES {
        let mut terms = lanes::Terms::default();
        let mut exacts: Vec<(usize, Figures)> =
            undecided.iter().map(|&i| (i, exact(s, i, limits, Grid::coarse(), &mut terms))).collect();
        exacts.sort_by(|(i, a), (j, b)| rank(a, b).then(i.cmp(j)));
        let need = FINE_CANDIDATES - eight.len();
        eight.extend(exacts.iter().take(need).map(|&(i, _)| i));
    }
    if eight.len() != FINE_CANDIDATES {
        return None;
    }
    // the fine look at the eight
    let fine = Table::new(true, [d.x, d.y], s.reach, s.l, limits);
    let (p, tc) = book.lanes(&eight);
    let mut acc = Acc::default();
    run(&fine, &p, 0, fine.len(), &mut acc);
    let looks = approx(&fine, &acc, &p, s.reach, s.l, &tc);
    let best = (0..FINE_CANDIDATES)
        .filter(|&j| looks[j].class == Class::Feasible)
        .min_by(|&a, &b| looks[a].hi.total_cmp(&looks[b].hi));
    // with a surely feasible candidate known, the surely infeasible ones and those surely
    // costlier rank after it: they cannot win, whatever the order
    let beaten =
        |j: usize| best.is_some_and(|w| j != w && (looks[j].class == Class::Infeasible || looks[j].lo > looks[w].hi));
    let (mut contenders, mut len) = ([0usize; FINE_CANDIDATES], 0);
    for j in (0..FINE_CANDIDATES).filter(|&j| !beaten(j)) {
        contenders[len] = eight[j];
        len += 1;
    }
    if let [winner] = contenders[..len] {
        return Some(winner);
    }
    Some(exact_fine(s, &contenders[..len], limits, &mut lanes::Terms::default()))
}

/// The exhaustive reference's fine pass over `eight` (those of the best eight of the coarse pass
/// that may win, any order; leaving out candidates that rank after another changes no winner):
/// their exact coarse figures give the reference's order, then the fine figures, the
/// lowest-ranked winning, ties to the earlier.
fn exact_fine(s: &Search, eight: &[usize], limits: &PlanLimits, terms: &mut lanes::Terms) -> usize {
    let mut order: Vec<(usize, Figures)> =
        eight.iter().map(|&i| (i, exact(s, i, limits, Grid::coarse(), terms))).collect();
    order.sort_by(|(i, a), (j, b)| rank(a, b).then(i.cmp(j)));
    let mut best: Option<(usize, Figures)> = None;
    for &(i, _) in &order {
        let tc = s.groups[i / GROUP].turn_cost;
        let cost = match best {
            Some((_, b)) if b.feasible => margin(b.cost, tc),
            _ => f64::INFINITY,
        };
        let c = s.candidate(i);
        let bound = Bound { cost, drop_infeasible: false, excess: f64::INFINITY };
        let mut f = lanes::assess(&c.path, s.reach, limits, bound, Grid::fine(), terms);
        f.cost += tc;
        if best.as_ref().is_none_or(|(_, b)| rank(&f, b) == Ordering::Less) {
            best = Some((i, f));
        }
    }
    best.expect("eight candidates").0
}

#[cfg(test)]
mod tests {
    use super::super::search::assess;
    use super::*;
    use crate::robot::Pose;
    use rand::{Rng, SeedableRng};
    use std::f64::consts::PI;

    /// The f32 look's claims, checked against the exact assessment of every candidate of
    /// random problems (task defaults and the pinning test's harder mixes): intervals hold the
    /// exact cost, a surely feasible (infeasible) candidate is exactly so, and the screening
    /// bound is below the exact coarse cost where no limit is surely broken.
    #[test]
    fn the_f32_look_bounds_the_exact_figures() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        let (mut decided, mut checked) = (0usize, 0usize);
        for (n, half, taus, ls, limits) in [
            (60, 5.0, (30.0, 30.0), (0.1, 0.1), PlanLimits::default()),
            (30, 0.8, (30.0, 30.0), (0.1, 0.1), PlanLimits::default()),
            (30, 20.0, (5.0, 60.0), (0.1, 0.1), PlanLimits::default()),
            (30, 6.0, (3.0, 40.0), (0.02, 0.6), PlanLimits::default()),
            (30, 6.0, (5.0, 30.0), (0.1, 0.3), PlanLimits { v_max: 0.3, w_max: 0.5 }),
        ] {
            for _ in 0..n {
                let goal = Pose::new(rng.gen_range(-3.0..3.0), rng.gen_range(-3.0..3.0), rng.gen_range(0.0..2.0 * PI));
                let start = Pose::new(
                    goal.x + rng.gen_range(-half..half),
                    goal.y + rng.gen_range(-half..half),
                    rng.gen_range(-PI..PI),
                );
                let (tau, l) = (rng.gen_range(taus.0..=taus.1), rng.gen_range(ls.0..=ls.1));
                let s = Search::new(&start, &goal, tau, l).unwrap();
                let book = Book::new(&s);
                let d = s.p1 - s.p0;
                let coarse = Table::new(false, [d.x, d.y], s.reach, s.l, &limits);
                let fine = Table::new(true, [d.x, d.y], s.reach, s.l, &limits);
                let mut lb = [0.0f32; N];
                let all = AllLanes {
                    v0x: &book.v0x,
                    v0y: &book.v0y,
                    v1x: &book.v1x,
                    v1y: &book.v1y,
                    rate: &book.rates,
                    turn_cost: &book.turn_costs,
                };
                screen(&coarse, &all, s.reach, s.l, &mut lb);
                for first in (0..N).step_by(W) {
                    let ids: Vec<usize> = (first..first + W).collect();
                    let (p, tc) = book.lanes(&ids);
                    for (t, grid) in [(&coarse, Grid::coarse()), (&fine, Grid::fine())] {
                        let mut acc = Acc::default();
                        run(t, &p, 0, t.len(), &mut acc);
                        let looks = approx(t, &acc, &p, s.reach, s.l, &tc);
                        for (j, &i) in ids.iter().enumerate() {
                            let c = s.candidate(i);
                            let mut f = assess(&c.path, s.reach, &limits, grid);
                            f.cost += c.turn_cost;
                            let a = looks[j];
                            let at = format!(
                                "candidate {i} of {start:?} -> {goal:?} tau {tau} l {l} {limits:?}: {a:?} {f:?}"
                            );
                            assert!(
                                a.lo <= f.cost && f.cost <= a.hi || !f.cost.is_finite() && a.class != Class::Feasible,
                                "{at}"
                            );
                            match a.class {
                                Class::Feasible => assert!(f.feasible, "{at}"),
                                Class::Infeasible => assert!(!f.feasible, "{at}"),
                                Class::Unknown => {}
                            }
                            if std::ptr::eq(t, &coarse) {
                                let broken = lb[i].is_nan();
                                assert!(!broken || !f.feasible, "screening: {at}");
                                assert!(broken || lb[i] as f64 <= f.cost, "screening bound {}: {at}", lb[i]);
                            }
                            decided += usize::from(a.class != Class::Unknown);
                            checked += 1;
                        }
                    }
                }
            }
        }
        assert!(decided * 100 >= checked * 95, "only {decided} of {checked} looks decided");
    }
}
