//! `wmr-server serve`: host environments for clients until SIGINT/SIGTERM.

use crate::host::{self, ServeOptions};
use crate::wire::PROTOCOL_VERSION;
use clap::Args;
use std::io::Write;
use std::time::Duration;

/// Arguments of `serve`.
#[derive(Debug, Args)]
#[command(after_help = "Prints exactly one line `ready <name> <protocol version>` on stdout once \
it accepts requests, or `taken <name> <protocol version>` (exit code 3) when another server \
already serves the name. SIGINT or SIGTERM shut it down and release its shared memory; SIGSTOP, \
SIGCONT and SIGTSTP do not. With --idle-exit-s it also exits once no client has been connected \
for that long (what a server auto-started by the Python client gets); without, it runs until \
stopped. A second server on a name already served is refused; stale resources of a killed \
server are cleaned up at start.")]
pub struct ServeArgs {
    /// Server name clients connect to [default: wmr-gym-u<uid>, scoped to the user].
    #[arg(long)]
    pub name: Option<String>,
    /// Env slots over all sessions; opening a session beyond them is refused.
    #[arg(long, default_value_t = 4096)]
    pub max_envs: usize,
    /// Clients connected at once.
    #[arg(long, default_value_t = 128)]
    pub max_clients: usize,
    /// Longest adaptive spin (microseconds) for the next request before blocking; 0 = always
    /// block (lowest CPU, a wake-up's latency more per step: `docs/wait-strategy.md`).
    #[arg(long, default_value_t = 1000)]
    pub spin_us: u64,
    /// Interval (milliseconds) of the check that reclaims the slots of vanished clients.
    #[arg(long, default_value_t = 250)]
    pub liveness_ms: u64,
    /// Threads that step batches of 128 envs or more in parallel [default: one per core].
    #[arg(long, default_value_t = 0, hide_default_value = true)]
    pub threads: usize,
    /// Exit once no client has been connected for this many seconds (also counted from the
    /// start) [default: run until SIGINT/SIGTERM].
    #[arg(long, value_name = "SECONDS", value_parser = parse_seconds)]
    pub idle_exit_s: Option<f64>,
    /// A session whose last step took at least this many microseconds steps on the worker
    /// pool while other sessions are served, so one big batch does not hold up every other
    /// client's step; 0 = never.
    #[arg(long, default_value_t = crate::host::BACKGROUND_MIN_STEP.as_micros() as u64)]
    pub background_min_step_us: u64,
}

fn parse_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && (0.0..=1e6).contains(&v) => Ok(v),
        _ => Err(format!("'{s}' is not a number of seconds in [0, 1e6]")),
    }
}

/// Exit code of `serve` when another live server already serves the name.
pub const EXIT_NAME_TAKEN: i32 = 3;

/// The exit code of a failed command: [`EXIT_NAME_TAKEN`] for a taken name, else 2.
pub fn exit_code(e: &anyhow::Error) -> i32 {
    if e.downcast_ref::<host::NameTaken>().is_some() {
        EXIT_NAME_TAKEN
    } else {
        2
    }
}

/// Runs `serve`.
pub fn run(a: &ServeArgs) -> anyhow::Result<()> {
    let name = a.name.clone().unwrap_or_else(crate::ipc::default_server_name);
    let opts = ServeOptions {
        max_envs: a.max_envs,
        max_clients: a.max_clients,
        spin: Duration::from_micros(a.spin_us),
        liveness: Duration::from_millis(a.liveness_ms.max(1)),
        threads: a.threads,
        idle_exit: a.idle_exit_s.map(Duration::from_secs_f64),
        background_min_step: (a.background_min_step_us > 0).then(|| Duration::from_micros(a.background_min_step_us)),
        ..ServeOptions::new(&name)
    };
    let announce = |word: &str| {
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "{word} {name} {PROTOCOL_VERSION}");
        let _ = out.flush();
    };
    let how = host::serve(&opts, || announce("ready")).inspect_err(|e| {
        if e.downcast_ref::<host::NameTaken>().is_some() {
            announce("taken");
        }
    })?;
    match how {
        host::Shutdown::Idle => crate::log_line!(
            "wmr-server: '{name}' exited after {} s without clients",
            a.idle_exit_s.unwrap_or_default()
        ),
        how => crate::log_line!("wmr-server: '{name}' shut down on a signal ({how:?})"),
    }
    Ok(())
}
