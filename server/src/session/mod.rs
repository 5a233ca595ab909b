//! The batch engine: the sessions of a server (or of one process), their envs, and every
//! operation on them, typed, with no encoding in it (envpool's `EnvPool` is the model). Three
//! thin front-ends drive it: [`crate::host`] (the wire: it alone decodes requests and encodes
//! replies), the Python module's in-process backend and `wmr-server bench`.
//!
//! Every input is validated before any env is touched, so a bad request leaves the session as
//! it was and never panics the server; each failure names the problem ([`Failure`]). Two
//! exceptions, both on purpose: a reset that names its envs and is then refused (bad option,
//! wrong number of seeds, a reset the task refuses) leaves those envs needing a new reset
//! ([`crate::task::Phase::Refused`]), so a client never steps on in an episode it asked to
//! replace; and a panic inside one session's work (a bug: validation is meant to make it
//! impossible) closes that session ([`Sessions::close_panicked`], [`Status::SessionClosed`])
//! while the others go on. Each env's lifecycle is its own ([`PoseEnv::phase`]).

mod batch;

pub use batch::{Autoreset, StepBuffers, StepIn, StepOut};

pub use crate::status::Status;
use crate::task::STATE_COLUMNS;
use crate::task::{space_spec, EpisodeInfo, EpisodeMetrics, PoseEnv, ResetOptions, SpaceSpec, TaskConfig};
use batch::Part;
use rayon::prelude::*;
use rustc_hash::FxHashMap as HashMap;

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

/// Result of an engine operation.
pub type Handled<T> = Result<T, Failure>;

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

/// One client's group of envs, sharing one `TaskConfig` (each env holds a copy).
#[derive(Debug)]
struct Session {
    owner: u128,
    obs_dim: usize,
    envs: Vec<PoseEnv>,
    /// The space spec, resolved config included.
    spec: SpaceSpec,
    /// Options of the episodes an autoreset starts.
    autoreset_options: ResetOptions,
}

/// An opened session: its id and shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Opened {
    /// Session id, for later calls.
    pub session: u64,
    /// Number of envs.
    pub n_envs: usize,
    /// Observation length per env.
    pub obs_dim: usize,
}

/// A reset of some envs of a session.
#[derive(Debug, Clone, Copy)]
pub struct ResetBatch<'a> {
    /// Env indices within the session; `None` resets all, in order.
    pub envs: Option<&'a [u32]>,
    /// One seed per reset env.
    pub seeds: &'a [u64],
    /// Empty (no options), or one per reset env.
    pub options: &'a [ResetOptions],
    /// Also return what each reset drew and planned (which makes now the plans the config reads
    /// anyway, and no other: see `EpisodeInfo`).
    pub with_info: bool,
}

/// What a reset returns.
#[derive(Debug, Clone, PartialEq)]
pub struct Reset {
    /// First observations of the reset envs, in request order, `obs_dim` each.
    pub obs: Vec<f32>,
    /// Observation length per env.
    pub obs_dim: usize,
    /// With [`ResetBatch::with_info`], the reset info of each env, in request order; else empty.
    pub info: Vec<EpisodeInfo>,
}

/// All sessions of a server and its env-slot budget.
#[derive(Debug)]
pub struct Sessions {
    max_envs: usize,
    used_envs: usize,
    next_id: u64,
    map: HashMap<u64, Session>,
    /// Sessions taken out to step elsewhere ([`Self::take`]), by id, with their owner.
    taken: HashMap<u64, u128>,
}

/// A session taken out of [`Sessions`] to be stepped or reset on another thread while the table serves
/// other sessions ([`Sessions::take`], [`Sessions::put`]): a batch big enough to keep the
/// request loop busy for long then no longer holds up every other client's step.
#[derive(Debug)]
pub struct Taken {
    id: u64,
    session: Session,
}

impl Taken {
    /// Number of envs and observation length.
    pub fn shape(&self) -> (usize, usize) {
        (self.session.envs.len(), self.session.obs_dim)
    }

    /// [`Sessions::step`] on the taken session.
    pub fn step<'o>(
        &mut self,
        input: StepIn<'_>,
        out: impl FnOnce(usize, usize) -> Handled<StepOut<'o>>,
    ) -> Handled<()> {
        step_session(&mut self.session, self.id, input, out)
    }

    /// [`Sessions::reset`] on the taken session.
    pub fn reset(&mut self, batch: ResetBatch<'_>) -> Handled<Reset> {
        Sessions::reset_of(&mut self.session, batch)
    }

    /// [`Sessions::refuse_reset`] on the taken session.
    pub fn refuse_reset(&mut self, envs: Option<&[u32]>) -> Handled<()> {
        Sessions::refuse_reset_of(&mut self.session, envs)
    }
}

/// Batches of at least this many envs are stepped in parallel: below it, handing work to
/// another thread costs more than the envs do (~0.1 us each), unless several of them must plan
/// their episode first (see `PoseEnv::reset`).
pub const PARALLEL_MIN_ENVS: usize = 128;

/// Disjoint mutable borrows of `envs[i]` for each `i` of `idx` (unique, in range), in order.
fn chosen<'a>(envs: &'a mut [PoseEnv], idx: &[usize]) -> Vec<(usize, &'a mut PoseEnv)> {
    let mut all: Vec<Option<&mut PoseEnv>> = envs.iter_mut().map(Some).collect();
    idx.iter().map(|&i| (i, all[i].take().expect("indices are unique"))).collect()
}

impl Sessions {
    /// An empty table with room for `max_envs` envs in all.
    pub fn new(max_envs: usize) -> Self {
        Self { max_envs, used_envs: 0, next_id: 1, map: HashMap::default(), taken: HashMap::default() }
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
            _ if self.taken.get(&id) == Some(&owner) => Err(Failure::new(
                Status::BadRequest,
                format!("session {id} has a step in progress; wait for its answer (one request at a time per session)"),
            )),
            _ => Err(Failure::new(Status::UnknownSession, format!("session {id} is not open for this client"))),
        }
    }

    /// True while session `id` is open (in the table or taken out).
    pub fn is_open(&self, id: u64) -> bool {
        self.map.contains_key(&id) || self.taken.contains_key(&id)
    }

    /// Takes session `id` of `owner` out of the table, to step it elsewhere ([`Taken::step`]);
    /// until [`Self::put`] gives it back, its requests are refused as in progress. Its envs
    /// stay counted.
    pub fn take(&mut self, owner: u128, id: u64) -> Handled<Taken> {
        self.session(owner, id)?;
        let session = self.map.remove(&id).expect("looked up above");
        self.taken.insert(id, owner);
        Ok(Taken { id, session })
    }

    /// Puts a taken session back.
    pub fn put(&mut self, t: Taken) {
        self.taken.remove(&t.id);
        self.map.insert(t.id, t.session);
    }

    /// Opens a session of `n_envs` envs of `config` for `owner`; its autoresets start their
    /// episodes without options.
    pub fn open(&mut self, owner: u128, n_envs: usize, config: TaskConfig) -> Handled<Opened> {
        self.open_with(owner, n_envs, config, ResetOptions::default())
    }

    /// [`Self::open`], the episodes its autoresets start having `autoreset_options`.
    pub fn open_with(
        &mut self,
        owner: u128,
        n_envs: usize,
        config: TaskConfig,
        autoreset_options: ResetOptions,
    ) -> Handled<Opened> {
        if n_envs == 0 {
            return Err(Failure::new(Status::BadRequest, "a session needs at least 1 env"));
        }
        if n_envs > self.free_envs() {
            return Err(Failure::new(
                Status::Capacity,
                format!(
                    "session of {n_envs} envs does not fit: {} of {} env slots free (see --max-envs)",
                    self.free_envs(),
                    self.max_envs
                ),
            ));
        }
        let spec = space_spec(&config);
        let env =
            PoseEnv::new(config).map_err(|e| Failure::new(Status::BadOption, format!("invalid task config: {e}")))?;
        // every float of the spec is served to clients: refuse a non-finite one now, by name
        crate::finite::check(&spec)
            .map_err(|e| Failure::new(Status::BadOption, format!("invalid task config: {e}")))?;
        let obs_dim = env.obs_dim();
        let id = self.next_id;
        self.next_id += 1;
        self.used_envs += n_envs;
        self.map.insert(id, Session { owner, obs_dim, envs: vec![env; n_envs], spec, autoreset_options });
        Ok(Opened { session: id, n_envs, obs_dim })
    }

    /// Closes a session and frees its slots.
    pub fn close(&mut self, owner: u128, id: u64) -> Handled<()> {
        let n = self.session(owner, id)?.envs.len();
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
                self.used_envs -= s.envs.len();
            }
        }
        dead.len()
    }

    /// The space spec of a session.
    pub fn spec(&mut self, owner: u128, id: u64) -> Handled<&SpaceSpec> {
        Ok(&self.session(owner, id)?.spec)
    }

    /// Number of envs and observation length of a session.
    pub fn shape(&mut self, owner: u128, id: u64) -> Handled<(usize, usize)> {
        let s = self.session(owner, id)?;
        Ok((s.envs.len(), s.obs_dim))
    }

    /// Closes session `id` of `owner` after a panic in its work (if it is open and theirs) and
    /// returns the failure to answer with; `what` names the request.
    pub fn close_panicked(&mut self, owner: u128, id: u64, what: &str, message: &str) -> Failure {
        let closed = match self.map.get(&id) {
            Some(s) if s.owner == owner && id != 0 => {
                let n = self.map.remove(&id).map_or(0, |s| s.envs.len());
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

    fn env_indices(s: &Session, envs: Option<&[u32]>, what: &str) -> Handled<Vec<usize>> {
        let k = s.envs.len();
        let idx: Vec<usize> = match envs {
            None => (0..k).collect(),
            Some(v) => v.iter().map(|&i| i as usize).collect(),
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

    /// Marks envs `envs` of a session (`None`: all) as needing a reset, after their reset was
    /// refused before it reached the engine (a front-end could not decode its options); an
    /// invalid selection changes nothing.
    pub fn refuse_reset(&mut self, owner: u128, id: u64, envs: Option<&[u32]>) -> Handled<()> {
        let s = self.session(owner, id)?;
        Self::refuse_reset_of(s, envs)
    }

    fn refuse_reset_of(s: &mut Session, envs: Option<&[u32]>) -> Handled<()> {
        for i in Self::env_indices(s, envs, "reset")? {
            s.envs[i].refuse_reset();
        }
        Ok(())
    }

    /// Resets envs of a session with one seed each and their options.
    ///
    /// An env whose reset is refused (bad options, wrong number of seeds, a reset the task
    /// refuses, e.g. an unknown scenario) must be reset again before stepping; several envs are
    /// reset in parallel on the current rayon pool, so the others of the batch are reset even
    /// then. A selection naming an env out of range or twice changes nothing.
    pub fn reset(&mut self, owner: u128, id: u64, batch: ResetBatch<'_>) -> Handled<Reset> {
        let s = self.session(owner, id)?;
        Self::reset_of(s, batch)
    }

    fn reset_of(s: &mut Session, batch: ResetBatch<'_>) -> Handled<Reset> {
        let idx = Self::env_indices(s, batch.envs, "reset")?;
        let r = Self::reset_envs(s, &idx, batch);
        if r.is_err() {
            // the client asked to replace these episodes: none of them goes on
            for &i in &idx {
                s.envs[i].refuse_reset();
            }
        }
        r
    }

    fn reset_envs(s: &mut Session, idx: &[usize], batch: ResetBatch<'_>) -> Handled<Reset> {
        if batch.seeds.len() != idx.len() {
            return Err(Failure::new(
                Status::BatchSize,
                format!("reset of {} envs got {} seeds", idx.len(), batch.seeds.len()),
            ));
        }
        if !(batch.options.is_empty() || batch.options.len() == idx.len()) {
            return Err(Failure::new(
                Status::BatchSize,
                format!(
                    "reset of {} envs got {} option objects (give none or one per env)",
                    idx.len(),
                    batch.options.len()
                ),
            ));
        }
        let d = s.obs_dim;
        let mut obs = vec![0f32; d * idx.len()];
        let default = ResetOptions::default();
        let envs = chosen(&mut s.envs, idx);
        let reset_one = |(j, ((i, env), o)): (usize, ((usize, &mut PoseEnv), &mut [f32]))| {
            let opt = batch.options.get(j).unwrap_or(&default);
            env.reset(batch.seeds[j], opt, o)
                .map_err(|e| Failure::new(Status::BadOption, format!("reset of env {i} refused: {e}")))?;
            Ok(if batch.with_info { env.episode_info() } else { None })
        };
        // an eager reset plans a path (~0.01 ms), so even a few are worth spreading over the
        // pool; up to 8 per task, as most resets plan nothing (~1 us: a task each cost a tenth)
        let results: Vec<Handled<Option<EpisodeInfo>>> = if envs.len() < 2 || rayon::current_num_threads() < 2 {
            envs.into_iter().zip(obs.chunks_exact_mut(d)).enumerate().map(reset_one).collect()
        } else {
            envs.into_par_iter().zip(obs.par_chunks_exact_mut(d)).enumerate().with_max_len(8).map(reset_one).collect()
        };
        // the first failure in request order
        let infos = results.into_iter().collect::<Handled<Vec<_>>>()?;
        Ok(Reset { obs, obs_dim: d, info: infos.into_iter().flatten().collect() })
    }

    /// Steps every env of a session in one call: checks the whole batch (its size, modes,
    /// finite agent actions, every env mid-episode) so a bad one changes nothing, then asks
    /// `out` for the output buffers (given the number of envs and the observation length; a
    /// front-end loans them only for a valid batch) and writes the results there. No
    /// allocation for batches below [`PARALLEL_MIN_ENVS`]; larger batches are split across the
    /// threads of the current rayon pool.
    pub fn step<'o>(
        &mut self,
        owner: u128,
        id: u64,
        input: StepIn<'_>,
        out: impl FnOnce(usize, usize) -> Handled<StepOut<'o>>,
    ) -> Handled<()> {
        let s = self.session(owner, id)?;
        step_session(s, id, input, out)
    }

    /// Metrics of the finished episodes of envs `envs` (`None`: all), `None` for an env whose
    /// episode has not ended.
    pub fn metrics(&mut self, owner: u128, id: u64, envs: Option<&[u32]>) -> Handled<Vec<Option<&EpisodeMetrics>>> {
        let s = self.session(owner, id)?;
        let idx = Self::env_indices(s, envs, "metrics")?;
        Ok(idx.iter().map(|&i| s.envs[i].episode_metrics()).collect())
    }

    /// True state of every env of a session into `out`, [`STATE_COLUMNS`] per env, env-major
    /// (NaN for an env never reset).
    pub fn state(&mut self, owner: u128, id: u64, out: &mut [f64]) -> Handled<()> {
        let s = self.session(owner, id)?;
        let c = STATE_COLUMNS.len();
        if out.len() != c * s.envs.len() {
            return Err(Failure::new(
                Status::Internal,
                format!("state buffer of {} values for {} envs of {c} columns", out.len(), s.envs.len()),
            ));
        }
        // in parallel: envs without a plan plan now (the z, z^d columns need it)
        out.par_chunks_exact_mut(c).zip(s.envs.par_iter_mut()).with_max_len(16).for_each(|(row, env)| {
            match env.state_row() {
                Some(r) => row.copy_from_slice(&r),
                None => row.fill(f64::NAN),
            }
        });
        Ok(())
    }

    /// What the last reset of each selected env (`None`: all) drew and planned, `None` for an
    /// env never reset.
    pub fn info(&mut self, owner: u128, id: u64, envs: Option<&[u32]>) -> Handled<Vec<Option<EpisodeInfo>>> {
        let s = self.session(owner, id)?;
        let idx = Self::env_indices(s, envs, "info")?;
        // in parallel: envs whose config reads the plan and whose planning was deferred plan now
        Ok(chosen(&mut s.envs, &idx).into_par_iter().with_max_len(1).map(|(_, env)| env.episode_info()).collect())
    }
}

/// The body of [`Sessions::step`] and [`Taken::step`].
fn step_session<'o>(
    s: &mut Session,
    id: u64,
    input: StepIn<'_>,
    out: impl FnOnce(usize, usize) -> Handled<StepOut<'o>>,
) -> Handled<()> {
    let (n, d) = (s.envs.len(), s.obs_dim);
    if input.modes.len() != n {
        return Err(Failure::new(
            Status::BatchSize,
            format!("step batch of {} envs sent to session {id} of {n} envs", input.modes.len()),
        ));
    }
    if input.actions.len() != 2 * n {
        return Err(Failure::new(
            Status::BatchSize,
            format!("step of {n} envs got {} action values, {} expected", input.actions.len(), 2 * n),
        ));
    }
    if input.autoreset != Autoreset::Off && input.seeds.len() != n {
        return Err(Failure::new(
            Status::BatchSize,
            format!("autoreset step of {n} envs got {} seeds, {n} expected", input.seeds.len()),
        ));
    }
    batch::check(&s.envs, input)?;
    let out = out(n, d)?;
    if out.envs(d) != Some(n) || (input.autoreset == Autoreset::SameStep && out.final_obs.len() != n * d) {
        return Err(Failure::new(Status::Internal, format!("step output buffers do not hold {n} envs of {d}")));
    }
    let part = Part { first: 0, envs: &mut s.envs, input, out, options: &s.autoreset_options };
    let threads = rayon::current_num_threads();
    // envs that plan at this step (reset since the last one in a config that reads the plan,
    // or unplanned and stepped by a baseline; ~0.03 ms each): worth spreading even in a
    // small batch
    let plans = if n < PARALLEL_MIN_ENVS {
        part.envs.iter().zip(input.modes).filter(|(e, &m)| e.plans_on_step(m)).count()
    } else {
        0
    };
    if threads < 2 || (n < PARALLEL_MIN_ENVS && plans < 2) {
        return part.step(d);
    }
    // a few parts per thread, so that threads that drew the planning envs get help
    let chunk = n.div_ceil(4 * threads);
    let mut parts = Vec::with_capacity(n.div_ceil(chunk));
    let mut rest = part;
    while rest.envs.len() > chunk {
        let (head, tail) = rest.split(chunk, d);
        parts.push(head);
        rest = tail;
    }
    parts.push(rest);
    // the first failure in env order, as a sequential loop would report
    parts.into_par_iter().map(|p| p.step(d)).collect::<Vec<_>>().into_iter().collect()
}

#[cfg(test)]
mod autoreset_tests;
#[cfg(test)]
mod tests;
