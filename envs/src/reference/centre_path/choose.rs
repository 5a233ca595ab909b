//! The planner's fast path: the exhaustive reference's choice, decided from the f32 look of
//! `approx.rs` wherever its intervals decide it, and from exact assessments of the few
//! candidates they leave open.
//!
//! Steps (coarse grid): every candidate is looked at on its [`SCREENED`] goal-end samples (a
//! lower bound on its cost, or a limit it surely breaks); the eight with the lowest bounds are
//! looked at in full, which sets `T`, the eighth lowest upper bound of a surely feasible
//! candidate; then every candidate whose bound is at most `T`. A candidate is out if it surely
//! breaks a limit or its cost is surely above `T` (eight feasible ones surely beat it); in if
//! at most seven others could beat it; the rest ("open") are assessed exactly and the best of
//! them fill the places left. The eight are then looked at on the fine grid: if one of them is
//! surely feasible and surely cheaper than every other that may be feasible, it ranks first
//! whatever the order, and wins. Anything else (fewer than eight surely feasible, a fine pass
//! the look cannot decide) goes to exact assessments: None, or the exact fine pass.

use super::approx::{approx, rate, run, Acc, Approx, Class, Lanes, Table, F8, SCREENED, W};
use super::lanes::{self, Bound};
use super::search::{rank, Figures, Grid, Search, FINE_CANDIDATES};
use super::{margin, PlanLimits, TopCosts};
use std::cmp::Ordering;

/// Counters of how the fast path went (tuning aid, tests only).
#[cfg(test)]
pub(super) mod stats {
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
    pub static COUNTS: [AtomicUsize; 8] = [const { AtomicUsize::new(0) }; 8];
    pub fn add(i: usize, n: usize) {
        COUNTS[i].fetch_add(n, Relaxed);
    }
}
#[cfg(not(test))]
mod stats {
    #[inline(always)]
    pub fn add(_: usize, _: usize) {}
}

/// The lanes of candidates `ids` (repeated to fill a vector).
fn lanes_of(s: &Search, ids: &[usize]) -> Lanes {
    let mut p = Lanes { v0x: F8([0.0; W]), v0y: F8([0.0; W]), v1x: F8([0.0; W]), v1y: F8([0.0; W]), rate: F8([0.0; W]) };
    for j in 0..W {
        let i = ids[j.min(ids.len() - 1)];
        let (v0, v1) = s.tangents(i);
        p.v0x.0[j] = v0.x as f32;
        p.v0y.0[j] = v0.y as f32;
        p.v1x.0[j] = v1.x as f32;
        p.v1y.0[j] = v1.y as f32;
        p.rate.0[j] = rate(s.groups[i / super::search::GROUP].law.horizon);
    }
    p
}

fn turn_cost(s: &Search, i: usize) -> f64 {
    s.groups[i / super::search::GROUP].turn_cost
}

/// The full coarse look at candidates `ids` (at most [`W`]).
fn look(s: &Search, t: &Table, ids: &[usize], out: &mut [Option<Approx>]) {
    if ids.is_empty() {
        return;
    }
    let p = lanes_of(s, ids);
    let mut acc = Acc::default();
    run(t, &p, 0, t.len(), &mut acc);
    let a = approx(t, &acc, s.reach, s.l, &turn_costs(s, ids), None);
    for (j, &i) in ids.iter().enumerate() {
        out[i] = Some(a[j]);
    }
}

/// The turn costs of lanes `ids` (repeated to fill a vector).
fn turn_costs(s: &Search, ids: &[usize]) -> [f64; W] {
    std::array::from_fn(|j| turn_cost(s, ids[j.min(ids.len() - 1)]))
}

/// The exact figures of candidate `i` on `grid`, as `assess` gives them (turn included).
fn exact(s: &Search, i: usize, limits: &PlanLimits, grid: &Grid, terms: &mut lanes::Terms) -> Figures {
    let c = s.candidate(i);
    let bound = Bound { cost: f64::INFINITY, drop_infeasible: false };
    let mut f = lanes::assess(&c.path, s.reach, limits, bound, grid, terms);
    f.cost += c.turn_cost;
    f
}

/// The reference's choice among the candidates, or None where it takes the exact planner.
pub(super) fn choose(s: &Search, limits: &PlanLimits) -> Option<usize> {
    let n = s.len();
    let d = s.p1 - s.p0;
    let coarse = Table::new(false, [d.x, d.y], s.reach, s.l, limits);
    // screening
    let mut lb = vec![f64::INFINITY; n];
    let mut open = Vec::with_capacity(n);
    for first in (0..n).step_by(W) {
        let ids: [usize; W] = std::array::from_fn(|j| (first + j).min(n - 1));
        let p = lanes_of(s, &ids);
        let mut acc = Acc::default();
        run(&coarse, &p, 0, SCREENED, &mut acc);
        let rest = coarse.rest_sum(&p);
        let looks = approx(&coarse, &acc, s.reach, s.l, &turn_costs(s, &ids), Some(rest));
        for (j, a) in looks.into_iter().enumerate().take(n - first) {
            let i = first + j;
            if a.class != Class::Infeasible {
                lb[i] = a.lo;
                open.push(i);
            }
        }
    }
    // the eight most promising first, then all that may still make the eight
    let mut full: Vec<Option<Approx>> = vec![None; n];
    let mut top = TopCosts::default();
    let mut first = [usize::MAX; FINE_CANDIDATES];
    let mut firsts = 0;
    for &i in &open {
        if firsts < FINE_CANDIDATES || lb[i] < lb[first[firsts - 1]] {
            let mut at = firsts.min(FINE_CANDIDATES - 1);
            while at > 0 && lb[first[at - 1]] > lb[i] {
                first[at] = first[at - 1];
                at -= 1;
            }
            first[at] = i;
            firsts = (firsts + 1).min(FINE_CANDIDATES);
        }
    }
    let record = |full: &[Option<Approx>], ids: &[usize], top: &mut TopCosts| {
        for &i in ids {
            if let Some(a) = full[i] {
                if a.class == Class::Feasible {
                    top.insert(a.hi);
                }
            }
        }
    };
    look(s, &coarse, &first[..firsts], &mut full);
    record(&full, &first[..firsts], &mut top);
    let threshold = |top: &TopCosts| if top.len < FINE_CANDIDATES { f64::INFINITY } else { top.costs[FINE_CANDIDATES - 1] };
    let mut batch = Vec::with_capacity(W);
    for &i in &open {
        if full[i].is_none() && lb[i] <= threshold(&top) {
            batch.push(i);
            if batch.len() == W {
                look(s, &coarse, &batch, &mut full);
                record(&full, &batch, &mut top);
                batch.clear();
            }
        }
    }
    if !batch.is_empty() {
        look(s, &coarse, &batch, &mut full);
        record(&full, &batch, &mut top);
    }
    stats::add(0, 1);
    stats::add(1, open.len());
    stats::add(2, full.iter().filter(|a| a.is_some()).count());
    if top.len < FINE_CANDIDATES {
        stats::add(3, 1);
        return None;
    }
    let t = threshold(&top);
    // the candidates that may make the eight, and those surely in
    let maybe: Vec<(usize, Approx)> = open
        .iter()
        .filter_map(|&i| full[i].map(|a| (i, a)))
        .filter(|(_, a)| a.class != Class::Infeasible && a.lo <= t)
        .collect();
    let mut eight = Vec::with_capacity(FINE_CANDIDATES);
    let mut undecided = Vec::new();
    for &(i, a) in &maybe {
        let rivals = maybe.iter().filter(|(j, b)| *j != i && b.lo <= a.hi).count();
        if a.class == Class::Feasible && a.hi <= t && rivals < FINE_CANDIDATES {
            eight.push(i);
        } else {
            undecided.push(i);
        }
    }
    let mut terms = lanes::Terms::default();
    stats::add(4, undecided.len());
    if eight.len() < FINE_CANDIDATES {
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
    let p = lanes_of(s, &eight);
    let mut acc = Acc::default();
    run(&fine, &p, 0, fine.len(), &mut acc);
    let looks = approx(&fine, &acc, s.reach, s.l, &turn_costs(s, &eight), None);
    let best = (0..FINE_CANDIDATES)
        .filter(|&j| looks[j].class == Class::Feasible)
        .min_by(|&a, &b| looks[a].hi.total_cmp(&looks[b].hi));
    if let Some(w) = best {
        let beats_all = (0..FINE_CANDIDATES)
            .all(|j| j == w || looks[j].class == Class::Infeasible || looks[j].lo > looks[w].hi);
        if beats_all {
            return Some(eight[w]);
        }
    }
    stats::add(5, 1);
    Some(exact_fine(s, &eight, limits, &mut terms))
}

/// The exhaustive reference's fine pass over `eight` (the best eight of the coarse pass, any
/// order): their exact coarse figures give the reference's order, then the fine figures, the
/// lowest-ranked winning, ties to the earlier.
fn exact_fine(s: &Search, eight: &[usize], limits: &PlanLimits, terms: &mut lanes::Terms) -> usize {
    let mut order: Vec<(usize, Figures)> =
        eight.iter().map(|&i| (i, exact(s, i, limits, Grid::coarse(), terms))).collect();
    order.sort_by(|(i, a), (j, b)| rank(a, b).then(i.cmp(j)));
    let mut best: Option<(usize, Figures)> = None;
    for &(i, _) in &order {
        let tc = turn_cost(s, i);
        let cost = match best {
            Some((_, b)) if b.feasible => margin(b.cost, tc),
            _ => f64::INFINITY,
        };
        let c = s.candidate(i);
        let bound = Bound { cost, drop_infeasible: false };
        let mut f = lanes::assess(&c.path, s.reach, limits, bound, Grid::fine(), terms);
        f.cost += tc;
        if best.as_ref().is_none_or(|(_, b)| rank(&f, b) == Ordering::Less) {
            best = Some((i, f));
        }
    }
    best.expect("eight candidates").0
}
