//! Obstacle traversal (thesis sections 3.2.2-3.5): the robot starts from rest on flat ground,
//! accelerates to the approach speed, and crosses an impulse bump, a ramp or a ditch while the
//! accelerometer of Tables A.6-A.7 logs at 200 Hz. Traces are aligned so that the first
//! obstacle contact is at 0.5 s, as in figures 3.10-3.16.

use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::actuators::DriveCommand;
use crate::error::{check_positive, Result};
use crate::maneuvers::history::History;
use crate::params::{ObstacleParams, RobotParams};
use crate::sensors::{Accelerometer, AccelerometerConfig};
use crate::terrain::{Obstacle, Terrain};
use crate::vehicle::state::{FL, FR, RL};
use crate::vehicle::{ContactUpdate, Effects, Integrator, Simulator};

/// Which validation obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleKind {
    /// The impulse bump of section 3.5.2.
    Bump,
    /// The ramp of section 3.5.3.
    Ramp,
    /// The negative obstacle of section 3.5.1.
    Ditch,
}

/// How the rear axle is driven during the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DriveMode {
    /// The saturated proportional speed controller of eq. 3.2 (the thesis's simulations).
    SpeedControl,
    /// A fixed throttle whose free-running speed is the approach speed (the experiments'
    /// "set position of the control trigger", section 3.3).
    ConstantThrottle,
}

/// Why a traverse failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureCause {
    /// The chassis struck the terrain (section 3.5.1: "collide with the far edge").
    ChassisStrike,
    /// The body's up axis pointed below the horizon.
    Rollover,
    /// The robot did not clear the obstacle in time.
    Stuck,
}

/// Settings of one traverse.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TraverseConfig {
    /// Approach speed, m/s.
    pub speed: f64,
    /// Drive mode.
    pub drive: DriveMode,
    /// Obstacle leading edge, m along x; the robot starts from rest far enough before it to
    /// reach the approach speed (see [`TraverseConfig::run_up`]).
    pub obstacle_x: f64,
    /// Time the robot has, after first contact, to clear the obstacle, s.
    pub clear_time: f64,
    /// Trace window before first contact, s (0.5 s in figures 3.10-3.16).
    pub window_before: f64,
    /// Trace window after first contact, s.
    pub window_after: f64,
    /// Accelerometer chain stages.
    pub sensor_filter: bool,
    /// Sensor noise on.
    pub sensor_noise: bool,
    /// ±4 g saturation on.
    pub sensor_saturation: bool,
    /// 12-bit quantisation on.
    pub sensor_quantisation: bool,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Integrator step, s. Default [`TRAVERSE_DT`].
    pub dt: f64,
    /// Integration scheme: the midpoint rule (`tests/convergence.rs` justifies it at `dt`; the
    /// default scheme's two-step form carries a derivative across the impact's kink, and the
    /// bump's peak moves by 0.55 % on halving its step against 0.11 %).
    pub integrator: Integrator,
    /// How often the wheel contacts are searched within a step.
    pub contact_update: ContactUpdate,
    /// Record ideal channels every this many steps (0: none).
    pub record_every: usize,
}

/// Integrator step of the obstacle runs, s. The wheels strike sharp edges (rigid corners, in
/// the lumped model): the filtered peak acceleration at the bump (2.9 m/s) is 53.2 m/s² at
/// 2 ms, 55.6 at 1 ms, 59.1 at 0.5 ms, 59.8 at 0.25 ms and 59.7 at 0.125 ms (the convergence
/// study, `tests/convergence.rs`, checks the last halving: 0.11 %), so 0.25 ms is the step it
/// justifies.
/// Braking and turning on fractal terrain converge at the default 2 ms.
pub const TRAVERSE_DT: f64 = 2.5e-4;

impl Default for TraverseConfig {
    fn default() -> Self {
        Self {
            speed: 2.9,
            drive: DriveMode::SpeedControl,
            obstacle_x: 0.0,
            clear_time: 3.0,
            window_before: 0.5,
            window_after: 1.5,
            sensor_filter: true,
            sensor_noise: true,
            sensor_saturation: true,
            sensor_quantisation: true,
            seed: 0,
            dt: TRAVERSE_DT,
            integrator: Integrator::Midpoint,
            contact_update: ContactUpdate::default(),
            record_every: 0,
        }
    }
}

impl TraverseConfig {
    /// Run-up from rest, m: 1 m plus the distance to reach the speed at 1.5 m/s², generous
    /// for the traction- and motor-limited acceleration of the robot.
    pub fn run_up(&self) -> f64 {
        1.0 + self.speed * self.speed / 3.0
    }
}

/// Outcome of one traverse.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TraverseResult {
    /// Whether the robot cleared the obstacle.
    pub success: bool,
    /// The first failure seen, if any.
    pub failure: Option<FailureCause>,
    /// Forward speed at first contact, m/s.
    pub contact_speed: f64,
    /// Simulated time of first contact from the start of the run, s.
    pub contact_time: f64,
    /// Sample times of the accelerometer trace, aligned so that first contact is at
    /// `window_before` (0.5 s), s.
    pub accel_t: Vec<f64>,
    /// Longitudinal (body x) specific force as logged, m/s².
    pub accel_x: Vec<f64>,
    /// Vertical (body z) specific force as logged, m/s².
    pub accel_z: Vec<f64>,
    /// Ideal channels (empty unless `record_every > 0`), time aligned like `accel_t`.
    pub history: History,
}

/// The terrain of a validation run: flat ground with one obstacle at `x`.
pub fn obstacle_terrain(kind: ObstacleKind, x: f64, obstacles: &ObstacleParams) -> Result<Terrain> {
    let o = match kind {
        ObstacleKind::Bump => Obstacle::from_bump_params(x, &obstacles.bump)?,
        ObstacleKind::Ramp => Obstacle::from_ramp_params(x, &obstacles.ramp)?,
        ObstacleKind::Ditch => Obstacle::from_ditch_params(x, &obstacles.ditch)?,
    };
    Ok(Terrain::flat().with_obstacle(o))
}

/// Runs one traverse of `terrain`, whose first obstacle starts at `cfg.obstacle_x`.
pub fn traverse(
    params: &RobotParams,
    effects: Effects,
    terrain: Arc<Terrain>,
    cfg: &TraverseConfig,
) -> Result<TraverseResult> {
    check_positive("speed", cfg.speed)?;
    check_positive("clear_time", cfg.clear_time)?;
    crate::error::check_non_negative("window_before", cfg.window_before)?;
    crate::error::check_non_negative("window_after", cfg.window_after)?;
    let x_end = terrain
        .obstacles()
        .iter()
        .map(Obstacle::x_end)
        .fold(cfg.obstacle_x, f64::max);
    let mut sim = Simulator::new(params, effects, terrain, cfg.dt)?;
    sim.set_integrator(cfg.integrator);
    sim.set_contact_update(cfg.contact_update);
    let start = cfg.obstacle_x - cfg.run_up() - sim.model().attach[FL].x;
    sim.place(start, 0.0, 0.0, 0.0)?;
    let drive = match cfg.drive {
        DriveMode::SpeedControl => DriveCommand::SpeedControl { v_des: cfg.speed },
        DriveMode::ConstantThrottle => {
            let d = &params.drive;
            DriveCommand::Throttle((cfg.speed / (d.no_load_speed * params.wheel.radius)).min(1.0))
        }
    };
    sim.set_drive(drive)?;
    let sensor_cfg = AccelerometerConfig {
        filter: cfg.sensor_filter,
        noise: cfg.sensor_noise,
        saturation: cfg.sensor_saturation,
        quantisation: cfg.sensor_quantisation,
    };
    let mut sensor = Accelerometer::new(&params.accelerometer, cfg.dt, sensor_cfg)?;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    // The robot starts at rest: the sensor's filters start in that steady state.
    sensor.reset([0.0, 0.0, crate::params::GRAVITY]);
    let mut samples: Vec<(f64, [f64; 3])> = Vec::new();
    let mut history = History::default();
    let mut contact: Option<(f64, f64)> = None;
    let mut failure = None;
    let mut success = false;
    let mut slow_since: Option<f64> = None;
    // Reaching the approach speed takes at most a few seconds (see `run_up`).
    let approach_limit = 4.0 + 2.0 * cfg.speed;
    let rear_x = sim.model().attach[RL].x;
    loop {
        if cfg.record_every > 0 && sim.steps() % cfg.record_every as u64 == 0 {
            history.record(&sim);
        }
        sim.step()?;
        let out = *sim.outputs();
        if let Some(s) = sensor.step(out.specific_force, &mut rng) {
            samples.push((s.time, s.specific_force));
        }
        let t = sim.time();
        if contact.is_none() {
            let touching = [FL, FR].iter().any(|&i| {
                out.normal_force[i] > 0.0 && out.contact_point[i][0] >= cfg.obstacle_x - 1e-9
            });
            if touching {
                contact = Some((t, sim.forward_speed()));
            } else if t > approach_limit {
                failure = Some(FailureCause::Stuck);
                break;
            }
            continue;
        }
        let (t_contact, _) = contact.expect("set above");
        let q = sim.orientation();
        if (q * nalgebra::Vector3::z()).z < 0.0 {
            failure = Some(FailureCause::Rollover);
            break;
        }
        if out.chassis_force > 0.0 && failure.is_none() {
            failure = Some(FailureCause::ChassisStrike);
        }
        let p = sim.state().position();
        let rear_axle_x = p[0] + (q * nalgebra::Vector3::new(rear_x, 0.0, 0.0)).x;
        if rear_axle_x > x_end + 0.05 && !success {
            success = failure.is_none();
        }
        slow_since = if sim.forward_speed() < 0.05 {
            slow_since.or(Some(t))
        } else {
            None
        };
        let stuck = slow_since.is_some_and(|t0| t - t0 > 1.0);
        let window_done = t >= t_contact + cfg.window_after;
        if (rear_axle_x > x_end + 0.05 && window_done) || stuck || t > t_contact + cfg.clear_time {
            if !success && failure.is_none() {
                failure = Some(FailureCause::Stuck);
            }
            break;
        }
    }
    // Cleared, and nothing went wrong before the run ended.
    let success = success && failure.is_none();
    let (t_contact, v_contact) = contact.unwrap_or((f64::NAN, 0.0));
    let t_shift = t_contact - cfg.window_before;
    let (mut accel_t, mut accel_x, mut accel_z) = (Vec::new(), Vec::new(), Vec::new());
    if contact.is_some() {
        for (t, f) in &samples {
            let ta = t - t_shift;
            if ta >= 0.0 && ta <= cfg.window_before + cfg.window_after + 1e-9 {
                accel_t.push(ta);
                accel_x.push(f[0]);
                accel_z.push(f[2]);
            }
        }
        if let Some(col) = history.columns.first_mut() {
            col.iter_mut().for_each(|v| *v -= t_shift);
        }
    }
    Ok(TraverseResult {
        success,
        failure,
        contact_speed: v_contact,
        contact_time: if contact.is_some() { t_contact } else { -1.0 },
        accel_t,
        accel_x,
        accel_z,
        history,
    })
}
