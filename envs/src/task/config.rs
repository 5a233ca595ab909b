//! Per-session configuration of the pose-regulation task, with documented defaults.

use crate::controller::ControllerKind;
use crate::disturbance::{DisturbanceModel, PoseNoise};
use crate::estimator::{EstimatorKind, EstimatorParams, ObserveEstimate};
use crate::reference::ReferenceMode;
use serde::{Deserialize, Serialize};

/// Which reward the task pays (see `reward.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum RewardForm {
    /// Potential-based shaping of the pose error, success bonus, effort and exit penalties.
    #[default]
    Shaped,
    /// A function of the reached and the desired pose alone, as Hindsight Experience Replay
    /// needs it: `-distance * (p + heading * h) + success * 1{within tolerance}`.
    Goal,
}

/// Weights of the reward (see `reward.rs` for the formula): potential-based shaping of the pose
/// error, a bonus for each step within the success tolerance, and an effort penalty.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardWeights {
    /// The reward's form: `shaped` (default) or `goal` (the goal env's, for HER).
    pub form: RewardForm,
    /// The `goal` form's weight per metre of pose distance per step.
    pub distance: f64,
    /// Scale of the shaping term `gamma * phi(s') - phi(s)`, per metre of potential.
    pub shaping: f64,
    /// Metres of potential per unit of heading distance |(cos e, sin e) - (1, 0)| (~|e| in rad).
    pub heading: f64,
    /// Discount of the shaping term: 1 makes the return compare across policies, the learner's
    /// gamma makes the shaping exactly policy-invariant (Ng, Harada, Russell 1999).
    pub gamma: f64,
    /// Paid on every step that ends within the success tolerance.
    pub success: f64,
    /// Per unit of |a|^2 (normalised command applied) per step.
    pub effort: f64,
    /// Penalty on the step that leaves the arena.
    pub exit: f64,
    /// Residual mode only: per unit of |a|^2 of the correction itself (the action), so that the
    /// learner keeps the baseline's command unless a correction pays.
    pub correction: f64,
    /// Per metre of the baseline's tracking error |z - z^d| (5) after the step: a dense signal
    /// for a residual that helps the baseline track (0 by default).
    pub tracking: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        Self {
            form: RewardForm::Shaped,
            distance: 0.1,
            shaping: 10.0,
            heading: 0.5,
            gamma: 1.0,
            success: 1.0,
            effort: 0.01,
            exit: 10.0,
            correction: 0.0,
            tracking: 0.0,
        }
    }
}

/// When a pose counts as reached: `info["is_success"]` and the success bonus of the reward.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SuccessTolerance {
    /// Largest distance of the robot centre to the goal position, m.
    pub position_m: f64,
    /// Largest |heading error|, degrees.
    pub heading_deg: f64,
}

impl Default for SuccessTolerance {
    fn default() -> Self {
        Self { position_m: 0.05, heading_deg: 5.0 }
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
    /// Append the goal seen from the robot: its position in the body frame (x ahead, y to the
    /// left) and its distance, so a drive-to-goal command is a linear function of the
    /// observation.
    pub include_body_goal: bool,
    pub reward: RewardWeights,
    /// Tolerance of `is_success` and of the reward's success bonus.
    pub success: SuccessTolerance,
    /// Residual control: the action is a correction added to this baseline's command (None:
    /// the action is the command itself).
    pub residual: Option<ControllerKind>,
    /// Largest residual correction, as a fraction of (v_max, w_max): the applied command is
    /// clip(baseline + residual_scale * a * (v_max, w_max)).
    pub residual_scale: f64,
    /// Estimator of pose and d run beside the plant (`crate::estimator`): `none` (default,
    /// the paper's loop on the measured pose) or `ekf`. With one, the baselines (and a
    /// residual's baseline) act on the estimated pose.
    pub estimator: EstimatorKind,
    /// The estimator's parameters; unset ones are derived per episode from its noise and
    /// disturbance models.
    pub estimator_params: EstimatorParams,
    /// The baselines subtract the estimated d from their command (needs an estimator).
    pub feedforward: bool,
    /// What the observation reports of the estimate: `none`, `beside` (estimated pose and d
    /// appended) or `instead` (the pose entries read the estimate; d appended).
    pub observe_estimate: ObserveEstimate,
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
            include_body_goal: false,
            reward: RewardWeights::default(),
            success: SuccessTolerance::default(),
            residual: None,
            residual_scale: 0.2,
            estimator: EstimatorKind::None,
            estimator_params: EstimatorParams::default(),
            feedforward: false,
            observe_estimate: ObserveEstimate::None,
        }
    }
}

impl TaskConfig {
    /// Checks every field against its physical range ([`crate::limits`], where the table of
    /// ranges is); the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        use crate::limits::{self as lim, check_abs, check_positive, check_range};
        let c = |r: Result<(), String>| r.map_err(|e| format!("config {e}"));
        c(check_positive("'tau'", self.tau, lim::MAX_TAU))?;
        c(check_range("'control_period'", self.control_period, lim::MIN_CONTROL_PERIOD, lim::MAX_CONTROL_PERIOD))?;
        c(check_positive("'l'", self.l, lim::MAX_L))?;
        c(check_positive("'v_max'", self.v_max, lim::MAX_SPEED))?;
        c(check_positive("'w_max'", self.w_max, lim::MAX_SPEED))?;
        c(check_positive("'arena_radius'", self.arena_radius, lim::MAX_ARENA_RADIUS))?;
        c(check_range("'start_half_width'", self.start_half_width, 0.0, lim::MAX_HALF_WIDTH))?;
        c(check_range("'goal_half_width'", self.goal_half_width, 0.0, lim::MAX_HALF_WIDTH))?;
        if self.control_period > self.tau {
            return Err("config 'control_period' must be <= tau".into());
        }
        let r = &self.reward;
        for (name, w) in [
            ("distance", r.distance),
            ("shaping", r.shaping),
            ("heading", r.heading),
            ("success", r.success),
            ("effort", r.effort),
            ("exit", r.exit),
            ("correction", r.correction),
            ("tracking", r.tracking),
        ] {
            c(check_abs(format_args!("'reward.{name}'"), w, lim::MAX_REWARD_WEIGHT))?;
        }
        if !(r.gamma.is_finite() && (0.0..=1.0).contains(&r.gamma)) {
            return Err(format!("config 'reward.gamma' must be in [0, 1] (got {})", lim::num(r.gamma)));
        }
        let t = &self.success;
        c(check_range("'success.position_m'", t.position_m, 0.0, lim::MAX_POSITION))?;
        if !(t.heading_deg.is_finite() && (0.0..=180.0).contains(&t.heading_deg)) {
            return Err(format!("config 'success.heading_deg' must be in [0, 180] (got {})", lim::num(t.heading_deg)));
        }
        if !(self.residual_scale.is_finite() && self.residual_scale > 0.0 && self.residual_scale <= 2.0) {
            return Err(format!("config 'residual_scale' must be in (0, 2] (got {})", lim::num(self.residual_scale)));
        }
        self.disturbance.validate().map_err(|e| format!("config 'disturbance': {e}"))?;
        self.noise.validate().map_err(|e| format!("config 'noise': {e}"))?;
        self.validate_estimator()
    }

    fn validate_estimator(&self) -> Result<(), String> {
        if self.estimator == EstimatorKind::None {
            let needs = |what: &str| format!("config '{what}' needs an estimator (set 'estimator': 'ekf')");
            if self.feedforward {
                return Err(needs("feedforward"));
            }
            if self.observe_estimate != ObserveEstimate::None {
                return Err(needs("observe_estimate"));
            }
        }
        self.estimator_params.validate().map_err(|e| format!("config {e}"))
    }

    /// Parses a JSON config; unknown keys are rejected by name.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let c: Self = serde_json::from_str(text).map_err(|e| format!("invalid task config: {e}"))?;
        c.validate()?;
        Ok(c)
    }
}
