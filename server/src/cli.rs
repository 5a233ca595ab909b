//! The command line of `wmr-server`, declared with clap.

use clap::{Parser, Subcommand};

/// Simulation server of a perturbed differential-drive robot (fixed-time pose regulation),
/// with the PI and super-twisting controllers of Becerra, Colunga and Romero as baselines.
#[derive(Debug, Parser)]
#[command(name = "wmr-server", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run scenarios offline with the baseline controllers and print their metrics.
    Baseline(crate::commands::baseline::BaselineArgs),
    /// Serve environments to clients over iceoryx2 shared memory until SIGINT/SIGTERM.
    Serve(crate::commands::serve::ServeArgs),
    /// Measure round-trip latency and batched throughput against the bare iceoryx2 transport
    /// and the in-process step.
    Bench(crate::commands::bench::BenchArgs),
}

/// Parses `args` (`args[0]` is the program name) and runs the command: the whole `wmr-server`
/// program as a library call, so the Python package can run the same server in its own
/// process. Returns the exit code: 0 on success and for `--help`/`--version`, clap's code
/// (2) for a usage error, 2 for a failed command, 3 when `serve` finds its name taken
/// ([`crate::commands::serve::EXIT_NAME_TAKEN`]); messages go to stderr (help to stdout).
pub fn run_from<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return e.exit_code();
        }
    };
    let ran = match cli.command {
        Command::Baseline(args) => crate::commands::baseline::run(&args),
        Command::Serve(args) => crate::commands::serve::run(&args),
        Command::Bench(args) => crate::commands::bench::run(&args),
    };
    match ran {
        Ok(()) => 0,
        Err(e) => {
            crate::log_line!("error: {e:#}");
            crate::commands::serve::exit_code(&e)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::run_from;

    #[test]
    fn run_from_returns_the_exit_codes() {
        assert_eq!(run_from(["wmr-server", "--version"]), 0);
        assert_eq!(run_from(["wmr-server", "--no-such-flag"]), 2);
        assert_eq!(run_from(["wmr-server", "baseline", "--scenario", "no-such-case"]), 2);
    }
}
