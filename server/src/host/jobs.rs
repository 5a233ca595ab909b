//! Background jobs: a big step or reset runs on the worker pool, its session taken out of the
//! table, while the loop answers the other sessions; it is answered when it is done.

use super::handlers::{run_reset, send_bytes, send_failure, send_step};
use super::{Host, Request, BACKGROUND_MIN_RESET_BYTES};
use crate::session::{Autoreset, Failure, Handled, StepBuffers, StepIn, Taken};
use crate::wire::{RequestHeader, RequestKind, StepFlags, StepLayout, LAYOUT_FINGERPRINT, PROTOCOL_VERSION};
use rustc_hash::FxHashMap as HashMap;
use std::time::{Duration, Instant};

/// What a job on the worker pool produced.
enum JobOutput {
    /// A step's outputs.
    Step(StepBuffers),
    /// A reset's reply bytes (observations, then the info) and their shape.
    Reset { bytes: Vec<u8>, n: u32, d: u32 },
}

/// The work of a background request, run on the taken session on the worker pool.
type Job = Box<dyn FnOnce(&mut Taken) -> Handled<JobOutput> + Send>;

/// A request finished on the worker pool: the session, its results, or its panic.
struct JobDone {
    id: u64,
    taken: Taken,
    /// The request's outputs, its refusal, or the message of its panic.
    result: Result<Result<JobOutput, Failure>, String>,
    took: Duration,
}

/// The background steps and resets of a server: their requests, waiting for [`JobDone`].
pub(super) struct Jobs {
    tx: std::sync::mpsc::Sender<JobDone>,
    rx: std::sync::mpsc::Receiver<JobDone>,
    pub(super) pending: HashMap<u64, (Request, RequestHeader)>,
    next: u64,
}

impl Jobs {
    pub(super) fn new() -> Self {
        let (tx, rx) = std::sync::mpsc::channel();
        Self { tx, rx, pending: HashMap::default(), next: 0 }
    }
}

impl Host {
    /// Starts a big step or reset of a session on the worker pool
    /// ([`BACKGROUND_MIN_STEP`](super::BACKGROUND_MIN_STEP), [`BACKGROUND_MIN_RESET_BYTES`]) and
    /// keeps its request until [`Self::finish_jobs`] answers it; gives the request back for the
    /// usual path otherwise (any other request, a small batch, no other session open, or
    /// anything the usual path must refuse).
    pub(super) fn in_background(&mut self, origin: u128, req: Request) -> Option<Request> {
        let h = *req.user_header();
        if self.sessions.len() < 2 || h.protocol != PROTOCOL_VERSION || h.fingerprint != LAYOUT_FINGERPRINT {
            return Some(req);
        }
        let job: Job = if h.kind == RequestKind::Step as u32 {
            let costly = |min: Duration| self.step_cost.get(&h.session).is_some_and(|c| *c >= min);
            if !self.background_min_step.is_some_and(costly) {
                return Some(req);
            }
            let n = h.n_envs as usize;
            let Some(flags) = StepFlags::from_u32(h.flags) else { return Some(req) };
            let Ok(input) = (StepLayout { n, obs_dim: 0, flags }).request(req.payload()) else { return Some(req) };
            let (actions, modes, seeds) = (input.actions.to_vec(), input.modes.to_vec(), input.seeds.to_vec());
            Box::new(move |taken: &mut Taken| {
                let (n, d) = taken.shape();
                let same = flags.autoreset == Autoreset::SameStep;
                let mut b = StepBuffers::with(n, d, same, flags.metrics);
                let input = StepIn { actions: &actions, modes: &modes, seeds: &seeds, autoreset: flags.autoreset };
                taken.step(input, |_, _| Ok(b.out()))?;
                Ok(JobOutput::Step(b))
            })
        } else if h.kind == RequestKind::Reset as u32 {
            let big_session =
                self.sessions.shape(origin, h.session).is_ok_and(|(n, _)| n >= crate::session::PARALLEL_MIN_ENVS);
            if self.background_min_step.is_none() || (req.payload().len() < BACKGROUND_MIN_RESET_BYTES && !big_session)
            {
                return Some(req);
            }
            let payload = req.payload().to_vec();
            Box::new(move |taken: &mut Taken| {
                let mut bytes = Vec::new();
                let (n, d) = run_reset(&payload, taken, &mut bytes)?;
                Ok(JobOutput::Reset { bytes, n, d })
            })
        } else {
            return Some(req);
        };
        let Ok(mut taken) = self.sessions.take(origin, h.session) else { return Some(req) };
        let id = self.jobs.next;
        self.jobs.next += 1;
        let tx = self.jobs.tx.clone();
        rayon::spawn(move || {
            let started = Instant::now();
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| job(&mut taken)))
                .map_err(|p| crate::session::panic_message(&*p));
            let _ = tx.send(JobDone { id, taken, result, took: started.elapsed() });
        });
        self.jobs.pending.insert(id, (req, h));
        None
    }

    /// Answers the background steps and resets that finished, and wakes their clients.
    pub(super) fn finish_jobs(&mut self) {
        while let Ok(done) = self.jobs.rx.try_recv() {
            let Some((req, h)) = self.jobs.pending.remove(&done.id) else { continue };
            let origin = req.origin().value();
            let (n, d) = done.taken.shape();
            match done.result {
                Ok(Ok(out)) => {
                    self.sessions.put(done.taken);
                    let sent = match out {
                        JobOutput::Step(b) => {
                            self.step_cost.insert(h.session, done.took);
                            send_step(&req, &h, n, d, &b)
                        }
                        JobOutput::Reset { bytes, n, d } => send_bytes(&req, &h, &bytes, n, d),
                    };
                    if let Err(f) = sent {
                        crate::log_line!("wmr-server: {}", f.message);
                    }
                }
                Ok(Err(f)) => {
                    self.sessions.put(done.taken);
                    send_failure(&req, &h, &f);
                }
                Err(msg) => {
                    // back in the table, then closed as any session whose request panicked
                    self.sessions.put(done.taken);
                    let what = if h.kind == RequestKind::Reset as u32 { "a Reset request" } else { "a Step request" };
                    let f = self.sessions.close_panicked(origin, h.session, what, &msg);
                    crate::log_line!("wmr-server: {}", f.message);
                    send_failure(&req, &h, &f);
                }
            }
            if let Some(key) = self.listeners.get(&origin) {
                let _ = self.done.notify_single_listener(key);
            }
        }
    }
}
