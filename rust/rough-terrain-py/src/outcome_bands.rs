//! Bindings for `rough_terrain_core::outcome_bands`: the request and the prediction cross as JSON
//! text (the core's serde types are the only definition of the format).

use pyo3::prelude::*;
use rough_terrain_core::batch::TerrainSpec;
use rough_terrain_core::error::parse_json;
use rough_terrain_core::outcome_bands::{predict_cancellable, run_up_snapshot, PredictRequest};
use rough_terrain_core::vehicle::Effects;
use rough_terrain_core::RobotParams;

use crate::cancel::cancellable;
use crate::errors::{bad_argument, IntoPyResult};

/// Runs a prediction request (JSON) over `threads` workers (None: all cores) with the GIL
/// released; returns the prediction as JSON. Ctrl-C stops it between runs (KeyboardInterrupt).
#[pyfunction]
#[pyo3(signature = (request, threads=None))]
fn predict_json(py: Python<'_>, request: &str, threads: Option<usize>) -> PyResult<String> {
    let req: PredictRequest = parse_json("prediction request", request).py()?;
    if threads == Some(0) {
        return Err(bad_argument("threads", "must be >= 1"));
    }
    let pred = cancellable(py, |cancel| predict_cancellable(&req, threads, cancel))?
        .py()?
        .expect("cancelled only by a signal, which returned above");
    Ok(serde_json::to_string(&pred).expect("serialises"))
}

/// A snapshot (JSON) of the robot driven from (x, y, yaw) for `time` s at `speed` under the
/// speed controller with steering command `steer`.
#[pyfunction]
#[pyo3(signature = (params, terrain, start, speed, steer=0.0, time=0.3, dt=rough_terrain_core::vehicle::DEFAULT_DT, effects=None))]
#[allow(clippy::too_many_arguments)]
fn run_up_snapshot_json(
    py: Python<'_>,
    params: &str,
    terrain: &str,
    start: [f64; 3],
    speed: f64,
    steer: f64,
    time: f64,
    dt: f64,
    effects: Option<&str>,
) -> PyResult<String> {
    let p = RobotParams::from_json(params).py()?;
    let t: TerrainSpec = parse_json("terrain", terrain).py()?;
    let e: Effects = match effects {
        Some(text) => parse_json("effects", text).py()?,
        None => Effects::default(),
    };
    let snap = py
        .detach(|| run_up_snapshot(&p, e, &t, start, speed, steer, time, dt))
        .py()?;
    Ok(serde_json::to_string(&snap).expect("serialises"))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(predict_json, m)?)?;
    m.add_function(wrap_pyfunction!(run_up_snapshot_json, m)?)?;
    Ok(())
}
