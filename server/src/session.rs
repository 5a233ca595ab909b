//! Env hosting without I/O: the sessions of a server, their env slots, and the handling of
//! every request kind on plain byte slices. [`crate::host`] moves those bytes through iceoryx2.
//!
//! Every input is validated before any env is touched, so a bad request leaves the session as
//! it was and never panics the server; each failure names the problem ([`Failure`]). Two
//! exceptions, both on purpose: a reset request that names its envs and is then refused (bad
//! option, wrong number of seeds, a reset the task refuses) leaves those envs needing a new
//! reset, so a client never steps on in an episode it asked to replace; and a panic inside one
//! session's work (a bug: validation is meant to make it impossible) closes that session
//! ([`Sessions::close_panicked`], [`Status::SessionClosed`]) while the others go on.
//!
//! Sizes: a JSON request is at most [`MAX_JSON_REQUEST_BYTES`] (an open request at most
//! [`MAX_OPEN_REQUEST_BYTES`]), checked before it is parsed; every number in it is then checked
//! against its physical range (`wmr_envs::limits`).

use crate::task::{space_spec, Action, PoseEnv, ResetOptions, TaskConfig, STATE_COLUMNS};
use crate::wire::{
    f32_payload_mut, BaselineMode, InfoRequest, MetricsRequest, OpenReply, OpenRequest, ResetRequest, Status,
    StepLayout,
};
use rayon::prelude::*;
use std::collections::HashMap;
use wmr_envs::controller::ControllerKind;

/// A refused request: the status and a message naming the problem.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Failure {
    /// Status code sent in the response header.
    pub status: Status,
    /// Human-readable message sent as the payload.
    pub message: String,
}

impl Failure {
    /// A failure with `status` and `message`.
    pub fn new(status: Status, message: impl Into<String>) -> Self {
        Self { status, message: message.into() }
    }
}

/// Result of a request handler.
pub type Handled<T> = Result<T, Failure>;

/// Largest JSON request (reset, metrics, info: they grow with the number of envs), bytes.
pub const MAX_JSON_REQUEST_BYTES: usize = 16 << 20;

/// Largest open request (one task config), bytes.
pub const MAX_OPEN_REQUEST_BYTES: usize = 1 << 20;

/// Parses a JSON request of at most `limit` bytes.
fn parse<T: serde::de::DeserializeOwned>(what: &str, payload: &[u8], limit: usize) -> Handled<T> {
    if payload.len() > limit {
        return Err(Failure::new(
            Status::BadRequest,
            format!("{what} request of {} bytes is larger than the limit of {limit} bytes", payload.len()),
        ));
    }
    serde_json::from_slice(payload).map_err(|e| bad_json(what, e))
}

/// JSON of a reply, refusing non-finite numbers (they would be written as `null`).
fn reply_json<T: serde::Serialize + ?Sized>(what: &str, value: &T) -> Handled<Vec<u8>> {
    crate::finite::to_vec(value).map_err(|e| Failure::new(Status::Task, format!("cannot encode the {what}: {e}")))
}

/// The message of a caught panic payload.
pub fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "(no message)".to_string()
    }
}

/// Lifecycle of one env slot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum EnvState {
    /// Never reset: stepping is refused.
    Fresh,
    /// Mid-episode.
    Running,
    /// The episode ended (terminated or truncated); metrics may be read; reset to go on.
    Ended,
    /// The last reset of this env was refused: stepping is refused until a reset succeeds.
    Refused,
}

#[derive(Debug)]
struct Slot {
    env: PoseEnv,
    state: EnvState,
}

/// One client's group of envs, sharing one `TaskConfig` (each env holds a copy).
#[derive(Debug)]
struct Session {
    owner: u128,
    obs_dim: usize,
    slots: Vec<Slot>,
    /// The space spec as JSON, encoded (and checked finite) when the session opened.
    spec: Vec<u8>,
}

/// All sessions of a server and its env-slot budget.
#[derive(Debug)]
pub struct Sessions {
    max_envs: usize,
    used_envs: usize,
    next_id: u64,
    map: HashMap<u64, Session>,
}

/// Batches of at least this many envs are stepped in parallel: below it, handing work to
/// another thread costs more than the envs do (~0.1 us each), unless several of them must plan
/// their episode first (see `PoseEnv::reset`).
pub const PARALLEL_MIN_ENVS: usize = 128;

/// A contiguous range of a session's envs with their parts of a step request and response.
struct Part<'a> {
    /// Index of `slots[0]` in the session (for messages).
    first: usize,
    slots: &'a mut [Slot],
    actions: &'a [f32],
    modes: &'a [u8],
    obs: &'a mut [f32],
    reward: &'a mut [f32],
    applied: &'a mut [f32],
    terminated: &'a mut [u8],
    truncated: &'a mut [u8],
    success: &'a mut [u8],
}

impl<'a> Part<'a> {
    /// Splits off the first `k` envs.
    fn split(self, k: usize, d: usize) -> (Part<'a>, Part<'a>) {
        let (s0, s1) = self.slots.split_at_mut(k);
        let (a0, a1) = self.actions.split_at(2 * k);
        let (m0, m1) = self.modes.split_at(k);
        let (o0, o1) = self.obs.split_at_mut(d * k);
        let (r0, r1) = self.reward.split_at_mut(k);
        let (p0, p1) = self.applied.split_at_mut(2 * k);
        let (t0, t1) = self.terminated.split_at_mut(k);
        let (u0, u1) = self.truncated.split_at_mut(k);
        let (c0, c1) = self.success.split_at_mut(k);
        let head = Part {
            first: self.first,
            slots: s0,
            actions: a0,
            modes: m0,
            obs: o0,
            reward: r0,
            applied: p0,
            terminated: t0,
            truncated: u0,
            success: c0,
        };
        let tail = Part {
            first: self.first + k,
            slots: s1,
            actions: a1,
            modes: m1,
            obs: o1,
            reward: r1,
            applied: p1,
            terminated: t1,
            truncated: u1,
            success: c1,
        };
        (head, tail)
    }

    /// Steps every env of the range in order; stops at the first failure.
    fn step(self, d: usize) -> Handled<()> {
        for (j, slot) in self.slots.iter_mut().enumerate() {
            let i = self.first + j;
            let action = match BaselineMode::from_u8(self.modes[j]) {
                Some(BaselineMode::Pi) => Action::Baseline(ControllerKind::Pi),
                Some(BaselineMode::Stc) => Action::Baseline(ControllerKind::Stc),
                _ => Action::Agent([self.actions[2 * j], self.actions[2 * j + 1]]),
            };
            let o = slot.env.step(action, &mut self.obs[j * d..(j + 1) * d]).map_err(|e| {
                slot.state = EnvState::Ended;
                Failure::new(Status::Task, format!("step of env {i} failed: {e}"))
            })?;
            self.reward[j] = o.reward;
            self.applied[2 * j] = o.applied[0];
            self.applied[2 * j + 1] = o.applied[1];
            self.terminated[j] = o.terminated as u8;
            self.truncated[j] = o.truncated as u8;
            self.success[j] = o.success as u8;
            if o.terminated || o.truncated {
                slot.state = EnvState::Ended;
            }
        }
        Ok(())
    }
}

/// Disjoint mutable borrows of `slots[i]` for each `i` of `idx` (unique, in range), in order.
fn chosen_slots<'a>(slots: &'a mut [Slot], idx: &[usize]) -> Vec<(usize, &'a mut Slot)> {
    let mut all: Vec<Option<&mut Slot>> = slots.iter_mut().map(Some).collect();
    idx.iter().map(|&i| (i, all[i].take().expect("indices are unique"))).collect()
}

fn bad_json(what: &str, e: serde_json::Error) -> Failure {
    Failure::new(Status::BadRequest, format!("invalid {what} request: {e}"))
}

impl Sessions {
    /// An empty table with room for `max_envs` envs in all.
    pub fn new(max_envs: usize) -> Self {
        Self { max_envs, used_envs: 0, next_id: 1, map: HashMap::new() }
    }

    /// Total env slots.
    pub fn max_envs(&self) -> usize {
        self.max_envs
    }

    /// Env slots not in use.
    pub fn free_envs(&self) -> usize {
        self.max_envs - self.used_envs
    }

    /// Number of open sessions.
    pub fn len(&self) -> usize {
        self.map.len()
    }

    /// True when no session is open.
    pub fn is_empty(&self) -> bool {
        self.map.is_empty()
    }

    fn session(&mut self, owner: u128, id: u64) -> Handled<&mut Session> {
        match self.map.get_mut(&id) {
            Some(s) if s.owner == owner => Ok(s),
            _ => Err(Failure::new(Status::UnknownSession, format!("session {id} is not open for this client"))),
        }
    }

    /// Opens a session for `owner` from a JSON [`OpenRequest`].
    pub fn open(&mut self, owner: u128, payload: &[u8]) -> Handled<OpenReply> {
        let req: OpenRequest = parse("open", payload, MAX_OPEN_REQUEST_BYTES)?;
        if req.n_envs == 0 {
            return Err(Failure::new(Status::BadRequest, "a session needs at least 1 env"));
        }
        if req.n_envs > self.free_envs() {
            return Err(Failure::new(
                Status::Capacity,
                format!(
                    "session of {} envs does not fit: {} of {} env slots free (see --max-envs)",
                    req.n_envs,
                    self.free_envs(),
                    self.max_envs
                ),
            ));
        }
        let config: TaskConfig = if req.config.is_null() {
            TaskConfig::default()
        } else {
            serde_json::from_value(req.config)
                .map_err(|e| Failure::new(Status::BadOption, format!("invalid task config: {e}")))?
        };
        let env = PoseEnv::new(config.clone())
            .map_err(|e| Failure::new(Status::BadOption, format!("invalid task config: {e}")))?;
        let spec = reply_json("spec", &space_spec(&config))?;
        let mut slots = Vec::with_capacity(req.n_envs);
        slots.resize_with(req.n_envs, || Slot { env: env.clone(), state: EnvState::Fresh });
        let obs_dim = slots[0].env.obs_dim();
        let id = self.next_id;
        self.next_id += 1;
        self.used_envs += req.n_envs;
        self.map.insert(id, Session { owner, obs_dim, slots, spec });
        Ok(OpenReply { session: id, n_envs: req.n_envs, obs_dim })
    }

    /// Closes a session and frees its slots.
    pub fn close(&mut self, owner: u128, id: u64) -> Handled<()> {
        let n = self.session(owner, id)?.slots.len();
        self.map.remove(&id);
        self.used_envs -= n;
        Ok(())
    }

    /// Closes every session whose owner is not in `alive` (clients that vanished); returns how
    /// many sessions were closed.
    pub fn reclaim(&mut self, alive: impl Fn(u128) -> bool) -> usize {
        let dead: Vec<u64> = self.map.iter().filter(|(_, s)| !alive(s.owner)).map(|(id, _)| *id).collect();
        for id in &dead {
            if let Some(s) = self.map.remove(id) {
                self.used_envs -= s.slots.len();
            }
        }
        dead.len()
    }

    /// The space spec of a session, as JSON.
    pub fn spec(&mut self, owner: u128, id: u64) -> Handled<Vec<u8>> {
        Ok(self.session(owner, id)?.spec.clone())
    }

    /// Closes session `id` of `owner` after a panic in its work (if it is open and theirs) and
    /// returns the failure to answer with; `what` names the request.
    pub fn close_panicked(&mut self, owner: u128, id: u64, what: &str, message: &str) -> Failure {
        let closed = match self.map.get(&id) {
            Some(s) if s.owner == owner && id != 0 => {
                let n = self.map.remove(&id).map_or(0, |s| s.slots.len());
                self.used_envs -= n;
                true
            }
            _ => false,
        };
        let (status, tail) = if closed {
            (Status::SessionClosed, format!("session {id} was closed (other sessions go on); open a new one"))
        } else {
            (Status::Internal, "the request was refused; other sessions go on".to_string())
        };
        Failure::new(status, format!("internal error in the server while handling {what}: {message}; {tail}"))
    }

    /// Runs `f` on the table; a panic inside it closes session `id` of `owner` (see
    /// [`Self::close_panicked`]) instead of unwinding further.
    pub fn guarded<T>(
        &mut self,
        owner: u128,
        id: u64,
        what: &str,
        f: impl FnOnce(&mut Self) -> Handled<T>,
    ) -> Handled<T> {
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(self))) {
            Ok(r) => r,
            Err(p) => Err(self.close_panicked(owner, id, what, &panic_message(&*p))),
        }
    }

    fn env_indices(s: &Session, envs: Option<Vec<u32>>, what: &str) -> Handled<Vec<usize>> {
        let k = s.slots.len();
        let idx: Vec<usize> = match envs {
            None => (0..k).collect(),
            Some(v) => v.into_iter().map(|i| i as usize).collect(),
        };
        let mut seen = vec![false; k];
        for &i in &idx {
            if i >= k {
                return Err(Failure::new(
                    Status::BadRequest,
                    format!("{what}: env index {i} out of range for a session of {k} envs"),
                ));
            }
            if std::mem::replace(&mut seen[i], true) {
                return Err(Failure::new(Status::BadRequest, format!("{what}: env index {i} given twice")));
            }
        }
        Ok(idx)
    }

    /// Resets envs from a JSON [`ResetRequest`]; returns the observations of the reset envs, in
    /// request order, as raw `f32` bytes, and the observation length.
    ///
    /// All options are parsed before any env is reset. An env whose reset fails in the task
    /// (e.g. an unknown scenario) must be reset again before stepping; several envs are reset in
    /// parallel on the current rayon pool, so the others of the batch are reset even then.
    pub fn reset(&mut self, owner: u128, id: u64, payload: &[u8]) -> Handled<(Vec<u8>, usize)> {
        let mut req: ResetRequest = parse("reset", payload, MAX_JSON_REQUEST_BYTES)?;
        let s = self.session(owner, id)?;
        let idx = Self::env_indices(s, req.envs.take(), "reset")?;
        let r = Self::reset_envs(s, &idx, req);
        if r.is_err() {
            // the client asked to replace these episodes: none of them goes on
            for &i in &idx {
                s.slots[i].state = EnvState::Refused;
            }
        }
        r
    }

    fn reset_envs(s: &mut Session, idx: &[usize], req: ResetRequest) -> Handled<(Vec<u8>, usize)> {
        if req.seeds.len() != idx.len() {
            return Err(Failure::new(
                Status::BatchSize,
                format!("reset of {} envs got {} seeds", idx.len(), req.seeds.len()),
            ));
        }
        if !(req.options.is_empty() || req.options.len() == idx.len()) {
            return Err(Failure::new(
                Status::BatchSize,
                format!(
                    "reset of {} envs got {} option objects (give none or one per env)",
                    idx.len(),
                    req.options.len()
                ),
            ));
        }
        let mut opts = Vec::with_capacity(idx.len());
        for (j, v) in req.options.into_iter().enumerate() {
            let o: ResetOptions = if v.is_null() {
                ResetOptions::default()
            } else {
                serde_json::from_value(v).map_err(|e| {
                    Failure::new(Status::BadOption, format!("invalid reset options for env {}: {e}", idx[j]))
                })?
            };
            opts.push(o);
        }
        let d = s.obs_dim;
        let mut out = vec![0u8; 4 * d * idx.len()];
        let obs = f32_payload_mut(&mut out).map_err(|e| Failure::new(Status::Internal, e.to_string()))?;
        let default = ResetOptions::default();
        let chosen = chosen_slots(&mut s.slots, idx);
        let reset_one = |(j, ((i, slot), o)): (usize, ((usize, &mut Slot), &mut [f32]))| {
            let opt = opts.get(j).unwrap_or(&default);
            match slot.env.reset(req.seeds[j], opt, o) {
                Ok(()) => {
                    slot.state = EnvState::Running;
                    Ok(())
                }
                Err(e) => {
                    slot.state = EnvState::Refused;
                    Err(Failure::new(Status::BadOption, format!("reset of env {i} refused: {e}")))
                }
            }
        };
        // an eager reset plans a path (~0.07 ms), so even a few are worth spreading over the pool
        if chosen.len() < 2 || rayon::current_num_threads() < 2 {
            chosen.into_iter().zip(obs.chunks_exact_mut(d)).enumerate().try_for_each(reset_one)?;
        } else {
            let results: Vec<Handled<()>> = chosen
                .into_par_iter()
                .zip(obs.par_chunks_exact_mut(d))
                .enumerate()
                .with_max_len(1)
                .map(reset_one)
                .collect();
            // the first failure in request order
            results.into_iter().collect::<Handled<()>>()?;
        }
        Ok((out, d))
    }

    /// Checks the header of a step request and returns the layout its payloads must have.
    pub fn step_layout(&mut self, owner: u128, id: u64, n_envs: usize) -> Handled<StepLayout> {
        let s = self.session(owner, id)?;
        if n_envs != s.slots.len() {
            return Err(Failure::new(
                Status::BatchSize,
                format!("step batch of {n_envs} envs sent to session {id} of {} envs", s.slots.len()),
            ));
        }
        Ok(StepLayout { n: n_envs, obs_dim: s.obs_dim })
    }

    /// Validates a whole step request (modes, finite agent actions, every env reset), so a bad
    /// batch changes nothing. Call before loaning the response.
    pub fn check_step(&mut self, owner: u128, id: u64, layout: StepLayout, request: &[u8]) -> Handled<()> {
        let s = self.session(owner, id)?;
        let req = layout.request(request).map_err(|e| Failure::new(Status::BadRequest, e.to_string()))?;
        for (i, slot) in s.slots.iter().enumerate() {
            let mode = req.modes[i];
            let Some(mode) = BaselineMode::from_u8(mode) else {
                return Err(Failure::new(
                    Status::BadRequest,
                    format!("unknown baseline mode {mode} for env {i} (0 = agent, 1 = PI, 2 = STC)"),
                ));
            };
            let a = &req.actions[2 * i..2 * i + 2];
            if mode == BaselineMode::Agent && !(a[0].is_finite() && a[1].is_finite()) {
                return Err(Failure::new(
                    Status::NonFinite,
                    format!("action of env {i} is not finite: [{}, {}]", a[0], a[1]),
                ));
            }
            match slot.state {
                EnvState::Running => {}
                EnvState::Fresh => {
                    return Err(Failure::new(Status::NotReset, format!("env {i} stepped before reset; reset it first")))
                }
                EnvState::Ended => {
                    return Err(Failure::new(
                        Status::NotReset,
                        format!("env {i} stepped after its episode ended; reset it first"),
                    ))
                }
                EnvState::Refused => {
                    return Err(Failure::new(
                        Status::NotReset,
                        format!(
                            "env {i} stepped after its last reset was refused; reset it (with valid options) first"
                        ),
                    ))
                }
            }
        }
        Ok(())
    }

    /// Steps every env of a checked request, writing the results in place into `response`
    /// (laid out by `layout`). No allocation for batches below [`PARALLEL_MIN_ENVS`]; larger
    /// batches are split across the threads of the current rayon pool.
    pub fn step(
        &mut self,
        owner: u128,
        id: u64,
        layout: StepLayout,
        request: &[u8],
        response: &mut [u8],
    ) -> Handled<()> {
        let s = self.session(owner, id)?;
        let req = layout.request(request).map_err(|e| Failure::new(Status::BadRequest, e.to_string()))?;
        let out = layout.response_mut(response).map_err(|e| Failure::new(Status::Internal, e.to_string()))?;
        let part = Part {
            first: 0,
            slots: &mut s.slots,
            actions: req.actions,
            modes: req.modes,
            obs: out.obs,
            reward: out.reward,
            applied: out.applied,
            terminated: out.terminated,
            truncated: out.truncated,
            success: out.success,
        };
        let n = layout.n;
        let threads = rayon::current_num_threads();
        // envs reset since the last step plan first (~0.07 ms each): worth spreading even in a
        // small batch
        let plans = if n < PARALLEL_MIN_ENVS { part.slots.iter().filter(|s| s.env.plan_pending()).count() } else { 0 };
        if threads < 2 || (n < PARALLEL_MIN_ENVS && plans < 2) {
            return part.step(layout.obs_dim);
        }
        // a few parts per thread, so that threads that drew the planning envs get help
        let chunk = n.div_ceil(4 * threads);
        let mut parts = Vec::with_capacity(n.div_ceil(chunk));
        let mut rest = part;
        while rest.slots.len() > chunk {
            let (head, tail) = rest.split(chunk, layout.obs_dim);
            parts.push(head);
            rest = tail;
        }
        parts.push(rest);
        // the first failure in env order, as a sequential loop would report
        parts.into_par_iter().map(|p| p.step(layout.obs_dim)).collect::<Vec<_>>().into_iter().collect()
    }

    /// Metrics of finished episodes from a JSON [`MetricsRequest`], as a JSON array with `null`
    /// for envs whose episode has not ended.
    pub fn metrics(&mut self, owner: u128, id: u64, payload: &[u8]) -> Handled<Vec<u8>> {
        let req: MetricsRequest = if payload.is_empty() {
            MetricsRequest { envs: None }
        } else {
            parse("metrics", payload, MAX_JSON_REQUEST_BYTES)?
        };
        let s = self.session(owner, id)?;
        let idx = Self::env_indices(s, req.envs, "metrics")?;
        let m: Vec<_> = idx.iter().map(|&i| s.slots[i].env.episode_metrics()).collect();
        reply_json("metrics", &m)
    }
}

impl Sessions {
    /// True state of every env of a session as raw `f64` bytes, [`STATE_COLUMNS`] per env
    /// (NaN for an env never reset).
    pub fn state(&mut self, owner: u128, id: u64) -> Handled<Vec<u8>> {
        let s = self.session(owner, id)?;
        let c = STATE_COLUMNS.len();
        let mut out = vec![0f64; c * s.slots.len()];
        // in parallel: envs whose planning was deferred plan now
        out.par_chunks_exact_mut(c).zip(s.slots.par_iter_mut()).with_max_len(16).for_each(|(row, slot)| {
            match slot.env.state_row() {
                Some(r) => row.copy_from_slice(&r),
                None => row.fill(f64::NAN),
            }
        });
        Ok(bytemuck::cast_slice(&out).to_vec())
    }

    /// What the last reset of each selected env drew and planned, from a JSON [`InfoRequest`]
    /// (empty = all envs), as a JSON array with `null` for envs never reset.
    pub fn info(&mut self, owner: u128, id: u64, payload: &[u8]) -> Handled<Vec<u8>> {
        let req: InfoRequest = if payload.is_empty() {
            InfoRequest { envs: None }
        } else {
            parse("info", payload, MAX_JSON_REQUEST_BYTES)?
        };
        let s = self.session(owner, id)?;
        let idx = Self::env_indices(s, req.envs, "info")?;
        // in parallel: envs whose planning was deferred plan now
        let v: Vec<_> = chosen_slots(&mut s.slots, &idx)
            .into_par_iter()
            .with_max_len(1)
            .map(|(_, slot)| slot.env.episode_info())
            .collect();
        reply_json("reset info", &v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn aligned(n: usize) -> Vec<u64> {
        vec![0u64; n.div_ceil(8)]
    }

    /// Opens, resets and steps a session of `n` envs on a pool of `threads`, with a baseline on
    /// every third env; returns every reset and step payload.
    fn run_on_pool(n: usize, threads: usize, steps: usize) -> Vec<Vec<u8>> {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut t = Sessions::new(n);
            let r = t.open(1, format!(r#"{{"n_envs": {n}}}"#).as_bytes()).unwrap();
            let seeds: Vec<u64> = (0..n as u64).map(|i| 1000 + 7 * i).collect();
            let reset = serde_json::to_vec(&serde_json::json!({ "seeds": seeds })).unwrap();
            let mut out = vec![t.reset(1, r.session, &reset).unwrap().0];
            let l = t.step_layout(1, r.session, n).unwrap();
            let mut rq = aligned(l.request_len());
            let rb = &mut bytemuck::cast_slice_mut::<u64, u8>(&mut rq)[..l.request_len()];
            let mut rs = aligned(l.response_len());
            let sb = &mut bytemuck::cast_slice_mut::<u64, u8>(&mut rs)[..l.response_len()];
            for k in 0..steps {
                let q = l.request_mut(rb).unwrap();
                for i in 0..n {
                    q.actions[2 * i] = ((i + k) % 7) as f32 / 3.0 - 1.0;
                    q.actions[2 * i + 1] = ((i * k) % 5) as f32 / 2.0 - 1.0;
                    q.modes[i] = if i % 3 == 2 { 1 + (i % 2) as u8 } else { 0 };
                }
                t.check_step(1, r.session, l, rb).unwrap();
                t.step(1, r.session, l, rb, sb).unwrap();
                out.push(sb.to_vec());
            }
            out
        })
    }

    #[test]
    fn parallel_batches_match_one_thread() {
        let n = PARALLEL_MIN_ENVS + 37; // uneven parts
        let one = run_on_pool(n, 1, 40);
        let three = run_on_pool(n, 3, 40);
        assert_eq!(one.len(), three.len());
        for (k, (a, b)) in one.iter().zip(&three).enumerate() {
            assert!(a == b, "payload {k} differs between 1 and 3 stepping threads");
        }
        // and the rewards are not all equal (the comparison has something to compare)
        let obs_dim = crate::task::space_spec(&TaskConfig::default()).observation.len();
        let l = StepLayout { n, obs_dim };
        let rewards = l.response(&one[1]).unwrap().reward.to_vec();
        assert!(rewards.iter().any(|&r| r != rewards[0]), "{rewards:?}");
    }

    #[test]
    fn lifecycle_and_errors() {
        let mut t = Sessions::new(5);
        let r = t.open(7, br#"{"n_envs": 2}"#).unwrap();
        assert_eq!(t.free_envs(), 3);
        let e = t.open(7, br#"{"n_envs": 4}"#).unwrap_err();
        assert_eq!(e.status, Status::Capacity);
        let e = t.open(7, br#"{"n_envs": 1, "config": {"nope": 1}}"#).unwrap_err();
        assert_eq!(e.status, Status::BadOption);
        assert!(e.message.contains("nope"), "{}", e.message);
        let e = t.step_layout(8, r.session, 2).unwrap_err();
        assert_eq!(e.status, Status::UnknownSession);
        let e = t.step_layout(7, r.session, 3).unwrap_err();
        assert_eq!(e.status, Status::BatchSize);
        let l = t.step_layout(7, r.session, 2).unwrap();
        let mut rq = aligned(l.request_len());
        let rb = &mut bytemuck::cast_slice_mut::<u64, u8>(&mut rq)[..l.request_len()];
        let e = t.check_step(7, r.session, l, rb).unwrap_err();
        assert_eq!(e.status, Status::NotReset);
        let (obs, d) = t.reset(7, r.session, br#"{"seeds": [1, 2]}"#).unwrap();
        assert_eq!(obs.len(), 4 * d * 2);
        let e = t.reset(7, r.session, br#"{"seeds": [1], "envs": [0], "options": [{"bogus": 1}]}"#).unwrap_err();
        assert_eq!(e.status, Status::BadOption);
        assert!(e.message.contains("bogus"), "{}", e.message);
        // env 0's reset was refused: it needs a new one
        assert_eq!(t.check_step(7, r.session, l, rb).unwrap_err().status, Status::NotReset);
        t.reset(7, r.session, br#"{"seeds": [1], "envs": [0]}"#).unwrap();
        t.check_step(7, r.session, l, rb).unwrap();
        l.request_mut(rb).unwrap().actions[1] = f32::NAN;
        let e = t.check_step(7, r.session, l, rb).unwrap_err();
        assert_eq!(e.status, Status::NonFinite);
        // a baseline ignores the (bad) action
        l.request_mut(rb).unwrap().modes[0] = 2;
        t.check_step(7, r.session, l, rb).unwrap();
        l.request_mut(rb).unwrap().modes[1] = 9;
        let e = t.check_step(7, r.session, l, rb).unwrap_err();
        assert!(e.message.contains("mode 9"), "{}", e.message);
        l.request_mut(rb).unwrap().modes[1] = 1;
        let mut rs = aligned(l.response_len());
        let sb = &mut bytemuck::cast_slice_mut::<u64, u8>(&mut rs)[..l.response_len()];
        t.step(7, r.session, l, rb, sb).unwrap();
        let st = t.state(7, r.session).unwrap();
        let st: &[f64] = bytemuck::cast_slice(&st);
        assert_eq!(st.len(), 2 * STATE_COLUMNS.len());
        assert!(st.iter().all(|v| v.is_finite()) && st[0] > 0.0, "{st:?}");
        let info: Vec<Option<crate::task::EpisodeInfo>> =
            serde_json::from_slice(&t.info(7, r.session, br#"{"envs": [1]}"#).unwrap()).unwrap();
        assert_eq!(info.len(), 1);
        assert!(info[0].as_ref().unwrap().episode_steps > 0);
        let e = t.info(7, r.session, br#"{"envs": [2]}"#).unwrap_err();
        assert!(e.message.contains("out of range"), "{}", e.message);
        assert_eq!(t.reclaim(|o| o != 7), 1);
        assert_eq!(t.free_envs(), 5);
        assert!(t.is_empty());
    }

    fn step_buffers(l: StepLayout) -> (Vec<u64>, usize) {
        (aligned(l.request_len()), l.request_len())
    }

    #[test]
    fn refused_resets_leave_their_envs_needing_a_reset() {
        let mut t = Sessions::new(4);
        let r = t.open(1, br#"{"n_envs": 2}"#).unwrap();
        t.reset(1, r.session, br#"{"seeds": [1, 2]}"#).unwrap();
        let l = t.step_layout(1, r.session, 2).unwrap();
        let (mut rq, n) = step_buffers(l);
        let rb = &mut bytemuck::cast_slice_mut::<u64, u8>(&mut rq)[..n];
        t.check_step(1, r.session, l, rb).unwrap();
        for (bad, status) in [
            (&br#"{"seeds": [3], "envs": [1], "options": [{"bogus": 1}]}"#[..], Status::BadOption),
            (br#"{"seeds": [3], "envs": [1], "options": [{"scenario": "no-such"}]}"#, Status::BadOption),
            (br#"{"seeds": [3], "envs": [1], "options": [{"start": [1e308, 0, 0]}]}"#, Status::BadOption),
            (br#"{"seeds": [3, 4], "envs": [1]}"#, Status::BatchSize),
        ] {
            let e = t.reset(1, r.session, bad).unwrap_err();
            assert_eq!(e.status, status, "{}", e.message);
            // the old episode of env 1 does not go on; env 0 was not asked about
            let e = t.check_step(1, r.session, l, rb).unwrap_err();
            assert_eq!(e.status, Status::NotReset);
            assert!(e.message.contains("env 1") && e.message.contains("refused"), "{}", e.message);
            t.reset(1, r.session, br#"{"seeds": [5], "envs": [1]}"#).unwrap();
            t.check_step(1, r.session, l, rb).unwrap();
        }
        // a request that names no envs (garbage) changes nothing
        assert_eq!(t.reset(1, r.session, b"{not json").unwrap_err().status, Status::BadRequest);
        t.check_step(1, r.session, l, rb).unwrap();
    }

    #[test]
    fn a_panic_closes_its_session_only() {
        let mut t = Sessions::new(4);
        let a = t.open(1, br#"{"n_envs": 2}"#).unwrap();
        let b = t.open(2, br#"{"n_envs": 2}"#).unwrap();
        let e = t
            .guarded(1, a.session, "a test request", |_| -> Handled<()> { std::panic::panic_any("boom".to_string()) })
            .unwrap_err();
        assert_eq!(e.status, Status::SessionClosed);
        assert!(e.message.contains("boom") && e.message.contains(&format!("session {} was closed", a.session)));
        assert_eq!(t.free_envs(), 2);
        assert_eq!(t.spec(1, a.session).unwrap_err().status, Status::UnknownSession);
        t.reset(2, b.session, br#"{"seeds": [1, 2]}"#).unwrap();
        // a request of no session: refused, nothing closed
        let e = t.guarded(2, 0, "an open request", |_| -> Handled<()> { std::panic::panic_any(7u8) }).unwrap_err();
        assert_eq!(e.status, Status::Internal);
        assert_eq!(t.len(), 1);
    }

    #[test]
    fn oversized_and_too_costly_requests_are_refused() {
        let mut t = Sessions::new(4);
        let term = r#"{"amplitude": [0.01, 0.0], "frequency_hz": 0.5, "phase": 0.0}"#;
        let cfg = |n: usize| {
            format!(
                r#"{{"n_envs": 1, "config": {{"disturbance": {{"kind": "sinusoids", "offset": [0, 0], "terms": [{}]}}}}}}"#,
                vec![term; n].join(",")
            )
        };
        let e = t.open(1, cfg(100_000).as_bytes()).unwrap_err();
        assert_eq!(e.status, Status::BadRequest);
        assert!(e.message.contains("limit"), "{}", e.message);
        let e = t.open(1, cfg(1000).as_bytes()).unwrap_err();
        assert_eq!(e.status, Status::BadOption);
        assert!(e.message.contains("1000 sinusoid terms"), "{}", e.message);
        assert!(t.is_empty() && t.free_envs() == 4);
        t.open(1, cfg(wmr_envs::limits::MAX_SINUSOID_TERMS).as_bytes()).unwrap();
    }
}
