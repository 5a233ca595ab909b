//! Python objects to and from the JSON data model, without JSON text (pydantic-core's
//! `validate_python` / `to_python` are the model): the native methods take the config and the
//! reset options as dicts and return the spec and reset info as dicts and lists.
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
    build(py, v, &mut OwnedKeys::new())
}

/// A value's Python object through the same [`Builder`] as JSON text (a `Value` is a
/// serde deserializer too).
fn build<'py>(py: Python<'py>, v: &Value, keys: &mut OwnedKeys<'py>) -> PyResult<Bound<'py, PyAny>> {
    use serde::de::DeserializeSeed;
    Builder { py, keys }.deserialize(v).map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))
}

/// A JSON array (per-env records: reset info) as a Python list, parsed straight into
/// Python objects (no value tree in between), each distinct object key made once: thousands of
/// records repeat the same dozen keys, and a fresh string per key and record cost more than
/// the rest of the conversion (its allocation, and Python hashing it again on every insert; a
/// shared string keeps its hash).
pub fn json_to_python<'py>(py: Python<'py>, json: &[u8]) -> Result<Bound<'py, PyList>, serde_json::Error> {
    use serde::de::DeserializeSeed;
    let mut de = serde_json::Deserializer::from_slice(json);
    let mut keys = OwnedKeys::new();
    let v = Builder { py, keys: &mut keys }.deserialize(&mut de)?;
    de.end()?;
    v.cast_into::<PyList>().map_err(|_| serde::de::Error::custom("expected a JSON array of records"))
}

/// Object keys met so far while parsing, as Python strings.
type OwnedKeys<'py> = std::collections::HashMap<String, Bound<'py, PyString>>;

/// Builds the Python object of one JSON value as serde_json parses it.
struct Builder<'a, 'py> {
    py: Python<'py>,
    keys: &'a mut OwnedKeys<'py>,
}

impl<'de, 'py> serde::de::DeserializeSeed<'de> for Builder<'_, 'py> {
    type Value = Bound<'py, PyAny>;
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de, 'py> serde::de::Visitor<'de> for Builder<'_, 'py> {
    type Value = Bound<'py, PyAny>;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_unit<E: serde::de::Error>(self) -> Result<Self::Value, E> {
        Ok(self.py.None().into_bound(self.py))
    }
    fn visit_bool<E: serde::de::Error>(self, b: bool) -> Result<Self::Value, E> {
        b.into_bound_py_any(self.py).map_err(E::custom)
    }
    fn visit_i64<E: serde::de::Error>(self, i: i64) -> Result<Self::Value, E> {
        i.into_bound_py_any(self.py).map_err(E::custom)
    }
    fn visit_u64<E: serde::de::Error>(self, u: u64) -> Result<Self::Value, E> {
        u.into_bound_py_any(self.py).map_err(E::custom)
    }
    fn visit_f64<E: serde::de::Error>(self, x: f64) -> Result<Self::Value, E> {
        x.into_bound_py_any(self.py).map_err(E::custom)
    }
    fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<Self::Value, E> {
        Ok(PyString::new(self.py, s).into_any())
    }
    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let (py, keys) = (self.py, self.keys);
        let l = PyList::empty(py);
        while let Some(v) = seq.next_element_seed(Builder { py, keys: &mut *keys })? {
            l.append(v).map_err(serde::de::Error::custom)?;
        }
        Ok(l.into_any())
    }
    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        let (py, keys) = (self.py, self.keys);
        let d = PyDict::new(py);
        while let Some(k) = map.next_key::<std::borrow::Cow<'de, str>>()? {
            let key = match keys.get(k.as_ref()) {
                Some(key) => key.clone(),
                None => keys.entry(k.clone().into_owned()).or_insert_with(|| PyString::new(py, &k)).clone(),
            };
            let v = map.next_value_seed(Builder { py, keys: &mut *keys })?;
            d.set_item(key, v).map_err(serde::de::Error::custom)?;
        }
        Ok(d.into_any())
    }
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
