//! The server backend: a session on a `wmr-server serve` process over iceoryx2, through the
//! server crate's own client (`wmr_server::client`) and wire types (nothing re-declared here).
//!
//! Waiting: every call runs with the GIL released (see `session.rs`; the one-env step lets it go
//! only once its answer is slow to come, `gil.rs`, through the client's slow hook installed
//! here); the client spins briefly,
//! then blocks in 20 ms slices, calling the wait hook installed here between slices (from the
//! connect on). The hook re-takes the GIL and runs `Python::check_signals`, so Ctrl-C (or any
//! signal handler that raises) aborts the wait: the handler's exception is kept and re-raised
//! by the session. The client checks the server's liveness every 200 ms while waiting, so a
//! server that died is reported as `ServerDied` within ~0.25 s; one that is alive but silent
//! (SIGSTOP) as `ServerTimeout` after the request timeout, naming its pid, and in the connect
//! as `ServerUnavailable` within `timeout_s`.

use crate::backend::{Backend, Error, Kind, StepIn, StepOut};
use pyo3::prelude::*;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use wmr_server::client::{Client, ClientError, ConnectOptions, SessionInfo, WaitHook};
use wmr_server::task::{EpisodeInfo, ResetOptions, SpaceSpec, TaskConfig};
use wmr_server::wire::Status;

pub use wmr_server::wire::PROTOCOL_VERSION;

/// A session of K envs on a server.
pub struct Remote {
    client: Client,
    session: Option<SessionInfo>,
    spec: SpaceSpec,
    /// The exception a signal handler raised during the last wait.
    signal: Arc<Mutex<Option<PyErr>>>,
    /// Set once the server is known to be gone: `close` then skips the (pointless) request.
    dead: bool,
}

/// A client error as the Python exception it raises: the one place errors are mapped. A
/// rejected request keeps the session usable; a server that vanished, timed out or broke the
/// protocol ends it.
fn map(e: ClientError) -> Error {
    let kind = match e {
        ClientError::Server { status: Status::VersionMismatch, .. } => Kind::Unavailable,
        ClientError::Server { .. } => Kind::Request,
        ClientError::NoServer { .. } | ClientError::ForeignServer { .. } => Kind::Unavailable,
        ClientError::Interrupted(_) => Kind::Interrupted,
        ClientError::Timeout { .. } => Kind::Timeout,
        ClientError::ServerGone(_) | ClientError::Transport(_) | ClientError::Protocol(_) => Kind::Died,
    };
    Error::new(kind, e.to_string())
}

/// Opens a session of `num_envs` envs on server `name`, waiting up to `timeout_s` for the
/// server to appear and answer the hello; later requests wait up to `request_timeout_s`.
/// A failure comes with the exception a signal handler raised while it waited, if any.
pub fn open(
    name: &str,
    num_envs: usize,
    config: &TaskConfig,
    reset_options: &ResetOptions,
    timeout_s: f64,
    request_timeout_s: f64,
) -> Result<Box<dyn Backend>, (Error, Option<PyErr>)> {
    crate::signals::keep_host_handlers();
    let signal = Arc::new(Mutex::new(None));
    let slot = signal.clone();
    // all of it with the GIL (`reattached`): even formatting the exception calls Python
    let hook: WaitHook = Box::new(move || {
        crate::gil::reattached(|| {
            Python::attach(|py| py.check_signals()).map_err(|e| {
                let m = e.to_string();
                *slot.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
                m
            })
        })
    });
    let take = |e: Error| {
        let interrupted = e.kind == Kind::Interrupted;
        let sig = if interrupted { signal.lock().unwrap_or_else(|p| p.into_inner()).take() } else { None };
        (e, sig)
    };
    let opts = ConnectOptions {
        connect_timeout: Duration::from_secs_f64(timeout_s),
        request_timeout: Some(Duration::from_secs_f64(request_timeout_s)),
        ..ConnectOptions::default()
    };
    let mut client = Client::connect_with_hook(name, opts, Some(hook)).map_err(|e| {
        take(match e {
            // nothing was opened yet: whatever went wrong, there is no usable server on the name
            ClientError::Transport(_)
            | ClientError::Protocol(_)
            | ClientError::ServerGone(_)
            | ClientError::Timeout { .. } => {
                Error::new(Kind::Unavailable, format!("cannot connect to the wmr-gym server '{name}': {e}"))
            }
            e => map(e),
        })
    })?;
    client.set_slow_hook(Some(Box::new(crate::gil::release_if_armed)));
    let (session, spec) = client.open_with(num_envs, config, reset_options).map_err(|e| take(map(e)))?;
    Ok(Box::new(Remote { client, session: Some(session), spec, signal, dead: false }))
}

impl Remote {
    fn s(&self) -> Result<SessionInfo, Error> {
        self.session.ok_or_else(|| Error::request("the session is closed"))
    }

    /// Maps an error and remembers a dead server, or a session the server closed.
    fn fail(&mut self, e: ClientError) -> Error {
        if e.status() == Some(Status::SessionClosed) {
            self.session = None;
        }
        let e = map(e);
        if matches!(e.kind, Kind::Died | Kind::Timeout) {
            self.dead = true;
        }
        e
    }
}

impl Backend for Remote {
    fn num_envs(&self) -> usize {
        self.session.map_or(0, |s| s.n_envs)
    }
    fn obs_dim(&self) -> usize {
        self.session.map_or(0, |s| s.obs_dim)
    }
    fn spec(&self) -> &SpaceSpec {
        &self.spec
    }
    fn reset(
        &mut self,
        indices: &[u32],
        seeds: &[u64],
        options: &[ResetOptions],
        with_info: bool,
        obs: &mut [f32],
    ) -> Result<Vec<EpisodeInfo>, Error> {
        let s = self.s()?;
        let opts = if options.iter().all(|o| *o == ResetOptions::default()) { &[][..] } else { options };
        let all = indices.len() == s.n_envs && indices.iter().enumerate().all(|(j, &i)| i as usize == j);
        let envs = if all { None } else { Some(indices) };
        self.client.reset_with(&s, envs, seeds, opts, with_info, obs).map_err(|e| self.fail(e))
    }
    fn step(&mut self, input: StepIn<'_>, out: StepOut<'_>) -> Result<(), Error> {
        let s = self.s()?;
        self.client.step_in(&s, input, out).map_err(|e| self.fail(e))
    }
    fn info(&mut self, indices: &[u32]) -> Result<Vec<Option<EpisodeInfo>>, Error> {
        let s = self.s()?;
        self.client.info(&s, Some(indices)).map_err(|e| self.fail(e))
    }
    fn metrics(&mut self, indices: &[u32]) -> Result<Vec<f64>, Error> {
        let s = self.s()?;
        self.client.metrics(&s, Some(indices)).map_err(|e| self.fail(e))
    }
    fn state(&mut self, out: &mut [f64]) -> Result<(), Error> {
        let s = self.s()?;
        self.client.state(&s, out).map_err(|e| self.fail(e))
    }
    fn close(&mut self) {
        if let Some(s) = self.session.take() {
            if !self.dead {
                let _ = self.client.close(s);
            }
        }
    }
    fn server_pid(&self) -> Option<u32> {
        Some(self.client.server_pid())
    }
    fn take_signal(&mut self) -> Option<PyErr> {
        self.signal.lock().unwrap_or_else(|p| p.into_inner()).take()
    }
}

impl Drop for Remote {
    fn drop(&mut self) {
        self.close();
    }
}

/// The per-user default server name (the server's own default, so both sides agree).
pub fn default_name() -> String {
    wmr_server::ipc::default_server_name()
}

/// Runs `wmr-server` with `argv` (argv[0] is the program name) in this process; returns its
/// exit code.
pub fn run_server(argv: Vec<String>) -> i32 {
    wmr_server::cli::run_from(argv)
}
