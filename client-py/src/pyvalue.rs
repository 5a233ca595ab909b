//! Python objects to and from the JSON data model, without JSON text (pydantic-core's
//! `validate_python` / `to_python` are the model): the native methods take the config and the
//! reset options as dicts and return the spec, reset info and metrics as dicts and lists.
//!
//! Into Rust: `None`, bool, int, float (finite), str, dict with str keys, list and tuple, and
//! NumPy arrays and scalars (through their `tolist()`); anything else, a non-finite float or an
//! int beyond 64 bits is a `RequestError` naming where it is (`options.start[0]`).

use crate::errors::request;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use pyo3::IntoPyObjectExt;
use serde_json::{Map, Number, Value};

/// Deepest nesting accepted from Python (a config is 4 levels deep).
const MAX_DEPTH: usize = 32;

/// `v` as Python objects: objects as dicts, arrays as lists, integers as int, floats as float.
pub fn to_python<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_bound_py_any(py)?,
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_bound_py_any(py)?,
            (None, Some(u)) => u.into_bound_py_any(py)?,
            _ => n.as_f64().unwrap_or(f64::NAN).into_bound_py_any(py)?,
        },
        Value::String(s) => s.into_bound_py_any(py)?,
        Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(to_python(py, x)?)?;
            }
            l.into_any()
        }
        Value::Object(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, to_python(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// `obj` in the JSON data model; `path` names it in errors (`config`, `options[2]`).
pub fn from_python(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<Value> {
    convert(obj, path, 0)
}

fn convert(obj: &Bound<'_, PyAny>, path: &str, depth: usize) -> PyResult<Value> {
    if depth > MAX_DEPTH {
        return Err(request(format!("{path} is nested deeper than {MAX_DEPTH} levels")));
    }
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if obj.cast::<PyInt>().is_ok() {
        if let Ok(i) = obj.extract::<i64>() {
            return Ok(Value::from(i));
        }
        return obj
            .extract::<u64>()
            .map(Value::from)
            .map_err(|_| request(format!("{path}: integer {obj} does not fit in 64 bits")));
    }
    if let Ok(f) = obj.cast::<PyFloat>() {
        let x = f.value();
        return Number::from_f64(x).map(Value::Number).ok_or_else(|| request(format!("{path} is not finite ({x})")));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.to_str()?.to_owned()));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut m = Map::new();
        for (k, v) in d.iter() {
            let key = k.cast::<PyString>().map_err(|_| request(format!("{path} has a key that is not a str: {k}")))?;
            let key = key.to_str()?.to_owned();
            let value = convert(&v, &format!("{path}.{key}"), depth + 1)?;
            m.insert(key, value);
        }
        return Ok(Value::Object(m));
    }
    if obj.cast::<PyList>().is_ok() || obj.cast::<PyTuple>().is_ok() {
        let mut a = Vec::new();
        for (i, v) in obj.try_iter()?.enumerate() {
            a.push(convert(&v?, &format!("{path}[{i}]"), depth + 1)?);
        }
        return Ok(Value::Array(a));
    }
    let numpy = obj.get_type().module().map(|m| m.to_string().starts_with("numpy")).unwrap_or(false);
    if numpy {
        if let Ok(plain) = obj.call_method0("tolist") {
            return convert(&plain, path, depth + 1);
        }
    }
    let ty = obj.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into());
    Err(request(format!("{path} must be None, a bool, number, str, dict or list, got a {ty}")))
}
