//! Temporary stand-in for `wmr_envs::task` with the planned signatures, so the server can be
//! built and tested before the lead's module lands. Deleted once `wmr_envs::task` is on main.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Session configuration (stand-in).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TaskConfig {
    /// Horizon, s.
    pub tau: f64,
    /// Control period, s.
    pub control_period: f64,
    /// Append 4 reference entries to the observation.
    pub include_reference: bool,
}

impl Default for TaskConfig {
    fn default() -> Self {
        Self {
            tau: 30.0,
            control_period: 0.05,
            include_reference: true,
        }
    }
}

/// Reset options (stand-in).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ResetOptions {
    /// Paper case name.
    pub scenario: Option<String>,
    /// Start pose [x, y, theta deg].
    pub start: Option<[f64; 3]>,
}

/// Baseline controllers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerKind {
    /// PI.
    Pi,
    /// STC.
    Stc,
}

/// Action of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    /// Normalised agent action.
    Agent([f32; 2]),
    /// Server-side baseline.
    Baseline(ControllerKind),
}

/// Outcome of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// Reward.
    pub reward: f32,
    /// Episode ended at tau.
    pub terminated: bool,
    /// Left to wrappers.
    pub truncated: bool,
    /// Normalised applied action.
    pub applied: [f32; 2],
}

/// Metrics at episode end.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMetrics {
    /// Final centre error, m.
    pub final_centre_error_m: f64,
}

/// Space entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpaceEntry {
    /// Name.
    pub name: String,
    /// Low bound.
    pub low: f32,
    /// High bound.
    pub high: f32,
}

/// Spaces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpaceSpec {
    /// Observation entries.
    pub observation: Vec<SpaceEntry>,
    /// Action entries.
    pub action: Vec<SpaceEntry>,
}

/// Errors of the task.
#[derive(Debug, Clone, PartialEq)]
pub enum TaskError {
    /// Invalid input, named.
    Invalid(String),
}

impl fmt::Display for TaskError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TaskError::Invalid(s) => f.write_str(s),
        }
    }
}

impl std::error::Error for TaskError {}

/// One environment (stand-in dynamics: a unicycle with a proportional baseline).
#[derive(Debug, Clone)]
pub struct PoseEnv {
    cfg: TaskConfig,
    pose: [f64; 3],
    t: f64,
    applied: [f32; 2],
    running: bool,
    done: bool,
    err_sum: f64,
}

impl PoseEnv {
    /// New env.
    pub fn new(cfg: TaskConfig) -> Result<Self, TaskError> {
        if !(cfg.tau > 0.0 && cfg.control_period > 0.0) {
            return Err(TaskError::Invalid("config 'tau' must be > 0".into()));
        }
        Ok(Self {
            cfg,
            pose: [0.0; 3],
            t: 0.0,
            applied: [0.0; 2],
            running: false,
            done: false,
            err_sum: 0.0,
        })
    }
    /// Observation length.
    pub fn obs_dim(&self) -> usize {
        if self.cfg.include_reference {
            11
        } else {
            7
        }
    }
    /// Spaces.
    pub fn space_spec(cfg: &TaskConfig) -> SpaceSpec {
        let n = if cfg.include_reference { 11 } else { 7 };
        SpaceSpec {
            observation: (0..n)
                .map(|i| SpaceEntry {
                    name: format!("o{i}"),
                    low: -30.0,
                    high: 30.0,
                })
                .collect(),
            action: (0..2)
                .map(|i| SpaceEntry {
                    name: format!("a{i}"),
                    low: -1.0,
                    high: 1.0,
                })
                .collect(),
        }
    }
    fn observe(&self, obs: &mut [f32]) {
        for (i, o) in obs.iter_mut().enumerate() {
            *o = match i {
                0 => self.pose[0] as f32,
                1 => self.pose[1] as f32,
                2 => self.pose[2].cos() as f32,
                3 => self.pose[2].sin() as f32,
                4 => (1.0 - self.t / self.cfg.tau) as f32,
                5 => self.applied[0],
                6 => self.applied[1],
                _ => 0.0,
            };
        }
    }
    /// Reset.
    pub fn reset(
        &mut self,
        seed: u64,
        opts: &ResetOptions,
        obs: &mut [f32],
    ) -> Result<(), TaskError> {
        if let Some(s) = &opts.scenario {
            if !s.starts_with("fig") {
                return Err(TaskError::Invalid(format!("unknown scenario '{s}'")));
            }
        }
        let mut x = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut next = || {
            x ^= x >> 33;
            x = x.wrapping_mul(0xff51afd7ed558ccd);
            (x >> 11) as f64 / (1u64 << 53) as f64 * 10.0 - 5.0
        };
        self.pose = opts
            .start
            .map(|s| [s[0], s[1], s[2].to_radians()])
            .unwrap_or([next(), next(), next()]);
        self.t = 0.0;
        self.applied = [0.0; 2];
        self.running = true;
        self.done = false;
        self.err_sum = 0.0;
        self.observe(obs);
        Ok(())
    }
    /// Step.
    pub fn step(&mut self, action: Action, obs: &mut [f32]) -> Result<StepOutcome, TaskError> {
        if !self.running {
            return Err(TaskError::Invalid("step before reset".into()));
        }
        let a = match action {
            Action::Agent(a) => a,
            Action::Baseline(k) => {
                let g = if k == ControllerKind::Pi { 0.5 } else { 0.8 };
                [
                    (-g * self.pose[0]).clamp(-1.0, 1.0) as f32,
                    (-g * self.pose[1]).clamp(-1.0, 1.0) as f32,
                ]
            }
        };
        let dt = self.cfg.control_period;
        let v = a[0] as f64;
        let w = 3.0 * a[1] as f64;
        self.pose[0] += dt * v * self.pose[2].cos();
        self.pose[1] += dt * v * self.pose[2].sin();
        self.pose[2] += dt * w;
        self.t += dt;
        self.applied = a;
        let dist = (self.pose[0].powi(2) + self.pose[1].powi(2)).sqrt();
        self.err_sum += dist;
        let terminated = self.t >= self.cfg.tau - 1e-9;
        if terminated {
            self.running = false;
            self.done = true;
        }
        self.observe(obs);
        Ok(StepOutcome {
            reward: -(dist * dt) as f32,
            terminated,
            truncated: false,
            applied: a,
        })
    }
    /// Metrics after termination.
    pub fn episode_metrics(&self) -> Option<EpisodeMetrics> {
        self.done.then(|| EpisodeMetrics {
            final_centre_error_m: (self.pose[0].powi(2) + self.pose[1].powi(2)).sqrt(),
        })
    }
}
