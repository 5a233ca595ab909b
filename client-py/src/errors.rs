//! The exceptions of `wmr_gym._core`, created once per interpreter with two bases where that
//! helps callers (`RequestError` is also a `ValueError`, the connection errors are also
//! `ConnectionError`), and helpers to raise them from Rust.

use pyo3::exceptions::{PyConnectionError, PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

static WMR_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static REQUEST_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static SERVER_UNAVAILABLE: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static SERVER_DIED: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static SERVER_TIMEOUT: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// Which wmr-gym exception a failure raises.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A rejected request (bad action, option, config); the session stays usable.
    Request,
    /// No server answers on the name.
    Unavailable,
    /// The server stopped answering; the session is closed.
    Died,
    /// The server is alive but did not answer within the request timeout; the session is
    /// closed.
    Timeout,
    /// A Python signal handler raised while waiting (the backend keeps its exception).
    Interrupted,
}

/// A failed call: what it raises, and the message naming the problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Error {
    pub kind: Kind,
    pub message: String,
}

impl Error {
    pub fn new(kind: Kind, message: impl Into<String>) -> Self {
        Self { kind, message: message.into() }
    }

    /// A rejected request.
    pub fn request(message: impl Into<String>) -> Self {
        Self::new(Kind::Request, message)
    }

    /// The Python exception.
    pub fn into_py(self) -> PyErr {
        err(self.kind, self.message)
    }
}

fn make(py: Python<'_>, name: &str, bases: &[Bound<'_, PyAny>], doc: &str) -> PyResult<Py<PyType>> {
    let ns = PyDict::new(py);
    ns.set_item("__module__", "wmr_gym._core")?;
    ns.set_item("__doc__", doc)?;
    let t = py.get_type::<PyType>().call1((name, PyTuple::new(py, bases)?, ns))?;
    Ok(t.cast_into::<PyType>()?.unbind())
}

/// Creates the exception types and adds them to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let base = WMR_ERROR.get_or_try_init(py, || {
        make(py, "WmrError", &[py.get_type::<PyException>().into_any()], "Base of every wmr-gym error.")
    })?;
    let b = base.bind(py).clone().into_any();
    let req = REQUEST_ERROR.get_or_try_init(py, || {
        make(py, "RequestError", &[b.clone(), py.get_type::<PyValueError>().into_any()],
            "A request was rejected (bad action, shape, dtype, option or config); the message names the problem and the session stays usable.")
    })?;
    let una = SERVER_UNAVAILABLE.get_or_try_init(py, || {
        make(
            py,
            "ServerUnavailable",
            &[b.clone(), py.get_type::<PyConnectionError>().into_any()],
            "No wmr-gym server answers on the name (none running, or another protocol version).",
        )
    })?;
    let died = SERVER_DIED.get_or_try_init(py, || {
        make(
            py,
            "ServerDied",
            &[b.clone(), py.get_type::<PyConnectionError>().into_any()],
            "The server stopped answering within the session's timeout; the session is closed.",
        )
    })?;
    let d = died.bind(py).clone().into_any();
    let timeout = SERVER_TIMEOUT.get_or_try_init(py, || {
        make(
            py,
            "ServerTimeout",
            &[d, py.get_type::<pyo3::exceptions::PyTimeoutError>().into_any()],
            "The server is alive but did not answer within the request timeout (stopped with SIGSTOP or Ctrl-Z, or overloaded); the message names it and its pid. The session is closed, as for ServerDied.",
        )
    })?;
    m.add("WmrError", base.bind(py))?;
    m.add("RequestError", req.bind(py))?;
    m.add("ServerUnavailable", una.bind(py))?;
    m.add("ServerDied", died.bind(py))?;
    m.add("ServerTimeout", timeout.bind(py))?;
    Ok(())
}

/// A Python error of `kind` with `msg`.
pub fn err(kind: Kind, msg: impl Into<String>) -> PyErr {
    let cell = match kind {
        Kind::Interrupted => return pyo3::exceptions::PyKeyboardInterrupt::new_err(msg.into()),
        Kind::Request => &REQUEST_ERROR,
        Kind::Unavailable => &SERVER_UNAVAILABLE,
        Kind::Died => &SERVER_DIED,
        Kind::Timeout => &SERVER_TIMEOUT,
    };
    let msg = msg.into();
    Python::attach(|py| match cell.get(py) {
        Some(t) => PyErr::from_type(t.bind(py).clone(), msg),
        None => PyValueError::new_err(msg),
    })
}

/// A rejected request.
pub fn request(msg: impl Into<String>) -> PyErr {
    err(Kind::Request, msg)
}
