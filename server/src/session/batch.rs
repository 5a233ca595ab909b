//! A batch step's typed inputs and outputs, and the stepping of a range of envs: the one
//! definition of the step output every front-end (wire, in-process backend, bench) fills.

use super::{Failure, Handled, Status};
use crate::task::{Action, Phase, PoseEnv, ResetOptions, TaskError, N_METRIC_COLUMNS};

/// What a step does with the envs whose episode ends: Gymnasium's autoreset modes, run by the
/// engine so that a vector step is one call whether or not episodes end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum Autoreset {
    /// An env whose episode ended refuses to step until it is reset.
    #[default]
    Off = 0,
    /// An env whose episode ends is reset in the same step: its row of `obs` is the new
    /// episode's first observation, its last one is in `final_obs`.
    SameStep = 1,
    /// An env whose episode ended at the previous step is reset instead of stepped: its row
    /// of `obs` is the new episode's first observation, with reward 0, not terminated, no
    /// success and an applied command of 0.
    NextStep = 2,
}

impl Autoreset {
    /// Decodes a wire code; `None` for an unknown one.
    pub fn from_code(code: u32) -> Option<Self> {
        Some(match code {
            0 => Self::Off,
            1 => Self::SameStep,
            2 => Self::NextStep,
            _ => return None,
        })
    }
}

/// Inputs of a batch step of K envs.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepIn<'a> {
    /// `[v, w]` normalised agent actions, env-major, `2 K`.
    pub actions: &'a [f32],
    /// Step mode codes ([`crate::task::Mode`]), one per env.
    pub modes: &'a [u8],
    /// With an autoreset, the seed of each env's next episode (K; read for the envs reset in
    /// this step); else empty.
    pub seeds: &'a [u64],
    /// What happens to the envs whose episode ends.
    pub autoreset: Autoreset,
}

impl<'a> StepIn<'a> {
    /// A step without autoreset.
    pub fn new(actions: &'a [f32], modes: &'a [u8]) -> Self {
        Self { actions, modes, ..Self::default() }
    }

    /// True when env `i`, whose episode ended, is reset in this step (next-step autoreset).
    fn resets_before(&self, env: &PoseEnv) -> bool {
        self.autoreset == Autoreset::NextStep && env.phase() == Phase::Ended
    }
}

/// Caller buffers a batch step writes into, each K long (obs K x D, applied K x 2).
#[derive(Debug)]
pub struct StepOut<'a> {
    /// Observations, env-major, `obs_dim` per env.
    pub obs: &'a mut [f32],
    /// Rewards, one per env.
    pub reward: &'a mut [f32],
    /// Normalised `[v, w]` actually applied (the baseline's when one was asked for), `2 K`.
    pub applied: &'a mut [f32],
    /// The episode terminated at this step.
    pub terminated: &'a mut [bool],
    /// The episode was truncated at this step.
    pub truncated: &'a mut [bool],
    /// The pose after the step is within the success tolerance (`info["is_success"]`).
    pub success: &'a mut [bool],
    /// Same-step autoreset: the last observation of each env reset in this step (K x D; the
    /// other rows are left as they are); else empty.
    pub final_obs: &'a mut [f32],
    /// The metrics of each env whose episode ended in this step, a row of
    /// [`crate::task::METRIC_COLUMNS`] each (K x columns; the other rows are left as they
    /// are); empty when not asked for.
    pub metrics: &'a mut [f64],
}

impl<'a> StepOut<'a> {
    /// Buffers of the six per-step outputs, without final observations or metrics.
    pub fn plain(
        obs: &'a mut [f32],
        reward: &'a mut [f32],
        applied: &'a mut [f32],
        terminated: &'a mut [bool],
        truncated: &'a mut [bool],
        success: &'a mut [bool],
    ) -> Self {
        Self { obs, reward, applied, terminated, truncated, success, final_obs: &mut [], metrics: &mut [] }
    }

    /// Number of envs the buffers hold, if their lengths agree with `obs_dim`.
    pub fn envs(&self, obs_dim: usize) -> Option<usize> {
        let k = self.reward.len();
        let ok = self.obs.len() == k * obs_dim
            && self.applied.len() == 2 * k
            && self.terminated.len() == k
            && self.truncated.len() == k
            && self.success.len() == k
            && (self.final_obs.is_empty() || self.final_obs.len() == k * obs_dim)
            && (self.metrics.is_empty() || self.metrics.len() == k * N_METRIC_COLUMNS);
        ok.then_some(k)
    }

    /// Splits off the first `k` envs.
    fn split(self, k: usize, d: usize) -> (StepOut<'a>, StepOut<'a>) {
        let (o0, o1) = self.obs.split_at_mut(d * k);
        let (r0, r1) = self.reward.split_at_mut(k);
        let (p0, p1) = self.applied.split_at_mut(2 * k);
        let (t0, t1) = self.terminated.split_at_mut(k);
        let (u0, u1) = self.truncated.split_at_mut(k);
        let (c0, c1) = self.success.split_at_mut(k);
        let (f0, f1) = self.final_obs.split_at_mut(if self.final_obs.is_empty() { 0 } else { d * k });
        let (m0, m1) = self.metrics.split_at_mut(if self.metrics.is_empty() { 0 } else { N_METRIC_COLUMNS * k });
        let head = StepOut {
            obs: o0,
            reward: r0,
            applied: p0,
            terminated: t0,
            truncated: u0,
            success: c0,
            final_obs: f0,
            metrics: m0,
        };
        let tail = StepOut {
            obs: o1,
            reward: r1,
            applied: p1,
            terminated: t1,
            truncated: u1,
            success: c1,
            final_obs: f1,
            metrics: m1,
        };
        (head, tail)
    }
}

/// Checks a whole batch before any env steps, so a bad batch changes nothing: every mode is
/// known, every agent action finite, every env mid-episode (or, with next-step autoreset,
/// ended and reset in this step). A large batch is checked on the
/// rayon pool (the pass reads one cache line of every env: a few percent of a 4,096-env step
/// on one thread); the failure named is always the first in env order.
pub(super) fn check(envs: &[PoseEnv], input: StepIn<'_>) -> Handled<()> {
    let bad = |i: usize| {
        if input.resets_before(&envs[i]) {
            return None;
        }
        action(input, i).and_then(|_| envs[i].check_steppable()).err()
    };
    let first = if envs.len() >= super::PARALLEL_MIN_ENVS && rayon::current_num_threads() > 1 {
        use rayon::prelude::*;
        (0..envs.len()).into_par_iter().with_min_len(256).find_first(|&i| bad(i).is_some())
    } else {
        (0..envs.len()).find(|&i| bad(i).is_some())
    };
    match first.and_then(|i| bad(i).map(|e| (i, e))) {
        Some((i, e)) => Err(env_failure(i, e)),
        None => Ok(()),
    }
}

fn action(input: StepIn<'_>, i: usize) -> Result<Action, TaskError> {
    Action::from_mode(input.modes[i], [input.actions[2 * i], input.actions[2 * i + 1]])
}

/// The failure of env `i` for a task error, with the status the error stands for.
pub(super) fn env_failure(i: usize, e: TaskError) -> Failure {
    let status = match e {
        TaskError::NonFiniteAction { .. } => Status::NonFinite,
        TaskError::UnknownMode(_) => Status::BadRequest,
        TaskError::NotReset | TaskError::EpisodeOver | TaskError::ResetRefused => Status::NotReset,
        _ => Status::Task,
    };
    Failure::new(status, format!("env {i} {e}"))
}

/// A contiguous range of a session's envs with their parts of a step's inputs and outputs.
pub(super) struct Part<'a> {
    /// Index of `envs[0]` in the session (for messages).
    pub first: usize,
    pub envs: &'a mut [PoseEnv],
    pub input: StepIn<'a>,
    pub out: StepOut<'a>,
    /// Options of the autoreset envs' new episodes.
    pub options: &'a ResetOptions,
}

impl<'a> Part<'a> {
    /// Splits off the first `k` envs.
    pub fn split(self, k: usize, d: usize) -> (Part<'a>, Part<'a>) {
        let (e0, e1) = self.envs.split_at_mut(k);
        let (a0, a1) = self.input.actions.split_at(2 * k);
        let (m0, m1) = self.input.modes.split_at(k);
        let (s0, s1) = self.input.seeds.split_at(if self.input.seeds.is_empty() { 0 } else { k });
        let (o0, o1) = self.out.split(k, d);
        let input = |actions, modes, seeds| StepIn { actions, modes, seeds, autoreset: self.input.autoreset };
        let head = Part { first: self.first, envs: e0, input: input(a0, m0, s0), out: o0, options: self.options };
        let tail = Part { first: self.first + k, envs: e1, input: input(a1, m1, s1), out: o1, options: self.options };
        (head, tail)
    }

    /// Steps every env of a checked range in order, with its autoreset; stops at the first
    /// failure.
    pub fn step(self, d: usize) -> Handled<()> {
        let (out, input, options) = (self.out, self.input, self.options);
        let c = N_METRIC_COLUMNS;
        for (j, env) in self.envs.iter_mut().enumerate() {
            let i = self.first + j;
            let obs = &mut out.obs[j * d..(j + 1) * d];
            if input.resets_before(env) {
                autoreset(env, i, input.seeds[j], options, obs)?;
                out.reward[j] = 0.0;
                out.applied[2 * j..2 * j + 2].fill(0.0);
                (out.terminated[j], out.truncated[j], out.success[j]) = (false, false, false);
                continue;
            }
            let a = action(input, j).map_err(|e| env_failure(i, e))?;
            let o = env.step(a, obs).map_err(|e| Failure::new(Status::Task, format!("step of env {i} failed: {e}")))?;
            out.reward[j] = o.reward;
            out.applied[2 * j] = o.applied[0];
            out.applied[2 * j + 1] = o.applied[1];
            out.terminated[j] = o.terminated;
            out.truncated[j] = o.truncated;
            out.success[j] = o.success;
            if !(o.terminated || o.truncated) {
                continue;
            }
            if let (false, Some(m)) = (out.metrics.is_empty(), env.episode_metrics()) {
                m.write_columns(&mut out.metrics[j * c..(j + 1) * c]);
            }
            if input.autoreset == Autoreset::SameStep {
                out.final_obs[j * d..(j + 1) * d].copy_from_slice(obs);
                autoreset(env, i, input.seeds[j], options, obs)?;
            }
        }
        Ok(())
    }
}

/// Starts env `i`'s next episode with `seed`, its first observation into `obs`.
fn autoreset(env: &mut PoseEnv, i: usize, seed: u64, options: &ResetOptions, obs: &mut [f32]) -> Handled<()> {
    env.reset(seed, options, obs).map_err(|e| Failure::new(Status::Task, format!("autoreset of env {i} refused: {e}")))
}

/// Owned output buffers of a batch step, for callers that keep theirs (tests, the bench).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepBuffers {
    /// See [`StepOut`] for each field.
    pub obs: Vec<f32>,
    pub reward: Vec<f32>,
    pub applied: Vec<f32>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    pub success: Vec<bool>,
    pub final_obs: Vec<f32>,
    pub metrics: Vec<f64>,
}

impl StepBuffers {
    /// Buffers for `n` envs of observation length `obs_dim`, without final observations or
    /// metrics.
    pub fn new(n: usize, obs_dim: usize) -> Self {
        Self::with(n, obs_dim, false, false)
    }

    /// Buffers for `n` envs, with room for final observations and metrics as asked.
    pub fn with(n: usize, obs_dim: usize, final_obs: bool, metrics: bool) -> Self {
        Self {
            obs: vec![0.0; n * obs_dim],
            reward: vec![0.0; n],
            applied: vec![0.0; 2 * n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            success: vec![false; n],
            final_obs: vec![0.0; if final_obs { n * obs_dim } else { 0 }],
            metrics: vec![0.0; if metrics { n * N_METRIC_COLUMNS } else { 0 }],
        }
    }

    /// The buffers as a step's output.
    pub fn out(&mut self) -> StepOut<'_> {
        StepOut {
            obs: &mut self.obs,
            reward: &mut self.reward,
            applied: &mut self.applied,
            terminated: &mut self.terminated,
            truncated: &mut self.truncated,
            success: &mut self.success,
            final_obs: &mut self.final_obs,
            metrics: &mut self.metrics,
        }
    }
}
