//! `wmr-server`: the simulation server of wmr-gym and its offline tools (all of it in the
//! library, see [`wmr_server::cli::run_from`], so the Python package runs the same code).

fn main() -> std::process::ExitCode {
    let code = wmr_server::cli::run_from(std::env::args_os());
    std::process::ExitCode::from(u8::try_from(code).unwrap_or(2))
}
