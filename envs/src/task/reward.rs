//! The reward: potential-based shaping of the pose error (Ng, Harada and Russell 1999), a bonus
//! for each step within the success tolerance, and an effort penalty.
//!
//! Poses are compared in the goal frame as the observation holds them, in `f32`:
//! `[x, y, cos e, sin e]`, the goal being `[0, 0, 1, 0]`. With `p` the centre's distance to the
//! goal (m), `h = |(cos e, sin e) - (1, 0)| = 2 |sin(e / 2)|` the heading distance (~|e| in rad
//! near the goal) and the potential `phi = -(p + w_head * h)`:
//!
//! `r = w_shape * (gamma * phi(s') - phi(s)) + w_success * 1{s' within tolerance}
//!      - w_effort * |a|^2 - w_exit * 1{s' left the arena}`
//!
//! where `a` is the normalised command applied over the step; in residual mode
//! `- w_correction * |c|^2` of the correction `c` (the action) is subtracted too, and with a
//! `tracking` weight `- w_tracking * |z - z^d|`, the baseline's tracking error (5) after the step. With the default `gamma = 1` the
//! shaping term of an episode sums to `phi(s_T) - phi(s_0)`, the pose error removed, so returns
//! compare across policies, each step is paid for the progress it makes, and standing still
//! earns nothing; the bonus pays for arriving early and staying. With `gamma` set to the
//! learner's discount the shaping is exactly policy-invariant (Ng, Harada and Russell 1999), at
//! the price of paying `(1 - gamma) |phi|` for each step spent away from the goal. Every operation is an `f32`
//! add, multiply or square root, so the goal env's `compute_reward` (NumPy, `float32`) reproduces
//! the served reward bit for bit from the achieved and desired goals.
//!
//! The `goal` form (the goal env's, for Hindsight Experience Replay, which re-evaluates rewards
//! from goals alone) is `r = -w_distance * (p + w_head * h) + w_success * 1{s' within tolerance}`
//! between the reached pose and the goal: no previous pose, command or arena in it.

use super::config::{RewardForm, RewardWeights, SuccessTolerance};

/// A pose in the goal frame of the episode: `[x m, y m, cos e, sin e]`, as in the observation.
pub type GoalPose = [f32; 4];

/// The goal of every episode in its own goal frame.
pub const ORIGIN: GoalPose = [0.0, 0.0, 1.0, 0.0];

/// Centre distance and heading distance between an achieved and a desired pose.
#[inline]
pub fn distances(achieved: &GoalPose, desired: &GoalPose) -> (f32, f32) {
    let (dx, dy) = (achieved[0] - desired[0], achieved[1] - desired[1]);
    let (dc, ds) = (achieved[2] - desired[2], achieved[3] - desired[3]);
    ((dx * dx + dy * dy).sqrt(), (dc * dc + ds * ds).sqrt())
}

/// The heading tolerance as a heading distance: `2 sin(tol / 2)`, exact for |e| <= tol.
pub fn heading_tolerance(tol: &SuccessTolerance) -> f32 {
    (2.0 * (0.5 * tol.heading_deg.to_radians()).sin()) as f32
}

/// True when `achieved` is within the tolerance of `desired`; `heading_tol` from
/// [`heading_tolerance`].
#[inline]
pub fn within(achieved: &GoalPose, desired: &GoalPose, tol: &SuccessTolerance, heading_tol: f32) -> bool {
    let (p, h) = distances(achieved, desired);
    p <= tol.position_m as f32 && h <= heading_tol
}

/// The potential `phi = -(p + w_head * h)`.
#[inline]
pub fn potential(w: &RewardWeights, achieved: &GoalPose, desired: &GoalPose) -> f32 {
    let (p, h) = distances(achieved, desired);
    -(p + w.heading as f32 * h)
}

/// The residual mode's extra term: `-w_correction * |c|^2` for the correction `c` (the action,
/// clipped), added to [`step_reward`].
#[inline]
pub fn correction_penalty(w: &RewardWeights, c: [f32; 2]) -> f32 {
    w.correction as f32 * (c[0] * c[0] + c[1] * c[1])
}

/// The optional tracking term: `-w_tracking * |z - z^d|` for the baseline's tracking error (5)
/// after the step, m, added to [`step_reward`].
#[inline]
pub fn tracking_penalty(w: &RewardWeights, error_m: f32) -> f32 {
    w.tracking as f32 * error_m
}

/// Reward of one step from `before` to `after` with the normalised command `applied`.
#[inline]
pub fn step_reward(
    w: &RewardWeights,
    before: &GoalPose,
    after: &GoalPose,
    success: bool,
    applied: [f32; 2],
    left_arena: bool,
) -> f32 {
    let bonus = if success { 1.0f32 } else { 0.0 };
    if w.form == RewardForm::Goal {
        return w.distance as f32 * potential(w, after, &ORIGIN) + w.success as f32 * bonus;
    }
    let shaping = w.gamma as f32 * potential(w, after, &ORIGIN) - potential(w, before, &ORIGIN);
    let exit = if left_arena { 1.0f32 } else { 0.0 };
    w.shaping as f32 * shaping + w.success as f32 * bonus
        - w.effort as f32 * (applied[0] * applied[0] + applied[1] * applied[1])
        - w.exit as f32 * exit
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heading_distance_is_the_chord_and_the_tolerance_matches_degrees() {
        let e = 0.3f64;
        let (_, h) = distances(&[0.0, 0.0, e.cos() as f32, e.sin() as f32], &ORIGIN);
        assert!((f64::from(h) - 2.0 * (e / 2.0).sin()).abs() < 1e-6, "{h}");
        let tol = SuccessTolerance { position_m: 0.05, heading_deg: 5.0 };
        let ht = heading_tolerance(&tol);
        let at = |deg: f64| {
            let r = deg.to_radians();
            [0.01, -0.02, r.cos() as f32, r.sin() as f32]
        };
        assert!(within(&at(4.9), &ORIGIN, &tol, ht));
        assert!(within(&at(-4.9), &ORIGIN, &tol, ht));
        assert!(!within(&at(5.1), &ORIGIN, &tol, ht));
        assert!(!within(&[0.05, 0.01, 1.0, 0.0], &ORIGIN, &tol, ht));
    }

    #[test]
    fn progress_pays_and_the_bonus_and_penalties_add() {
        let w = RewardWeights::default();
        let far = [2.0, 0.0, 1.0, 0.0];
        let near = [1.9, 0.0, 1.0, 0.0];
        let r_in = step_reward(&w, &far, &near, false, [0.0; 2], false);
        let r_out = step_reward(&w, &near, &far, false, [0.0; 2], false);
        assert!((r_in - 1.0).abs() < 1e-5 && (r_out + 1.0).abs() < 1e-5, "{r_in} {r_out}");
        let discounted = RewardWeights { gamma: 0.99, ..w };
        let r = step_reward(&discounted, &far, &far, false, [0.0; 2], false);
        assert!((r - 10.0 * 0.01 * 2.0).abs() < 1e-5, "gamma < 1 pays (1 - gamma) |phi| for standing: {r}");
        let at = [0.0, 0.0, 1.0, 0.0];
        assert_eq!(step_reward(&w, &at, &at, true, [0.0; 2], false), w.success as f32);
        let r = step_reward(&w, &at, &at, false, [1.0, -1.0], true);
        assert!((r - (-2.0 * w.effort as f32 - w.exit as f32)).abs() < 1e-6, "{r}");
        let goal = RewardWeights { form: RewardForm::Goal, ..w };
        let r = step_reward(&goal, &far, &near, false, [1.0, 1.0], true);
        assert!((r + 0.1 * 1.9).abs() < 1e-6, "the goal form sees the reached pose only: {r}");
    }
}
