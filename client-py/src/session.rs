//! `wmr_gym._core.Session`: K environments on one backend, with batched reset/step into fresh
//! NumPy arrays. Calls release the GIL while they wait and check for Python signals
//! (Ctrl-C) between bounded waiting slices.

use crate::backend::{Backend, Error, StepOut, STATE_COLUMNS};
use crate::errors::{err, request, Kind};
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use std::sync::Mutex;

fn to_py(e: Error) -> PyErr {
    match e {
        Error::Request(m) => err(Kind::Request, m),
        Error::Unavailable(m) => err(Kind::Unavailable, m),
        Error::Died(m) => err(Kind::Died, m),
        Error::Interrupted => pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted"),
    }
}

/// Runs `f` on the backend with the GIL released. A waiting backend re-takes the GIL between
/// bounded slices to run Python's signal handlers, so Ctrl-C aborts a wait with
/// KeyboardInterrupt; a server that died closes the session.
fn without_gil<T: Send>(
    py: Python<'_>,
    slot: &Mutex<Option<Box<dyn Backend>>>,
    f: impl FnOnce(&mut dyn Backend) -> Result<T, Error> + Send,
) -> PyResult<T> {
    let r = py.detach(move || {
        let mut guard = slot.lock().unwrap_or_else(|p| p.into_inner());
        let Some(b) = guard.as_mut() else {
            return Err((Error::Request("the session is closed".into()), None));
        };
        let r = f(b.as_mut());
        match r {
            Ok(v) => Ok(v),
            Err(Error::Interrupted) => Err((Error::Interrupted, b.take_signal())),
            Err(e @ Error::Died(_)) => {
                if let Some(mut b) = guard.take() {
                    b.close();
                }
                Err((e, None))
            }
            Err(e) => Err((e, None)),
        }
    });
    match r {
        Ok(v) => Ok(v),
        Err((_, Some(sig))) => Err(sig),
        Err((e, None)) => Err(to_py(e)),
    }
}

/// One session of K environments served together.
#[pyclass(module = "wmr_gym._core", name = "Session")]
pub struct Session {
    backend: Mutex<Option<Box<dyn Backend>>>,
    #[pyo3(get)]
    num_envs: usize,
    #[pyo3(get)]
    obs_dim: usize,
    #[pyo3(get)]
    spec_json: String,
    #[pyo3(get)]
    backend_name: &'static str,
}

impl Session {
    /// Wraps an opened backend.
    pub fn from_backend(b: Box<dyn Backend>, backend_name: &'static str) -> Self {
        Self {
            num_envs: b.num_envs(),
            obs_dim: b.obs_dim(),
            spec_json: b.spec_json(),
            backend: Mutex::new(Some(b)),
            backend_name,
        }
    }
}

#[pymethods]
impl Session {
    /// Opens a session of `num_envs` environments on the server `name`.
    #[new]
    #[pyo3(signature = (name, num_envs, config_json = "{}", timeout_s = 1.0))]
    fn new(py: Python<'_>, name: &str, num_envs: usize, config_json: &str, timeout_s: f64) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(request("num_envs must be >= 1"));
        }
        if !(timeout_s.is_finite() && timeout_s > 0.0) {
            return Err(request("timeout_s must be finite and > 0"));
        }
        let b = py.detach(|| crate::remote::open(name, num_envs, config_json, timeout_s)).map_err(to_py)?;
        Ok(Self::from_backend(b, "server"))
    }

    /// An in-process session: the same task stepped in this process without a server.
    #[staticmethod]
    #[pyo3(signature = (num_envs, config_json = "{}"))]
    fn local(num_envs: usize, config_json: &str) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(request("num_envs must be >= 1"));
        }
        let b = crate::local::Local::new(num_envs, config_json).map_err(to_py)?;
        Ok(Self::from_backend(Box::new(b), "local"))
    }

    /// Resets envs `indices` (u32, M) with `seeds` (u64, M) and per-env options JSON (or None).
    /// Returns their observations (M, D) float32 and, with `with_info`, one reset-info JSON
    /// string per env (else an empty list, which saves the server a round trip).
    #[pyo3(signature = (indices, seeds, options, with_info = true))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        indices: PyReadonlyArray1<'py, u32>,
        seeds: PyReadonlyArray1<'py, u64>,
        options: Vec<Option<String>>,
        with_info: bool,
    ) -> PyResult<(Bound<'py, PyArray2<f32>>, Vec<String>)> {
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
        let d = self.obs_dim;
        let mut obs = vec![0f32; m * d];
        let infos = without_gil(py, &self.backend, |b| b.reset(&idx, &sd, &options, with_info, &mut obs))?;
        let obs = Array2::from_shape_vec((m, d), obs).expect("shape").into_pyarray(py);
        Ok((obs, infos))
    }

    /// Steps all K envs: `actions` float32 (K, 2), `modes` uint8 (K,) (0 agent, 1 PI, 2 STC).
    /// Returns fresh arrays (obs (K, D), reward (K,), terminated (K,), truncated (K,),
    /// applied (K, 2)).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f32>,
        modes: PyReadonlyArray1<'py, u8>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray1<f32>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray2<f32>>,
    )> {
        let k = self.num_envs;
        if actions.shape() != [k, 2] {
            return Err(request(format!("actions must have shape ({k}, 2), got {:?}", actions.shape())));
        }
        if modes.shape() != [k] {
            return Err(request(format!("modes must have shape ({k},), got {:?}", modes.shape())));
        }
        let a = match actions.as_slice() {
            Ok(s) => s.to_vec(),
            Err(_) => actions.as_array().iter().copied().collect::<Vec<f32>>(),
        };
        let md = modes.as_slice()?.to_vec();
        // Rejected here, before anything is sent, for both backends: the message names the env.
        for (i, (&m, a)) in md.iter().zip(a.chunks_exact(2)).enumerate() {
            if m == 0 && !(a[0].is_finite() && a[1].is_finite()) {
                return Err(request(format!("action of env {i} is not finite: [{}, {}]", a[0], a[1])));
            }
        }
        let d = self.obs_dim;
        let (mut obs, mut rew) = (vec![0f32; k * d], vec![0f32; k]);
        let (mut term, mut trunc, mut app) = (vec![false; k], vec![false; k], vec![0f32; k * 2]);
        without_gil(py, &self.backend, |b| {
            let out = StepOut {
                obs: &mut obs,
                reward: &mut rew,
                terminated: &mut term,
                truncated: &mut trunc,
                applied: &mut app,
            };
            b.step(&a, &md, out)
        })?;
        Ok((
            Array2::from_shape_vec((k, d), obs).expect("shape").into_pyarray(py),
            Array1::from_vec(rew).into_pyarray(py),
            Array1::from_vec(term).into_pyarray(py),
            Array1::from_vec(trunc).into_pyarray(py),
            Array2::from_shape_vec((k, 2), app).expect("shape").into_pyarray(py),
        ))
    }

    /// Metrics JSON of env `index`'s last finished episode, or None while it runs.
    fn metrics(&self, py: Python<'_>, index: usize) -> PyResult<Option<String>> {
        if index >= self.num_envs {
            return Err(request(format!("env index {index} out of range (num_envs {})", self.num_envs)));
        }
        let all = without_gil(py, &self.backend, |b| b.metrics(&[index as u32]))?;
        let mut v: Vec<Option<serde_json::Value>> =
            serde_json::from_str(&all).map_err(|e| request(format!("bad metrics reply: {e}")))?;
        Ok(v.pop().flatten().map(|m| m.to_string()))
    }

    /// Metrics of the last finished episodes of envs `indices` (u32, M) in one round trip, as
    /// a JSON array of M objects (`null` for an env whose episode runs).
    fn metrics_many(&self, py: Python<'_>, indices: PyReadonlyArray1<'_, u32>) -> PyResult<String> {
        let idx = indices.as_slice()?.to_vec();
        if let Some(&bad) = idx.iter().find(|&&i| i as usize >= self.num_envs) {
            return Err(request(format!("env index {bad} out of range (num_envs {})", self.num_envs)));
        }
        without_gil(py, &self.backend, |b| b.metrics(&idx))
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
