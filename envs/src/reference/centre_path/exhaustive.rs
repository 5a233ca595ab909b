//! The centre planner's reference: every candidate assessed on every sample, no pruning. It
//! defines which plan the planner must choose; [`super::plan`] reaches the same choice with a
//! fraction of the work (tests pin the two together, the bench prints their cost ratio).

use super::search::{assess, best_few, candidates, rank, Grid};
use super::{CentrePlan, PlanLimits};
use crate::robot::Pose;
use std::cmp::Ordering;

/// Plans the centre from `start` to `goal` over `tau` by brute force: a coarse pass over every
/// candidate, then a fine pass over the best few; the lowest-ranked fine figures win, ties to the
/// better coarse rank.
pub fn plan(start: &Pose, goal: &Pose, tau: f64, l: f64, limits: &PlanLimits) -> CentrePlan {
    let Some((all, reach)) = candidates(start, goal, tau, l) else {
        return CentrePlan::rotate_to(start, goal);
    };
    let figures: Vec<_> = all
        .iter()
        .map(|c| {
            let mut f = assess(&c.path, reach, limits, Grid::coarse());
            f.cost += c.turn_cost;
            f
        })
        .collect();
    let mut best = None;
    for i in best_few(&figures) {
        let c = &all[i];
        let mut f = assess(&c.path, reach, limits, Grid::fine());
        f.cost += c.turn_cost;
        if best.as_ref().is_none_or(|(_, b)| rank(&f, b) == Ordering::Less) {
            best = Some((c, f));
        }
    }
    let (c, _) = best.expect("the grid is not empty");
    CentrePlan::Path { turn: c.turn, path: c.path, direction: c.dir }
}

#[cfg(test)]
mod tests {
    use super::super::search::{assess, candidates, Grid, FINE_CANDIDATES};
    use super::*;
    use rand::{Rng, SeedableRng};
    use std::f64::consts::PI;

    /// A random planning problem: start within `half` of a random goal, any headings.
    fn problem(rng: &mut impl Rng, half: f64) -> (Pose, Pose) {
        let goal = Pose::new(rng.gen_range(-3.0..3.0), rng.gen_range(-3.0..3.0), rng.gen_range(0.0..2.0 * PI));
        let start =
            Pose::new(goal.x + rng.gen_range(-half..half), goal.y + rng.gen_range(-half..half), rng.gen_range(-PI..PI));
        (start, goal)
    }

    /// Feasible candidates of the coarse pass: below [`FINE_CANDIDATES`], the planner cannot
    /// prune at all, so the pinning below must meet such problems too.
    fn feasible_coarse(start: &Pose, goal: &Pose, tau: f64, l: f64, limits: &PlanLimits) -> usize {
        let (all, reach) = candidates(start, goal, tau, l).unwrap();
        all.iter().filter(|c| assess(&c.path, reach, limits, Grid::coarse()).feasible).count()
    }

    #[test]
    fn planner_chooses_exactly_the_exhaustive_plan() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let (mut few_feasible, mut checked) = (0, 0);
        // the task's defaults (tau 30 s, l 0.1 m, starts within 5 m), then near and far starts,
        // short and long horizons, other offsets and tight limits
        for (n, half, taus, ls, limits) in [
            (4000, 5.0, (30.0, 30.0), (0.1, 0.1), PlanLimits::default()),
            (1000, 0.8, (30.0, 30.0), (0.1, 0.1), PlanLimits::default()),
            (1000, 20.0, (5.0, 60.0), (0.1, 0.1), PlanLimits::default()),
            (1000, 6.0, (3.0, 40.0), (0.02, 0.6), PlanLimits::default()),
            (1000, 6.0, (5.0, 30.0), (0.1, 0.3), PlanLimits { v_max: 0.3, w_max: 0.5 }),
        ] {
            for _ in 0..n {
                let (start, goal) = problem(&mut rng, half);
                let tau = rng.gen_range(taus.0..=taus.1);
                let l = rng.gen_range(ls.0..=ls.1);
                let fast = super::super::plan(&start, &goal, tau, l, &limits);
                let reference = plan(&start, &goal, tau, l, &limits);
                assert_eq!(fast, reference, "start {start:?} goal {goal:?} tau {tau} l {l} {limits:?}");
                checked += 1;
                if feasible_coarse(&start, &goal, tau, l, &limits) < FINE_CANDIDATES {
                    few_feasible += 1;
                }
            }
        }
        assert!(few_feasible >= 50, "only {few_feasible} of {checked} problems without pruning");
    }

    #[test]
    fn portable_and_vector_code_choose_alike() {
        use std::sync::atomic::Ordering::Relaxed;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
        let limits = PlanLimits::default();
        let problems: Vec<_> = (0..300).map(|_| problem(&mut rng, 5.0)).collect();
        let vector: Vec<_> = problems.iter().map(|(s, g)| super::super::plan(s, g, 30.0, 0.1, &limits)).collect();
        super::super::lanes::PORTABLE_ONLY.store(true, Relaxed);
        let portable: Vec<_> = problems.iter().map(|(s, g)| super::super::plan(s, g, 30.0, 0.1, &limits)).collect();
        super::super::lanes::PORTABLE_ONLY.store(false, Relaxed);
        assert_eq!(vector, portable);
        for ((s, g), p) in problems.iter().zip(&portable) {
            assert_eq!(*p, plan(s, g, 30.0, 0.1, &limits));
        }
    }

    #[test]
    fn start_at_the_goal_turns_on_the_spot_in_both() {
        let (start, goal) = (Pose::new(1.0, -2.0, 0.5), Pose::new(1.0, -2.0, -2.5));
        let limits = PlanLimits::default();
        let p = plan(&start, &goal, 30.0, 0.1, &limits);
        assert_eq!(p, super::super::plan(&start, &goal, 30.0, 0.1, &limits));
        assert_eq!(p, CentrePlan::Rotate { from: 0.5, to: 0.5 + crate::angle::wrap(-3.0) });
    }
}
