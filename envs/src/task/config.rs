//! Per-session configuration of the pose-regulation task, with documented defaults.

use crate::disturbance::{DisturbanceModel, PoseNoise};
use crate::reference::ReferenceMode;
use serde::{Deserialize, Serialize};

/// Weights of the reward (see `reward.rs` for the formula).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardWeights {
    /// Per metre of centre distance to the goal, per unit of normalised time.
    pub position: f64,
    /// Per unit of (1 - cos heading error), per unit of normalised time.
    pub heading: f64,
    /// Per unit of |a|^2 (normalised action), per unit of normalised time.
    pub effort: f64,
    /// Multiplies the pose-error term once more at the final step (t = tau or leaving the arena).
    pub terminal: f64,
    /// Extra penalty for leaving the arena.
    pub exit: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        Self { position: 1.0, heading: 1.0, effort: 0.05, terminal: 10.0, exit: 10.0 }
    }
}

/// Configuration of a session of environments: fixed for its lifetime. Every field has a
/// default; reset options (`ResetOptions`) override the per-episode ones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TaskConfig {
    /// Horizon tau, s: the goal must be reached at t = tau (episode length).
    pub tau: f64,
    /// Control period, s (one env step). The paper uses 5 ms; 50 ms keeps episodes at 600 steps.
    pub control_period: f64,
    /// Virtual point offset l, m (used by the baselines and the reference observation).
    pub l: f64,
    /// |v| limit, m/s: action 1.0 maps to it; baselines are saturated to it too.
    pub v_max: f64,
    /// |w| limit, rad/s.
    pub w_max: f64,
    /// Random starts are uniform in goal + [-h, h]^2, h in m.
    pub start_half_width: f64,
    /// Random goal positions are uniform in [-h, h]^2 (0: the origin), m.
    pub goal_half_width: f64,
    /// The episode terminates when the centre leaves the disc of this radius around the goal, m.
    pub arena_radius: f64,
    /// Disturbance model drawn per episode.
    pub disturbance: DisturbanceModel,
    /// Sensor noise on the measured pose (observation and baselines).
    pub noise: PoseNoise,
    /// Reference the baselines track and the observation reports.
    pub reference: ReferenceMode,
    /// Append the baseline reference (z^d - z and dz^d, goal frame) to the observation.
    pub include_reference: bool,
    pub reward: RewardWeights,
}

impl Default for TaskConfig {
    fn default() -> Self {
        Self {
            tau: crate::scenario::PAPER_TAU,
            control_period: 0.05,
            l: crate::scenario::PAPER_L,
            v_max: 1.0,
            w_max: 3.0,
            start_half_width: 5.0,
            goal_half_width: 0.0,
            arena_radius: 15.0,
            disturbance: DisturbanceModel::RandomConstant { low: [-0.15, -0.15], high: [0.15, 0.15] },
            noise: PoseNoise::default(),
            reference: ReferenceMode::Centre,
            include_reference: true,
            reward: RewardWeights::default(),
        }
    }
}

impl TaskConfig {
    /// Checks every field; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |v: f64, name: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("config '{name}' must be finite and > 0 (got {v})"))
            }
        };
        pos(self.tau, "tau")?;
        pos(self.control_period, "control_period")?;
        pos(self.l, "l")?;
        pos(self.v_max, "v_max")?;
        pos(self.w_max, "w_max")?;
        pos(self.arena_radius, "arena_radius")?;
        if !(self.start_half_width.is_finite() && self.start_half_width >= 0.0) {
            return Err("config 'start_half_width' must be finite and >= 0".into());
        }
        if !(self.goal_half_width.is_finite() && self.goal_half_width >= 0.0) {
            return Err("config 'goal_half_width' must be finite and >= 0".into());
        }
        if self.control_period > self.tau {
            return Err("config 'control_period' must be <= tau".into());
        }
        let r = &self.reward;
        if ![r.position, r.heading, r.effort, r.terminal, r.exit].iter().all(|v| v.is_finite()) {
            return Err("config 'reward' weights must be finite".into());
        }
        self.disturbance.validate().map_err(|e| format!("config 'disturbance': {e}"))?;
        self.noise.validate().map_err(|e| format!("config 'noise': {e}"))
    }

    /// Parses a JSON config; unknown keys are rejected by name.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let c: Self = serde_json::from_str(text).map_err(|e| format!("invalid task config: {e}"))?;
        c.validate()?;
        Ok(c)
    }
}
