//! Answering requests: the protocol check, the dispatch by kind, one method per kind, and the
//! encoding and sending of replies and failures.

use super::{Host, Request};
use crate::session::{Failure, Handled, Reset, ResetBatch, Sessions, StepBuffers, Taken};
use crate::wire::{
    EnvsRequest, HelloReply, HelloRequest, InfoReply, Message, OpenReply, OpenRequest, RequestHeader, RequestKind,
    ResetInfo, ResetRequest, ResponseHeader, Status, StepFlags, StepLayout, WireError, LAYOUT_FINGERPRINT,
    PROTOCOL_VERSION,
};
use iceoryx2::prelude::*;
use std::time::Instant;

impl Host {
    /// Answers one request. A panic in its handling (a bug) closes the request's session, so
    /// one session's failure never takes the server and the other sessions down.
    pub(super) fn respond(&mut self, origin: u128, req: Request) {
        let Some(req) = self.in_background(origin, req) else { return };
        let h = *req.user_header();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.handle(origin, &h, &req)));
        match r {
            Ok(Ok(())) => {}
            Ok(Err(f)) => send_failure(&req, &h, &f),
            Err(p) => {
                let kind =
                    RequestKind::from_u32(h.kind).map_or_else(|| format!("kind {}", h.kind), |k| format!("{k:?}"));
                let msg = crate::session::panic_message(&*p);
                let f = self.sessions.close_panicked(origin, h.session, &format!("a {kind} request"), &msg);
                crate::log_line!("wmr-server: {}", f.message);
                send_failure(&req, &h, &f);
            }
        }
    }

    fn handle(&mut self, origin: u128, h: &RequestHeader, req: &Request) -> Result<(), Failure> {
        if h.protocol != PROTOCOL_VERSION || h.fingerprint != LAYOUT_FINGERPRINT {
            return Err(Failure::new(
                Status::VersionMismatch,
                format!(
                    "protocol mismatch: client speaks version {} (layout {:#018x}), server speaks version {} (layout {:#018x}); rebuild the client against this server",
                    h.protocol, h.fingerprint, PROTOCOL_VERSION, LAYOUT_FINGERPRINT
                ),
            ));
        }
        let Some(kind) = RequestKind::from_u32(h.kind) else {
            return Err(Failure::new(Status::BadRequest, format!("unknown request kind {}", h.kind)));
        };
        match kind {
            RequestKind::Hello => self.hello(origin, h, req),
            RequestKind::Open => self.open(origin, h, req),
            RequestKind::Spec => self.spec(origin, h, req),
            RequestKind::Reset => self.reset(origin, h, req),
            RequestKind::Step => self.step(origin, h, req),
            RequestKind::Metrics => self.metrics(origin, h, req),
            RequestKind::State => self.state(origin, h, req),
            RequestKind::Info => self.info(origin, h, req),
            RequestKind::Close => {
                self.sessions.close(origin, h.session)?;
                send_bytes(req, h, &[], 0, 0)
            }
        }
    }

    /// Hello: remembers the client's wake-up listener, answers with the server's figures.
    fn hello(&mut self, origin: u128, h: &RequestHeader, req: &Request) -> Result<(), Failure> {
        let hello = HelloRequest::decode(req.payload()).map_err(bad_request)?;
        let schema = crate::wire::schema_fingerprint();
        if hello.schema != schema {
            return Err(Failure::new(
                Status::VersionMismatch,
                format!(
                    "the client's config and option fields (schema {:#018x}) differ from the server's ({schema:#018x}): they were built from different sources; rebuild the client against this server",
                    hello.schema
                ),
            ));
        }
        let mut key = None;
        self.done.for_each_listener(|m, d| {
            if d.listener_id.value() == hello.listener_id {
                key = Some(m.listener_key());
                CallbackProgression::Stop
            } else {
                CallbackProgression::Continue
            }
        });
        let Some(k) = key else {
            return Err(Failure::new(
                Status::BadRequest,
                "hello: no listener with that id on the answer event service",
            ));
        };
        self.listeners.insert(origin, k);
        let reply = HelloReply {
            server_version: env!("CARGO_PKG_VERSION").to_string(),
            protocol: PROTOCOL_VERSION,
            max_envs: self.sessions.max_envs(),
            free_envs: self.sessions.free_envs(),
            pid: std::process::id(),
        };
        reply_with(&mut self.scratch, req, h, &reply, 0, 0)
    }

    /// Open: a session of the request's config, its autoresets starting episodes with the
    /// request's reset options.
    fn open(&mut self, origin: u128, h: &RequestHeader, req: &Request) -> Result<(), Failure> {
        let open = OpenRequest::decode(req.payload()).map_err(bad_request)?;
        let o = self.sessions.open_with(origin, open.n_envs, open.config, open.reset_options)?;
        let spec = self.sessions.spec(origin, o.session)?.clone();
        let reply = OpenReply { session: o.session, n_envs: o.n_envs, obs_dim: o.obs_dim, spec };
        reply_with(&mut self.scratch, req, h, &reply, o.n_envs as u32, o.obs_dim as u32)
    }

    fn spec(&mut self, origin: u128, h: &RequestHeader, req: &Request) -> Result<(), Failure> {
        let spec = self.sessions.spec(origin, h.session)?;
        reply_with(&mut self.scratch, req, h, spec, 0, 0)
    }

    fn reset(&mut self, origin: u128, h: &RequestHeader, req: &Request) -> Result<(), Failure> {
        let mut target = InTable { sessions: &mut self.sessions, owner: origin, id: h.session };
        let (n, d) = run_reset(req.payload(), &mut target, &mut self.scratch)?;
        send_bytes(req, h, &self.scratch, n, d)
    }

    /// Step: the engine writes its results straight into the loaned response.
    fn step(&mut self, origin: u128, h: &RequestHeader, req: &Request) -> Result<(), Failure> {
        let n = h.n_envs as usize;
        let flags = StepFlags::from_u32(h.flags)
            .ok_or_else(|| Failure::new(Status::BadRequest, format!("unknown step flags {:#x}", h.flags)))?;
        let input = StepLayout { n, obs_dim: 0, flags }
            .request(req.payload())
            .map_err(|e| Failure::new(Status::BadRequest, e.to_string()))?;
        let mut resp = None;
        let slot = &mut resp;
        // a step's cost only matters while other sessions could wait behind it
        // (`in_background`): a lone session's step is not timed
        let started = (self.sessions.len() > 1).then(Instant::now);
        let stepped = self.sessions.step(origin, h.session, input, move |n, d| {
            let layout = StepLayout { n, obs_dim: d, flags };
            let r = slot.insert(
                req.loan_slice(layout.response_len())
                    .map_err(|e| Failure::new(Status::Internal, format!("cannot loan the response: {e:?}")))?,
            );
            *r.user_header_mut() = ok_header(h, n as u32, d as u32);
            layout.step_out(r.payload_mut()).map_err(|e| Failure::new(Status::Internal, e.to_string()))
        });
        let took = started.map(|t| t.elapsed());
        let sent = stepped.and_then(|()| {
            let resp = resp.expect("a step that succeeded loaned its response");
            resp.send().map_err(|e| Failure::new(Status::Internal, format!("cannot send the response: {e:?}")))
        });
        // bookkeeping after the answer is on its way
        if let Some(took) = took {
            self.step_cost.insert(h.session, took);
        }
        sent.map(drop)
    }

    fn metrics(&mut self, origin: u128, h: &RequestHeader, req: &Request) -> Result<(), Failure> {
        let m = envs_request(req.payload())?;
        let metrics = self.sessions.metrics(origin, h.session, m.envs.as_deref())?;
        let rows = crate::wire::query::metrics_rows(&metrics);
        send_bytes(req, h, bytemuck::cast_slice(&rows), metrics.len() as u32, 0)
    }

    fn state(&mut self, origin: u128, h: &RequestHeader, req: &Request) -> Result<(), Failure> {
        let (n, _) = self.sessions.shape(origin, h.session)?;
        let mut out = vec![0f64; n * crate::wire::STATE_COLUMNS.len()];
        self.sessions.state(origin, h.session, &mut out)?;
        send_bytes(req, h, bytemuck::cast_slice(&out), n as u32, 0)
    }

    fn info(&mut self, origin: u128, h: &RequestHeader, req: &Request) -> Result<(), Failure> {
        let i = envs_request(req.payload())?;
        let info = InfoReply(self.sessions.info(origin, h.session, i.envs.as_deref())?);
        reply_with(&mut self.scratch, req, h, &info, 0, 0)
    }
}

/// A metrics or info request; an empty payload asks for every env.
fn envs_request(payload: &[u8]) -> Result<EnvsRequest, Failure> {
    if payload.is_empty() {
        return Ok(EnvsRequest { envs: None });
    }
    EnvsRequest::decode(payload).map_err(bad_request)
}

/// A payload that does not decode: a malformed request.
fn bad_request(e: WireError) -> Failure {
    Failure::new(Status::BadRequest, e.0)
}

/// What a reset request resets: a session in the table, or one taken out of it to run on the
/// worker pool.
pub(super) trait ResetTarget {
    fn reset(&mut self, batch: ResetBatch<'_>) -> Handled<Reset>;
}

/// Session `id` of `owner` in the table.
struct InTable<'a> {
    sessions: &'a mut Sessions,
    owner: u128,
    id: u64,
}

impl ResetTarget for InTable<'_> {
    fn reset(&mut self, batch: ResetBatch<'_>) -> Handled<Reset> {
        self.sessions.reset(self.owner, self.id, batch)
    }
}

impl ResetTarget for Taken {
    fn reset(&mut self, batch: ResetBatch<'_>) -> Handled<Reset> {
        Taken::reset(self, batch)
    }
}

/// Runs the reset request `payload` on `target` and writes its reply into `out` (the first
/// observations, then, with `with_info`, the reset info); returns the reply's number of
/// observations and their length.
pub(super) fn run_reset(
    payload: &[u8],
    target: &mut impl ResetTarget,
    out: &mut Vec<u8>,
) -> Result<(u32, u32), Failure> {
    let r = ResetRequest::decode(payload).map_err(bad_request)?;
    let batch = ResetBatch { envs: r.envs.as_deref(), seeds: &r.seeds, options: &r.options, with_info: r.with_info };
    let reset = target.reset(batch)?;
    let d = reset.obs_dim;
    let info = r.with_info.then_some(ResetInfo(reset.info));
    crate::wire::reset::encode_reply(&reset.obs, info.as_ref(), out)
        .map_err(|e| Failure::new(Status::Internal, e.0))?;
    Ok(((reset.obs.len() / d.max(1)) as u32, d as u32))
}

/// Sends `value` as a reply, encoded into `scratch`, the host's reused buffer, passed apart
/// from the session table so that a reply can borrow from the table (the spec is encoded where
/// it lies, not cloned first).
fn reply_with<T: Message>(
    scratch: &mut Vec<u8>,
    req: &Request,
    h: &RequestHeader,
    value: &T,
    n: u32,
    d: u32,
) -> Result<(), Failure> {
    scratch.clear();
    value.encode_into(scratch).map_err(|e| Failure::new(Status::Internal, e.0))?;
    send_bytes(req, h, scratch, n, d)
}

fn ok_header(h: &RequestHeader, n: u32, d: u32) -> ResponseHeader {
    ResponseHeader {
        protocol: PROTOCOL_VERSION,
        status: Status::Ok as u32,
        fingerprint: LAYOUT_FINGERPRINT,
        seq: h.seq,
        n_envs: n,
        obs_dim: d,
    }
}

pub(super) fn send_bytes(req: &Request, h: &RequestHeader, bytes: &[u8], n: u32, d: u32) -> Result<(), Failure> {
    let mut resp = req
        .loan_slice(bytes.len())
        .map_err(|e| Failure::new(Status::Internal, format!("cannot loan the response: {e:?}")))?;
    resp.payload_mut().copy_from_slice(bytes);
    *resp.user_header_mut() = ok_header(h, n, d);
    resp.send().map_err(|e| Failure::new(Status::Internal, format!("cannot send the response: {e:?}")))
}

/// Answers a step with results computed elsewhere ([`Host::finish_jobs`]).
pub(super) fn send_step(req: &Request, h: &RequestHeader, n: usize, d: usize, b: &StepBuffers) -> Result<(), Failure> {
    let flags = StepFlags::from_u32(h.flags).unwrap_or_default();
    let layout = StepLayout { n, obs_dim: d, flags };
    let mut r = req
        .loan_slice(layout.response_len())
        .map_err(|e| Failure::new(Status::Internal, format!("cannot loan the response: {e:?}")))?;
    *r.user_header_mut() = ok_header(h, n as u32, d as u32);
    let out = layout.step_out(r.payload_mut()).map_err(|e| Failure::new(Status::Internal, e.to_string()))?;
    out.obs.copy_from_slice(&b.obs);
    out.reward.copy_from_slice(&b.reward);
    out.applied.copy_from_slice(&b.applied);
    out.terminated.copy_from_slice(&b.terminated);
    out.truncated.copy_from_slice(&b.truncated);
    out.success.copy_from_slice(&b.success);
    out.final_obs.copy_from_slice(&b.final_obs);
    out.metrics.copy_from_slice(&b.metrics);
    r.send().map_err(|e| Failure::new(Status::Internal, format!("cannot send the response: {e:?}")))
}

pub(super) fn send_failure(req: &Request, h: &RequestHeader, f: &Failure) {
    let msg = f.message.as_bytes();
    match req.loan_slice(msg.len()) {
        Ok(mut resp) => {
            resp.payload_mut().copy_from_slice(msg);
            *resp.user_header_mut() = ResponseHeader { status: f.status as u32, ..ok_header(h, 0, 0) };
            if let Err(e) = resp.send() {
                crate::log_line!("wmr-server: cannot send an error response: {e:?}");
            }
        }
        Err(e) => crate::log_line!("wmr-server: cannot loan an error response: {e:?}"),
    }
}
