//! The pose-regulation task served to learners: fixed-time pose regulation of the perturbed
//! robot, with the paper's controllers available as server-side baselines.
//!
//! | | |
//! |---|---|
//! | Action | `Box(-1, 1, (2,), float32)`: (v / v_max, w / w_max), clipped to [-1, 1]; with `residual`, a correction of at most `residual_scale` added to the PI or STC command; the disturbance adds after saturation, as in (1) |
//! | Observation | `Box(float32)`, entries in [`spec::space_spec`]: goal-frame pose, heading error as cos/sin, time to go, applied and measured (odometry) velocities, optionally the baseline reference |
//! | Reward | see [`reward`]: potential-based shaping of the pose error, a bonus per step within the success tolerance, an effort penalty |
//! | Start | seeded: start uniform in goal + [-h, h]^2 with any heading, goal heading uniform in [0, 2pi), disturbance from the configured model; reset options fix any of them |
//! | Termination | t = tau (time to go is observed), or the centre leaves the arena disc; `truncated` is left to wrappers |
//!
//! Same seed and options give a bit-identical episode. The random start/goal draws use their own
//! stream of the seed; the disturbance and noise use the seed exactly as `wmr-server baseline
//! --seed` does, so a fixed scenario stepped here with a baseline gives that command's metrics.

pub mod columns;
pub mod config;
pub mod options;
pub mod reward;
pub mod spec;

pub use columns::{METRIC_COLUMNS, METRIC_LABELS, N_METRIC_COLUMNS};
pub use config::{RewardForm, RewardWeights, SuccessTolerance, TaskConfig};
pub use options::{DisturbanceOption, ResetOptions};
pub use spec::{space_spec, SpaceEntry, SpaceSpec};

use crate::controller::{ActuatorLimits, Controller, ControllerKind, PiController, PiGains, StcController, StcGains};
use crate::episode::Episode;
use crate::estimator::{Ekf, EstimatorKind, ObserveEstimate, Tuning};
use crate::metrics::{HorizonMetrics, RunMetrics};
use crate::reference::{PlanError, PlanLimits, ReferenceMode};
use crate::robot::Pose;
use crate::scenario::{self, Scenario};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use reward::GoalPose;
use serde::{Deserialize, Serialize};
use spec::index as ix;
use std::f64::consts::PI;
use std::sync::Arc;

/// What drives one step: the learner's normalised action or a server-side baseline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    /// (v / v_max, w / w_max), clipped to [-1, 1].
    Agent([f32; 2]),
    /// The paper's PI (6) or STC (13) tracking the reference of the reset (planned at this
    /// step if the episode has no plan yet: the same plan, see [`PoseEnv`]).
    Baseline(ControllerKind),
}

impl Action {
    /// The action of step mode `code` ([`Mode`]) with the agent's action `agent` (ignored by a
    /// baseline); an unknown code or a non-finite agent action is refused by name.
    pub fn from_mode(code: u8, agent: [f32; 2]) -> Result<Self, TaskError> {
        let action = match Mode::from_code(code) {
            Some(Mode::Agent) => Action::Agent(agent),
            Some(Mode::Pi) => Action::Baseline(ControllerKind::Pi),
            Some(Mode::Stc) => Action::Baseline(ControllerKind::Stc),
            None => return Err(TaskError::UnknownMode(code)),
        };
        action.check()?;
        Ok(action)
    }

    /// `Ok` unless an agent action holds NaN or an infinity: the one finiteness check of an
    /// action, run by [`PoseEnv::step`] and, for a whole batch before any env steps, by hosts.
    pub fn check(&self) -> Result<(), TaskError> {
        if let Action::Agent(a) = self {
            if let Some(index) = a.iter().position(|v| !v.is_finite()) {
                return Err(TaskError::NonFiniteAction { index, action: *a });
            }
        }
        Ok(())
    }
}

/// Step mode of one env of a batch: who drives its step. The codes are the wire's and Python's
/// (`wmr_gym.Mode`), defined here once.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Mode {
    /// Apply the client's (normalised) action.
    Agent = 0,
    /// Apply the PI controller (6) on the reference planned at reset.
    Pi = 1,
    /// Apply the super-twisting controller (13).
    Stc = 2,
}

impl Mode {
    /// Every mode, in code order.
    pub const ALL: [Mode; 3] = [Mode::Agent, Mode::Pi, Mode::Stc];

    /// Decodes a mode byte; `None` for an unknown value.
    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.get(usize::from(code)).copied()
    }

    /// Upper-case name (`AGENT`, `PI`, `STC`), as Python's `Mode` members are called.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Agent => "AGENT",
            Mode::Pi => "PI",
            Mode::Stc => "STC",
        }
    }

    /// `0 = AGENT, 1 = PI, 2 = STC`: the table for error messages.
    pub fn table() -> String {
        Self::ALL.iter().map(|m| format!("{} = {}", *m as u8, m.name())).collect::<Vec<_>>().join(", ")
    }
}

/// Where an env is in its episode: the one record of its lifecycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Never reset: stepping is refused.
    Fresh,
    /// Mid-episode.
    Running,
    /// The episode ended (terminated); metrics may be read; reset to go on.
    Ended,
    /// The last reset was refused (by the env or by its host): stepping is refused until a
    /// reset succeeds.
    Refused,
}

/// Result of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    pub reward: f32,
    pub terminated: bool,
    pub truncated: bool,
    /// The command applied, normalised like the action.
    pub applied: [f32; 2],
    /// The true pose after the step is within the success tolerance (`info["is_success"]`).
    pub success: bool,
}

/// Why a reset or step was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TaskError {
    #[error("stepped before reset; reset it first")]
    NotReset,
    #[error("stepped after its episode ended; reset it first")]
    EpisodeOver,
    #[error("stepped after its last reset was refused; reset it (with valid options) first")]
    ResetRefused,
    #[error("action is not finite: [{}, {}] (entry {index})", action[0], action[1])]
    NonFiniteAction { index: usize, action: [f32; 2] },
    #[error("unknown step mode {0} ({table})", table = Mode::table())]
    UnknownMode(u8),
    #[error("observation buffer has length {got}, expected {expected}")]
    BadBuffer { got: usize, expected: usize },
    #[error("{0}")]
    InvalidOption(String),
    #[error("{0}")]
    InvalidConfig(String),
    #[error("planning failed: {0}")]
    Plan(#[from] PlanError),
}

/// Metrics of a finished episode: its metrics over [0, tau] as `wmr-server baseline` computes
/// them ([`HorizonMetrics`], flattened: each is a top-level field, as in `baseline --json`),
/// and what the episode was.
///
/// An episode that never planned (see [`PoseEnv`]: a config that reads no plan, and no
/// baseline step) has no point error, tracking MSE, direction nor trajectory: they are None
/// (JSON `null`). One that planned after its first step (a baseline joined mid-episode) has
/// all but the tracking MSE.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMetrics {
    #[serde(flatten)]
    pub run: HorizonMetrics,
    /// Control periods stepped.
    pub steps: usize,
    pub left_arena: bool,
    /// Reference mode of the episode (planned or not).
    pub reference: String,
    /// Direction and trajectory of the baseline plan, None if the episode never planned.
    pub direction: Option<String>,
    pub trajectory: Option<String>,
}

impl EpisodeMetrics {
    fn new(m: &RunMetrics, ep: &Episode, left_arena: bool) -> Self {
        Self {
            run: m.horizon,
            steps: ep.k,
            left_arena,
            reference: ep.mode.name().into(),
            direction: ep.plan().map(|p| p.direction.name().into()),
            trajectory: ep.plan().map(|p| p.trajectory.label().into()),
        }
    }
}

/// Server seeds are drawn below this bound (`rng.integers(0, SEED_BOUND)` in Python): every
/// seed is then a non-negative int64 too, which NumPy and JSON readers hold exactly. The seed
/// rule, defined here once and served to Python.
pub const SEED_BOUND: u64 = 1 << 63;

/// Names of the columns of [`PoseEnv::state_row`]: time, true pose of the robot centre, the
/// virtual point z and the baseline reference z^d, world frame, SI units (s, m, rad).
pub const STATE_COLUMNS: [&str; 8] = ["t", "x", "y", "theta", "z_x", "z_y", "zd_x", "zd_y"];

/// What was drawn or planned at a reset: what a client needs to render an episode and to check
/// its physics independently (start, goal, realised disturbance, the baseline plan).
///
/// Asking for it plans nothing the config would not plan anyway: in a config that needs the
/// plan (see [`PoseEnv`]) it is made now (the first step would make it: same plan); in one that
/// does not, `direction` and `trajectory` are None until something plans the episode. So a
/// reset's info is the same for the same seed either way, and a single env's `reset()`, which
/// always returns info, does not undo the saving.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeInfo {
    /// Start pose [x m, y m, theta rad], world frame.
    pub start: [f64; 3],
    /// Goal pose [x m, y m, theta rad], world frame.
    pub goal: [f64; 3],
    /// Disturbance (d1 on v in m/s, d2 on w in rad/s) at t = 0.
    pub disturbance_at_start: [f64; 2],
    /// True when the disturbance is constant over the episode.
    pub disturbance_constant: bool,
    /// Motion direction of the baseline plan (forward or backward), None if not planned.
    pub direction: Option<String>,
    /// Trajectory label of the baseline plan, None if not planned.
    pub trajectory: Option<String>,
    /// Reference construction ("paper" or "centre").
    pub reference: String,
    /// Virtual point offset l, m.
    pub l: f64,
    /// Episode duration tau, s.
    pub tau: f64,
    /// Control period, s.
    pub control_period: f64,
    /// Control periods in the episode.
    pub episode_steps: usize,
}

/// True when a config reads the reference plan in every episode: the observation's reference
/// entries, a residual's baseline command, a tracking reward term. Otherwise an episode plans
/// only if a baseline steps it, or a state row is asked for (see [`PoseEnv`]).
pub fn config_needs_plan(cfg: &TaskConfig) -> bool {
    cfg.include_reference || cfg.residual.is_some() || cfg.reward.tracking != 0.0
}

/// One environment of the task.
///
/// Planning is lazy. A centre-mode plan (a search over 360 candidate curves) is made
/// only when something needs it: in every episode if the config reads it
/// ([`config_needs_plan`], e.g. the default config, whose observation has the reference
/// entries); else at the first baseline (PI/STC) step, at a [`Self::state_row`] (its z, z^d
/// columns; rendering reads them) or by [`Self::ensure_plan`]. An episode without a plan
/// evaluates no reference per step either. A plan made late is the plan of the reset (a pure
/// function of start, goal, tau, l) and the episode goes on bit for bit as if planned at reset
/// (see [`Episode::ensure_plan`]); made after the first step, only its tracking MSE is
/// absent. Paper-mode episodes plan at
/// reset whatever the config: their planning can fail, and such a reset is refused.
#[derive(Debug, Clone)]
pub struct PoseEnv {
    /// Shared by the clones of an env (a session's envs are clones of its first): read on
    /// every step, one copy stays in cache for all of them instead of 272 B per env.
    cfg: Arc<TaskConfig>,
    obs_dim: usize,
    /// [`config_needs_plan`] of `cfg`.
    needs_plan: bool,
    episode: Option<Episode>,
    pi: Controller,
    stc: Controller,
    applied: [f64; 2],
    /// (v, w) measured over the last step from two measured poses (odometry), m/s and rad/s.
    measured_velocity: [f64; 2],
    /// sin and cos of the goal heading, fixed per episode (the goal frame of the observation).
    goal_sc: (f64, f64),
    /// The true pose in the goal frame at the current instant (the reward's `s`).
    pose_now: GoalPose,
    /// The heading tolerance as a heading distance (see `reward::heading_tolerance`).
    heading_tol: f32,
    phase: Phase,
    left_arena: bool,
    metrics: Option<EpisodeMetrics>,
}

impl PoseEnv {
    /// A new environment; it must be reset before the first step.
    pub fn new(cfg: TaskConfig) -> Result<Self, TaskError> {
        cfg.validate().map_err(TaskError::InvalidConfig)?;
        let limits = ActuatorLimits { v_max: cfg.v_max, w_max: cfg.w_max };
        Ok(Self {
            obs_dim: space_spec(&cfg).observation.len(),
            needs_plan: config_needs_plan(&cfg),
            pi: Controller::Pi(PiController::new(PiGains::default(), limits)),
            stc: Controller::Stc(StcController::new(StcGains::default(), limits)),
            heading_tol: reward::heading_tolerance(&cfg.success),
            cfg: Arc::new(cfg),
            episode: None,
            applied: [0.0; 2],
            measured_velocity: [0.0; 2],
            goal_sc: (0.0, 1.0),
            pose_now: reward::ORIGIN,
            phase: Phase::Fresh,
            left_arena: false,
            metrics: None,
        })
    }

    /// Length of the observation vector.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Where the env is in its episode.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// `Ok` when the env may step; else why not ([`TaskError::NotReset`],
    /// [`TaskError::EpisodeOver`] or [`TaskError::ResetRefused`]).
    pub fn check_steppable(&self) -> Result<(), TaskError> {
        match self.phase {
            Phase::Running => Ok(()),
            Phase::Fresh => Err(TaskError::NotReset),
            Phase::Ended => Err(TaskError::EpisodeOver),
            Phase::Refused => Err(TaskError::ResetRefused),
        }
    }

    /// Marks a reset its host refused before reaching the env (bad options, wrong number of
    /// seeds): the client asked to replace the episode, so the old one does not go on.
    pub fn refuse_reset(&mut self) {
        self.phase = Phase::Refused;
    }

    /// The current episode, if reset, with the plan the config needs made now if it was
    /// pending (see [`Self::plan_pending`]); a config that needs none leaves it unplanned.
    pub fn episode(&mut self) -> Option<&Episode> {
        self.plan_deferred();
        self.episode.as_ref()
    }

    /// True when the config needs the plan ([`config_needs_plan`]) and the current episode has
    /// none yet: between a reset that deferred its planning (see [`Self::reset`]) and the first
    /// step, which then plans first.
    pub fn plan_pending(&self) -> bool {
        self.needs_plan && self.unplanned()
    }

    /// True when a step in mode `mode` (a [`Mode`] code) would plan the current episode first:
    /// its plan is pending, or it has none and `mode` is a baseline's.
    pub fn plans_on_step(&self, mode: u8) -> bool {
        self.plan_pending() || (self.unplanned() && matches!(Mode::from_code(mode), Some(Mode::Pi | Mode::Stc)))
    }

    /// True when the current episode runs and has no plan.
    fn unplanned(&self) -> bool {
        self.phase == Phase::Running && self.episode.as_ref().is_some_and(|e| e.plan().is_none())
    }

    /// Plans the current episode now, whatever the config (no-op if planned or never reset);
    /// the episode is unchanged by it (see [`Episode::ensure_plan`]).
    pub fn ensure_plan(&mut self) {
        if let Some(ep) = self.episode.as_mut() {
            ep.ensure_plan(&PlanLimits::default()).expect("a running episode's planning cannot fail");
        }
    }

    /// Makes the plan a config needs if it is pending; no-op otherwise.
    fn plan_deferred(&mut self) {
        if self.plan_pending() {
            self.ensure_plan();
        }
    }

    /// The scenario an episode with this seed and these options runs.
    pub fn scenario_for(&self, seed: u64, opts: &ResetOptions) -> Result<Scenario, TaskError> {
        let cfg = &self.cfg;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(1); // start/goal draws apart from the disturbance/noise stream
        let mut s = match &opts.scenario {
            Some(name) => scenario::by_name(name).map_err(TaskError::InvalidOption)?,
            None => {
                let gh = cfg.goal_half_width;
                let gx = if gh > 0.0 { rng.gen_range(-gh..=gh) } else { 0.0 };
                let gy = if gh > 0.0 { rng.gen_range(-gh..=gh) } else { 0.0 };
                let goal = Pose::new(gx, gy, rng.gen_range(0.0..2.0 * PI));
                let h = cfg.start_half_width;
                let (sx, sy) = if h > 0.0 { (rng.gen_range(-h..=h), rng.gen_range(-h..=h)) } else { (0.0, 0.0) };
                let start = Pose::new(gx + sx, gy + sy, rng.gen_range(-PI..PI));
                Scenario {
                    name: format!("random-{seed}"),
                    start,
                    goal,
                    tau: cfg.tau,
                    dt: cfg.control_period,
                    l: cfg.l,
                    disturbance: cfg.disturbance.clone(),
                    noise: cfg.noise,
                }
            }
        };
        let pose = |p: [f64; 3]| Pose::new(p[0], p[1], p[2].to_radians());
        if let Some(p) = opts.start {
            s.start = pose(p);
        }
        if let Some(p) = opts.goal {
            s.goal = pose(p);
        }
        if let Some(t) = opts.tau {
            s.tau = t;
        }
        if let Some(dt) = opts.control_period {
            s.dt = dt;
        }
        if let Some(d) = &opts.disturbance {
            s.disturbance = d.model();
        }
        if let Some(n) = opts.noise {
            s.noise = n;
        }
        s.validate().map_err(|e| TaskError::InvalidOption(format!("reset options: {e}")))?;
        Ok(s)
    }

    /// Starts an episode and writes its first observation.
    ///
    /// In the centre reference mode without sensor noise the first observation does not depend
    /// on the plan (the reference starts at rest on the robot's own virtual point, so its
    /// entries are 0), and planning (~0.03 ms, far more than a step) waits for the first step.
    /// Why: a server steps a batch on several threads, so the plans of the envs that reset
    /// between two batch steps are then made in parallel with the other envs' steps instead of
    /// one by one in the reset request. The episode is the same either way. In a config that
    /// needs no plan a centre-mode episode does not plan at all unless something asks (see
    /// [`PoseEnv`]); a paper-mode one plans here, since its planning can fail.
    /// A refused reset leaves the env [`Phase::Refused`].
    pub fn reset(&mut self, seed: u64, opts: &ResetOptions, obs: &mut [f32]) -> Result<(), TaskError> {
        let r = self.start_episode(seed, opts, obs);
        self.phase = if r.is_ok() { Phase::Running } else { Phase::Refused };
        r
    }

    fn start_episode(&mut self, seed: u64, opts: &ResetOptions, obs: &mut [f32]) -> Result<(), TaskError> {
        self.check_buffer(obs)?;
        let s = self.scenario_for(seed, opts)?;
        let mode = opts.reference.unwrap_or(self.cfg.reference);
        self.pi.reset();
        self.stc.reset();
        self.applied = [0.0; 2];
        self.measured_velocity = [0.0; 2];
        self.left_arena = false;
        self.metrics = None;
        self.goal_sc = s.goal.theta.sin_cos();
        self.pose_now = self.goal_frame(&s.start, &s.goal);
        self.episode = None;
        crate::reference::check_inputs(&s.start, &s.goal, s.tau, s.l)?;
        let mut ep = Episode::unplanned(&s, mode, seed);
        let estimating = self.cfg.estimator != EstimatorKind::None;
        if estimating {
            let tuning = Tuning::for_episode(&self.cfg.estimator_params, &s.noise, &s.disturbance, s.dt);
            ep.attach_estimator(Ekf::new(&tuning, &ep.measured), self.cfg.feedforward);
        }
        // plan now: paper mode (it can fail: refuse the reset), or a first observation that
        // needs the reference at a noisy measured (or an estimated) pose
        let inexact = !s.noise.is_zero() || estimating;
        if mode == ReferenceMode::Paper || (self.needs_plan && inexact) {
            ep.ensure_plan(&PlanLimits::default())?;
        }
        let planned = ep.plan().is_some();
        self.episode = Some(ep);
        if planned || inexact {
            let seen = self.seen_pose();
            self.write_obs(obs, seen);
        } else {
            self.write_first_obs(obs, self.pose_now);
        }
        Ok(())
    }

    /// Applies one control period and writes the next observation.
    pub fn step(&mut self, action: Action, obs: &mut [f32]) -> Result<StepOutcome, TaskError> {
        self.check_buffer(obs)?;
        self.check_steppable()?;
        action.check()?;
        if self.plan_pending() || matches!(action, Action::Baseline(_)) {
            self.ensure_plan(); // no-op once planned
        }
        let (v_max, w_max) = (self.cfg.v_max, self.cfg.w_max);
        let ep = self.episode.as_mut().expect("checked");
        let mut correction = None;
        let (v, w) = match action {
            Action::Agent(a) => {
                let (a0, a1) = (f64::from(a[0]).clamp(-1.0, 1.0), f64::from(a[1]).clamp(-1.0, 1.0));
                match self.cfg.residual {
                    None => (a0 * v_max, a1 * w_max),
                    Some(kind) => {
                        let c = if kind == ControllerKind::Pi { &mut self.pi } else { &mut self.stc };
                        let (bv, bw) = ep.baseline_command(c).expect("a residual config plans");
                        let k = self.cfg.residual_scale;
                        correction = Some([a0 as f32, a1 as f32]);
                        ((bv + k * a0 * v_max).clamp(-v_max, v_max), (bw + k * a1 * w_max).clamp(-w_max, w_max))
                    }
                }
            }
            Action::Baseline(ControllerKind::Pi) => ep.baseline_command(&mut self.pi).expect("planned above"),
            Action::Baseline(ControllerKind::Stc) => ep.baseline_command(&mut self.stc).expect("planned above"),
        };
        let a = [v / v_max, w / w_max];
        let before = ep.measured;
        ep.advance(v, w);
        self.applied = a;
        self.measured_velocity = if ep.exact_measurement() && ep.plant.disturbance.is_constant() {
            let d = ep.plant.disturbance.at(ep.plant.t); // constant: any instant's
            [v + d[0], w + d[1]] // what `odometry` gives from exact poses, in exact arithmetic
        } else {
            odometry(&before, &ep.measured, ep.dt)
        };
        let (pose, heading) = (ep.plant.pose, ep.plant.heading_sc());
        let goal = ep.goal;
        let left = (pose.position() - goal.position()).norm() > self.cfg.arena_radius;
        let terminated = ep.done() || left;
        if terminated {
            let m = ep.metrics().unwrap_or_else(|| ep.metrics_now());
            self.metrics = Some(EpisodeMetrics::new(&m, ep, left));
            self.phase = Phase::Ended;
            self.left_arena = left;
        }
        let exact = ep.exact_measurement() && ep.estimator().is_none();
        let (prev, now) = (self.pose_now, self.goal_frame_sc(&pose, heading, &goal));
        self.pose_now = now;
        let success = reward::within(&now, &reward::ORIGIN, &self.cfg.success, self.heading_tol);
        let applied = [a[0] as f32, a[1] as f32];
        let mut r = reward::step_reward(&self.cfg.reward, &prev, &now, success, applied, left);
        if let Some(c) = correction {
            r -= reward::correction_penalty(&self.cfg.reward, c);
        }
        if self.cfg.reward.tracking != 0.0 {
            let ep = self.episode.as_ref().expect("checked");
            let (z, (zd, _)) = (ep.point().expect("planned"), ep.reference().expect("planned"));
            let error = (z - zd).norm(); // (5)
            r -= reward::tracking_penalty(&self.cfg.reward, error as f32);
        }
        let seen = if exact { now } else { self.seen_pose() };
        self.write_obs(obs, seen);
        Ok(StepOutcome { reward: r, terminated, truncated: false, applied, success })
    }

    /// What the last reset drew and planned (None before the first reset). Plans only what
    /// the config plans anyway (see [`EpisodeInfo`]): without a plan, direction and trajectory
    /// are None.
    pub fn episode_info(&mut self) -> Option<EpisodeInfo> {
        self.plan_deferred();
        let ep = self.episode.as_ref()?;
        let (p, g) = (ep.start, ep.goal);
        Some(EpisodeInfo {
            start: [p.x, p.y, p.theta],
            goal: [g.x, g.y, g.theta],
            disturbance_at_start: ep.plant.disturbance.at(0.0),
            disturbance_constant: ep.plant.disturbance.is_constant(),
            direction: ep.plan().map(|p| p.direction.name().into()),
            trajectory: ep.plan().map(|p| p.trajectory.label().into()),
            reference: ep.mode.name().into(),
            l: ep.l,
            tau: ep.tau,
            control_period: ep.dt,
            episode_steps: ep.n,
        })
    }

    /// True state now, columns [`STATE_COLUMNS`], f64 (None before the first reset). The z and
    /// z^d columns need the plan: an unplanned episode plans now (whatever the config; the
    /// episode is unchanged by it, see [`Episode::ensure_plan`]), so a rendered env, which
    /// reads a state row after every step, always plans.
    pub fn state_row(&mut self) -> Option<[f64; 8]> {
        self.ensure_plan();
        let ep = self.episode.as_ref()?;
        let p = ep.plant.pose;
        let z = ep.point().expect("planned");
        let (zd, _) = ep.reference().expect("planned");
        Some([ep.t(), p.x, p.y, p.theta, z.x, z.y, zd.x, zd.y])
    }

    /// Metrics of the episode that just ended (None while it runs).
    pub fn episode_metrics(&self) -> Option<&EpisodeMetrics> {
        self.metrics.as_ref()
    }

    fn check_buffer(&self, obs: &[f32]) -> Result<(), TaskError> {
        if obs.len() != self.obs_dim {
            return Err(TaskError::BadBuffer { got: obs.len(), expected: self.obs_dim });
        }
        Ok(())
    }

    /// `pose` in the goal frame of the episode as the observation holds it: `[x, y, cos e, sin
    /// e]`, positions clipped to the observation bound.
    fn goal_frame(&self, pose: &Pose, goal: &Pose) -> GoalPose {
        self.goal_frame_sc(pose, pose.theta.sin_cos(), goal)
    }

    /// [`Self::goal_frame`] with the sine and cosine of `pose.theta` known (the plant's).
    fn goal_frame_sc(&self, pose: &Pose, (sp, cp): (f64, f64), goal: &Pose) -> GoalPose {
        let (s, c) = self.goal_sc;
        let pb = f64::from(spec::position_bound(&self.cfg));
        let (dx, dy) = (pose.x - goal.x, pose.y - goal.y);
        let (xg, yg) = (c * dx + s * dy, -s * dx + c * dy);
        // e = theta - theta_goal, by the angle-difference rule
        let (se, ce) = (sp * c - cp * s, cp * c + sp * s);
        [xg.clamp(-pb, pb) as f32, yg.clamp(-pb, pb) as f32, ce as f32, se as f32]
    }

    /// Writes the first observation of a deferred reset, from the start pose alone: what
    /// [`Self::write_obs`] writes at t = 0 for an exact measurement, with the reference entries
    /// at their planned values, 0 (z^d(0) is the robot's own virtual point, dz^d(0) = 0).
    fn write_first_obs(&self, obs: &mut [f32], pose: GoalPose) {
        obs[..4].copy_from_slice(&pose);
        obs[ix::TIME_TO_GO] = 1.0;
        obs[ix::V_APPLIED..ix::BASE_LEN].fill(0.0);
        if self.cfg.include_reference {
            obs[ix::REFERENCE..ix::REFERENCE + 4].fill(0.0);
        }
        self.write_body_goal(obs, &pose);
    }

    /// Writes the body-frame goal entries ([`spec::body_goal_index`]) of a config with
    /// `include_body_goal`, from the pose entries `pose` (goal frame).
    fn write_body_goal(&self, obs: &mut [f32], pose: &GoalPose) {
        if !self.cfg.include_body_goal {
            return;
        }
        let [x, y, c, s] = pose.map(f64::from);
        // the goal is at -(x, y) from the centre in the goal frame; rotate by -e into the body
        let (bx, by) = (-(c * x + s * y), s * x - c * y);
        let pb = f64::from(spec::position_bound(&self.cfg));
        let b = spec::body_goal_index(&self.cfg);
        obs[b] = bx.clamp(-pb, pb) as f32;
        obs[b + 1] = by.clamp(-pb, pb) as f32;
        obs[b + 2] = x.hypot(y).min(pb) as f32;
    }

    /// The pose the observation's pose entries report, in the goal frame: the measured one,
    /// or the estimate when the config observes it instead.
    fn seen_pose(&self) -> GoalPose {
        let ep = self.episode.as_ref().expect("reset");
        let instead = self.cfg.observe_estimate == ObserveEstimate::Instead;
        let pose = if instead { ep.feedback_pose() } else { ep.measured };
        self.goal_frame(&pose, &ep.goal)
    }

    /// Writes the estimate entries ([`spec::estimate_index`]) of a config that observes them.
    fn write_estimate(&self, obs: &mut [f32]) {
        let ep = self.episode.as_ref().expect("reset");
        let (Some(e), mode) = (ep.estimator(), self.cfg.observe_estimate) else { return };
        let mut i = spec::estimate_index(&self.cfg);
        match mode {
            ObserveEstimate::None => return,
            ObserveEstimate::Instead => {}
            ObserveEstimate::Beside => {
                obs[i..i + 4].copy_from_slice(&self.goal_frame(&e.pose(), &ep.goal));
                i += 4;
            }
        }
        let db = f64::from(spec::DISTURBANCE_ESTIMATE_BOUND);
        let d = e.disturbance();
        obs[i] = (d[0] / self.cfg.v_max).clamp(-db, db) as f32;
        obs[i + 1] = (d[1] / self.cfg.w_max).clamp(-db, db) as f32;
    }

    /// Writes the observation whose pose entries are `pose` (in the goal frame).
    fn write_obs(&self, obs: &mut [f32], pose: GoalPose) {
        let ep = self.episode.as_ref().expect("reset");
        let (s, c) = self.goal_sc;
        let to_goal = |dx: f64, dy: f64| (c * dx + s * dy, -s * dx + c * dy);
        let pb = f64::from(spec::position_bound(&self.cfg));
        let ttg = ((ep.tau - ep.t()) / ep.tau).clamp(0.0, 1.0);
        let ob = f64::from(spec::ODOMETRY_BOUND);
        obs[..4].copy_from_slice(&pose);
        obs[ix::TIME_TO_GO] = ttg as f32;
        obs[ix::V_APPLIED] = self.applied[0].clamp(-1.0, 1.0) as f32;
        obs[ix::W_APPLIED] = self.applied[1].clamp(-1.0, 1.0) as f32;
        obs[ix::V_MEASURED] = (self.measured_velocity[0] / self.cfg.v_max).clamp(-ob, ob) as f32;
        obs[ix::W_MEASURED] = (self.measured_velocity[1] / self.cfg.w_max).clamp(-ob, ob) as f32;
        if self.cfg.include_reference {
            let (zd, dzd) = ep.reference().expect("a config with reference entries plans");
            let z = if self.cfg.observe_estimate == ObserveEstimate::Instead {
                ep.feedback_point().expect("planned")
            } else {
                ep.measured_point().expect("planned")
            };
            let (rx, ry) = to_goal(zd.x - z.x, zd.y - z.y);
            let (vx, vy) = to_goal(dzd.x, dzd.y);
            let vb = f64::from(spec::REF_SPEED_BOUND);
            let r = ix::REFERENCE;
            obs[r] = rx.clamp(-pb, pb) as f32;
            obs[r + 1] = ry.clamp(-pb, pb) as f32;
            obs[r + 2] = vx.clamp(-vb, vb) as f32;
            obs[r + 3] = vy.clamp(-vb, vb) as f32;
        }
        self.write_estimate(obs);
        self.write_body_goal(obs, &pose);
    }
}

/// The body velocity (v, w) that moves `from` to `to` in `dt` along a circular arc: the exact
/// inverse of the zero-order-hold solution of (1) (`robot::integrate_arc`), so for a constant
/// disturbance it is the command plus d exactly; from measured poses it is what odometry sees.
pub fn odometry(from: &Pose, to: &Pose, dt: f64) -> [f64; 2] {
    let dth = to.theta - from.theta;
    let half = 0.5 * dth;
    let sinc = if half.abs() < 1e-4 { 1.0 - half * half / 6.0 } else { half.sin() / half };
    let (sm, cm) = (from.theta + half).sin_cos();
    let along = (to.x - from.x) * cm + (to.y - from.y) * sm; // chord along the mean heading, (1)
    [along / (dt * sinc), dth / dt]
}

#[cfg(test)]
mod tests;
