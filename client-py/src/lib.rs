//! `wmr_gym._core`: the private native module of the `wmr_gym` Python package.
//!
//! It binds the server crate's client (`Session`, over iceoryx2, with the server's own wire
//! types) and its entry point (`run_server`, so the package can start a server with the same
//! interpreter), plus an in-process backend (`Session.local`). The public Python API is in
//! `wmr_gym`; this module is an implementation detail described by `_core.pyi`.

mod backend;
mod errors;
mod gil;
mod local;
mod pyvalue;
mod remote;
mod session;
mod signals;

use pyo3::prelude::*;

/// The per-user default server name, so two users never collide.
#[pyfunction]
fn default_server_name() -> String {
    remote::default_name()
}

/// Runs `wmr-server` with `argv` (argv[0] is the program name) in this process and returns its
/// exit code (`serve` returns on SIGINT/SIGTERM after releasing its shared memory). The GIL is
/// released while it runs, so Python threads (the parent watch of `wmr_gym.server`) go on.
#[pyfunction]
fn run_server(py: Python<'_>, argv: Vec<String>) -> i32 {
    py.detach(|| remote::run_server(argv))
}

/// The task's facts Python must not restate, served from their Rust definitions: the step
/// mode codes, the paper cases, the metric names, the state columns, the seed rule and the
/// default task's spec (limits, bounds, reward weights).
fn served_facts(m: &Bound<'_, PyModule>) -> PyResult<()> {
    use wmr_envs::task::{space_spec, Mode, TaskConfig, SEED_BOUND};
    let py = m.py();
    let modes = pyo3::types::PyDict::new(py);
    for mode in Mode::ALL {
        modes.set_item(mode.name(), mode as u8)?;
    }
    m.add("MODES", modes)?;
    m.add("PAPER_CASES", wmr_envs::scenario::PAPER_NAMES.to_vec())?;
    m.add("METRIC_NAMES", wmr_envs::metrics::HorizonMetrics::NAMES.to_vec())?;
    m.add("METRIC_COLUMNS", wmr_envs::task::METRIC_COLUMNS.to_vec())?;
    let labels = pyo3::types::PyDict::new(py);
    for (column, names) in wmr_envs::task::METRIC_LABELS {
        labels.set_item(column, names.to_vec())?;
    }
    m.add("METRIC_LABELS", labels)?;
    m.add("STATE_COLUMNS", backend::STATE_COLUMNS.to_vec())?;
    m.add("SEED_BOUND", SEED_BOUND)?;
    let spec = serde_json::to_value(space_spec(&TaskConfig::default()))
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(format!("cannot encode the default spec: {e}")))?;
    m.add("DEFAULT_SPEC", pyvalue::to_python(py, &spec)?)?;
    Ok(())
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<session::Session>()?;
    m.add_function(wrap_pyfunction!(default_server_name, m)?)?;
    m.add_function(wrap_pyfunction!(run_server, m)?)?;
    m.add("PROTOCOL_VERSION", remote::PROTOCOL_VERSION)?;
    served_facts(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
