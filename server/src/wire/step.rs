//! Step: every env of a session, in one fixed layout of typed regions ([`StepLayout`]) that
//! both sides read and write in place in shared memory: no encoding and no allocation per step.

use super::codec::{pod, pod_mut, WireError};
use super::N_METRIC_COLUMNS;
use crate::session::{Autoreset, StepIn, StepOut};

/// What a step request asks beyond the step, in its header's `flags`: bits 0-1 the autoreset
/// mode ([`Autoreset`]), bit 2 the metrics of the episodes that end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StepFlags {
    /// What happens to the envs whose episode ends.
    pub autoreset: Autoreset,
    /// Answer with the metrics of the episodes that end in the step.
    pub metrics: bool,
}

impl StepFlags {
    /// The header's `flags` word.
    pub fn to_u32(self) -> u32 {
        self.autoreset as u32 | (u32::from(self.metrics) << 2)
    }

    /// Decodes a header's `flags`; `None` for an unknown mode or bit.
    pub fn from_u32(v: u32) -> Option<Self> {
        if v & !0b111 != 0 {
            return None;
        }
        Some(Self { autoreset: Autoreset::from_code(v & 0b11)?, metrics: v & 0b100 != 0 })
    }
}

/// Byte layout of a step request and response for `n` envs with observations of `obs_dim`.
///
/// Request: `actions: [f32; 2n]` at 0, with an autoreset `seeds: [u64; n]` at `8n`, then
/// `modes: [u8; n]`.
/// Response: with metrics `metrics: [f64; n * N_METRIC_COLUMNS]` at 0, then `obs: [f32;
/// n*obs_dim]`, `reward: [f32; n]`, `applied: [f32; 2n]`, with a same-step autoreset
/// `final_obs: [f32; n*obs_dim]`, then `terminated: [u8; n]`, `truncated: [u8; n]`,
/// `success: [u8; n]`, contiguous in that order. Only the rows of the envs whose episode
/// ended (metrics) or that were reset in the step (final_obs) hold values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepLayout {
    /// Number of envs in the batch.
    pub n: usize,
    /// Observation length per env.
    pub obs_dim: usize,
    /// What the step asks beyond the step.
    pub flags: StepFlags,
}

/// Mutable view of a step request payload, for the client to fill in place.
#[derive(Debug)]
pub struct StepRequestMut<'a> {
    /// `[v, w]` normalised actions, env-major.
    pub actions: &'a mut [f32],
    /// With an autoreset, the seed of each env's next episode; else empty.
    pub seeds: &'a mut [u64],
    /// [`Mode`] bytes, one per env.
    pub modes: &'a mut [u8],
}

/// Borrowed view of a step response payload.
#[derive(Debug)]
pub struct StepResponseView<'a> {
    /// Observations, env-major, `obs_dim` per env.
    pub obs: &'a [f32],
    /// Rewards, one per env.
    pub reward: &'a [f32],
    /// Normalised `[v, w]` actually applied (the baseline's when one was asked for).
    pub applied: &'a [f32],
    /// 1 when the episode terminated at this step.
    pub terminated: &'a [u8],
    /// 1 when the episode was truncated at this step.
    pub truncated: &'a [u8],
    /// 1 when the pose after the step is within the success tolerance (`info["is_success"]`).
    pub success: &'a [u8],
    /// Same-step autoreset: last observations of the envs reset in the step; else empty.
    pub final_obs: &'a [f32],
    /// Metrics rows of the envs whose episode ended; empty unless asked for.
    pub metrics: &'a [f64],
}

impl StepLayout {
    /// The layout of a plain step (no autoreset, no metrics).
    pub fn plain(n: usize, obs_dim: usize) -> Self {
        Self { n, obs_dim, flags: StepFlags::default() }
    }

    fn seeds_len(&self) -> usize {
        if self.flags.autoreset == Autoreset::Off {
            0
        } else {
            8 * self.n
        }
    }

    fn metrics_len(&self) -> usize {
        if self.flags.metrics {
            8 * self.n * N_METRIC_COLUMNS
        } else {
            0
        }
    }

    fn final_obs_len(&self) -> usize {
        if self.flags.autoreset == Autoreset::SameStep {
            4 * self.n * self.obs_dim
        } else {
            0
        }
    }

    /// Bytes of a step request.
    pub fn request_len(&self) -> usize {
        9 * self.n + self.seeds_len()
    }

    /// Bytes of a step response.
    pub fn response_len(&self) -> usize {
        self.metrics_len() + 4 * self.n * self.obs_dim + 15 * self.n + self.final_obs_len()
    }

    fn check(&self, what: &str, got: usize, want: usize) -> Result<(), WireError> {
        if got == want {
            Ok(())
        } else {
            Err(WireError(format!("step {what} payload has {got} bytes, {want} expected for {} envs", self.n)))
        }
    }

    /// The engine's step input, viewed in place in a step request payload.
    pub fn request<'a>(&self, bytes: &'a [u8]) -> Result<StepIn<'a>, WireError> {
        self.check("request", bytes.len(), self.request_len())?;
        let (a, rest) = bytes.split_at(8 * self.n);
        let (seeds, m) = rest.split_at(self.seeds_len());
        Ok(StepIn { actions: pod::<f32>(a)?, modes: m, seeds: pod(seeds)?, autoreset: self.flags.autoreset })
    }

    /// Views a step request payload mutably.
    pub fn request_mut<'a>(&self, bytes: &'a mut [u8]) -> Result<StepRequestMut<'a>, WireError> {
        self.check("request", bytes.len(), self.request_len())?;
        let (a, rest) = bytes.split_at_mut(8 * self.n);
        let (seeds, m) = rest.split_at_mut(self.seeds_len());
        Ok(StepRequestMut { actions: pod_mut::<f32>(a)?, seeds: pod_mut(seeds)?, modes: m })
    }

    /// Views a step response payload.
    pub fn response<'a>(&self, bytes: &'a [u8]) -> Result<StepResponseView<'a>, WireError> {
        self.check("response", bytes.len(), self.response_len())?;
        let n = self.n;
        let (metrics, rest) = bytes.split_at(self.metrics_len());
        let (obs, rest) = rest.split_at(4 * n * self.obs_dim);
        let (reward, rest) = rest.split_at(4 * n);
        let (applied, rest) = rest.split_at(8 * n);
        let (final_obs, rest) = rest.split_at(self.final_obs_len());
        let (terminated, rest) = rest.split_at(n);
        let (truncated, success) = rest.split_at(n);
        Ok(StepResponseView {
            obs: pod::<f32>(obs)?,
            reward: pod::<f32>(reward)?,
            applied: pod::<f32>(applied)?,
            terminated,
            truncated,
            success,
            final_obs: pod::<f32>(final_obs)?,
            metrics: pod(metrics)?,
        })
    }

    /// The engine's output buffers over a step response payload, for the server to fill in
    /// place. The flag regions are zeroed first (so their bytes are valid `bool`s).
    pub fn step_out<'a>(&self, bytes: &'a mut [u8]) -> Result<StepOut<'a>, WireError> {
        self.check("response", bytes.len(), self.response_len())?;
        let n = self.n;
        let (metrics, rest) = bytes.split_at_mut(self.metrics_len());
        let (obs, rest) = rest.split_at_mut(4 * n * self.obs_dim);
        let (reward, rest) = rest.split_at_mut(4 * n);
        let (applied, rest) = rest.split_at_mut(8 * n);
        let (final_obs, flags) = rest.split_at_mut(self.final_obs_len());
        flags.fill(0);
        // SAFETY: every byte of `flags` is 0, a valid `bool`; `bool` has the size and alignment
        // of `u8`, and the engine writes only `bool`s through the view, which lives as long as
        // the borrow of `bytes`.
        let flags: &mut [bool] = unsafe { std::slice::from_raw_parts_mut(flags.as_mut_ptr().cast(), flags.len()) };
        let (terminated, rest) = flags.split_at_mut(n);
        let (truncated, success) = rest.split_at_mut(n);
        Ok(StepOut {
            obs: pod_mut::<f32>(obs)?,
            reward: pod_mut::<f32>(reward)?,
            applied: pod_mut::<f32>(applied)?,
            terminated,
            truncated,
            success,
            final_obs: pod_mut::<f32>(final_obs)?,
            metrics: pod_mut(metrics)?,
        })
    }

    /// Copies a step response payload into the engine's output type (on the client); the
    /// final observations and metrics rows of the envs whose episode ended, where `out` has
    /// room for them (the other rows are left as they are).
    pub fn copy_response(&self, bytes: &[u8], out: StepOut<'_>) -> Result<(), WireError> {
        let v = self.response(bytes)?;
        if out.envs(self.obs_dim) != Some(self.n) {
            return Err(WireError(format!("step output buffers do not hold {} envs of {}", self.n, self.obs_dim)));
        }
        out.obs.copy_from_slice(v.obs);
        out.reward.copy_from_slice(v.reward);
        out.applied.copy_from_slice(v.applied);
        for (flags, bytes) in [(out.terminated, v.terminated), (out.truncated, v.truncated), (out.success, v.success)] {
            flags.iter_mut().zip(bytes).for_each(|(f, &b)| *f = b != 0);
        }
        let (d, c) = (self.obs_dim, N_METRIC_COLUMNS);
        let final_obs = !v.final_obs.is_empty() && out.final_obs.len() == v.final_obs.len();
        let metrics = !v.metrics.is_empty() && out.metrics.len() == v.metrics.len();
        for i in (0..self.n).filter(|&i| v.terminated[i] != 0 || v.truncated[i] != 0) {
            if final_obs {
                out.final_obs[i * d..(i + 1) * d].copy_from_slice(&v.final_obs[i * d..(i + 1) * d]);
            }
            if metrics {
                out.metrics[i * c..(i + 1) * c].copy_from_slice(&v.metrics[i * c..(i + 1) * c]);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_layout_round_trip() {
        let l = StepLayout::plain(3, 7);
        // u64 backing store gives the alignment the service guarantees.
        let mut store = vec![0u64; l.response_len().div_ceil(8)];
        let bytes = &mut bytemuck::cast_slice_mut::<u64, u8>(&mut store)[..l.response_len()];
        bytes.fill(0xff); // a flag region full of bytes that are not bools until step_out zeroes it
        {
            let m = l.step_out(bytes).unwrap();
            assert_eq!(m.obs.len(), 21);
            assert!(!m.terminated.iter().chain(m.truncated.iter()).chain(m.success.iter()).any(|&f| f));
            m.obs[20] = 1.5;
            m.reward[2] = -2.0;
            m.applied[5] = 0.25;
            m.terminated[1] = true;
            m.truncated[2] = true;
            m.success[0] = true;
        }
        let v = l.response(bytes).unwrap();
        assert_eq!((v.obs[20], v.reward[2], v.applied[5]), (1.5, -2.0, 0.25));
        assert_eq!((v.terminated, v.truncated, v.success), (&[0, 1, 0][..], &[0, 0, 1][..], &[1, 0, 0][..]));
        let (mut obs, mut rew, mut app) = (vec![0.0; 21], vec![0.0; 3], vec![0.0; 6]);
        let (mut t, mut u, mut c) = ([false; 3], [false; 3], [false; 3]);
        let out = StepOut::plain(&mut obs, &mut rew, &mut app, &mut t, &mut u, &mut c);
        l.copy_response(bytes, out).unwrap();
        assert_eq!(
            (obs[20], rew[2], app[5], t, u, c),
            (1.5, -2.0, 0.25, [false, true, false], [false, false, true], [true, false, false])
        );
        let e = l.response(&bytes[..10]).unwrap_err();
        assert!(e.0.contains("10 bytes"), "{e}");
        let mut rq = vec![0u64; l.request_len().div_ceil(8)];
        let rb = &mut bytemuck::cast_slice_mut::<u64, u8>(&mut rq)[..l.request_len()];
        let r = l.request_mut(rb).unwrap();
        assert_eq!((r.actions.len(), r.seeds.len(), r.modes.len()), (6, 0, 3));
    }

    #[test]
    fn autoreset_regions_are_laid_out_aligned_and_apart() {
        for autoreset in [Autoreset::SameStep, Autoreset::NextStep] {
            let flags = StepFlags { autoreset, metrics: true };
            assert_eq!(StepFlags::from_u32(flags.to_u32()), Some(flags));
            let l = StepLayout { n: 3, obs_dim: 5, flags };
            let mut rq = vec![0u64; l.request_len().div_ceil(8)];
            let rb = &mut bytemuck::cast_slice_mut::<u64, u8>(&mut rq)[..l.request_len()];
            let r = l.request_mut(rb).unwrap();
            r.seeds.copy_from_slice(&[7, u64::MAX, 9]);
            r.modes[2] = 2;
            let v = l.request(rb).unwrap();
            assert_eq!((v.seeds, v.modes, v.autoreset), (&[7, u64::MAX, 9][..], &[0, 0, 2][..], autoreset));
            let mut store = vec![0u64; l.response_len().div_ceil(8)];
            let bytes = &mut bytemuck::cast_slice_mut::<u64, u8>(&mut store)[..l.response_len()];
            {
                let m = l.step_out(bytes).unwrap();
                let same = autoreset == Autoreset::SameStep;
                assert_eq!((m.final_obs.len(), m.metrics.len()), (if same { 15 } else { 0 }, 3 * N_METRIC_COLUMNS));
                m.metrics[N_METRIC_COLUMNS] = 0.5;
                m.obs[0] = 2.0;
                if same {
                    m.final_obs[14] = 3.0;
                }
                m.success[2] = true;
            }
            let v = l.response(bytes).unwrap();
            assert_eq!((v.metrics[N_METRIC_COLUMNS], v.obs[0], v.success), (0.5, 2.0, &[0, 0, 1][..]));
            assert_eq!(v.final_obs.last().copied(), (autoreset == Autoreset::SameStep).then_some(3.0));
        }
        assert_eq!(StepFlags::from_u32(3), None, "mode 3 is not a mode");
        assert_eq!(StepFlags::from_u32(8), None, "bit 3 means nothing");
    }
}
