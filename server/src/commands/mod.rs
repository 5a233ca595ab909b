//! One module per subcommand.

pub mod baseline;

use crate::cli::{Cli, Command};

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Baseline(args) => baseline::run(&args),
    }
}
