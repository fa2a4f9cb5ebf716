//! Bindings for `rough_terrain_core::unmodelled` (the registry of unmodelled effects) and the
//! field-trial maneuver.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::Value;

/// A JSON tree as Python objects (dicts, lists, floats, ints, strings, bools, None).
pub fn value_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match n.as_i64() {
            Some(i) if !n.is_f64() => i.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(value_to_py(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let d = PyDict::new(py);
            for (k, item) in map {
                d.set_item(k, value_to_py(py, item)?)?;
            }
            d.into_any()
        }
    })
}

/// The registry of unmodelled effects: `{"effects": [{"name", "kind", "description",
/// "params": [{"name", "unit", "default", "min", "max"}]}]}`; with `detail`, each effect also
/// has `physics` and each parameter its dotted `path` and `source`.
#[pyfunction]
#[pyo3(signature = (detail=false))]
fn unmodelled_effects(py: Python<'_>, detail: bool) -> PyResult<Bound<'_, PyAny>> {
    value_to_py(py, &rough_terrain_core::unmodelled::registry_json(detail))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(unmodelled_effects, m)?)?;
    Ok(())
}
