//! Bindings for `rough_terrain_core::batch` and the maneuvers: cases cross as JSON text (the
//! core's serde types are the only definition of the format), results come back as dicts of
//! floats and NumPy arrays that own the Rust vectors (no copies).

use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rough_terrain_core::batch::{self, run_case, Case, CaseResult};
use rough_terrain_core::error::parse_json;
use rough_terrain_core::maneuvers::History;
use rough_terrain_core::maneuvers::CHANNELS;

use crate::cancel::cancellable;
use crate::errors::{bad_argument, to_py, IntoPyResult};

fn parse_case(text: &str) -> PyResult<Case> {
    parse_json("case", text).map_err(to_py)
}

fn history_dict<'py>(py: Python<'py>, h: History) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, col) in CHANNELS.iter().zip(h.columns) {
        d.set_item(*name, col.into_pyarray(py))?;
    }
    Ok(d)
}

pub(crate) fn result_dict<'py>(py: Python<'py>, r: CaseResult) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    match r {
        CaseResult::Braking(b) => {
            d.set_item("maneuver", "braking")?;
            d.set_item("stopping_distance", b.stopping_distance)?;
            d.set_item("stopping_time", b.stopping_time)?;
            d.set_item("stopped", b.stopped)?;
            d.set_item("chassis_strike", b.chassis_strike)?;
            d.set_item("history", history_dict(py, b.history)?)?;
        }
        CaseResult::Turning(t) => {
            d.set_item("maneuver", "turning")?;
            d.set_item("path_x", t.path_x.into_pyarray(py))?;
            d.set_item("path_y", t.path_y.into_pyarray(py))?;
            d.set_item("heading_change", t.heading_change)?;
            d.set_item("max_roll", t.max_roll)?;
            d.set_item("rollover", t.rollover)?;
            d.set_item("history", history_dict(py, t.history)?)?;
        }
        CaseResult::Traverse(t) => {
            d.set_item("maneuver", "traverse")?;
            d.set_item("success", t.success)?;
            let failure = t.failure.map(|f| {
                serde_json::to_value(f)
                    .ok()
                    .and_then(|v| v.as_str().map(str::to_owned))
                    .unwrap_or_default()
            });
            d.set_item("failure", failure)?;
            d.set_item("contact_speed", t.contact_speed)?;
            d.set_item("contact_time", t.contact_time)?;
            d.set_item("accel_t", t.accel_t.into_pyarray(py))?;
            d.set_item("accel_x", t.accel_x.into_pyarray(py))?;
            d.set_item("accel_z", t.accel_z.into_pyarray(py))?;
            d.set_item("history", history_dict(py, t.history)?)?;
        }
        CaseResult::FieldTrial(f) => {
            let f = *f;
            d.set_item("maneuver", "field_trial")?;
            for (name, col) in [
                ("t", f.t),
                ("ax", f.ax),
                ("ay", f.ay),
                ("az", f.az),
                ("gx", f.gx),
                ("gy", f.gy),
                ("gz", f.gz),
                ("steer", f.steer),
            ] {
                d.set_item(name, col.into_pyarray(py))?;
            }
            let e = PyDict::new(py);
            let ev = f.events;
            for (name, v) in [
                ("front_touch", ev.front_touch),
                ("front_leave", ev.front_leave),
                ("rear_touch", ev.rear_touch),
                ("rear_leave", ev.rear_leave),
                ("landing", ev.landing),
                ("stop", ev.stop),
            ] {
                e.set_item(name, v)?;
            }
            d.set_item("events", e)?;
            d.set_item("contact_speed", f.contact_speed)?;
            d.set_item("approach_speed", f.approach_speed)?;
            d.set_item("end_time", f.end_time)?;
            d.set_item("rolled_over", f.rolled_over)?;
            d.set_item("chassis_strike", f.chassis_strike)?;
            d.set_item("history", history_dict(py, f.history)?)?;
        }
    }
    Ok(d)
}

/// Parses a case (JSON text) without running it: raises the error running it would raise for
/// malformed or unknown fields.
#[pyfunction]
fn check_case_json(case: &str) -> PyResult<()> {
    parse_case(case).map(|_| ())
}

/// Runs one case (JSON text) with the GIL released; returns its result dict.
#[pyfunction]
fn run_case_json<'py>(py: Python<'py>, case: &str) -> PyResult<Bound<'py, PyDict>> {
    let case = parse_case(case)?;
    let result = py.detach(|| run_case(&case)).py()?;
    result_dict(py, result)
}

/// Runs many cases (JSON texts) over `threads` workers (None: all cores) with the GIL
/// released; Ctrl-C stops it between cases (KeyboardInterrupt). Returns one entry per case, in order: its result dict, or the exception its
/// parse or run raised (bad input naming `cases[i]`, or divergence), so one failure loses
/// nothing else.
#[pyfunction]
#[pyo3(signature = (cases, threads=None))]
fn run_batch_json(
    py: Python<'_>,
    cases: Vec<String>,
    threads: Option<usize>,
) -> PyResult<Vec<Py<PyAny>>> {
    if threads == Some(0) {
        return Err(bad_argument("threads", "must be >= 1"));
    }
    let results = cancellable(py, |cancel| batch::run_batch_json(&cases, threads, cancel))?
        .py()?
        .expect("cancelled only by a signal, which returned above");
    results
        .into_iter()
        .map(|r| match r {
            Ok(r) => Ok(result_dict(py, r)?.into_any().unbind()),
            Err(e) => Ok(to_py(e).into_value(py).into_any()),
        })
        .collect()
}

/// The default obstacle sizes as JSON text.
#[pyfunction]
fn default_obstacle_params_json() -> String {
    serde_json::to_string(&rough_terrain_core::params::ObstacleParams::default())
        .expect("serialises")
}

/// Normalised RMS path error of eq. 4.1.
#[pyfunction]
fn path_error(x: Vec<f64>, y: Vec<f64>, x_nominal: Vec<f64>, y_nominal: Vec<f64>) -> PyResult<f64> {
    rough_terrain_core::maneuvers::path_error(&x, &y, &x_nominal, &y_nominal).py()
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(default_obstacle_params_json, m)?)?;
    m.add_function(wrap_pyfunction!(path_error, m)?)?;
    m.add_function(wrap_pyfunction!(check_case_json, m)?)?;
    m.add_function(wrap_pyfunction!(run_case_json, m)?)?;
    m.add_function(wrap_pyfunction!(run_batch_json, m)?)?;
    Ok(())
}
