//! Maneuver outcome bands: the "trajectory band" of the thesis's planner (chapters 1 and 4).
//!
//! From a [`Snapshot`] of a running simulation, every candidate maneuver (brake, hold, hard
//! turn left or right at several steer angles, ...) is simulated under each of M parameter
//! samples, in parallel, over a fixed horizon. Per maneuver the runs are reduced to a band of
//! outcomes: where the robot stops, the band its path sweeps, and the probabilities of
//! rollover, chassis strike and collision with given obstacles. Section 4.4 shows why a band
//! and not a single path: parameter uncertainty and the terrain spread the outcomes, and a
//! planner that wants safety margins needs that spread.
//!
//! The terrain is built once and shared by all runs. Each run restores the snapshot into a
//! simulator built from its own parameter sample. The snapshot's state is kept as it is: the
//! suspension travel is measured from each sample's own static equilibrium, so a sample with a
//! softer spring starts with the same travel but a different spring force, and its suspension
//! settles onto its own equilibrium early in the horizon (the measured state is what a planner
//! knows; the parameters are what it does not).
//!
//! Every run is a pure function of its inputs and runs are reduced in input order, so the
//! result is bit-identical whatever the thread count.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::actuators::step_steer_command;
use crate::actuators::DriveCommand;
use crate::batch::TerrainSpec;
use crate::error::{check_finite, check_positive, Result, SimError};
use crate::maneuvers::{horizontal_velocity, ForwardStop, Integration, RunUp};
use crate::params::RobotParams;
use crate::terrain::{Surface, Terrain};
use crate::vehicle::{Effects, Simulator, Snapshot};

/// Default steer rise time of the turn candidates, s (the turning maneuver's default,
/// `TurningConfig::rise_time`).
pub(crate) const DEFAULT_RISE_TIME: f64 = 0.2;

fn default_rise_time() -> f64 {
    DEFAULT_RISE_TIME
}

/// One candidate maneuver, started at the snapshot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Candidate {
    /// Emergency stop: rear wheels locked (section 4.2.1), steering command held.
    Brake,
    /// Keep the drive and steering commands in force at the snapshot.
    Hold,
    /// Hard turn: the eq. 3.2 speed controller holds the snapshot's forward speed while the
    /// steering command moves from its snapshot value to `steer` along the cubic step of
    /// figure 4.3 and stays there (section 4.2.2's reactive "hard turn").
    Turn {
        /// Target steer angle of the virtual centre wheel, rad (positive: left).
        steer: f64,
        /// Rise time of the cubic step, s.
        #[serde(default = "default_rise_time")]
        rise_time: f64,
    },
    /// Brake (rear wheels locked) while steering to `steer` as in [`Candidate::Turn`].
    BrakeTurn {
        /// Target steer angle, rad.
        steer: f64,
        /// Rise time of the cubic step, s.
        #[serde(default = "default_rise_time")]
        rise_time: f64,
    },
}

impl Candidate {
    fn validate(&self) -> Result<()> {
        match self {
            Candidate::Brake | Candidate::Hold => Ok(()),
            Candidate::Turn { steer, rise_time } | Candidate::BrakeTurn { steer, rise_time } => {
                check_finite("steer", *steer)?;
                crate::error::check_non_negative("rise_time", *rise_time)
            }
        }
    }

    fn brakes(&self) -> bool {
        matches!(self, Candidate::Brake | Candidate::BrakeTurn { .. })
    }
}

/// A vertical cylinder the robot must not touch, in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CircleObstacle {
    /// Centre x, m.
    pub x: f64,
    /// Centre y, m.
    pub y: f64,
    /// Radius, m.
    pub radius: f64,
}

/// Everything a prediction needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PredictRequest {
    /// The state to predict from.
    pub snapshot: Snapshot,
    /// The terrain the snapshot was taken on.
    pub terrain: TerrainSpec,
    /// Switchable effects.
    #[serde(default)]
    pub effects: Effects,
    /// Candidate maneuvers (K).
    pub candidates: Vec<Candidate>,
    /// Parameter samples (M); each candidate is simulated once under each.
    pub samples: Vec<RobotParams>,
    /// Obstacles for the collision probabilities.
    #[serde(default)]
    pub obstacles: Vec<CircleObstacle>,
    /// Prediction horizon, s.
    pub horizon: f64,
    /// Interval between path points, s.
    #[serde(default = "default_path_interval")]
    pub path_interval: f64,
    /// Integrator step, s.
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// A braking run ends when the horizontal CG speed falls below this, m/s.
    #[serde(default = "default_stop_speed")]
    pub stop_speed: f64,
    /// Lower and upper quantiles of the bands (0.05 and 0.95 by default).
    #[serde(default = "default_quantiles")]
    pub quantiles: [f64; 2],
    /// Keep every run's outcome in the result (off by default).
    #[serde(default)]
    pub keep_runs: bool,
}

fn default_path_interval() -> f64 {
    0.05
}
fn default_dt() -> f64 {
    crate::vehicle::DEFAULT_DT
}
fn default_stop_speed() -> f64 {
    0.02
}
fn default_quantiles() -> [f64; 2] {
    [0.05, 0.95]
}

impl PredictRequest {
    fn validate(&self) -> Result<()> {
        if self.candidates.is_empty() {
            return Err(SimError::invalid(
                "candidates",
                0,
                "need at least one candidate",
            ));
        }
        if self.samples.is_empty() {
            return Err(SimError::invalid(
                "samples",
                0,
                "need at least one parameter sample",
            ));
        }
        for c in &self.candidates {
            c.validate()?;
        }
        for (i, p) in self.samples.iter().enumerate() {
            p.validate().map_err(|e| match e {
                SimError::InvalidValue {
                    field,
                    value,
                    reason,
                } => SimError::InvalidValue {
                    field: format!("samples[{i}].{field}"),
                    value,
                    reason,
                },
                other => other,
            })?;
        }
        for o in &self.obstacles {
            check_finite("obstacle.x", o.x)?;
            check_finite("obstacle.y", o.y)?;
            check_positive("obstacle.radius", o.radius)?;
        }
        self.validate_snapshot_state()?;
        check_positive("horizon", self.horizon)?;
        check_positive("path_interval", self.path_interval)?;
        check_positive("stop_speed", self.stop_speed)?;
        let [lo, hi] = self.quantiles;
        if !(0.0..=1.0).contains(&lo) || !(0.0..=1.0).contains(&hi) || lo > hi {
            return Err(SimError::invalid(
                "quantiles",
                format!("[{lo}, {hi}]"),
                "need 0 <= lo <= hi <= 1",
            ));
        }
        Ok(())
    }

    /// Times of the path points, s after the snapshot: 0, interval, ..., horizon.
    pub fn path_times(&self) -> Vec<f64> {
        let n = (self.horizon / self.path_interval + 1e-9).floor() as usize;
        (0..=n).map(|i| i as f64 * self.path_interval).collect()
    }
}

/// The outcome of one run (one candidate under one parameter sample).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunOutcome {
    /// CG x at the path times (held at its last value after the run ended), m.
    pub path_x: Vec<f64>,
    /// CG y at the path times, m.
    pub path_y: Vec<f64>,
    /// Where the run ended (the stop, the rollover, the divergence or the horizon), m.
    pub end: [f64; 2],
    /// Whether the robot stopped within the horizon: for [`Candidate::Brake`] its forward motion
    /// fell below `stop_speed` (as [`crate::maneuvers::braking`] ends a stop), for the others
    /// its horizontal speed did.
    pub stopped: bool,
    /// Time of the stop after the snapshot, s (NaN if it did not stop).
    pub stop_time: f64,
    /// Whether the body's up axis pointed below the horizon.
    pub rollover: bool,
    /// Whether the chassis struck the terrain.
    pub strike: bool,
    /// Whether the footprint touched each obstacle, in the request's order.
    pub collision: Vec<bool>,
    /// Whether the integration diverged (the run counts up to its last valid step).
    pub diverged: bool,
}

/// Per-time band of the paths of one candidate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PathBand {
    /// Mean x per path time, m.
    pub mean_x: Vec<f64>,
    /// Mean y per path time, m.
    pub mean_y: Vec<f64>,
    /// Lower quantile of x per path time, m.
    pub lo_x: Vec<f64>,
    /// Upper quantile of x, m.
    pub hi_x: Vec<f64>,
    /// Lower quantile of y, m.
    pub lo_y: Vec<f64>,
    /// Upper quantile of y, m.
    pub hi_y: Vec<f64>,
    /// Upper quantile of the distance from the mean point per path time (the tube radius), m.
    pub radius: Vec<f64>,
}

/// The band of outcomes of one candidate over the M samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CandidateBand {
    /// The candidate.
    pub candidate: Candidate,
    /// Runs (M).
    pub runs: usize,
    /// Mean end point, m.
    pub end_mean: [f64; 2],
    /// Covariance of the end point, m².
    pub end_cov: [[f64; 2]; 2],
    /// Lower and upper quantiles of the end point's x, m.
    pub end_x_band: [f64; 2],
    /// Lower and upper quantiles of the end point's y, m.
    pub end_y_band: [f64; 2],
    /// Distance from the snapshot position to the end point: lower quantile, median, upper
    /// quantile, m (the stopping distance band of a braking candidate).
    pub travel_band: [f64; 3],
    /// Fraction of runs that stopped within the horizon.
    pub p_stopped: f64,
    /// Fraction of runs that rolled over.
    pub p_rollover: f64,
    /// Fraction of runs with a chassis strike.
    pub p_strike: f64,
    /// Fraction of runs touching each obstacle.
    pub p_collision: Vec<f64>,
    /// Fraction of runs that diverged.
    pub p_diverged: f64,
    /// Path band.
    pub path: PathBand,
}

/// The prediction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Prediction {
    /// Path times after the snapshot, s.
    pub path_t: Vec<f64>,
    /// One band per candidate, in the request's order.
    pub bands: Vec<CandidateBand>,
    /// Every run, candidate-major (`runs[k * M + m]`), if `keep_runs`.
    pub runs: Vec<RunOutcome>,
    /// Integrator steps taken over all runs.
    pub steps: u64,
}

/// Whether the robot's rectangular footprint (half length `hl` along the heading, half width
/// `hw`), centred at `c` with heading `yaw`, touches the circle.
pub(crate) fn footprint_touches(
    c: [f64; 2],
    yaw: f64,
    hl: f64,
    hw: f64,
    o: &CircleObstacle,
) -> bool {
    let (s, co) = yaw.sin_cos();
    let (dx, dy) = (o.x - c[0], o.y - c[1]);
    // Obstacle centre in the footprint's axes, then the nearest point of the rectangle.
    let u = co * dx + s * dy;
    let v = -s * dx + co * dy;
    let nu = u.clamp(-hl, hl);
    let nv = v.clamp(-hw, hw);
    (u - nu).hypot(v - nv) <= o.radius
}

/// Runs one candidate under one parameter sample: its outcome, the steps taken, and its
/// divergence if it diverged.
fn run_one(
    req: &PredictRequest,
    terrain: &Arc<Terrain>,
    cand: &Candidate,
    params: &RobotParams,
    times: &[f64],
) -> Result<(RunOutcome, u64, Option<SimError>)> {
    let mut sim = Simulator::new(params, req.effects, Arc::clone(terrain), req.dt)?;
    sim.restore(&req.snapshot)?;
    let snap = &req.snapshot;
    let c0 = snap.steer_command;
    let v0 = sim.forward_speed();
    let (drive, target) = match *cand {
        Candidate::Brake => (DriveCommand::LockRear, None),
        Candidate::Hold => (snap.drive, None),
        Candidate::Turn { steer, rise_time } => (
            DriveCommand::SpeedControl { v_des: v0.max(0.0) },
            Some((steer, rise_time)),
        ),
        Candidate::BrakeTurn { steer, rise_time } => {
            (DriveCommand::LockRear, Some((steer, rise_time)))
        }
    };
    sim.set_drive(drive)?;
    let half_length = params.chassis.half_length;
    let half_width = 0.5 * (params.geometry.track + params.wheel.width);
    let steps = (req.horizon / req.dt).round() as u64;
    let stride = req.path_interval / req.dt;
    let mut out = RunOutcome {
        path_x: Vec::with_capacity(times.len()),
        path_y: Vec::with_capacity(times.len()),
        end: [0.0; 2],
        stopped: false,
        stop_time: f64::NAN,
        rollover: false,
        strike: false,
        collision: vec![false; req.obstacles.len()],
        diverged: false,
    };
    let check_collisions = |sim: &Simulator<Terrain>, hits: &mut [bool]| {
        if hits.is_empty() {
            return;
        }
        let p = sim.state().position();
        let yaw = sim.euler_angles().2;
        for (hit, o) in hits.iter_mut().zip(&req.obstacles) {
            *hit |= footprint_touches([p[0], p[1]], yaw, half_length, half_width, o);
        }
    };
    // The straight stop ends as `maneuvers::braking` ends it; the other candidates when the
    // robot is at rest.
    let forward_stop = matches!(cand, Candidate::Brake).then(|| ForwardStop::at(&sim));
    let mut taken = 0u64;
    let mut divergence = None;
    let mut next = 0usize;
    for k in 0..=steps {
        while next < times.len() && k as f64 + 1e-9 >= next as f64 * stride {
            let p = sim.state().position();
            out.path_x.push(p[0]);
            out.path_y.push(p[1]);
            next += 1;
        }
        check_collisions(&sim, &mut out.collision);
        if k == steps {
            break;
        }
        if let Some((steer, rise)) = target {
            let t = k as f64 * req.dt;
            let cmd = c0 + step_steer_command(t, steer - c0, 0.0, rise, req.horizon + 1.0);
            sim.set_steer(cmd)?;
        }
        match sim.step() {
            Ok(o) => out.strike |= o.chassis_force > 0.0,
            Err(e @ SimError::Diverged { .. }) => {
                out.diverged = true;
                divergence = Some(e);
                break;
            }
            Err(e) => return Err(e),
        }
        taken += 1;
        if (sim.orientation() * Vector3::z()).z < 0.0 {
            out.rollover = true;
            break;
        }
        if !out.stopped {
            let stopped = match forward_stop {
                Some(f) => f.reached(&sim, req.stop_speed),
                None => horizontal_velocity(&sim).norm() < req.stop_speed,
            };
            if stopped {
                out.stopped = true;
                out.stop_time = (k + 1) as f64 * req.dt;
                // A braked robot at rest stays there: nothing more to simulate.
                if cand.brakes() {
                    break;
                }
            }
        }
    }
    let p = sim.state().position();
    out.end = [p[0], p[1]];
    check_collisions(&sim, &mut out.collision);
    while out.path_x.len() < times.len() {
        out.path_x.push(p[0]);
        out.path_y.push(p[1]);
    }
    Ok((out, taken, divergence))
}

/// Linear-interpolation quantile of sorted data (numpy's default "linear" method).
pub(crate) fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        1 => sorted[0],
        n => {
            let h = (n - 1) as f64 * q.clamp(0.0, 1.0);
            let lo = h.floor() as usize;
            let hi = (lo + 1).min(n - 1);
            sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
        }
    }
}

fn sorted(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn fraction(runs: &[RunOutcome], f: impl Fn(&RunOutcome) -> bool) -> f64 {
    runs.iter().filter(|r| f(r)).count() as f64 / runs.len() as f64
}

fn band(
    cand: Candidate,
    runs: &[RunOutcome],
    start: [f64; 2],
    q: [f64; 2],
    n_obs: usize,
) -> CandidateBand {
    let n = runs.len();
    let ex: Vec<f64> = runs.iter().map(|r| r.end[0]).collect();
    let ey: Vec<f64> = runs.iter().map(|r| r.end[1]).collect();
    let (mx, my) = (mean(&ex), mean(&ey));
    let denom = if n > 1 { (n - 1) as f64 } else { 1.0 };
    let mut cov = [[0.0; 2]; 2];
    for (x, y) in ex.iter().zip(&ey) {
        let (dx, dy) = (x - mx, y - my);
        cov[0][0] += dx * dx / denom;
        cov[0][1] += dx * dy / denom;
        cov[1][1] += dy * dy / denom;
    }
    cov[1][0] = cov[0][1];
    let travel = sorted(
        runs.iter()
            .map(|r| (r.end[0] - start[0]).hypot(r.end[1] - start[1]))
            .collect(),
    );
    let (sx, sy) = (sorted(ex), sorted(ey));
    let points = runs.first().map_or(0, |r| r.path_x.len());
    let mut path = PathBand {
        mean_x: Vec::with_capacity(points),
        mean_y: Vec::with_capacity(points),
        lo_x: Vec::with_capacity(points),
        hi_x: Vec::with_capacity(points),
        lo_y: Vec::with_capacity(points),
        hi_y: Vec::with_capacity(points),
        radius: Vec::with_capacity(points),
    };
    for i in 0..points {
        let xs: Vec<f64> = runs.iter().map(|r| r.path_x[i]).collect();
        let ys: Vec<f64> = runs.iter().map(|r| r.path_y[i]).collect();
        let (cx, cy) = (mean(&xs), mean(&ys));
        let dist = sorted(
            xs.iter()
                .zip(&ys)
                .map(|(x, y)| (x - cx).hypot(y - cy))
                .collect(),
        );
        let (xs, ys) = (sorted(xs), sorted(ys));
        path.mean_x.push(cx);
        path.mean_y.push(cy);
        path.lo_x.push(quantile_sorted(&xs, q[0]));
        path.hi_x.push(quantile_sorted(&xs, q[1]));
        path.lo_y.push(quantile_sorted(&ys, q[0]));
        path.hi_y.push(quantile_sorted(&ys, q[1]));
        path.radius.push(quantile_sorted(&dist, q[1]));
    }
    CandidateBand {
        candidate: cand,
        runs: n,
        end_mean: [mx, my],
        end_cov: cov,
        end_x_band: [quantile_sorted(&sx, q[0]), quantile_sorted(&sx, q[1])],
        end_y_band: [quantile_sorted(&sy, q[0]), quantile_sorted(&sy, q[1])],
        travel_band: [
            quantile_sorted(&travel, q[0]),
            quantile_sorted(&travel, 0.5),
            quantile_sorted(&travel, q[1]),
        ],
        p_stopped: fraction(runs, |r| r.stopped),
        p_rollover: fraction(runs, |r| r.rollover),
        p_strike: fraction(runs, |r| r.strike),
        p_collision: (0..n_obs)
            .map(|j| fraction(runs, |r| r.collision[j]))
            .collect(),
        p_diverged: fraction(runs, |r| r.diverged),
        path,
    }
}

impl PredictRequest {
    /// The snapshot's orientation is a unit quaternion (a zero or garbled one would make every
    /// run diverge and the bands a table of zeros).
    fn validate_snapshot_state(&self) -> Result<()> {
        let q = self.snapshot.state.quaternion();
        let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(norm.is_finite() && (norm - 1.0).abs() <= MAX_QUATERNION_NORM_ERROR) {
            return Err(SimError::invalid(
                "snapshot.state quaternion",
                format!("{q:?} (norm {norm})"),
                "must be a unit quaternion",
            ));
        }
        Ok(())
    }

    /// The snapshot's CG is not buried: at most [`MAX_START_DEPTH`] below the surface under it.
    fn validate_snapshot_on(&self, terrain: &Terrain) -> Result<()> {
        let p = self.snapshot.state.position();
        let ground = terrain.height(p[0], p[1]);
        if !p[2].is_finite() || p[2] < ground - MAX_START_DEPTH {
            return Err(SimError::invalid(
                "snapshot.state position",
                format!("[{}, {}, {}]", p[0], p[1], p[2]),
                format!(
                    "the CG is {:.3} m below the terrain surface (z = {ground:.3} m) under it",
                    ground - p[2]
                ),
            ));
        }
        Ok(())
    }
}

/// A snapshot's quaternion within this of unit norm is accepted (rounded text is fine).
const MAX_QUATERNION_NORM_ERROR: f64 = 1e-3;
/// Largest depth of the snapshot's CG below the terrain surface under it, m: no state the robot
/// reaches has its CG below the ground (the margin is for a tilted body over a steep slope).
const MAX_START_DEPTH: f64 = 0.05;

/// Simulates every candidate under every parameter sample over `threads` workers (None: all
/// cores) and reduces the runs to one band per candidate. A prediction in which every run
/// diverged is an error (`SimError::Diverged`, naming the first run's divergence), not bands
/// of zeros.
pub fn predict(req: &PredictRequest, threads: Option<usize>) -> Result<Prediction> {
    let never = AtomicBool::new(false);
    Ok(predict_cancellable(req, threads, &never)?.expect("never cancelled"))
}

/// [`predict`] that checks `cancel` before each run: once it is set, the runs not yet started
/// are not run and the call returns `Ok(None)` as soon as the running ones end.
pub fn predict_cancellable(
    req: &PredictRequest,
    threads: Option<usize>,
    cancel: &AtomicBool,
) -> Result<Option<Prediction>> {
    req.validate()?;
    let terrain = Arc::new(req.terrain.build()?);
    req.validate_snapshot_on(&terrain)?;
    let times = req.path_times();
    let m = req.samples.len();
    let jobs: Vec<(usize, usize)> = (0..req.candidates.len())
        .flat_map(|k| (0..m).map(move |s| (k, s)))
        .collect();
    let run = || {
        jobs.par_iter()
            .map(|&(k, s)| {
                if cancel.load(Ordering::Relaxed) {
                    return Ok(None);
                }
                run_one(req, &terrain, &req.candidates[k], &req.samples[s], &times).map(Some)
            })
            .collect::<Result<Option<Vec<_>>>>()
    };
    let results = match threads {
        None => run()?,
        Some(0) => return Err(SimError::invalid("threads", 0, "must be >= 1")),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| SimError::invalid("threads", n, e.to_string()))?
            .install(run)?,
    };
    let Some(results) = results else {
        return Ok(None);
    };
    let steps = results.iter().map(|(_, s, _)| s).sum();
    if let Some((_, _, Some(first))) = results.first() {
        if results.iter().all(|(r, _, _)| r.diverged) {
            let SimError::Diverged { step, time, cause } = first else {
                unreachable!("run_one keeps only divergences")
            };
            return Err(SimError::Diverged {
                step: *step,
                time: *time,
                cause: format!(
                    "every one of the {} runs diverged; the first: {cause}",
                    results.len()
                ),
            });
        }
    }
    let runs: Vec<RunOutcome> = results.into_iter().map(|(r, _, _)| r).collect();
    let p = req.snapshot.state.position();
    let start = [p[0], p[1]];
    let bands = req
        .candidates
        .iter()
        .enumerate()
        .map(|(k, c)| {
            band(
                *c,
                &runs[k * m..(k + 1) * m],
                start,
                req.quantiles,
                req.obstacles.len(),
            )
        })
        .collect();
    Ok(Some(Prediction {
        path_t: times,
        bands,
        runs: if req.keep_runs { runs } else { Vec::new() },
        steps,
    }))
}

/// A snapshot of a robot placed at (x, y) with heading `yaw` and driven for `time` seconds under
/// the eq. 3.2 speed controller at `speed` with steering command `steer`: a running simulation
/// to predict from, for examples, tests and the command line.
#[allow(clippy::too_many_arguments)]
pub fn run_up_snapshot(
    params: &RobotParams,
    effects: Effects,
    terrain: &TerrainSpec,
    start: [f64; 3],
    speed: f64,
    steer: f64,
    time: f64,
    dt: f64,
) -> Result<Snapshot> {
    crate::error::check_non_negative("speed", speed)?;
    crate::error::check_non_negative("time", time)?;
    check_finite("steer", steer)?;
    let run_up = RunUp {
        start,
        speed,
        steer,
        time,
    };
    let terrain = Arc::new(terrain.build()?);
    let sim = run_up.simulate(params, effects, terrain, Integration::at(dt), |_| {})?;
    Ok(sim.snapshot())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closed_form::BrakingCase;
    use crate::maneuvers::{braking, BrakingConfig};

    fn request(
        candidates: Vec<Candidate>,
        samples: Vec<RobotParams>,
        horizon: f64,
    ) -> PredictRequest {
        let p = RobotParams::default();
        let snapshot = run_up_snapshot(
            &p,
            Effects::default(),
            &TerrainSpec::Flat,
            [0.0, 0.0, 0.0],
            3.0,
            0.0,
            0.3,
            crate::vehicle::DEFAULT_DT,
        )
        .unwrap();
        PredictRequest {
            snapshot,
            terrain: TerrainSpec::Flat,
            effects: Effects::default(),
            candidates,
            samples,
            obstacles: vec![],
            horizon,
            path_interval: 0.05,
            dt: crate::vehicle::DEFAULT_DT,
            stop_speed: 0.01,
            quantiles: [0.05, 0.95],
            keep_runs: true,
        }
    }

    #[test]
    fn footprint_circle_geometry() {
        let o = CircleObstacle {
            x: 1.0,
            y: 0.0,
            radius: 0.1,
        };
        // Rectangle 0.3 x 0.2 at the origin: its front edge is at 0.15, circle's edge at 0.9.
        assert!(!footprint_touches([0.0, 0.0], 0.0, 0.15, 0.1, &o));
        assert!(footprint_touches([0.76, 0.0], 0.0, 0.15, 0.1, &o));
        // Turned 90 degrees the footprint reaches 0.1 along x: it touches from x = 0.8 on.
        assert!(!footprint_touches(
            [0.79, 0.0],
            std::f64::consts::FRAC_PI_2,
            0.15,
            0.1,
            &o
        ));
        assert!(footprint_touches(
            [0.81, 0.0],
            std::f64::consts::FRAC_PI_2,
            0.15,
            0.1,
            &o
        ));
        // Corner case: nearest point is the corner (0.15, 0.1) at distance 0.0707 from (0.2, 0.15).
        let c = CircleObstacle {
            x: 0.2,
            y: 0.15,
            radius: 0.07,
        };
        assert!(!footprint_touches([0.0, 0.0], 0.0, 0.15, 0.1, &c));
        let c = CircleObstacle { radius: 0.071, ..c };
        assert!(footprint_touches([0.0, 0.0], 0.0, 0.15, 0.1, &c));
    }

    #[test]
    fn quantiles_match_linear_interpolation() {
        let v = [1.0, 2.0, 4.0, 8.0];
        assert_eq!(quantile_sorted(&v, 0.0), 1.0);
        assert_eq!(quantile_sorted(&v, 1.0), 8.0);
        // h = 3 * 0.5 = 1.5 -> halfway between 2 and 4.
        assert_eq!(quantile_sorted(&v, 0.5), 3.0);
        assert!((quantile_sorted(&v, 0.9) - (4.0 + 0.7 * 4.0)).abs() < 1e-12);
    }

    #[test]
    fn braking_band_matches_the_braking_maneuver() {
        // The same robot, snapshot taken after the braking maneuver's settle phase: the
        // predicted stop must agree with `maneuvers::braking` run the same way.
        let p = RobotParams::default();
        let req = request(vec![Candidate::Brake], vec![p.clone()], 4.0);
        let pred = predict(&req, Some(1)).unwrap();
        let cfg = BrakingConfig {
            speed: 3.0,
            settle_time: 0.3,
            stop_speed: 0.01,
            ..Default::default()
        };
        let direct = braking(&p, Effects::default(), Arc::new(Terrain::flat()), &cfg).unwrap();
        let b = &pred.bands[0];
        assert!(pred.runs[0].stopped);
        assert!(
            (b.travel_band[1] - direct.stopping_distance).abs() < 1e-9,
            "{b:?} {direct:?}"
        );
        // And the rigid-car closed form is within a few per cent (soft springs here).
        let mu = crate::validation::realised_sliding_friction(&p, 3.0).unwrap();
        let closed = BrakingCase::from_params(&p, mu, 3.0)
            .stopping_distance()
            .unwrap();
        assert!(
            (b.travel_band[1] / closed - 1.0).abs() < 0.08,
            "{} vs {closed}",
            b.travel_band[1]
        );
        assert_eq!(b.p_stopped, 1.0);
        assert_eq!(b.p_rollover, 0.0);
    }

    #[test]
    fn friction_spread_orders_the_stops_and_widens_the_band() {
        let base = RobotParams::default();
        let samples: Vec<RobotParams> = [0.6, 0.8, 1.0, 1.2]
            .iter()
            .map(|&mu| {
                let mut p = base.clone();
                p.tire.friction = mu;
                p
            })
            .collect();
        let req = request(vec![Candidate::Brake, Candidate::Hold], samples, 2.0);
        let pred = predict(&req, None).unwrap();
        let d: Vec<f64> = pred.runs[..4]
            .iter()
            .map(|r| r.end[0] - req.snapshot.state.0[0])
            .collect();
        // Stopping distance falls with friction, about as 1/mu.
        assert!(d.windows(2).all(|w| w[0] > w[1]), "{d:?}");
        assert!((d[0] / d[3] - 2.0).abs() < 0.3, "{d:?}");
        let brake = &pred.bands[0];
        assert!(brake.travel_band[0] < brake.travel_band[2]);
        assert!(brake.travel_band[0] >= d[3] - 1e-9 && brake.travel_band[2] <= d[0] + 1e-9);
        // Holding speed on flat ground: the same path whatever the friction (no slip to speak
        // of), 3 m/s for 2 s.
        let hold = &pred.bands[1];
        assert_eq!(hold.p_stopped, 0.0);
        let travel = hold.travel_band[1];
        assert!((travel - 6.0).abs() < 0.15, "{travel}");
        assert!(
            hold.path.radius.last().unwrap() < &0.05,
            "{:?}",
            hold.path.radius
        );
    }

    #[test]
    fn turns_go_their_way_and_collisions_are_counted() {
        let p = RobotParams::default();
        let cands = vec![
            Candidate::Turn {
                steer: 0.2,
                rise_time: 0.2,
            },
            Candidate::Turn {
                steer: -0.2,
                rise_time: 0.2,
            },
            Candidate::Hold,
        ];
        let mut req = request(cands, vec![p], 1.5);
        let s = req.snapshot.state.position();
        // An obstacle 2 m straight ahead: holding hits it, turning away at 0.2 rad misses it.
        req.obstacles = vec![CircleObstacle {
            x: s[0] + 2.0,
            y: s[1],
            radius: 0.2,
        }];
        let pred = predict(&req, Some(2)).unwrap();
        let [left, right, hold] = [&pred.bands[0], &pred.bands[1], &pred.bands[2]];
        assert!(left.end_mean[1] > 0.5, "{:?}", left.end_mean);
        assert!(right.end_mean[1] < -0.5, "{:?}", right.end_mean);
        // Mirror symmetry of the robot (centred CG; inertia products break it only slightly).
        assert!((left.end_mean[1] + right.end_mean[1]).abs() < 0.05 * left.end_mean[1]);
        assert_eq!(hold.p_collision, vec![1.0]);
        assert_eq!(left.p_collision, vec![0.0]);
        assert_eq!(pred.path_t.len(), 31);
        assert_eq!(left.path.mean_x.len(), 31);
    }

    #[test]
    fn thread_count_does_not_change_bits() {
        let mut samples = Vec::new();
        for i in 0..6 {
            let mut p = RobotParams::default();
            p.body.mass *= 1.0 + 0.05 * (i as f64 - 2.5);
            p.tire.friction = 0.7 + 0.05 * i as f64;
            samples.push(p);
        }
        let mut req = request(
            vec![
                Candidate::BrakeTurn {
                    steer: 0.3,
                    rise_time: 0.1,
                },
                Candidate::Turn {
                    steer: 0.4,
                    rise_time: 0.1,
                },
            ],
            samples,
            1.0,
        );
        req.terrain = TerrainSpec::Midpoint {
            iterations: 6,
            fractal_dimension: 2.3,
            size: 8.0,
            amplitude: 0.05,
            seed: 3,
            origin: [-1.0, -4.0],
        };
        req.snapshot = run_up_snapshot(
            &RobotParams::default(),
            Effects::default(),
            &req.terrain,
            [0.0, 0.0, 0.0],
            3.0,
            0.0,
            0.2,
            crate::vehicle::DEFAULT_DT,
        )
        .unwrap();
        let a = predict(&req, Some(1)).unwrap();
        let b = predict(&req, Some(2)).unwrap();
        let bits = |p: &Prediction| serde_json::to_string(p).unwrap();
        assert_eq!(bits(&a), bits(&b));
    }

    #[test]
    fn bad_requests_name_the_field() {
        let mut req = request(vec![], vec![RobotParams::default()], 1.0);
        assert!(predict(&req, None)
            .unwrap_err()
            .to_string()
            .contains("candidates"));
        req.candidates = vec![Candidate::Brake];
        req.horizon = -1.0;
        assert!(predict(&req, None)
            .unwrap_err()
            .to_string()
            .contains("horizon"));
        req.horizon = 1.0;
        req.samples[0].body.mass = -2.0;
        let e = predict(&req, None).unwrap_err().to_string();
        assert!(e.contains("samples[0].body.mass"), "{e}");
    }

    /// A zero quaternion or a body 5 m underground used to give bands of zeros with every run
    /// diverged (and `rough-terrain predict` exit status 0).
    #[test]
    fn bad_snapshots_and_all_diverged_predictions_are_errors() {
        let good = request(vec![Candidate::Brake], vec![RobotParams::default()], 0.2);
        let mut req = good.clone();
        req.snapshot.state.0[3..7].fill(0.0);
        let e = predict(&req, Some(1)).unwrap_err();
        assert!(matches!(e, SimError::InvalidValue { .. }), "{e}");
        assert!(e.to_string().contains("snapshot.state quaternion"), "{e}");
        let mut req = good.clone();
        req.snapshot.state.0[2] -= 5.0;
        let e = predict(&req, Some(1)).unwrap_err().to_string();
        assert!(e.contains("snapshot.state position"), "{e}");
        assert!(e.contains("below the terrain surface"), "{e}");
        // Every run diverges: a tire 10^5 times too stiff.
        let mut stiff = RobotParams::default();
        stiff.set("tire.stiffness", serde_json::json!(1e8)).unwrap();
        let mut req = good.clone();
        req.samples = vec![stiff.clone(), stiff.clone()];
        req.candidates = vec![Candidate::Brake, Candidate::Hold];
        let e = predict(&req, Some(1)).unwrap_err();
        assert!(matches!(e, SimError::Diverged { .. }), "{e}");
        assert!(
            e.to_string().contains("every one of the 4 runs diverged"),
            "{e}"
        );
        // One run that does not diverge keeps the prediction, with its divergence fraction.
        req.samples[1] = RobotParams::default();
        let p = predict(&req, Some(1)).unwrap();
        assert!(p.bands.iter().all(|b| b.p_diverged == 0.5));
        predict(&good, Some(1)).unwrap();
    }
}
