//! Many independent simulations over all cores.
//!
//! A [`Case`] is everything one run needs: parameters, effects, a terrain description and a
//! maneuver. [`run_batch`] runs a slice of cases with rayon and returns the results in input
//! order. Each case is a pure function of its own fields (terrain seeds included), so the
//! results are bit-identical to running the cases one by one, whatever the thread count or
//! the batch size. A worker builds each case's fractal terrain in the arrays of its previous
//! case's ([`GridStorage`]): the same heights, without fresh memory for every case.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{parse_json, Result, SimError};
use crate::maneuvers::obstacle_terrain;
use crate::maneuvers::{
    braking, field_trial, traverse, turning, BrakingConfig, BrakingResult, FieldTrialConfig,
    FieldTrialResult, ObstacleKind, TraverseConfig, TraverseResult, TurningConfig, TurningResult,
};
use crate::params::{ObstacleParams, RobotParams};
use crate::terrain::{
    midpoint_displacement_in, spectral_surface, GridStorage, Heightfield, Terrain,
};
use crate::vehicle::Effects;

/// A terrain, described so that a worker can build it (deterministically) itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TerrainSpec {
    /// Flat ground at z = 0.
    Flat,
    /// Fractal midpoint displacement (section 2.3.2) over a square of side `size`, corners at
    /// z = 0, lower-left corner at `origin`.
    Midpoint {
        /// Passes N ((2^N+1)² points).
        iterations: u32,
        /// Fractal dimension D.
        fractal_dimension: f64,
        /// Side length, m.
        size: f64,
        /// Full width σ of the first pass's uniform noise, m.
        amplitude: f64,
        /// Seed of the ChaCha stream.
        seed: u64,
        /// Lower-left corner, m.
        origin: [f64; 2],
    },
    /// Spectral fractional-Brownian surface with exact fractal dimension.
    Spectral {
        /// Points per side.
        points: usize,
        /// Fractal dimension D.
        fractal_dimension: f64,
        /// Side length, m.
        size: f64,
        /// RMS height, m.
        rms: f64,
        /// Seed.
        seed: u64,
        /// Lower-left corner, m.
        origin: [f64; 2],
    },
    /// Flat ground with one validation obstacle whose leading edge is at x.
    Obstacle {
        /// Which obstacle.
        obstacle: ObstacleKind,
        /// Leading edge, m.
        x: f64,
        /// Obstacle sizes.
        sizes: ObstacleParams,
    },
}

impl TerrainSpec {
    /// Builds the terrain.
    pub fn build(&self) -> Result<Terrain> {
        self.build_in(GridStorage::default())
    }

    /// [`TerrainSpec::build`], a fractal heightfield in `storage`'s arrays.
    fn build_in(&self, storage: GridStorage) -> Result<Terrain> {
        let shift = |hf: Heightfield, origin: [f64; 2]| -> Result<Terrain> {
            Ok(Terrain::on_heightfield(hf.with_origin(origin)?))
        };
        match self {
            TerrainSpec::Flat => Ok(Terrain::flat()),
            TerrainSpec::Midpoint {
                iterations,
                fractal_dimension,
                size,
                amplitude,
                seed,
                origin,
            } => shift(
                midpoint_displacement_in(
                    storage,
                    *iterations,
                    *fractal_dimension,
                    *size,
                    *amplitude,
                    *seed,
                )?,
                *origin,
            ),
            TerrainSpec::Spectral {
                points,
                fractal_dimension,
                size,
                rms,
                seed,
                origin,
            } => shift(
                spectral_surface(*points, *fractal_dimension, *size, *rms, *seed)?,
                *origin,
            ),
            TerrainSpec::Obstacle { obstacle, x, sizes } => {
                sizes.validate()?;
                obstacle_terrain(*obstacle, *x, sizes)
            }
        }
    }
}

/// Which maneuver, with its settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "maneuver", content = "config", rename_all = "snake_case")]
pub enum ManeuverSpec {
    /// Emergency braking.
    Braking(BrakingConfig),
    /// Constant-speed turn.
    Turning(TurningConfig),
    /// Obstacle traversal (the terrain must hold the obstacle at `obstacle_x`).
    Traverse(TraverseConfig),
    /// Field trial: the obstacle course of the terrain's first obstacle, or free driving on a
    /// terrain without one.
    FieldTrial(FieldTrialConfig),
}

/// One independent run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Robot parameters.
    pub params: RobotParams,
    /// Switchable effects.
    #[serde(default)]
    pub effects: Effects,
    /// Terrain.
    pub terrain: TerrainSpec,
    /// Maneuver.
    pub maneuver: ManeuverSpec,
}

/// The result of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "maneuver", content = "result", rename_all = "snake_case")]
pub enum CaseResult {
    /// Braking result.
    Braking(BrakingResult),
    /// Turning result.
    Turning(TurningResult),
    /// Traverse result.
    Traverse(TraverseResult),
    /// Field trial result (boxed: it is the largest).
    FieldTrial(Box<FieldTrialResult>),
}

/// Runs one case.
pub fn run_case(case: &Case) -> Result<CaseResult> {
    run_case_in(case, &mut GridStorage::default())
}

/// [`run_case`] with the terrain built in `storage`'s arrays, which then hold the terrain's
/// own for the next case.
fn run_case_in(case: &Case, storage: &mut GridStorage) -> Result<CaseResult> {
    let terrain = Arc::new(case.terrain.build_in(std::mem::take(storage))?);
    let t = terrain.clone();
    let result = match &case.maneuver {
        ManeuverSpec::Braking(c) => CaseResult::Braking(braking(&case.params, case.effects, t, c)?),
        ManeuverSpec::Turning(c) => CaseResult::Turning(turning(&case.params, case.effects, t, c)?),
        ManeuverSpec::Traverse(c) => {
            CaseResult::Traverse(traverse(&case.params, case.effects, t, c)?)
        }
        ManeuverSpec::FieldTrial(c) => {
            CaseResult::FieldTrial(Box::new(field_trial(&case.params, case.effects, t, c)?))
        }
    };
    // The maneuver's simulator is gone, so the terrain is ours alone again.
    if let Ok(terrain) = Arc::try_unwrap(terrain) {
        *storage = terrain.into_storage();
    }
    Ok(result)
}

/// Runs every case, in parallel over `threads` workers (None: all cores), and returns the
/// results in input order. A failing case (bad input, divergence) gives its own error and
/// does not affect the others.
pub fn run_batch(cases: &[Case], threads: Option<usize>) -> Result<Vec<Result<CaseResult>>> {
    in_pool(threads, || {
        cases
            .par_iter()
            .map_init(GridStorage::default, |storage, case| {
                run_case_in(case, storage)
            })
            .collect()
    })
}

/// Parses case `index` of a batch from JSON text; the error names `cases[index]` and the
/// path of the field at fault.
pub fn parse_case(index: usize, text: &str) -> Result<Case> {
    parse_json(&format!("cases[{index}]"), text)
}

/// [`run_batch`] of cases given as JSON texts, parsed case by case so that an unparsable case
/// gets its own error ([`parse_case`]) and the others still run. `cancel` is checked before
/// each case: once it is set, the cases not yet started are not run and the call returns
/// `None` as soon as the running ones end.
pub fn run_batch_json<S: AsRef<str> + Sync>(
    texts: &[S],
    threads: Option<usize>,
    cancel: &AtomicBool,
) -> Result<Option<Vec<Result<CaseResult>>>> {
    let results: Vec<Option<Result<CaseResult>>> = in_pool(threads, || {
        texts
            .par_iter()
            .enumerate()
            .map_init(GridStorage::default, |storage, (i, text)| {
                if cancel.load(Ordering::Relaxed) {
                    return None;
                }
                Some(parse_case(i, text.as_ref()).and_then(|case| run_case_in(&case, storage)))
            })
            .collect()
    })?;
    Ok(results.into_iter().collect())
}

/// Runs `work` on `threads` workers (None: rayon's global pool over all cores).
fn in_pool<T: Send>(threads: Option<usize>, work: impl FnOnce() -> T + Send) -> Result<T> {
    match threads {
        None => Ok(work()),
        Some(0) => Err(SimError::invalid("threads", 0, "must be >= 1")),
        Some(n) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| SimError::invalid("threads", n, e.to_string()))?;
            Ok(pool.install(work))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unparsable_case_fails_alone() {
        let case = Case {
            params: RobotParams::default(),
            effects: Effects::default(),
            terrain: TerrainSpec::Flat,
            maneuver: ManeuverSpec::Braking(BrakingConfig {
                speed: 2.0,
                ..BrakingConfig::default()
            }),
        };
        let good = serde_json::to_string(&case).unwrap();
        let bad = good.replacen("\"speed\"", "\"sped\"", 1);
        let texts = [good.as_str(), bad.as_str(), "{", good.as_str()];
        let go = AtomicBool::new(false);
        let results = run_batch_json(&texts, Some(2), &go).unwrap().unwrap();
        let expected = run_case(&case).unwrap();
        assert_eq!(results[0].as_ref().unwrap(), &expected);
        assert_eq!(results[3].as_ref().unwrap(), &expected);
        let e1 = results[1].as_ref().unwrap_err().to_string();
        assert!(
            e1.starts_with("cannot parse cases[1]: at `maneuver"),
            "{e1}"
        );
        assert!(e1.contains("sped"), "{e1}");
        let e2 = results[2].as_ref().unwrap_err().to_string();
        assert!(e2.starts_with("cannot parse cases[2]"), "{e2}");
        assert!(run_batch_json(&texts, Some(0), &go).is_err());
        // A set flag runs nothing.
        let stop = AtomicBool::new(true);
        assert_eq!(run_batch_json(&texts, Some(1), &stop).unwrap(), None);
    }
}
