//! A field trial as a real robot's log records it, for holding logs against the simulation
//! (the sim-to-real diagnosis): the robot is placed at the approach speed a lead time before
//! the obstacle (or anywhere on flat ground, for free driving), driven under its drive law, a
//! logged command series, or the thesis's emergency stop or turn, and logged by the accelerometer chain (and optionally a gyro) of a
//! logger that starts at its own time.
//!
//! Against [`super::traverse`]: no run-up from rest (the placement is at speed, and the lead
//! time is where the robot settles under its drive law: eq. 3.2, or the constant throttle of
//! `unmodelled.constant_throttle`), the full three-axis chain with the unmodelled sensor
//! effects ([`crate::sensors::Accelerometer::for_robot`]), a logger not synchronised with the
//! run, and the ideal event times of the crossing. Both share [`obstacle_terrain`] and the
//! traverse's integration defaults ([`TRAVERSE_DT`], the midpoint rule).
//!
//! # Events
//! Ideal, from the contact outputs at the start of each step (the step's first evaluation):
//! the front wheels first touch the obstacle (a front wheel's contact point on its footprint,
//! [`crate::terrain::Surface::on_obstacle`]), leave it (the step after the last such step),
//! the rear wheels touch and leave it likewise, and landing: the first step after the rear
//! wheels leave with all four wheels on the ground off the obstacle. An event that does not
//! happen before the run ends is `None`. A braked trial's stop is found after each step.
//!
//! # Cost
//! One trial is one simulator run at the traverse's 0.25 ms step, with nothing allocated in
//! the loop beyond the logged samples and one byte of contact flags per step (the bench
//! `field_trial` of `benches/simulator.rs` times the reference trial).

use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::braking::ForwardStop;
use super::history::History;
use super::traverse::TRAVERSE_DT;
use super::TurningConfig;
use crate::actuators::{step_steer_command, DriveCommand};
use crate::error::{check_finite, check_non_negative, check_positive, Result, SimError};
use crate::params::{RobotParams, GRAVITY};
use crate::sensors::{Accelerometer, AccelerometerConfig};
use crate::terrain::{Obstacle, ObstacleShape, Surface, Terrain};
use crate::vehicle::state::{FL, WHEELS};
use crate::vehicle::{ContactUpdate, Effects, Integrator, Simulator};

/// A logged command: values held from each time to the next (zero-order hold), the first
/// value before the first time.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandSeries {
    /// Times, s after placement, strictly increasing.
    pub t: Vec<f64>,
    /// Values, one per time.
    pub value: Vec<f64>,
}

impl CommandSeries {
    fn validate(&self, field: &str, range: Option<[f64; 2]>) -> Result<()> {
        if self.t.is_empty() || self.t.len() != self.value.len() {
            return Err(SimError::invalid(
                format!("{field}.t"),
                format!("{} times, {} values", self.t.len(), self.value.len()),
                "needs one value per time and at least one",
            ));
        }
        for (k, (&t, &v)) in self.t.iter().zip(&self.value).enumerate() {
            check_finite(&format!("{field}.t[{k}]"), t)?;
            check_finite(&format!("{field}.value[{k}]"), v)?;
            if k > 0 && t <= self.t[k - 1] {
                return Err(SimError::invalid(
                    format!("{field}.t[{k}]"),
                    t,
                    "times must increase strictly",
                ));
            }
            if let Some([lo, hi]) = range {
                if !(lo..=hi).contains(&v) {
                    return Err(SimError::invalid(
                        format!("{field}.value[{k}]"),
                        v,
                        format!("must lie in [{lo}, {hi}]"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The held value at `t`, advancing the cursor `k` (times are visited in order).
    #[inline]
    fn at(&self, t: f64, k: &mut usize) -> f64 {
        while *k + 1 < self.t.len() && self.t[*k + 1] <= t {
            *k += 1;
        }
        self.value[*k]
    }
}

/// How the robot is driven.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TrialDrive {
    /// Hold the trial's `speed` with the parameters' drive law: eq. 3.2, or the constant
    /// throttle by `unmodelled.constant_throttle` (the thesis's real robot).
    #[default]
    SpeedHold,
    /// Replay a logged command series. The drive is the `throttle` series (normalised, in
    /// [-1, 1]) or the `target_speed` series (m/s, through the drive law); with neither the
    /// speed hold. `steer` is the servo command, rad (straight without it).
    Replay {
        /// Throttle series.
        #[serde(default)]
        throttle: Option<CommandSeries>,
        /// Target speed series.
        #[serde(default)]
        target_speed: Option<CommandSeries>,
        /// Steering series.
        #[serde(default)]
        steer: Option<CommandSeries>,
    },
    /// The emergency stop of section 4.2.1: the speed hold until `at`, s after placement, then
    /// both rear wheels locked ([`DriveCommand::LockRear`]) to the end of the run.
    Brake {
        /// Brake application, s after placement.
        at: f64,
    },
    /// The turn of section 4.2.2: the speed hold, and from `at`, s after placement, the cubic
    /// steer step of [`TurningConfig`] (its defaults for the fields not given).
    Turn {
        /// Start of the steer step, s after placement.
        at: f64,
        /// Peak steer angle, rad (positive: left).
        #[serde(default = "turn_defaults::theta_max")]
        theta_max: f64,
        /// Rise (and fall) time, s.
        #[serde(default = "turn_defaults::rise_time")]
        rise_time: f64,
        /// Hold time at the peak, s.
        #[serde(default = "turn_defaults::hold_time")]
        hold_time: f64,
    },
}

/// [`TrialDrive::Turn`]'s defaults: the turning maneuver's, so that a field turn is the
/// thesis's turn unless told otherwise.
mod turn_defaults {
    use super::TurningConfig;

    pub fn theta_max() -> f64 {
        TurningConfig::default().theta_max
    }
    pub fn rise_time() -> f64 {
        TurningConfig::default().rise_time
    }
    pub fn hold_time() -> f64 {
        TurningConfig::default().hold_time
    }
}

/// The forward speed below which a braked field trial has stopped, m/s (the braking
/// maneuver's default [`super::BrakingConfig::stop_speed`]).
const STOP_SPEED: f64 = 0.01;

/// The logger of a field trial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoggerConfig {
    /// First sample instant, s after placement (a logger not synchronised with the run).
    pub start: f64,
    /// Sampling rate, Hz (None: `accelerometer.sample_rate_hz`, Table A.7's 200 Hz).
    pub sample_rate_hz: Option<f64>,
    /// The chain's low-pass on.
    pub filter: bool,
    /// Sensor noise on (drawn from `seed`).
    pub noise: bool,
    /// The ±4 g range's saturation on.
    pub saturation: bool,
    /// The 12-bit converter on.
    pub quantisation: bool,
    /// Seed of the noise streams (the accelerometer's and the gyro's are independent).
    pub seed: u64,
    /// Log the gyro's three ideal rates too (body axes, or the sensor's when misaligned).
    pub gyro: bool,
    /// White noise on each gyro sample, rad/s rms (0: ideal).
    pub gyro_noise_rms: f64,
}

impl Default for LoggerConfig {
    fn default() -> Self {
        Self {
            start: 0.0,
            sample_rate_hz: None,
            filter: true,
            noise: true,
            saturation: true,
            quantisation: true,
            seed: 0,
            gyro: false,
            gyro_noise_rms: 0.0,
        }
    }
}

/// Settings of one field trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FieldTrialConfig {
    /// Approach speed (obstacle) or initial speed (free driving), m/s.
    pub speed: f64,
    /// Time from placement to the front wheels' first touch of the obstacle at `speed`, s:
    /// the robot is placed `speed · lead_time` before the point where its front wheels meet
    /// the obstacle.
    pub lead_time: f64,
    /// Run length after the first touch, s.
    pub after_contact: f64,
    /// Run length for free driving (terrain without obstacles), and the longest run if the
    /// obstacle is never touched, s.
    pub duration: f64,
    /// Start of free driving: CG position (x, y), m, and heading, rad.
    pub start: [f64; 3],
    /// How the robot is driven.
    pub drive: TrialDrive,
    /// The logger.
    pub logger: LoggerConfig,
    /// Integrator step, s (default [`TRAVERSE_DT`]).
    pub dt: f64,
    /// Integration scheme (the traverse's: the midpoint rule).
    pub integrator: Integrator,
    /// How often the wheel contacts are searched within a step.
    pub contact_update: ContactUpdate,
    /// Record ideal channels every this many steps (0: none).
    pub record_every: usize,
}

impl Default for FieldTrialConfig {
    fn default() -> Self {
        Self {
            speed: 2.9,
            lead_time: 0.6,
            after_contact: 1.5,
            duration: 5.0,
            start: [0.0; 3],
            drive: TrialDrive::default(),
            logger: LoggerConfig::default(),
            dt: TRAVERSE_DT,
            integrator: Integrator::Midpoint,
            contact_update: ContactUpdate::default(),
            record_every: 0,
        }
    }
}

impl FieldTrialConfig {
    /// Checks every number; errors name the field and the value.
    pub fn validate(&self) -> Result<()> {
        check_non_negative("speed", self.speed)?;
        check_non_negative("lead_time", self.lead_time)?;
        check_non_negative("after_contact", self.after_contact)?;
        check_positive("duration", self.duration)?;
        for (k, v) in self.start.iter().enumerate() {
            check_finite(&format!("start[{k}]"), *v)?;
        }
        check_non_negative("logger.start", self.logger.start)?;
        if let Some(f) = self.logger.sample_rate_hz {
            check_positive("logger.sample_rate_hz", f)?;
        }
        check_non_negative("logger.gyro_noise_rms", self.logger.gyro_noise_rms)?;
        check_positive("dt", self.dt)?;
        if let TrialDrive::Replay {
            throttle,
            target_speed,
            steer,
        } = &self.drive
        {
            if throttle.is_some() && target_speed.is_some() {
                return Err(SimError::invalid(
                    "drive",
                    "throttle and target_speed",
                    "give one drive series, not both",
                ));
            }
            if let Some(s) = throttle {
                s.validate("drive.throttle", Some([-1.0, 1.0]))?;
            }
            if let Some(s) = target_speed {
                s.validate("drive.target_speed", None)?;
            }
            if let Some(s) = steer {
                s.validate("drive.steer", None)?;
            }
        }
        match self.drive {
            TrialDrive::Brake { at } => check_non_negative("drive.at", at)?,
            TrialDrive::Turn {
                at,
                theta_max,
                rise_time,
                hold_time,
            } => {
                check_non_negative("drive.at", at)?;
                check_finite("drive.theta_max", theta_max)?;
                check_non_negative("drive.rise_time", rise_time)?;
                check_non_negative("drive.hold_time", hold_time)?;
            }
            _ => {}
        }
        Ok(())
    }
}

/// The ideal event times of a crossing, s after placement (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TrialEvents {
    /// The front wheels first touch the obstacle.
    pub front_touch: Option<f64>,
    /// The front wheels leave it.
    pub front_leave: Option<f64>,
    /// The rear wheels first touch it.
    pub rear_touch: Option<f64>,
    /// The rear wheels leave it.
    pub rear_leave: Option<f64>,
    /// All four wheels back on the ground.
    pub landing: Option<f64>,
    /// A braked trial's stop: the end of the forward motion after the brakes lock, as the
    /// braking maneuver ends a stop ([`ForwardStop`], below 0.01 m/s).
    pub stop: Option<f64>,
}

/// Outcome of one field trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FieldTrialResult {
    /// Sample instants, s after placement.
    pub t: Vec<f64>,
    /// Logged specific force along the sensor's x, y, z, m/s².
    pub ax: Vec<f64>,
    /// See `ax`.
    pub ay: Vec<f64>,
    /// See `ax`.
    pub az: Vec<f64>,
    /// Logged rates about the sensor's x, y, z, rad/s (empty without the gyro).
    pub gx: Vec<f64>,
    /// See `gx`.
    pub gy: Vec<f64>,
    /// See `gx`.
    pub gz: Vec<f64>,
    /// Ideal event times (the crossing's `None` for free driving).
    pub events: TrialEvents,
    /// The steer command in force at each sample, rad (empty unless the drive steers: a
    /// replayed `steer` series or a turn), for writing the trial's command log.
    pub steer: Vec<f64>,
    /// Forward speed at the front wheels' first touch, m/s.
    pub contact_speed: Option<f64>,
    /// Mean forward speed over the last 0.5 s before the first touch (or since placement if
    /// shorter), m/s.
    pub approach_speed: Option<f64>,
    /// Simulated time at the end of the run, s.
    pub end_time: f64,
    /// Whether the body's up axis pointed below the horizon (the run stops there).
    pub rolled_over: bool,
    /// Time of the first chassis-terrain strike, s.
    pub chassis_strike: Option<f64>,
    /// Ideal channels (empty unless `record_every > 0`).
    pub history: History,
}

/// Window of [`FieldTrialResult::approach_speed`], s.
pub const APPROACH_WINDOW: f64 = 0.5;

const FRONT_ON: u8 = 1;
const REAR_ON: u8 = 2;
const ALL_GROUND: u8 = 4;

/// Horizontal distance from the front axle to the obstacle's leading edge at which a rolling
/// wheel (radius `r`, centre `zc` above the ground) first touches it, m.
fn touch_offset(obstacle: &Obstacle, r: f64, zc: f64) -> f64 {
    match obstacle.shape() {
        // The leading corner enters the wheel's circle.
        ObstacleShape::Bump { height, .. } => {
            let dz = zc - height;
            if dz < r {
                (r * r - dz * dz).sqrt()
            } else {
                0.0
            }
        }
        // The incline's line comes within r of the centre.
        ObstacleShape::Ramp { length, height } => {
            let theta = (height / length).atan();
            (r - zc * theta.cos()) / theta.sin()
        }
        // The contact point below the centre passes the edge.
        ObstacleShape::Ditch { .. } => 0.0,
    }
}

/// Runs one field trial on `terrain`: the obstacle course of its first obstacle, or free
/// driving when it has none.
pub fn field_trial(
    params: &RobotParams,
    effects: Effects,
    terrain: Arc<Terrain>,
    cfg: &FieldTrialConfig,
) -> Result<FieldTrialResult> {
    cfg.validate()?;
    let obstacle = terrain
        .obstacles()
        .iter()
        .copied()
        .min_by(|a, b| a.x_start().total_cmp(&b.x_start()));
    let mut sim = Simulator::new(params, effects, terrain.clone(), cfg.dt)?;
    sim.set_integrator(cfg.integrator);
    sim.set_contact_update(cfg.contact_update);
    let model = sim.model();
    let front_x = model.attach[FL].x;
    let deflection = model.static_tire_deflection.iter().sum::<f64>() / WHEELS as f64;
    let r = params.wheel.radius;
    let (x, y, yaw) = match &obstacle {
        Some(o) => {
            let axle = o.x_start() - touch_offset(o, r, r - deflection) - cfg.speed * cfg.lead_time;
            (axle - front_x, 0.0, 0.0)
        }
        None => (cfg.start[0], cfg.start[1], cfg.start[2]),
    };
    sim.place(x, y, yaw, cfg.speed)?;

    let (mut throttle, mut target, mut steer) = (None, None, None);
    let (mut brake_at, mut turn) = (None, None);
    match &cfg.drive {
        TrialDrive::Replay {
            throttle: th,
            target_speed,
            steer: st,
        } => {
            throttle = th.as_ref();
            target = target_speed.as_ref();
            steer = st.as_ref();
        }
        TrialDrive::Brake { at } => brake_at = Some(*at),
        &TrialDrive::Turn {
            at,
            theta_max,
            rise_time,
            hold_time,
        } => turn = Some((at, theta_max, rise_time, hold_time)),
        TrialDrive::SpeedHold => {}
    }
    let steers = steer.is_some() || turn.is_some();
    let hold = DriveCommand::SpeedControl { v_des: cfg.speed };
    sim.set_drive(hold)?;

    let mut sensor_params = params.clone();
    if let Some(f) = cfg.logger.sample_rate_hz {
        sensor_params.accelerometer.sample_rate_hz = f;
    }
    let lg = &cfg.logger;
    let chain = AccelerometerConfig {
        filter: lg.filter,
        noise: lg.noise,
        saturation: lg.saturation,
        quantisation: lg.quantisation,
    };
    let mut sensor = Accelerometer::for_robot(&sensor_params, cfg.dt, chain)?;
    // Placed level at speed: the chain in that steady state, its first sample at `start`.
    sensor.reset([0.0, 0.0, GRAVITY]);
    sensor.start_at(lg.start)?;
    let mut rng = ChaCha8Rng::seed_from_u64(lg.seed);
    let mut gyro_rng = ChaCha8Rng::seed_from_u64(lg.seed);
    gyro_rng.set_stream(1);

    let end_limit = match obstacle {
        Some(_) => cfg.duration.max(cfg.lead_time + cfg.after_contact),
        None => cfg.duration,
    };
    let steps_max = (end_limit / cfg.dt).ceil() as usize + 1;
    let rate = sensor_params.accelerometer.sample_rate_hz;
    let n_samples = ((end_limit - lg.start).max(0.0) * rate) as usize + 2;
    let with_gyro = |n: usize| if lg.gyro { n } else { 0 };
    let mut out = FieldTrialResult {
        t: Vec::with_capacity(n_samples),
        ax: Vec::with_capacity(n_samples),
        ay: Vec::with_capacity(n_samples),
        az: Vec::with_capacity(n_samples),
        gx: Vec::with_capacity(with_gyro(n_samples)),
        gy: Vec::with_capacity(with_gyro(n_samples)),
        gz: Vec::with_capacity(with_gyro(n_samples)),
        events: TrialEvents::default(),
        steer: Vec::with_capacity(if steers { n_samples } else { 0 }),
        contact_speed: None,
        approach_speed: None,
        end_time: 0.0,
        rolled_over: false,
        chassis_strike: None,
        history: steps_max
            .checked_div(cfg.record_every)
            .map_or_else(History::default, |n| History::with_capacity(n + 1)),
    };
    let mut flags: Vec<u8> = Vec::with_capacity(if obstacle.is_some() { steps_max } else { 0 });
    let mut speeds: Vec<f64> = Vec::with_capacity(if obstacle.is_some() { steps_max } else { 0 });
    let (mut k_throttle, mut k_target, mut k_steer) = (0, 0, 0);
    let mut gyro_prev = [0.0; 3];
    let mut end = end_limit;
    let mut stopping: Option<ForwardStop> = None;
    let mut steer_now = 0.0;
    loop {
        let t = sim.time();
        if t >= end - 0.5 * cfg.dt {
            break;
        }
        if let Some(s) = throttle {
            sim.set_drive(DriveCommand::Throttle(s.at(t, &mut k_throttle)))?;
        } else if let Some(s) = target {
            sim.set_drive(DriveCommand::SpeedControl {
                v_des: s.at(t, &mut k_target),
            })?;
        }
        if let Some(s) = steer {
            steer_now = s.at(t, &mut k_steer);
            sim.set_steer(steer_now)?;
        } else if let Some((at, theta_max, rise, hold)) = turn {
            steer_now = step_steer_command(t, theta_max, at, rise, hold);
            sim.set_steer(steer_now)?;
        }
        if brake_at.is_some_and(|at| t >= at - 0.5 * cfg.dt) && stopping.is_none() {
            stopping = Some(ForwardStop::at(&sim));
            sim.set_drive(DriveCommand::LockRear)?;
        }
        if cfg.record_every > 0 && sim.steps() % cfg.record_every as u64 == 0 {
            out.history.record(&sim);
        }
        let speed = sim.forward_speed();
        let o = *sim.step()?;
        if obstacle.is_some() {
            let mut f = 0;
            let mut ground = 0;
            for i in 0..WHEELS {
                if o.normal_force[i] > 0.0 {
                    let [px, py, _] = o.contact_point[i];
                    if terrain.on_obstacle(px, py) {
                        f |= if i < 2 { FRONT_ON } else { REAR_ON };
                    } else {
                        ground += 1;
                    }
                }
            }
            if ground == WHEELS {
                f |= ALL_GROUND;
            }
            if f & FRONT_ON != 0 && out.events.front_touch.is_none() {
                out.events.front_touch = Some(t);
                out.contact_speed = Some(speed);
                end = t + cfg.after_contact;
            }
            flags.push(f);
            speeds.push(speed);
        }
        let w = sim.state().angular_velocity_body();
        let gyro_now = sensor.effects().in_sensor_axes([w[0], w[1], w[2]]);
        if let Some(s) = sensor.step(o.specific_force, &mut rng) {
            out.t.push(s.time);
            out.ax.push(s.specific_force[0]);
            out.ay.push(s.specific_force[1]);
            out.az.push(s.specific_force[2]);
            if steers {
                out.steer.push(steer_now);
            }
            if lg.gyro {
                // The rate at the sample instant, linear over the step as the chain's is.
                let alpha = (1.0 - (sim.time() - s.time) / cfg.dt).clamp(0.0, 1.0);
                let mut g = [0.0; 3];
                for (j, gj) in g.iter_mut().enumerate() {
                    *gj = gyro_prev[j] + alpha * (gyro_now[j] - gyro_prev[j]);
                    if lg.gyro_noise_rms > 0.0 {
                        *gj += lg.gyro_noise_rms * crate::numerics::standard_normal(&mut gyro_rng);
                    }
                }
                out.gx.push(g[0]);
                out.gy.push(g[1]);
                out.gz.push(g[2]);
            }
        }
        gyro_prev = gyro_now;
        if let Some(stop) = &stopping {
            if out.events.stop.is_none() && stop.reached(&sim, STOP_SPEED) {
                out.events.stop = Some(sim.time());
            }
        }
        let q = sim.orientation();
        if (q * nalgebra::Vector3::z()).z < 0.0 {
            out.rolled_over = true;
            break;
        }
    }
    out.end_time = sim.time();
    out.chassis_strike = sim.first_strike();
    if let Some(t_touch) = out.events.front_touch {
        let dt = cfg.dt;
        let time = |k: usize| k as f64 * dt;
        let k_touch = (t_touch / dt).round() as usize;
        let last = |bit: u8| flags.iter().rposition(|f| f & bit != 0);
        let first = |bit: u8| flags.iter().position(|f| f & bit != 0);
        let left = |k: Option<usize>| k.filter(|&k| k + 1 < flags.len()).map(|k| time(k + 1));
        out.events.front_leave = left(last(FRONT_ON));
        out.events.rear_touch = first(REAR_ON).map(time);
        out.events.rear_leave = out.events.rear_touch.and(left(last(REAR_ON)));
        if let Some(t_leave) = out.events.rear_leave {
            let k0 = (t_leave / dt).round() as usize;
            out.events.landing = flags[k0..]
                .iter()
                .position(|f| f & ALL_GROUND != 0)
                .map(|k| time(k0 + k));
        }
        let k_from = ((t_touch - APPROACH_WINDOW).max(0.0) / dt).round() as usize;
        let window = &speeds[k_from.min(k_touch)..k_touch];
        if !window.is_empty() {
            out.approach_speed = Some(window.iter().sum::<f64>() / window.len() as f64);
        }
    }
    Ok(out)
}
