//! Bindings for the studies of `rough_terrain_env.analysis`: the braking closed form of
//! `closed_form` over many inputs, and the stiff configuration of `validation` (section 4.3.2).

use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use rough_terrain_core::closed_form::{thesis_stopping_distance, BrakingCase};
use rough_terrain_core::params::{
    STUDY_TERRAIN_AMPLITUDE, STUDY_TERRAIN_ITERATIONS, STUDY_TERRAIN_SIZE,
};
use rough_terrain_core::randomization::{
    apply_named, thesis_factors, FactorTarget, NOMINAL_ROUGHNESS, SOBOL_RANGE, UNCERTAINTY_LEVELS,
};
use rough_terrain_core::validation::{realised_sliding_friction, stiff_robot, STIFF_DT};
use rough_terrain_core::{RobotParams, SimError};

use crate::errors::{bad_argument, to_py, IntoPyResult};

/// Prefixes the field of a validation error with the row it came from.
fn in_row(i: usize, e: SimError) -> PyErr {
    to_py(match e {
        SimError::InvalidValue {
            field,
            value,
            reason,
        } => SimError::InvalidValue {
            field: format!("row {i}: {field}"),
            value,
            reason,
        },
        other => other,
    })
}

fn distance(case: &BrakingCase, model: &str) -> rough_terrain_core::Result<f64> {
    match model {
        "thesis" => thesis_stopping_distance(case),
        _ => case.stopping_distance(),
    }
}

fn check_model(model: &str) -> PyResult<()> {
    match model {
        "exact" | "thesis" => Ok(()),
        other => Err(bad_argument(
            "model",
            format!("expected `exact` or `thesis`, got `{other}`"),
        )),
    }
}

/// Stopping distances of the braking closed form, one per row of `cases` (columns m_v, m_t,
/// I_t, r, h, L, b, mu, v0). `model` is `exact` (`BrakingCase::stopping_distance`) or
/// `thesis` (`closed_form::thesis_stopping_distance`, B.15-B.18 corrected).
#[pyfunction]
fn braking_closed_form<'py>(
    py: Python<'py>,
    cases: PyReadonlyArray2<'py, f64>,
    model: &str,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    check_model(model)?;
    let a = cases.as_array();
    if a.ncols() != 9 {
        return Err(bad_argument(
            "cases",
            format!(
                "need 9 columns (m_v, m_t, I_t, r, h, L, b, mu, v0), got {}",
                a.ncols()
            ),
        ));
    }
    let mut out = Vec::with_capacity(a.nrows());
    for (i, row) in a.rows().into_iter().enumerate() {
        let c = BrakingCase {
            m_v: row[0],
            m_t: row[1],
            i_t: row[2],
            r: row[3],
            h: row[4],
            l: row[5],
            b: row[6],
            mu: row[7],
            v0: row[8],
        };
        out.push(distance(&c, model).map_err(|e| in_row(i, e))?);
    }
    Ok(out.into_pyarray(py))
}

/// Applies factor values (`randomization::apply_named`) for one row.
fn apply_row(
    base: &RobotParams,
    roughness: f64,
    names: &[String],
    row: &[f64],
) -> rough_terrain_core::Result<(RobotParams, f64)> {
    let named: Vec<(&str, f64)> = names
        .iter()
        .map(String::as_str)
        .zip(row.iter().copied())
        .collect();
    apply_named(base, roughness, &named)
}

fn matrix_rows(x: &PyReadonlyArray2<'_, f64>, names: &[String]) -> PyResult<Vec<Vec<f64>>> {
    let a = x.as_array();
    if a.ncols() != names.len() {
        return Err(bad_argument(
            "x",
            format!("{} columns for {} factor names", a.ncols(), names.len()),
        ));
    }
    Ok(a.rows().into_iter().map(|r| r.to_vec()).collect())
}

/// The closed-form stopping distance for each row of `x`, whose columns are the Table 4.1
/// factors `names` (`randomization`) applied to `params` (JSON). The locked tires'
/// sliding friction is the one the Magic Formula realises at the rear load
/// (`validation::realised_sliding_friction`), so the peak friction `tire.friction` is the
/// friction factor, as in the simulation.
#[pyfunction]
fn braking_closed_form_from_factors<'py>(
    py: Python<'py>,
    params: &str,
    names: Vec<String>,
    x: PyReadonlyArray2<'py, f64>,
    v0: f64,
    model: &str,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    check_model(model)?;
    let base = RobotParams::from_json(params).py()?;
    let rows = matrix_rows(&x, &names)?;
    let out = py.detach(|| {
        rows.iter()
            .enumerate()
            .map(|(i, row)| {
                let run = || -> rough_terrain_core::Result<f64> {
                    let (p, _) = apply_row(&base, NOMINAL_ROUGHNESS, &names, row)?;
                    let mu = realised_sliding_friction(&p, v0)?;
                    distance(&BrakingCase::from_params(&p, mu, v0), model)
                };
                run().map_err(|e| (i, e))
            })
            .collect::<Result<Vec<f64>, (usize, SimError)>>()
    });
    let out = out.map_err(|(i, e)| in_row(i, e))?;
    Ok(out.into_pyarray(py))
}

/// Parameter sets (JSON) and terrain roughness for each row of `x`, whose columns are the
/// Table 4.1 factors `names` applied to `params` with nominal roughness `roughness`. With
/// `stiff`, each set then gets the near-rigid springs of section 4.3.2 (keeping its friction).
#[pyfunction]
#[pyo3(signature = (params, roughness, names, x, stiff=false))]
fn apply_factors_json(
    py: Python<'_>,
    params: &str,
    roughness: f64,
    names: Vec<String>,
    x: PyReadonlyArray2<'_, f64>,
    stiff: bool,
) -> PyResult<Vec<(String, f64)>> {
    let base = RobotParams::from_json(params).py()?;
    let rows = matrix_rows(&x, &names)?;
    let out = py.detach(|| {
        rows.iter()
            .enumerate()
            .map(|(i, row)| {
                let run = || -> rough_terrain_core::Result<(String, f64)> {
                    let (mut p, d) = apply_row(&base, roughness, &names, row)?;
                    if stiff {
                        p = stiff_robot(&p, p.tire.friction)?;
                    }
                    Ok((p.to_json(), d))
                };
                run().map_err(|e| (i, e))
            })
            .collect::<Result<Vec<_>, (usize, SimError)>>()
    });
    out.map_err(|(i, e)| in_row(i, e))
}

/// The eleven factors of Table 4.1 (`randomization::thesis_factors`) as JSON: name,
/// symbol, title, description, unit, nominal (for `params` and `roughness`), physical bounds
/// and the parameter paths each moves.
#[pyfunction]
fn thesis_factors_json(params: &str, roughness: f64) -> PyResult<String> {
    let p = RobotParams::from_json(params).py()?;
    let rows: Vec<serde_json::Value> = thesis_factors()
        .iter()
        .map(|f| {
            let b = f.bounds(&p);
            let (kind, paths): (&str, Vec<&str>) = match f.target {
                FactorTarget::Parameter(path) => ("parameter", vec![path]),
                FactorTarget::Scale(paths) => ("scale", paths.to_vec()),
                FactorTarget::Roughness => ("roughness", vec![]),
            };
            serde_json::json!({
                "name": f.name,
                "symbol": f.symbol,
                "title": f.title,
                "description": f.description,
                "unit": f.unit,
                "nominal": f.nominal(&p, roughness),
                "lower": b.lo,
                "upper": if b.hi.is_finite() { serde_json::json!(b.hi) } else { serde_json::Value::Null },
                "lower_closed": b.lo_closed,
                "kind": kind,
                "paths": paths,
            })
        })
        .collect();
    Ok(serde_json::Value::Array(rows).to_string())
}

/// The robot with the near-rigid springs of section 4.3.2 (`validation::stiff_robot`) and peak
/// friction `peak_friction`, as JSON.
#[pyfunction]
fn stiff_params_json(params: &str, peak_friction: f64) -> PyResult<String> {
    let p = RobotParams::from_json(params).py()?;
    Ok(stiff_robot(&p, peak_friction).py()?.to_json())
}

/// Sliding friction ratio of the locked rear tires at the rear load of a stop from `v0`.
#[pyfunction]
fn realised_sliding_friction_of(params: &str, v0: f64) -> PyResult<f64> {
    let p = RobotParams::from_json(params).py()?;
    realised_sliding_friction(&p, v0).py()
}

/// (Σ |c - t|, Σ |t|) along ISO/TS 18571's banded time-warping path of two equal-length
/// records (`rough_terrain_core::metrics::dtw_path_sums`).
#[pyfunction]
fn dtw_path_sums(
    py: Python<'_>,
    candidate: PyReadonlyArray1<'_, f64>,
    reference: PyReadonlyArray1<'_, f64>,
    band: usize,
) -> PyResult<(f64, f64)> {
    let (c, t) = (candidate.as_array().to_vec(), reference.as_array().to_vec());
    let [a, b] = py
        .detach(|| rough_terrain_core::metrics::dtw_path_sums(&c, &t, band))
        .py()?;
    Ok((a, b))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(dtw_path_sums, m)?)?;
    m.add_function(wrap_pyfunction!(braking_closed_form, m)?)?;
    m.add_function(wrap_pyfunction!(braking_closed_form_from_factors, m)?)?;
    m.add_function(wrap_pyfunction!(apply_factors_json, m)?)?;
    m.add_function(wrap_pyfunction!(thesis_factors_json, m)?)?;
    m.add_function(wrap_pyfunction!(stiff_params_json, m)?)?;
    m.add_function(wrap_pyfunction!(realised_sliding_friction_of, m)?)?;
    m.add("STIFF_DT", STIFF_DT)?;
    m.add("SOBOL_RANGE", SOBOL_RANGE)?;
    m.add("NOMINAL_ROUGHNESS", NOMINAL_ROUGHNESS)?;
    m.add("STUDY_TERRAIN_ITERATIONS", STUDY_TERRAIN_ITERATIONS)?;
    m.add("STUDY_TERRAIN_SIZE", STUDY_TERRAIN_SIZE)?;
    m.add("STUDY_TERRAIN_AMPLITUDE", STUDY_TERRAIN_AMPLITUDE)?;
    m.add("UNCERTAINTY_LEVELS", UNCERTAINTY_LEVELS.to_vec())?;
    Ok(())
}
