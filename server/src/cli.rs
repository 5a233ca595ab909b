//! The command line of `wmr-server`, declared with clap.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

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
    Baseline(BaselineArgs),
    /// Serve environments to clients over iceoryx2 shared memory until SIGINT/SIGTERM.
    Serve(crate::commands::serve::ServeArgs),
    /// Measure round-trip latency and batched throughput against the bare iceoryx2 transport
    /// and the in-process step.
    Bench(crate::commands::bench::BenchArgs),
}

/// Which baseline controllers to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControllerChoice {
    /// PI controller with integral action, eq. (6).
    Pi,
    /// Super-twisting controller, eq. (13).
    Stc,
    /// Both, PI first.
    Both,
}

/// Which reference construction to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ReferenceChoice {
    /// The paper's parabolas (22)/(24) for the virtual point, chosen by Algorithm 1.
    Paper,
    /// A planned path for the robot centre with its heading fed forward (beyond the paper).
    Centre,
}

/// Built-in scenario suites.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SuiteChoice {
    /// The paper's eight cases (Figs. 4 and 7).
    Paper,
    /// `--count` seeded random starts in [-5, 5]^2, any heading, goal at the origin with any heading.
    Random,
}

/// Arguments of `wmr-server baseline`.
#[derive(Debug, Args)]
pub struct BaselineArgs {
    /// A built-in suite (default `paper` when no scenario is named).
    #[arg(long, value_enum)]
    pub suite: Option<SuiteChoice>,
    /// A paper scenario by name (repeatable): fig4-theta0, fig4-theta150, fig4-theta220,
    /// fig4-theta315, fig7-p1, fig7-p2, fig7-p3, fig7-p4.
    #[arg(long = "scenario", value_name = "NAME")]
    pub scenarios: Vec<String>,
    /// A JSON scenario file: {"scenarios": [{"name", "start": [x, y, theta_deg], "goal": [x, y,
    /// theta_deg], "tau", "disturbance": [d1, d2]}, ...]}; missing fields take the paper's defaults.
    #[arg(long = "scenarios", value_name = "FILE")]
    pub scenario_file: Option<PathBuf>,
    /// Controller(s) to run.
    #[arg(long, value_enum, default_value = "both")]
    pub controller: ControllerChoice,
    /// Reference construction (repeat for both, e.g. `--reference paper --reference centre`).
    #[arg(long, value_enum, default_values = ["paper"])]
    pub reference: Vec<ReferenceChoice>,
    /// Number of scenarios of the random suite.
    #[arg(long, default_value_t = 1000)]
    pub count: usize,
    /// Seed of the random suite and of the disturbance and noise draws.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Success tolerance on the final position error, cm (summary line).
    #[arg(long, default_value_t = 1.0)]
    pub tolerance_cm: f64,
    /// Success tolerance on the final orientation error, degrees (summary line).
    #[arg(long, default_value_t = 1.0)]
    pub tolerance_deg: f64,
    /// Write a CSV time series (t, x, y, theta, z1, z2, zd1, zd2, v, w) per run into DIR.
    #[arg(long, value_name = "DIR")]
    pub trace: Option<PathBuf>,
    /// Print one JSON object per run instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Parses `args` (`args[0]` is the program name) and runs the command: the whole `wmr-server`
/// program as a library call, so the Python package can run the same server in its own
/// process. Returns the exit code: 0 on success and for `--help`/`--version`, clap's code
/// (2) for a usage error, 2 for a failed command; messages go to stderr (help to stdout).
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
    match crate::commands::run(cli) {
        Ok(()) => 0,
        Err(e) => {
            crate::log_line!("error: {e:#}");
            2
        }
    }
}

#[cfg(test)]
mod tests {
    use super::run_from;

    // Only the success path here: the failing ones print `error: ...` lines, which
    // scripts/test.sh reads as a failed build. They are covered through the Python package
    // (client-py/tests/test_server.py::test_run_server_cli_exit_codes).
    #[test]
    fn run_from_returns_exit_code_0_for_version() {
        assert_eq!(run_from(["wmr-server", "--version"]), 0);
    }
}
