//! The reward: dense shaping by pose error and control effort, a terminal term on the final
//! pose error.
//!
//! With `p` the centre's distance to the goal (m), `e` the heading error, `a` the normalised
//! action applied, `dt` the control period and `tau` the horizon:
//!
//! `r = -(dt / tau) * (w_pos * p + w_head * (1 - cos e) + w_eff * |a|^2)`
//!
//! and on the final step (t = tau, or leaving the arena) additionally
//! `-w_term * (w_pos * p + w_head * (1 - cos e))`, and `-w_exit` when the arena was left.
//! Summed over an episode the dense part is a time average, so it does not scale with the
//! control period.

use super::config::RewardWeights;

/// Dense reward of one step; `cos_e` is the cosine of the heading error.
#[inline]
pub fn dense(w: &RewardWeights, dist: f64, cos_e: f64, a: [f64; 2], dt: f64, tau: f64) -> f64 {
    -(dt / tau) * (w.position * dist + w.heading * (1.0 - cos_e) + w.effort * (a[0] * a[0] + a[1] * a[1]))
}

/// Terminal reward at the final step.
#[inline]
pub fn terminal(w: &RewardWeights, dist: f64, cos_e: f64, left_arena: bool) -> f64 {
    -w.terminal * (w.position * dist + w.heading * (1.0 - cos_e)) - if left_arena { w.exit } else { 0.0 }
}
