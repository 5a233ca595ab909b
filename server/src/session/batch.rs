//! A batch step's typed inputs and outputs, and the stepping of a range of envs: the one
//! definition of the step output every front-end (wire, in-process backend, bench) fills.

use super::{Failure, Handled, Status};
use crate::task::{Action, PoseEnv, TaskError};

/// Inputs of a batch step of K envs.
#[derive(Debug, Clone, Copy)]
pub struct StepIn<'a> {
    /// `[v, w]` normalised agent actions, env-major, `2 K`.
    pub actions: &'a [f32],
    /// Step mode codes ([`crate::task::Mode`]), one per env.
    pub modes: &'a [u8],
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
}

impl<'a> StepOut<'a> {
    /// Number of envs the buffers hold, if their lengths agree with `obs_dim`.
    pub fn envs(&self, obs_dim: usize) -> Option<usize> {
        let k = self.reward.len();
        let ok = self.obs.len() == k * obs_dim
            && self.applied.len() == 2 * k
            && self.terminated.len() == k
            && self.truncated.len() == k
            && self.success.len() == k;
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
        let head = StepOut { obs: o0, reward: r0, applied: p0, terminated: t0, truncated: u0, success: c0 };
        (head, StepOut { obs: o1, reward: r1, applied: p1, terminated: t1, truncated: u1, success: c1 })
    }
}

/// Checks a whole batch before any env steps, so a bad batch changes nothing: every mode is
/// known, every agent action finite, every env mid-episode. A large batch is checked on the
/// rayon pool (the pass reads one cache line of every env: a few percent of a 4,096-env step
/// on one thread); the failure named is always the first in env order.
pub(super) fn check(envs: &[PoseEnv], input: StepIn<'_>) -> Handled<()> {
    let bad = |i: usize| action(input, i).and_then(|_| envs[i].check_steppable()).err();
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
}

impl<'a> Part<'a> {
    /// Splits off the first `k` envs.
    pub fn split(self, k: usize, d: usize) -> (Part<'a>, Part<'a>) {
        let (e0, e1) = self.envs.split_at_mut(k);
        let (a0, a1) = self.input.actions.split_at(2 * k);
        let (m0, m1) = self.input.modes.split_at(k);
        let (o0, o1) = self.out.split(k, d);
        let head = Part { first: self.first, envs: e0, input: StepIn { actions: a0, modes: m0 }, out: o0 };
        (head, Part { first: self.first + k, envs: e1, input: StepIn { actions: a1, modes: m1 }, out: o1 })
    }

    /// Steps every env of a checked range in order; stops at the first failure.
    pub fn step(self, d: usize) -> Handled<()> {
        let out = self.out;
        for (j, env) in self.envs.iter_mut().enumerate() {
            let i = self.first + j;
            let a = action(self.input, j).map_err(|e| env_failure(i, e))?;
            let o = env
                .step(a, &mut out.obs[j * d..(j + 1) * d])
                .map_err(|e| Failure::new(Status::Task, format!("step of env {i} failed: {e}")))?;
            out.reward[j] = o.reward;
            out.applied[2 * j] = o.applied[0];
            out.applied[2 * j + 1] = o.applied[1];
            out.terminated[j] = o.terminated;
            out.truncated[j] = o.truncated;
            out.success[j] = o.success;
        }
        Ok(())
    }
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
}

impl StepBuffers {
    /// Buffers for `n` envs of observation length `obs_dim`.
    pub fn new(n: usize, obs_dim: usize) -> Self {
        Self {
            obs: vec![0.0; n * obs_dim],
            reward: vec![0.0; n],
            applied: vec![0.0; 2 * n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            success: vec![false; n],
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
        }
    }
}
