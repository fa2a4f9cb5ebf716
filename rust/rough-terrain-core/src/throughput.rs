//! Whole-simulator throughput, for `rough-terrain bench` (criterion benches cover the parts).
//!
//! The workload is the reference: the robot under the eq. 3.2 speed controller at
//! 3 m/s with a slow steering sweep, over fractal midpoint-displacement terrain of D = 2.3
//! (257 x 257 points over 8 m, 5 cm first-pass amplitude), at the default integrator step.

use std::sync::Arc;
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::maneuvers::{Integration, RunUp};
use crate::params::{
    RobotParams, STUDY_TERRAIN_AMPLITUDE, STUDY_TERRAIN_ITERATIONS, STUDY_TERRAIN_SIZE,
};
use crate::terrain::{midpoint_displacement, Terrain};
use crate::vehicle::{Effects, Simulator};

/// Measured throughput.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Throughput {
    /// Integrator steps per second on one core (median over the repeats).
    pub substeps_per_second_per_core: f64,
    /// Its smallest and largest value over the repeats.
    pub substeps_per_second_per_core_range: [f64; 2],
    /// Simulated seconds per wall-clock second on one core.
    pub realtime_factor_per_core: f64,
    /// Integrator step, s.
    pub dt: f64,
    /// Steps timed per simulator.
    pub steps: u64,
    /// Workers of the parallel run.
    pub threads: usize,
    /// Timings of each kind, taken in turn.
    pub repeats: usize,
    /// Aggregate steps per second of the parallel run (median over the repeats).
    pub parallel_substeps_per_second: f64,
    /// Its smallest and largest value over the repeats.
    pub parallel_substeps_per_second_range: [f64; 2],
    /// parallel / (threads x single): 1 is perfect scaling.
    pub parallel_efficiency: f64,
    /// Bytes one simulator holds besides its shared terrain.
    pub bytes_per_simulator: usize,
    /// Bytes of the terrain.
    pub terrain_bytes: usize,
}

/// The reference terrain: the study terrain of `params` (MPD, 257 x 257 points over 8 m, 5 cm
/// amplitude) at D = 2.3, seed 2024, starting 1 m behind the origin and centred on it.
pub fn reference_terrain() -> Result<Arc<Terrain>> {
    let hf = midpoint_displacement(
        STUDY_TERRAIN_ITERATIONS,
        2.3,
        STUDY_TERRAIN_SIZE,
        STUDY_TERRAIN_AMPLITUDE,
        2024,
    )?;
    Ok(Arc::new(Terrain::on_heightfield(
        hf.with_origin([-1.0, -STUDY_TERRAIN_SIZE / 2.0])?,
    )))
}

/// The reference robot on `terrain`: default parameters and effects, default step, at 3 m/s
/// under the eq. 3.2 speed controller.
pub fn reference_simulator(terrain: Arc<Terrain>) -> Result<Simulator<Terrain>> {
    let run_up = RunUp {
        start: [0.0; 3],
        speed: 3.0,
        steer: 0.0,
        time: 0.0,
    };
    run_up.simulate(
        &RobotParams::default(),
        Effects::default(),
        terrain,
        Integration::at(crate::vehicle::DEFAULT_DT),
        |_| {},
    )
}

/// Simulated time of one lap of the reference workload, s: 4.5 m at 3 m/s, within the 8 m
/// terrain that starts 1 m behind the start line.
const LAP_TIME: f64 = 1.5;

/// Step `k` of the reference workload: back to the start line every `LAP_TIME` of simulated
/// time (so any step count stays on the fractal ground), a slow steering sweep (0.15 rad at
/// 2 rad/s), one integrator step.
pub fn reference_step(sim: &mut Simulator<Terrain>, k: u64) -> Result<()> {
    let lap = (LAP_TIME / sim.dt()).round() as u64;
    if k % lap == 0 && k > 0 {
        sim.place(0.0, 0.0, 0.0, 3.0)?;
    }
    sim.set_steer(0.15 * (2.0 * (k % lap) as f64 * sim.dt()).sin())?;
    sim.step()?;
    Ok(())
}

/// Runs `steps` steps of the reference workload. Returns wall seconds.
fn run(sim: &mut Simulator<Terrain>, steps: u64) -> Result<f64> {
    let start = Instant::now();
    for k in 0..steps {
        reference_step(sim, k)?;
    }
    Ok(start.elapsed().as_secs_f64())
}

/// Times one simulator for `steps` steps, then `threads` simulators side by side, `repeats`
/// times in turn (so a drift of the machine's speed touches both alike); reports medians.
pub fn measure(steps: u64, threads: usize, repeats: usize) -> Result<Throughput> {
    if steps == 0 {
        return Err(SimError::invalid("steps", steps, "must be >= 1"));
    }
    if threads == 0 {
        return Err(SimError::invalid("threads", threads, "must be >= 1"));
    }
    if repeats == 0 {
        return Err(SimError::invalid("repeats", repeats, "must be >= 1"));
    }
    let terrain = reference_terrain()?;
    let mut sim = reference_simulator(terrain.clone())?;
    run(&mut sim, steps.min(500))?; // warm caches
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SimError::invalid("threads", threads, e.to_string()))?;
    let mut sims: Vec<_> = (0..threads)
        .map(|_| reference_simulator(terrain.clone()))
        .collect::<Result<_>>()?;
    let (mut single, mut parallel) = (Vec::new(), Vec::new());
    for _ in 0..repeats {
        single.push(steps as f64 / run(&mut sim, steps)?);
        let wall = pool.install(|| -> Result<f64> {
            let start = Instant::now();
            sims.par_iter_mut()
                .map(|s| run(s, steps).map(|_| ()))
                .collect::<Result<Vec<()>>>()?;
            Ok(start.elapsed().as_secs_f64())
        })?;
        parallel.push((threads as u64 * steps) as f64 / wall);
    }
    let (per_core, per_core_range) = median_and_range(&mut single);
    let (par, par_range) = median_and_range(&mut parallel);
    Ok(Throughput {
        substeps_per_second_per_core: per_core,
        substeps_per_second_per_core_range: per_core_range,
        realtime_factor_per_core: per_core * sim.dt(),
        dt: sim.dt(),
        steps,
        threads,
        repeats,
        parallel_substeps_per_second: par,
        parallel_substeps_per_second_range: par_range,
        parallel_efficiency: par / (threads as f64 * per_core),
        bytes_per_simulator: sim.memory_bytes(),
        terrain_bytes: std::mem::size_of::<Terrain>() + terrain_heap_bytes(&terrain),
    })
}

/// Median (the mean of the middle two for an even count) and [min, max].
fn median_and_range(v: &mut [f64]) -> (f64, [f64; 2]) {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let median = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    (median, [v[0], v[n - 1]])
}

fn terrain_heap_bytes(t: &Terrain) -> usize {
    match t.ground() {
        crate::terrain::Ground::Heightfield(h) => std::mem::size_of_val(h.heights()),
        crate::terrain::Ground::Plane { .. } => 0,
    }
}
