//! Bindings for `rough_terrain_core::env`: one environment (`Env`), the vector engine
//! (`VectorEnv`, stepping with the GIL released into caller-owned NumPy buffers) and the
//! Table 4.1 factor table. Configurations and reset options cross as JSON text; the Gymnasium
//! classes live in `rough_terrain_env/envs/`.

use numpy::PyReadwriteArray2;
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rough_terrain_core::env::{EndReason, NUM_TERMS, REWARD_TERMS};
use rough_terrain_core::env::{
    Env, EnvConfig, EnvState, EpisodeStatus, RenderState, ResetOptions, TaskKind, VectorBuffers,
    VectorEnv,
};
use rough_terrain_core::randomization::{self, FactorTarget, NUM_FACTORS};
use rough_terrain_core::terrain::Surface;
use rough_terrain_core::RobotParams;

use crate::errors::{bad_argument, IntoPyResult};

fn options(text: Option<&str>) -> PyResult<ResetOptions> {
    match text {
        None => Ok(ResetOptions::default()),
        Some(t) => ResetOptions::from_json(t).py(),
    }
}

/// The (drive, steering) pair of a shape (2,) array; the core checks the values.
fn action_pair(action: &PyReadonlyArray1<'_, f32>) -> PyResult<[f32; 2]> {
    let a = action.as_array();
    if a.len() != 2 {
        return Err(bad_argument(
            "action",
            format!(
                "shape ({},) given, expected (2,) (drive, steering)",
                a.len()
            ),
        ));
    }
    Ok([a[0], a[1]])
}

fn sample_dict<'py>(py: Python<'py>, env: &Env) -> PyResult<Option<Bound<'py, PyDict>>> {
    let Some(s) = env.sample() else {
        return Ok(None);
    };
    let d = PyDict::new(py);
    let f = PyDict::new(py);
    for (factor, v) in randomization::thesis_factors().iter().zip(s.factors) {
        f.set_item(factor.name, v)?;
    }
    d.set_item("factors", f)?;
    d.set_item("speed", s.speed)?;
    d.set_item("obstacle_range", s.obstacle_range)?;
    d.set_item("obstacle_width", s.obstacle_width)?;
    d.set_item("obstacle_offset", s.obstacle_offset)?;
    d.set_item("turn_direction", s.turn_direction)?;
    d.set_item("terrain_seed", s.terrain_seed)?;
    let e = PyDict::new(py);
    let names = rough_terrain_core::unmodelled::registry()
        .iter()
        .flat_map(|e| e.params.iter().map(move |p| (e.name, p.name)));
    for ((effect, param), v) in names.zip(s.effects) {
        e.set_item(format!("unmodelled.{effect}.{param}"), v)?;
    }
    d.set_item("effects", e)?;
    Ok(Some(d))
}

fn status_dict<'py>(py: Python<'py>, s: EpisodeStatus) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("steps", s.steps)?;
    d.set_item("time", s.time)?;
    d.set_item("distance", s.distance)?;
    d.set_item("heading_change", s.heading_change)?;
    d.set_item("path_error", s.path_error)?;
    d.set_item("peak_g", s.peak_g)?;
    d.set_item("end_reason", s.end.name())?;
    d.set_item("divergence", s.divergence)?;
    Ok(d)
}

fn render_dict<'py>(py: Python<'py>, r: RenderState) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("position", r.position.to_vec())?;
    d.set_item("euler", r.euler.to_vec())?;
    d.set_item("steer", r.steer)?;
    d.set_item(
        "footprint",
        r.footprint.iter().map(|c| c.to_vec()).collect::<Vec<_>>(),
    )?;
    d.set_item(
        "wheels",
        r.wheels.iter().map(|c| c.to_vec()).collect::<Vec<_>>(),
    )?;
    d.set_item("wheel_radius", r.wheel_radius)?;
    let obstacles = PyList::empty(py);
    for (rect, h) in r.obstacles {
        obstacles.append((rect.to_vec(), h))?;
    }
    d.set_item("obstacles", obstacles)?;
    d.set_item("area", r.area.to_vec())?;
    d.set_item(
        "nominal_path",
        r.nominal_path
            .iter()
            .map(|c| c.to_vec())
            .collect::<Vec<_>>(),
    )?;
    d.set_item("time", r.time)?;
    Ok(d)
}

fn terrain_heights<'py>(
    py: Python<'py>,
    env: &Env,
    x: PyReadonlyArray1<'py, f64>,
    y: PyReadonlyArray1<'py, f64>,
) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
    let Some(sim) = env.simulator() else {
        return Ok(None);
    };
    let (x, y) = (x.as_array(), y.as_array());
    if x.len() != y.len() {
        return Err(bad_argument(
            "y",
            format!(
                "length {} differs from the length {} of x",
                y.len(),
                x.len()
            ),
        ));
    }
    let t = sim.terrain();
    let z: Vec<f64> = x
        .iter()
        .zip(y.iter())
        .map(|(&a, &b)| t.height(a, b))
        .collect();
    Ok(Some(z.into_pyarray(py)))
}

fn slice_mut<'a, T: numpy::Element>(
    name: &str,
    a: &'a mut PyReadwriteArray1<'_, T>,
) -> PyResult<&'a mut [T]> {
    a.as_slice_mut()
        .map_err(|e| bad_argument(name, format!("must be C-contiguous ({e})")))
}

fn slice2_mut<'a, T: numpy::Element>(
    name: &str,
    a: &'a mut PyReadwriteArray2<'_, T>,
) -> PyResult<&'a mut [T]> {
    a.as_slice_mut()
        .map_err(|e| bad_argument(name, format!("must be C-contiguous ({e})")))
}

/// One environment (core `env::Env`).
#[pyclass(name = "Env", module = "rough_terrain_env._core")]
pub struct PyEnv {
    inner: Env,
}

#[pymethods]
impl PyEnv {
    /// An environment from a JSON config (`{"task": ..., ...}`, merged over the task defaults).
    #[new]
    fn new(config_json: &str) -> PyResult<Self> {
        let config = EnvConfig::from_json(config_json).py()?;
        Ok(Self {
            inner: Env::new(config).py()?,
        })
    }

    /// Length of the observation vector.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }

    /// Control period, s.
    #[getter]
    fn control_dt(&self) -> f64 {
        self.inner.control_dt()
    }

    /// The full configuration as JSON.
    fn config_json(&self) -> String {
        self.inner.config().to_json()
    }

    /// Observation entry names.
    fn observation_names(&self) -> Vec<String> {
        self.inner.layout().names().to_vec()
    }

    /// (low, high) bounds of the observation, float32.
    fn observation_bounds<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<f32>>) {
        let l = self.inner.layout();
        (
            l.low().to_vec().into_pyarray(py),
            l.high().to_vec().into_pyarray(py),
        )
    }

    /// Starts an episode; writes the first observation into `obs` (float32, length obs_dim).
    #[pyo3(signature = (obs, seed=None, options_json=None))]
    fn reset(
        &mut self,
        py: Python<'_>,
        mut obs: PyReadwriteArray1<'_, f32>,
        seed: Option<u64>,
        options_json: Option<&str>,
    ) -> PyResult<()> {
        let opts = options(options_json)?;
        let o = slice_mut("obs", &mut obs)?;
        let env = &mut self.inner;
        py.detach(|| env.reset(seed, &opts, o)).py()
    }

    /// One control step; writes the observation into `obs`. Returns (reward, terminated,
    /// truncated, end_reason).
    fn step(
        &mut self,
        py: Python<'_>,
        action: PyReadonlyArray1<'_, f32>,
        mut obs: PyReadwriteArray1<'_, f32>,
    ) -> PyResult<(f64, bool, bool, &'static str)> {
        let a = action_pair(&action)?;
        let o = slice_mut("obs", &mut obs)?;
        let env = &mut self.inner;
        let r = py.detach(|| env.step(a, o)).py()?;
        Ok((r.reward, r.terminated, r.truncated, r.end.name()))
    }

    /// Reward terms of the last step, float64 (order: `reward_term_names()`).
    fn reward_terms<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.reward_terms().to_vec().into_pyarray(py)
    }

    /// What the current episode drew (factors by name, speed, obstacle, terrain seed).
    fn sample<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        sample_dict(py, &self.inner)
    }

    /// Running measures of the current episode.
    fn status<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.inner.status().map(|s| status_dict(py, s)).transpose()
    }

    /// Geometry for drawing the scene.
    fn render_state<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.inner
            .render_state()
            .map(|r| render_dict(py, r))
            .transpose()
    }

    /// Terrain heights (obstacles included) at the points (x[k], y[k]); None before a reset.
    fn terrain_heights<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'py, f64>,
        y: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        terrain_heights(py, &self.inner, x, y)
    }

    /// The complete state as JSON text (core `Env::state`): `Env.from_state` of it continues
    /// with the same bits.
    fn get_state(&self) -> String {
        self.inner.state().to_json()
    }

    /// An environment in the state `get_state` returned (the episode is replayed, with the GIL
    /// released).
    #[staticmethod]
    fn from_state(py: Python<'_>, state: &str) -> PyResult<Self> {
        let state = EnvState::from_json(state).py()?;
        let inner = py.detach(|| Env::from_state(&state)).py()?;
        Ok(Self { inner })
    }
}

/// N environments stepped in one call (core `env::VectorEnv`).
#[pyclass(name = "VectorEnv", module = "rough_terrain_env._core")]
pub struct PyVectorEnv {
    inner: VectorEnv,
}

#[pymethods]
impl PyVectorEnv {
    /// `num_envs` sub-environments of one JSON config on `threads` workers (None: all cores).
    #[new]
    #[pyo3(signature = (config_json, num_envs, threads=None))]
    fn new(config_json: &str, num_envs: usize, threads: Option<usize>) -> PyResult<Self> {
        let config = EnvConfig::from_json(config_json).py()?;
        Ok(Self {
            inner: VectorEnv::new(config, num_envs, threads).py()?,
        })
    }

    /// Number of sub-environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }

    /// Length of one observation.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }

    /// Worker threads.
    #[getter]
    fn threads(&self) -> usize {
        self.inner.threads()
    }

    /// Resets the sub-environments selected by `mask` (all if None) with `seeds` (one entry,
    /// int or None, per sub-environment) and JSON `options`, into the buffers.
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (seeds, options_json, mask, obs, reward, terminated, truncated, terms, reset, factors, end))]
    fn reset(
        &mut self,
        py: Python<'_>,
        seeds: Vec<Option<u64>>,
        options_json: Option<&str>,
        mask: Option<PyReadonlyArray1<'_, bool>>,
        mut obs: PyReadwriteArray2<'_, f32>,
        mut reward: PyReadwriteArray1<'_, f64>,
        mut terminated: PyReadwriteArray1<'_, bool>,
        mut truncated: PyReadwriteArray1<'_, bool>,
        mut terms: PyReadwriteArray2<'_, f64>,
        mut reset: PyReadwriteArray1<'_, bool>,
        mut factors: PyReadwriteArray2<'_, f64>,
        mut end: PyReadwriteArray1<'_, u8>,
    ) -> PyResult<()> {
        let opts = options(options_json)?;
        let mask: Option<Vec<bool>> = mask.map(|m| m.as_array().to_vec());
        let mut buf = VectorBuffers {
            obs: slice2_mut("obs", &mut obs)?,
            reward: slice_mut("reward", &mut reward)?,
            terminated: slice_mut("terminated", &mut terminated)?,
            truncated: slice_mut("truncated", &mut truncated)?,
            terms: slice2_mut("terms", &mut terms)?,
            reset: slice_mut("reset", &mut reset)?,
            factors: slice2_mut("factors", &mut factors)?,
            end: slice_mut("end", &mut end)?,
        };
        let inner = &mut self.inner;
        py.detach(|| inner.reset(&seeds, &opts, mask.as_deref(), &mut buf))
            .py()
    }

    /// Steps every sub-environment with its row of `actions` (float32, (N, 2)), autoresetting
    /// (NEXT_STEP) those whose previous step ended, into the buffers; the GIL is released.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray2<'_, f32>,
        mut obs: PyReadwriteArray2<'_, f32>,
        mut reward: PyReadwriteArray1<'_, f64>,
        mut terminated: PyReadwriteArray1<'_, bool>,
        mut truncated: PyReadwriteArray1<'_, bool>,
        mut terms: PyReadwriteArray2<'_, f64>,
        mut reset: PyReadwriteArray1<'_, bool>,
        mut factors: PyReadwriteArray2<'_, f64>,
        mut end: PyReadwriteArray1<'_, u8>,
    ) -> PyResult<()> {
        let n = self.inner.num_envs();
        let shape = actions.as_array().shape().to_vec();
        if shape != [n, 2] {
            return Err(bad_argument(
                "actions",
                format!("shape {shape:?} given, expected ({n}, 2)"),
            ));
        }
        let a = actions
            .as_slice()
            .map_err(|e| bad_argument("actions", format!("must be C-contiguous ({e})")))?;
        let mut buf = VectorBuffers {
            obs: slice2_mut("obs", &mut obs)?,
            reward: slice_mut("reward", &mut reward)?,
            terminated: slice_mut("terminated", &mut terminated)?,
            truncated: slice_mut("truncated", &mut truncated)?,
            terms: slice2_mut("terms", &mut terms)?,
            reset: slice_mut("reset", &mut reset)?,
            factors: slice2_mut("factors", &mut factors)?,
            end: slice_mut("end", &mut end)?,
        };
        let inner = &mut self.inner;
        py.detach(|| inner.step(a, &mut buf)).py()
    }

    /// Whether sub-environment `i` resets at the next step.
    fn needs_reset(&self, i: usize) -> PyResult<bool> {
        self.check(i)?;
        Ok(self.inner.needs_reset(i))
    }

    /// What sub-environment `i`'s current episode drew.
    fn sample<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.check(i)?;
        sample_dict(py, self.inner.env(i))
    }

    /// Running measures of sub-environment `i`'s episode.
    fn status<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.check(i)?;
        self.inner
            .env(i)
            .status()
            .map(|s| status_dict(py, s))
            .transpose()
    }

    /// Geometry of sub-environment `i` for drawing.
    fn render_state<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.check(i)?;
        self.inner
            .env(i)
            .render_state()
            .map(|r| render_dict(py, r))
            .transpose()
    }

    /// Terrain heights of sub-environment `i` at the points (x[k], y[k]).
    fn terrain_heights<'py>(
        &self,
        py: Python<'py>,
        i: usize,
        x: PyReadonlyArray1<'py, f64>,
        y: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        self.check(i)?;
        terrain_heights(py, self.inner.env(i), x, y)
    }

    /// Every sub-environment's episode measures in one call, for the batched info: `status`
    /// (float64, (5, N)) gets the rows time, distance, heading_change, peak_g, path_error;
    /// `sample` (float64, (5, N)) speed, obstacle_range, obstacle_width, obstacle_offset,
    /// turn_direction; `terrain_seed` (uint64, N). NaN (seed 0) before a sub-environment's
    /// first reset.
    fn info_into(
        &self,
        mut status: PyReadwriteArray2<'_, f64>,
        mut sample: PyReadwriteArray2<'_, f64>,
        mut terrain_seed: PyReadwriteArray1<'_, u64>,
    ) -> PyResult<()> {
        let n = self.inner.num_envs();
        for (name, shape) in [
            ("status", status.as_array().shape().to_vec()),
            ("sample", sample.as_array().shape().to_vec()),
        ] {
            if shape != [5, n] {
                return Err(bad_argument(
                    name,
                    format!("shape {shape:?} given, expected (5, {n})"),
                ));
            }
        }
        let st = slice2_mut("status", &mut status)?;
        let sa = slice2_mut("sample", &mut sample)?;
        let seeds = slice_mut("terrain_seed", &mut terrain_seed)?;
        if seeds.len() != n {
            return Err(bad_argument(
                "terrain_seed",
                format!("length {} given, expected {n}", seeds.len()),
            ));
        }
        for i in 0..n {
            let env = self.inner.env(i);
            let s = env.status();
            let row = s.as_ref().map_or([f64::NAN; 5], |s| {
                [s.time, s.distance, s.heading_change, s.peak_g, s.path_error]
            });
            for (k, v) in row.into_iter().enumerate() {
                st[k * n + i] = v;
            }
            let (row, seed) = env.sample().map_or(([f64::NAN; 5], 0), |s| {
                (
                    [
                        s.speed,
                        s.obstacle_range,
                        s.obstacle_width,
                        s.obstacle_offset,
                        s.turn_direction,
                    ],
                    s.terrain_seed,
                )
            });
            for (k, v) in row.into_iter().enumerate() {
                sa[k * n + i] = v;
            }
            seeds[i] = seed;
        }
        Ok(())
    }
}

impl PyVectorEnv {
    fn check(&self, i: usize) -> PyResult<()> {
        if i >= self.inner.num_envs() {
            return Err(bad_argument(
                "index",
                format!(
                    "{i} out of range for {} sub-environments",
                    self.inner.num_envs()
                ),
            ));
        }
        Ok(())
    }
}

/// The default configuration of a task (`"braking"`, ...), JSON.
#[pyfunction]
fn env_default_config_json(task: &str) -> PyResult<String> {
    let t: TaskKind =
        serde_json::from_value(serde_json::Value::String(task.into())).map_err(|_| {
            bad_argument(
                "task",
                format!("{task:?}: expected one of braking, turning, bump, ramp, ditch"),
            )
        })?;
    Ok(EnvConfig::for_task(t).to_json())
}

/// Names of the reward terms, in the order of the term arrays.
#[pyfunction]
fn reward_term_names() -> Vec<&'static str> {
    REWARD_TERMS.to_vec()
}

/// Names of the end reasons, indexed by their code.
#[pyfunction]
fn end_reason_names() -> Vec<&'static str> {
    EndReason::ALL.iter().map(|r| r.name()).collect()
}

/// Every end reason, by code: a list of dicts (name, code, success, failure, truncation), the
/// core's classification, so no Python module keeps its own list.
#[pyfunction]
fn end_reasons(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let out = PyList::empty(py);
    for r in EndReason::ALL {
        let d = PyDict::new(py);
        d.set_item("name", r.name())?;
        d.set_item("code", r as u8)?;
        d.set_item("success", r.is_success())?;
        d.set_item("failure", r.is_failure())?;
        d.set_item("truncation", r.is_truncation())?;
        out.append(d)?;
    }
    Ok(out)
}

/// The tasks in registration order, what each is as the core defines it: a list of dicts with
/// `task` (its config name, e.g. `"braking"`), `id` (`"Braking-v0"`), `reward_terms` (the
/// names of the terms its reward can have, in term order), `end_reasons` (the reasons its
/// episodes can end with, by code), `success` (those that are successes) and
/// `default_config_json` (its default configuration).
#[pyfunction]
fn tasks(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let out = PyList::empty(py);
    for t in TaskKind::ALL {
        let info = t.info();
        let d = PyDict::new(py);
        d.set_item("task", info.name)?;
        d.set_item("id", info.id)?;
        let terms: Vec<&str> = info.reward_terms.iter().map(|&i| REWARD_TERMS[i]).collect();
        d.set_item("reward_terms", terms)?;
        let ends: Vec<&str> = info.end_reasons.iter().map(|r| r.name()).collect();
        d.set_item("end_reasons", ends)?;
        let success: Vec<&str> = info.successes().map(|r| r.name()).collect();
        d.set_item("success", success)?;
        d.set_item("default_config_json", EnvConfig::for_task(t).to_json())?;
        out.append(d)?;
    }
    Ok(out)
}

/// The Table 4.1 factors: a list of dicts (name, symbol, title, description, kind, paths, unit,
/// nominal_source), in the table's order.
#[pyfunction]
fn thesis_factors(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let out = PyList::empty(py);
    for f in randomization::thesis_factors() {
        let d = PyDict::new(py);
        d.set_item("name", f.name)?;
        d.set_item("symbol", f.symbol)?;
        d.set_item("title", f.title)?;
        d.set_item("description", f.description)?;
        let (kind, paths): (&str, Vec<&str>) = match f.target {
            FactorTarget::Parameter(p) => ("parameter", vec![p]),
            FactorTarget::Scale(ps) => ("scale", ps.to_vec()),
            FactorTarget::Roughness => ("roughness", vec![]),
        };
        d.set_item("kind", kind)?;
        d.set_item("paths", paths)?;
        d.set_item("unit", f.unit)?;
        d.set_item("nominal_source", f.nominal_source)?;
        out.append(d)?;
    }
    Ok(out)
}

/// Applies the eleven factor values to a parameter set (JSON) and roughness:
/// returns (params JSON, roughness).
#[pyfunction]
fn apply_factors(params_json: &str, roughness: f64, values: Vec<f64>) -> PyResult<(String, f64)> {
    let p = RobotParams::from_json(params_json).py()?;
    let (q, d) = randomization::apply(&p, roughness, &values).py()?;
    Ok((q.to_json(), d))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyEnv>()?;
    m.add_class::<PyVectorEnv>()?;
    m.add_function(wrap_pyfunction!(env_default_config_json, m)?)?;
    m.add_function(wrap_pyfunction!(reward_term_names, m)?)?;
    m.add_function(wrap_pyfunction!(end_reason_names, m)?)?;
    m.add_function(wrap_pyfunction!(end_reasons, m)?)?;
    m.add_function(wrap_pyfunction!(tasks, m)?)?;
    m.add_function(wrap_pyfunction!(thesis_factors, m)?)?;
    m.add_function(wrap_pyfunction!(apply_factors, m)?)?;
    m.add("NUM_REWARD_TERMS", NUM_TERMS)?;
    m.add("NUM_FACTORS", NUM_FACTORS)?;
    // UNCERTAINTY_LEVELS, SOBOL_RANGE and NOMINAL_ROUGHNESS of the same core module are added
    // by analysis.rs.
    Ok(())
}
