//! Bindings for the closed-form validation and the throughput measurement.

use pyo3::prelude::*;
use rough_terrain_core::RobotParams;

use crate::errors::IntoPyResult;

/// Braking on flat ground with stiff springs against the closed form: JSON list of rows.
#[pyfunction]
fn validate_closed_form_json(
    py: Python<'_>,
    params: &str,
    peak_frictions: Vec<f64>,
    speeds: Vec<f64>,
) -> PyResult<String> {
    let p = RobotParams::from_json(params).py()?;
    let rows = py
        .detach(|| {
            rough_terrain_core::validation::braking_closed_form(&p, &peak_frictions, &speeds)
        })
        .py()?;
    Ok(serde_json::to_string(&rows).expect("serialises"))
}

/// Whole-simulator throughput (JSON), with the GIL released.
#[pyfunction]
fn throughput_json(py: Python<'_>, steps: u64, threads: usize, repeats: usize) -> PyResult<String> {
    let t = py
        .detach(|| rough_terrain_core::throughput::measure(steps, threads, repeats))
        .py()?;
    Ok(serde_json::to_string(&t).expect("serialises"))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(validate_closed_form_json, m)?)?;
    m.add_function(wrap_pyfunction!(throughput_json, m)?)?;
    Ok(())
}
