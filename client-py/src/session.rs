//! `wmr_gym._core.Session`: K environments on one backend, with batched reset/step into fresh
//! NumPy arrays. Calls release the GIL while they wait (the one-env step once its answer is
//! slow to come, `gil.rs`) and check for Python signals (Ctrl-C) between bounded waiting slices.

use crate::backend::{Autoreset, Backend, Error, Kind, StepIn, StepOut, STATE_COLUMNS};
use crate::errors::request;
use crate::pyvalue::{from_python, to_python};
use numpy::ndarray::{Array2, Dimension, Ix1, Ix2};
use numpy::{
    Element, IntoPyArray, PyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyList;
use std::sync::Mutex;
use wmr_server::task::{ResetOptions, TaskConfig};
use wmr_server::wire::N_METRIC_COLUMNS;

/// What a backend call's failure leaves: an interrupted wait gives the signal handler's
/// exception back, a server that died or timed out closes the session (the next call says
/// so), any other failure keeps it.
fn settle<T>(slot: &mut Option<Box<dyn Backend>>, r: Result<T, Error>) -> Result<T, (Error, Option<PyErr>)> {
    match r {
        Ok(v) => Ok(v),
        Err(e) if e.kind == Kind::Interrupted => Err((e, slot.as_mut().and_then(|b| b.take_signal()))),
        Err(e) if matches!(e.kind, Kind::Died | Kind::Timeout) => {
            if let Some(mut b) = slot.take() {
                b.close();
            }
            Err((e, None))
        }
        Err(e) => Err((e, None)),
    }
}

/// A settled result as Python sees it: the signal handler's exception, or the error's kind.
fn raise<T>(r: Result<T, (Error, Option<PyErr>)>) -> PyResult<T> {
    match r {
        Ok(v) => Ok(v),
        Err((_, Some(sig))) => Err(sig),
        Err((e, None)) => Err(e.into_py()),
    }
}

/// The error of a call on a session that was closed (by the user, or by a dead server).
fn closed() -> Error {
    Error::request("the session is closed")
}

/// Runs `f` on the backend with the GIL released. A waiting backend re-takes the GIL between
/// bounded slices to run Python's signal handlers, so Ctrl-C aborts a wait with
/// KeyboardInterrupt; a server that died closes the session.
fn without_gil<T: Send>(
    py: Python<'_>,
    slot: &Mutex<Option<Box<dyn Backend>>>,
    f: impl FnOnce(&mut dyn Backend) -> Result<T, Error> + Send,
) -> PyResult<T> {
    raise(py.detach(move || {
        let mut guard = slot.lock().unwrap_or_else(|p| p.into_inner());
        let r = match guard.as_mut() {
            Some(b) => f(b.as_mut()),
            None => Err(closed()),
        };
        settle(&mut guard, r)
    }))
}

/// [`without_gil`] for a call that is usually quick (a one-env step): the GIL stays held
/// unless the answer is slow to come (`gil.rs`), which saves letting it go and taking it back
/// (~60 ns of a ~3 us step). When another thread has the session (its lock is taken, and that
/// thread may wait for the GIL), this is [`without_gil`].
fn held_while_quick<T: Send>(
    py: Python<'_>,
    slot: &Mutex<Option<Box<dyn Backend>>>,
    f: impl FnOnce(&mut dyn Backend) -> Result<T, Error> + Send,
) -> PyResult<T> {
    let Ok(mut guard) = slot.try_lock() else { return without_gil(py, slot, f) };
    let r = {
        let _armed = crate::gil::Armed::new(py);
        match guard.as_mut() {
            Some(b) => f(b.as_mut()),
            None => Err(closed()),
        }
    };
    raise(settle(&mut guard, r))
}

/// One session of K environments served together.
#[pyclass(module = "wmr_gym._core", name = "Session")]
pub struct Session {
    backend: Mutex<Option<Box<dyn Backend>>>,
    #[pyo3(get)]
    num_envs: usize,
    #[pyo3(get)]
    obs_dim: usize,
    /// The space spec as Python objects, converted once at open.
    spec: Py<PyAny>,
    #[pyo3(get)]
    backend_name: &'static str,
}

impl Session {
    /// Wraps an opened backend.
    pub fn from_backend(py: Python<'_>, b: Box<dyn Backend>, backend_name: &'static str) -> PyResult<Self> {
        Ok(Self {
            num_envs: b.num_envs(),
            obs_dim: b.obs_dim(),
            spec: to_python(py, &json("spec", b.spec())?)?.unbind(),
            backend: Mutex::new(Some(b)),
            backend_name,
        })
    }
}

/// `v` in the JSON data model, refusing non-finite numbers (they would become `null`).
fn json<T: serde::Serialize>(what: &str, v: &T) -> PyResult<serde_json::Value> {
    wmr_server::finite::check(v).map_err(|e| request(format!("cannot convert the {what}: {e}")))?;
    serde_json::to_value(v).map_err(|e| request(format!("cannot convert the {what}: {e}")))
}

/// Per-env records (reset info) as a Python list of dicts (`None` for a missing one), through
/// their JSON text: parsed straight into Python objects, each distinct key made once
/// (`pyvalue::json_to_python`), which costs less for thousands of envs than a value tree.
fn py_list<'py, T: serde::Serialize>(py: Python<'py>, records: &[T], what: &str) -> PyResult<Bound<'py, PyList>> {
    let text = wmr_server::finite::to_vec(records).map_err(|e| request(format!("cannot convert the {what}: {e}")))?;
    crate::pyvalue::json_to_python(py, &text).map_err(|e| request(format!("cannot convert the {what}: {e}")))
}

/// A typed value from a Python dict (None: its default); unknown keys and wrong types are a
/// `RequestError` naming them, raised before anything is sent.
fn typed_from<T: serde::de::DeserializeOwned + Default>(
    obj: Option<&Bound<'_, PyAny>>,
    path: &str,
    what: &str,
) -> PyResult<T> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else { return Ok(T::default()) };
    T::deserialize(from_python(obj, path)?).map_err(|e| request(format!("invalid {what}: {e}")))
}

/// `config` (a dict of `TaskConfig` fields, or None).
fn task_config(config: Option<&Bound<'_, PyAny>>) -> PyResult<TaskConfig> {
    typed_from(config, "config", "task config")
}

/// `options` (a dict of `ResetOptions` fields, or None): those of the episodes autoresets start.
fn autoreset_options(options: Option<&Bound<'_, PyAny>>) -> PyResult<ResetOptions> {
    typed_from(options, "reset_options", "reset options")
}

/// `arg` as a NumPy array of element `T` and dimension `D`, else a TypeError naming what was
/// expected and what came. A plain cast, no borrow bookkeeping: the step methods only copy a
/// few values out of their inputs, with the GIL held, right away.
fn typed<'a, 'py, T: Element, D: Dimension>(
    arg: &'a Bound<'py, PyAny>,
    name: &str,
    want: &str,
) -> PyResult<&'a Bound<'py, PyArray<T, D>>> {
    arg.cast::<PyArray<T, D>>().map_err(|_| {
        let got = match arg.cast::<PyUntypedArray>() {
            Ok(a) => format!("an array of dtype {} with {} dimension(s)", a.dtype(), a.ndim()),
            Err(_) => format!("a {}", arg.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into())),
        };
        PyTypeError::new_err(format!("{name} must be a {want} ndarray, got {got}"))
    })
}

/// Step inputs of a batch: on the stack up to [`Inputs::INLINE`] envs, else on the heap.
enum Inputs {
    Inline([f32; 2 * Inputs::INLINE], [u8; Inputs::INLINE], usize),
    Heap(Vec<f32>, Vec<u8>),
}

impl Inputs {
    const INLINE: usize = 8;

    fn new(k: usize) -> Self {
        if k <= Self::INLINE {
            Inputs::Inline([0.0; 2 * Self::INLINE], [0; Self::INLINE], k)
        } else {
            Inputs::Heap(vec![0.0; 2 * k], vec![0; k])
        }
    }

    /// Actions (2 K) and modes (K).
    fn slices(&mut self) -> (&mut [f32], &mut [u8]) {
        match self {
            Inputs::Inline(a, m, k) => (&mut a[..2 * *k], &mut m[..*k]),
            Inputs::Heap(a, m) => (a, m),
        }
    }
}

/// The fresh NumPy arrays a batch step writes into.
struct Outputs<'py> {
    obs: Bound<'py, PyArray2<f32>>,
    reward: Bound<'py, PyArray1<f32>>,
    terminated: Bound<'py, PyArray1<bool>>,
    truncated: Bound<'py, PyArray1<bool>>,
    applied: Bound<'py, PyArray2<f32>>,
    success: Bound<'py, PyArray1<bool>>,
    final_obs: Bound<'py, PyArray2<f32>>,
    metrics: Bound<'py, PyArray2<f64>>,
}

impl<'py> Outputs<'py> {
    /// Arrays for `k` envs of `d` observations, with room for final observations and metrics
    /// when asked (else 0 rows), all zeros (so the rows of envs that did not end are 0).
    fn new(py: Python<'py>, k: usize, d: usize, final_obs: bool, metrics: bool) -> Self {
        Self {
            obs: PyArray2::zeros(py, [k, d], false),
            reward: PyArray1::zeros(py, k, false),
            terminated: PyArray1::zeros(py, k, false),
            truncated: PyArray1::zeros(py, k, false),
            applied: PyArray2::zeros(py, [k, 2], false),
            success: PyArray1::zeros(py, k, false),
            final_obs: PyArray2::zeros(py, [if final_obs { k } else { 0 }, d], false),
            metrics: PyArray2::zeros(py, [if metrics { k } else { 0 }, N_METRIC_COLUMNS], false),
        }
    }

    /// The arrays as the engine's output buffers.
    ///
    /// # Safety
    /// The arrays must be fresh and not shared with anyone, so that writing them with the GIL
    /// released is safe.
    unsafe fn out(&self) -> StepOut<'_> {
        StepOut {
            obs: self.obs.as_slice_mut().expect("contiguous"),
            reward: self.reward.as_slice_mut().expect("contiguous"),
            terminated: self.terminated.as_slice_mut().expect("contiguous"),
            truncated: self.truncated.as_slice_mut().expect("contiguous"),
            applied: self.applied.as_slice_mut().expect("contiguous"),
            success: self.success.as_slice_mut().expect("contiguous"),
            final_obs: self.final_obs.as_slice_mut().expect("contiguous"),
            metrics: self.metrics.as_slice_mut().expect("contiguous"),
        }
    }
}

impl Session {
    /// A batch's actions (float32 (K, 2)) and modes (uint8 (K,)), checked and copied while
    /// the GIL is held (another thread may write the arrays once it is released); small
    /// batches stay on the stack.
    fn inputs(&self, actions: &Bound<'_, PyAny>, modes: &Bound<'_, PyAny>) -> PyResult<Inputs> {
        let k = self.num_envs;
        let actions = typed::<f32, Ix2>(actions, "actions", "float32 (K, 2)")?;
        let modes = typed::<u8, Ix1>(modes, "modes", "uint8 (K,)")?;
        if actions.shape() != [k, 2] {
            return Err(request(format!("actions must have shape ({k}, 2), got {:?}", actions.shape())));
        }
        if modes.shape() != [k] {
            return Err(request(format!("modes must have shape ({k},), got {:?}", modes.shape())));
        }
        let mut inputs = Inputs::new(k);
        let (a, md) = inputs.slices();
        // SAFETY: read with the GIL held and copied at once.
        match unsafe { actions.as_slice() } {
            Ok(s) => a.copy_from_slice(s),
            Err(_) => a.iter_mut().zip(actions.to_owned_array().iter()).for_each(|(d, s)| *d = *s),
        }
        match unsafe { modes.as_slice() } {
            Ok(s) => md.copy_from_slice(s),
            Err(_) => md.iter_mut().zip(modes.to_owned_array().iter()).for_each(|(d, s)| *d = *s),
        }
        Ok(inputs)
    }
}

#[pymethods]
impl Session {
    /// Opens a session of `num_envs` environments on the server `name`: finding the server,
    /// connecting and the hello take at most `timeout_s`, every later request at most
    /// `request_timeout_s` (then `ServerTimeout`).
    /// `reset_options` (a dict, or None) are the options of the episodes its autoresets start.
    #[new]
    #[pyo3(signature = (name, num_envs, config = None, timeout_s = 1.0, request_timeout_s = 10.0, reset_options = None))]
    fn new(
        py: Python<'_>,
        name: &str,
        num_envs: usize,
        config: Option<&Bound<'_, PyAny>>,
        timeout_s: f64,
        request_timeout_s: f64,
        reset_options: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(request("num_envs must be >= 1"));
        }
        if !(timeout_s.is_finite() && timeout_s > 0.0 && timeout_s <= 1e6) {
            return Err(request(format!("timeout_s must be in (0, 1e6] seconds, got {timeout_s}")));
        }
        if !(request_timeout_s.is_finite() && request_timeout_s > 0.0 && request_timeout_s <= 1e6) {
            return Err(request(format!("request_timeout_s must be in (0, 1e6] seconds, got {request_timeout_s}")));
        }
        let config = task_config(config)?;
        let options = autoreset_options(reset_options)?;
        let b = py
            .detach(|| crate::remote::open(name, num_envs, &config, &options, timeout_s, request_timeout_s))
            .map_err(|(e, sig)| sig.unwrap_or_else(|| e.into_py()))?;
        Self::from_backend(py, b, "server")
    }

    /// Process id of the server this session runs on (None for the local backend).
    #[getter]
    fn server_pid(&self) -> Option<u32> {
        self.backend.lock().ok().and_then(|g| g.as_ref().and_then(|b| b.server_pid()))
    }

    /// An in-process session: the same task stepped in this process without a server.
    #[staticmethod]
    #[pyo3(signature = (num_envs, config = None, reset_options = None))]
    fn local(
        py: Python<'_>,
        num_envs: usize,
        config: Option<&Bound<'_, PyAny>>,
        reset_options: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(request("num_envs must be >= 1"));
        }
        let b = crate::local::Local::new(num_envs, task_config(config)?, autoreset_options(reset_options)?)
            .map_err(Error::into_py)?;
        Self::from_backend(py, Box::new(b), "local")
    }

    /// The space spec: observation and action entries (names, units, bounds), episode length,
    /// the resolved config. The same dict on every call.
    #[getter]
    fn spec(&self, py: Python<'_>) -> Py<PyAny> {
        self.spec.clone_ref(py)
    }

    /// Resets envs `indices` (u32, M) with `seeds` (u64, M) and per-env options (a dict, or
    /// None). Returns their observations (M, D) float32 and, with `with_info`, one reset-info
    /// dict per env from the same reply (else an empty list).
    #[pyo3(signature = (indices, seeds, options, with_info = true))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        indices: PyReadonlyArray1<'py, u32>,
        seeds: PyReadonlyArray1<'py, u64>,
        options: Vec<Bound<'py, PyAny>>,
        with_info: bool,
    ) -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyList>)> {
        let idx = indices.as_slice()?.to_vec();
        let sd = seeds.as_slice()?.to_vec();
        let m = idx.len();
        if sd.len() != m || options.len() != m {
            return Err(request(format!(
                "reset needs as many seeds and options as indices ({m}), got {} and {}",
                sd.len(),
                options.len()
            )));
        }
        if let Some(&bad) = idx.iter().find(|&&i| i as usize >= self.num_envs) {
            return Err(request(format!("env index {bad} out of range (num_envs {})", self.num_envs)));
        }
        let options = options
            .iter()
            .zip(&idx)
            .enumerate()
            .map(|(j, (o, i))| typed_from(Some(o), &format!("options[{j}]"), &format!("reset options for env {i}")))
            .collect::<PyResult<Vec<ResetOptions>>>()?;
        let d = self.obs_dim;
        let mut obs = vec![0f32; m * d];
        let infos = without_gil(py, &self.backend, |b| b.reset(&idx, &sd, &options, with_info, &mut obs))?;
        let obs = Array2::from_shape_vec((m, d), obs).expect("shape").into_pyarray(py);
        Ok((obs, py_list(py, &infos, "reset")?))
    }

    /// Steps all K envs: `actions` float32 (K, 2), `modes` uint8 (K,) (0 agent, 1 PI, 2 STC).
    /// Returns fresh arrays (obs (K, D), reward (K,), terminated (K,), truncated (K,),
    /// applied (K, 2), success (K,)), success being `info["is_success"]`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        modes: &Bound<'py, PyAny>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray1<f32>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray1<bool>>,
    )> {
        let mut inputs = self.inputs(actions, modes)?;
        let (a, md) = inputs.slices();
        let o = Outputs::new(py, self.num_envs, self.obs_dim, false, false);
        // SAFETY: fresh arrays nobody else sees yet (see `Outputs::out`).
        let out = unsafe { o.out() };
        without_gil(py, &self.backend, |b| b.step(StepIn::new(a, md), out))?;
        Ok((o.obs, o.reward, o.terminated, o.truncated, o.applied, o.success))
    }

    /// [`Self::step`] with the engine's autoreset: `seeds` uint64 (K,) the seed of each env's
    /// next episode (read for the envs reset in this step), `autoreset`
    /// 1 same-step or 2 next-step. Returns the six arrays of `step`, then the last observations
    /// of the envs reset in the step (K, D) (same-step; else None) and the metrics of the
    /// episodes that ended (K, len(METRIC_COLUMNS)) float64, each meaningful only in the rows
    /// of those envs (the others are 0).
    #[allow(clippy::type_complexity)]
    fn step_autoreset<'py>(
        &self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        modes: &Bound<'py, PyAny>,
        seeds: PyReadonlyArray1<'py, u64>,
        autoreset: u32,
    ) -> PyResult<(
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray1<f32>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray1<bool>>,
        Option<Bound<'py, PyArray2<f32>>>,
        Bound<'py, PyArray2<f64>>,
    )> {
        let mode = match Autoreset::from_code(autoreset) {
            Some(Autoreset::Off) | None => {
                return Err(request(format!("autoreset must be 1 (same step) or 2 (next step), got {autoreset}")))
            }
            Some(m) => m,
        };
        let k = self.num_envs;
        let seeds = seeds.as_slice()?.to_vec();
        if seeds.len() != k {
            return Err(request(format!("seeds must have shape ({k},), got ({},)", seeds.len())));
        }
        let mut inputs = self.inputs(actions, modes)?;
        let (a, md) = inputs.slices();
        let same = mode == Autoreset::SameStep;
        let o = Outputs::new(py, k, self.obs_dim, same, true);
        // SAFETY: fresh arrays nobody else sees yet (see `Outputs::out`).
        let out = unsafe { o.out() };
        let input = StepIn { actions: a, modes: md, seeds: &seeds, autoreset: mode };
        without_gil(py, &self.backend, |b| b.step(input, out))?;
        let final_obs = same.then_some(o.final_obs);
        Ok((o.obs, o.reward, o.terminated, o.truncated, o.applied, o.success, final_obs, o.metrics))
    }

    /// The single env's step (the session must have one env): `action` float32 (2,), `mode`
    /// 0 agent, 1 PI, 2 STC. Returns (obs (D,), reward, terminated, truncated, applied (2,),
    /// success, metrics), the scalars as Python float and bools, and the metrics of the
    /// episode as a float64 row of METRIC_COLUMNS when it ended in this step (else None): what
    /// `Env.step` returns, without the batch arrays and their indexing, in one round trip.
    #[allow(clippy::type_complexity)]
    #[pyo3(signature = (action, mode = 0))]
    fn step1<'py>(
        &self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
        mode: u8,
    ) -> PyResult<(
        Bound<'py, PyArray1<f32>>,
        f64,
        bool,
        bool,
        Bound<'py, PyArray1<f32>>,
        bool,
        Option<Bound<'py, PyArray1<f64>>>,
    )> {
        if self.num_envs != 1 {
            return Err(request(format!("step1 needs a session of 1 env, this one has {}", self.num_envs)));
        }
        let action = typed::<f32, Ix1>(action, "action", "float32 (2,)")?;
        if action.shape() != [2] {
            return Err(request(format!("action must have shape (2,), got {:?}", action.shape())));
        }
        // Two values copied with the GIL held (no borrow bookkeeping needed for that).
        let a = [action.get_owned([0]).expect("shape"), action.get_owned([1]).expect("shape")];
        // SAFETY: uninitialised f32s, every one written by a step that succeeds (and the
        // arrays dropped unseen when it fails)
        let (obs, app) = unsafe { (PyArray1::<f32>::new(py, self.obs_dim, false), PyArray1::<f32>::new(py, 2, false)) };
        let (mut rew, mut term, mut trunc, mut succ) = ([0f32], [false], [false], [false]);
        let mut metrics = [f64::NAN; N_METRIC_COLUMNS];
        // SAFETY: as in `step`, fresh arrays nobody else sees yet.
        let out = unsafe {
            StepOut {
                obs: obs.as_slice_mut().expect("contiguous"),
                reward: &mut rew,
                terminated: &mut term,
                truncated: &mut trunc,
                applied: app.as_slice_mut().expect("contiguous"),
                success: &mut succ,
                final_obs: &mut [],
                metrics: &mut metrics,
            }
        };
        held_while_quick(py, &self.backend, |b| b.step(StepIn::new(&a, &[mode]), out))?;
        let ended = (term[0] || trunc[0]).then(|| PyArray1::from_slice(py, &metrics));
        Ok((obs, f64::from(rew[0]), term[0], trunc[0], app, succ[0], ended))
    }

    /// Metrics rows (M, len(METRIC_COLUMNS)) float64 of the last finished episodes of envs
    /// `indices` (u32, M), in one round trip; all NaN for an env whose episode runs.
    fn metrics<'py>(&self, py: Python<'py>, indices: PyReadonlyArray1<'_, u32>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let idx = indices.as_slice()?.to_vec();
        if let Some(&bad) = idx.iter().find(|&&i| i as usize >= self.num_envs) {
            return Err(request(format!("env index {bad} out of range (num_envs {})", self.num_envs)));
        }
        let rows = without_gil(py, &self.backend, |b| b.metrics(&idx))?;
        Ok(Array2::from_shape_vec((idx.len(), N_METRIC_COLUMNS), rows).expect("shape").into_pyarray(py))
    }

    /// What the last resets of envs `indices` (u32, M) drew and planned, in one round trip, as
    /// a list of M dicts (None for an env never reset).
    fn info<'py>(&self, py: Python<'py>, indices: PyReadonlyArray1<'_, u32>) -> PyResult<Bound<'py, PyList>> {
        let idx = indices.as_slice()?.to_vec();
        if let Some(&bad) = idx.iter().find(|&&i| i as usize >= self.num_envs) {
            return Err(request(format!("env index {bad} out of range (num_envs {})", self.num_envs)));
        }
        py_list(py, &without_gil(py, &self.backend, |b| b.info(&idx))?, "info")
    }

    /// True state of every env, float64 (K, len(STATE_COLUMNS)), world frame, SI units.
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let c = STATE_COLUMNS.len();
        let mut out = vec![0f64; self.num_envs * c];
        without_gil(py, &self.backend, |b| b.state(&mut out))?;
        Ok(Array2::from_shape_vec((self.num_envs, c), out).expect("shape").into_pyarray(py))
    }

    /// True once `close` ran.
    #[getter]
    fn closed(&self) -> bool {
        self.backend.lock().map(|g| g.is_none()).unwrap_or(true)
    }

    /// Releases the session's slots on the server; idempotent.
    fn close(&self, py: Python<'_>) {
        py.detach(|| {
            let mut g = self.backend.lock().unwrap_or_else(|p| p.into_inner());
            if let Some(mut b) = g.take() {
                b.close();
            }
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Session(backend={}, num_envs={}, obs_dim={}, closed={})",
            self.backend_name,
            self.num_envs,
            self.obs_dim,
            self.closed()
        )
    }
}
