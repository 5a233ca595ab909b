//! `wmr-server`: the simulation server of wmr-gym and its offline tools.

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = wmr_server::cli::Cli::parse();
    match wmr_server::commands::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}
