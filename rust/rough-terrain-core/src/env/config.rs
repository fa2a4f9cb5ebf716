//! Configuration of an environment: the task, control rate, robot, sensors, terrain,
//! randomisation, rewards and episode ends, with per-task defaults ([`EnvConfig::for_task`]).
//!
//! Configurations cross the Python boundary as JSON: [`EnvConfig::from_json`] starts from the
//! task's defaults and merges the given object into them key by key (nested objects merge, so
//! `{"task": "braking", "params": {"tire": {"friction": 0.8}}}` changes one parameter), then
//! rejects unknown keys and validates every number. Per-reset choices are [`ResetOptions`].

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::tasks::TaskInfo;
use crate::error::{
    check_finite, check_non_negative, check_open_interval, check_positive, Result, SimError,
};
use crate::params::{ObstacleParams, RobotParams};
use crate::params::{STUDY_TERRAIN_AMPLITUDE, STUDY_TERRAIN_ITERATIONS, STUDY_TERRAIN_SIZE};
use crate::randomization::{factor_index, RandomizationConfig, Randomizer, NOMINAL_ROUGHNESS};
use crate::vehicle::{Effects, Integrator};

/// The tasks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskKind {
    /// `Braking-v0`: an obstacle appears at short range on rough ground; stop or avoid it.
    Braking,
    /// `Turning-v0`: the 90° hard turn of section 4.2.2 past a short-range obstacle.
    Turning,
    /// `Bump-v0`: cross the impulse bump of section 3.5.2.
    Bump,
    /// `Ramp-v0`: cross the ramp of section 3.5.3.
    Ramp,
    /// `Ditch-v0`: cross the negative obstacle of section 3.5.1.
    Ditch,
}

impl TaskKind {
    /// Every task, in registration order.
    pub const ALL: [TaskKind; 5] = [
        TaskKind::Braking,
        TaskKind::Turning,
        TaskKind::Bump,
        TaskKind::Ramp,
        TaskKind::Ditch,
    ];

    /// The Gymnasium name without namespace, e.g. `"Braking-v0"`.
    pub fn id(self) -> &'static str {
        self.info().id
    }

    /// What the task is: names, reward terms, end reasons ([`TaskInfo`]).
    pub fn info(self) -> &'static TaskInfo {
        super::tasks::info(self)
    }
}

/// How the drive action a₀ ∈ [-1, 1] reaches the rear axle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DriveMapping {
    /// `DriveCommand::Throttle(a₀)`: the ESC and DC motor in all four quadrants; a₀ < 0 brakes
    /// through the motor and then reverses.
    Throttle,
    /// a₀ >= 0: `Throttle(a₀)`; a₀ < 0: `LockRear`, the wheel-locking brake of the emergency
    /// braking maneuver (section 4.2.1).
    LockBrake,
}

/// Whether the terrain under the robot is flat or fractal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GroundKind {
    /// Flat ground at z = 0 (the validation runs, section 3.3).
    Flat,
    /// Midpoint-displacement fractal ground (section 2.3.2) with the episode's D.
    Fractal,
}

/// Terrain generation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainConfig {
    /// Flat or fractal ground.
    pub ground: GroundKind,
    /// Nominal fractal dimension D, in (2, 3) (see `crate::randomization::NOMINAL_ROUGHNESS`).
    pub roughness: f64,
    /// Midpoint-displacement passes N: (2^N + 1)² points (at most 10).
    pub iterations: u32,
    /// Side of the square terrain, m.
    pub size: f64,
    /// Full width σ of the first pass's uniform noise, m.
    pub amplitude: f64,
    /// Lower-left corner relative to the start position, m.
    pub origin: [f64; 2],
}

impl Default for TerrainConfig {
    fn default() -> Self {
        Self {
            ground: GroundKind::Fractal,
            roughness: NOMINAL_ROUGHNESS,
            iterations: STUDY_TERRAIN_ITERATIONS,
            size: STUDY_TERRAIN_SIZE,
            amplitude: STUDY_TERRAIN_AMPLITUDE,
            origin: [-1.0, -STUDY_TERRAIN_SIZE / 2.0],
        }
    }
}

/// Standard deviations of the Gaussian noise added to the observation channels when
/// [`SensorConfig::noise`] is on. **ASSUMPTION**: the thesis lists only the accelerometer's
/// noise (Table A.6, applied by its own chain); these are typical of a hobby-grade IMU,
/// encoder and servo potentiometer at this scale.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObservationNoise {
    /// Body velocities, m/s.
    pub velocity: f64,
    /// Roll and pitch, rad.
    pub angle: f64,
    /// Angular rates, rad/s.
    pub rate: f64,
    /// Wheel speeds, rad/s.
    pub wheel_speed: f64,
    /// Suspension travel, m.
    pub suspension: f64,
    /// Steering angle, rad.
    pub steer: f64,
    /// Height scan, m.
    pub scan: f64,
}

impl Default for ObservationNoise {
    fn default() -> Self {
        Self {
            velocity: 0.05,
            angle: 0.01,
            rate: 0.02,
            wheel_speed: 0.5,
            suspension: 0.0005,
            steer: 0.005,
            scan: 0.005,
        }
    }
}

/// Sensors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// Noise on: the accelerometer's 10 mg rms (Table A.6) and [`ObservationNoise`] on the
    /// other channels.
    pub noise: bool,
    /// The accelerometer's 100 Hz low-pass (Table A.6).
    pub filter: bool,
    /// The accelerometer's ±4 g range.
    pub saturation: bool,
    /// The logger's 12-bit converter (Table A.7).
    pub quantisation: bool,
    /// Noise levels of the other channels.
    pub noise_std: ObservationNoise,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            noise: false,
            filter: true,
            saturation: true,
            quantisation: true,
            noise_std: ObservationNoise::default(),
        }
    }
}

/// The local height scan: a `rows` x `cols` grid ahead of the robot, aligned with its heading
/// (horizontal, ignoring roll and pitch), heights relative to the ground under the CG.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScanConfig {
    /// Rows along the heading (0 disables the scan).
    pub rows: usize,
    /// Columns across the heading.
    pub cols: usize,
    /// Distance of the first row ahead of the CG, m.
    pub start: f64,
    /// Row spacing, m.
    pub spacing_x: f64,
    /// Column spacing, m (the grid is centred on the heading line).
    pub spacing_y: f64,
    /// Heights are clipped to ±this, m (the observation bound).
    pub clip: f64,
}

impl Default for ScanConfig {
    fn default() -> Self {
        Self {
            rows: 8,
            cols: 5,
            start: 0.2,
            spacing_x: 0.2,
            spacing_y: 0.15,
            clip: 0.5,
        }
    }
}

/// Which way the turn goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TurnDirection {
    /// To the left (positive yaw), as the thesis's nominal turn.
    Left,
    /// To the right.
    Right,
    /// Either, with equal probability, per episode.
    Random,
}

/// Task-specific settings. Ranges `[lo, hi]` are sampled uniformly per episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaskSettings {
    /// Approach speed at the hand-over to the agent, m/s.
    pub speed: [f64; 2],
    /// Gap from the robot's front (front wheels' leading edge) to the obstacle's leading edge
    /// at the hand-over, m (nominal: the robot's real gap depends on the settling run).
    pub obstacle_range: [f64; 2],
    /// Width across the path of the Braking/Turning obstacle, m.
    pub obstacle_width: [f64; 2],
    /// Lateral offset of that obstacle's centre from the path, m (positive: left).
    pub obstacle_offset: [f64; 2],
    /// Length along the path of that obstacle, m.
    pub obstacle_length: f64,
    /// Height of that obstacle, m: taller than the wheel radius, so it cannot be driven over.
    pub obstacle_height: f64,
    /// Sizes of the validation obstacles (Bump, Ramp, Ditch).
    pub obstacles: ObstacleParams,
    /// Turn direction (Turning).
    pub turn_direction: TurnDirection,
    /// Peak steer angle θ_max of the nominal turn, rad (`maneuvers::TurningConfig`).
    pub theta_max: f64,
    /// Rise and fall time of the nominal turn's cubic steer step, s.
    pub rise_time: f64,
    /// Hold time of the nominal turn, s (90° at 4 m/s with the defaults).
    pub hold_time: f64,
    /// Largest heading-change error at the end of the turn that counts as success, rad.
    pub heading_tolerance: f64,
    /// Horizontal speed below which the robot counts as stopped (Braking), m/s.
    pub stop_speed: f64,
    /// Deceleration a_ref of the braking hazard term's stopping distance v²/(2 a_ref), m/s².
    ///
    /// Default 2.3 m/s²: what the nominal robot achieves on flat ground, measured through the
    /// environment with full reverse throttle from 3, 4 and 5 m/s (2.25, 2.28, 2.35 m/s²:
    /// 2.0, 3.5 and 5.3 m) and with the rear-wheel lock from 3 and 4 m/s (2.28, 2.30 m/s²;
    /// from 5 m/s the locked robot spins out).
    pub braking_deceleration: f64,
}

impl Default for TaskSettings {
    fn default() -> Self {
        let turning = crate::maneuvers::TurningConfig::default();
        Self {
            speed: [3.0, 5.0],
            obstacle_range: [2.0, 6.0],
            obstacle_width: [0.4, 1.0],
            obstacle_offset: [-0.2, 0.2],
            obstacle_length: 0.3,
            obstacle_height: 0.2,
            obstacles: ObstacleParams::default(),
            turn_direction: TurnDirection::Left,
            theta_max: turning.theta_max,
            rise_time: turning.rise_time,
            hold_time: turning.hold_time,
            heading_tolerance: 0.5,
            stop_speed: 0.05,
            braking_deceleration: 2.3,
        }
    }
}

/// Reward weights. Every term is reported separately in `info`; the reward is their sum.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardWeights {
    /// Bonus at a successful end.
    pub success: f64,
    /// Penalty at a failed end (collision, rollover, chassis strike, spin, stuck, left area).
    pub failure: f64,
    /// Penalty per control step.
    pub time: f64,
    /// Penalty on the squared change of the action between steps.
    pub control: f64,
    /// Weight of the braking hazard potential (Braking).
    pub hazard: f64,
    /// Reward per metre of progress along the path (traverse tasks).
    pub progress: f64,
    /// Weight of the squared path error (Turning).
    pub tracking: f64,
    /// Path error scale of the tracking term, m.
    pub tracking_scale: f64,
    /// Weight of the squared relative speed error (Turning).
    pub speed: f64,
    /// Weight of the specific-force excess over `impact_threshold_g`, per g.
    pub impact: f64,
    /// Specific force above which the impact term starts, g.
    pub impact_threshold_g: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        Self {
            success: 10.0,
            failure: 10.0,
            time: 0.0,
            control: 0.01,
            hazard: 0.0,
            progress: 0.0,
            tracking: 0.0,
            tracking_scale: 0.5,
            speed: 0.0,
            impact: 0.05,
            impact_threshold_g: 4.0,
        }
    }
}

/// Episode ends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerminationConfig {
    /// Rollover when the body's up axis tilts beyond this from the vertical, rad (thesis
    /// section 4.2.2 and the turning maneuver: |roll| or |pitch| beyond 90°).
    pub rollover_angle: f64,
    /// Spin when the sideslip angle |atan2(v_y, v_x)| exceeds this at speed, rad.
    pub spin_slip_angle: f64,
    /// Speed above which the spin test applies, m/s.
    pub spin_min_speed: f64,
    /// Whether a chassis-terrain strike ends the episode (a failure).
    pub chassis_strike: bool,
    /// Stuck (traverse tasks) when slower than `stuck_speed` for this long, s.
    pub stuck_time: f64,
    /// See `stuck_time`, m/s.
    pub stuck_speed: f64,
    /// The robot's footprint is enlarged by this for the obstacle collision test, m.
    pub collision_margin: f64,
    /// Allowed area for the CG, `[x_min, x_max, y_min, y_max]` relative to the start, m.
    pub area: [f64; 4],
}

impl Default for TerminationConfig {
    fn default() -> Self {
        Self {
            rollover_angle: std::f64::consts::FRAC_PI_2,
            spin_slip_angle: 0.8,
            spin_min_speed: 0.5,
            chassis_strike: true,
            stuck_time: 1.0,
            stuck_speed: 0.05,
            collision_margin: 0.01,
            area: [-0.5, 6.5, -2.0, 2.0],
        }
    }
}

/// Everything that defines an environment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvConfig {
    /// The task.
    pub task: TaskKind,
    /// Control (agent) rate, Hz.
    pub control_hz: f64,
    /// Physics step, s; `1 / (control_hz · physics_dt)` must be an integer (the substeps).
    pub physics_dt: f64,
    /// Integration scheme of the physics: the default on fractal ground, the midpoint rule for
    /// the obstacle tasks (at their 1 ms step, which their sharp edges need).
    pub integrator: Integrator,
    /// Episode time limit after the hand-over (truncation), s.
    pub time_limit: f64,
    /// Straight run under the eq. 3.2 speed controller before the agent takes over, s.
    ///
    /// `Simulator::place` already starts the robot at static equilibrium with rolling wheels
    /// (on flat ground the suspension then moves by under 0.1 mm in the first control step);
    /// the default 0.1 s lets the tire relaxation states and the accelerometer's filter reach
    /// their rolling values and the robot settle onto rough ground, at a tenth of the cost of
    /// a typical episode.
    pub settle_time: f64,
    /// How the drive action reaches the rear axle.
    pub drive: DriveMapping,
    /// Base robot parameters (randomisation acts on these).
    pub params: RobotParams,
    /// Switchable model effects.
    pub effects: Effects,
    /// Sensors.
    pub sensor: SensorConfig,
    /// Height scan.
    pub scan: ScanConfig,
    /// Terrain.
    pub terrain: TerrainConfig,
    /// Domain randomisation.
    pub randomization: RandomizationConfig,
    /// Task settings.
    pub task_settings: TaskSettings,
    /// Reward weights.
    pub rewards: RewardWeights,
    /// Episode ends.
    pub termination: TerminationConfig,
}

impl EnvConfig {
    /// The defaults of `task`: the common ones with the task's own changes (each task unit's
    /// `Task::defaults`).
    pub fn for_task(task: TaskKind) -> Self {
        let mut c = Self {
            task,
            control_hz: 50.0,
            physics_dt: crate::vehicle::DEFAULT_DT,
            integrator: Integrator::default(),
            time_limit: 5.0,
            settle_time: 0.1,
            drive: DriveMapping::Throttle,
            params: RobotParams::default(),
            effects: Effects::default(),
            sensor: SensorConfig::default(),
            scan: ScanConfig::default(),
            terrain: TerrainConfig::default(),
            randomization: RandomizationConfig::default(),
            task_settings: TaskSettings::default(),
            rewards: RewardWeights::default(),
            termination: TerminationConfig::default(),
        };
        super::tasks::apply_defaults(&mut c);
        c
    }

    /// Parses a JSON object holding at least `"task"`, merged over that task's defaults (see
    /// the module docs), and validates it.
    pub fn from_json(text: &str) -> Result<Self> {
        let user: Value = serde_json::from_str(text).map_err(|e| SimError::Parse {
            what: "environment config".into(),
            detail: e.to_string(),
        })?;
        Self::from_value(user)
    }

    /// As [`EnvConfig::from_json`] from a JSON tree.
    pub fn from_value(user: Value) -> Result<Self> {
        let task = user
            .get("task")
            .cloned()
            .ok_or_else(|| SimError::invalid("task", "missing", "the config must name a task"))?;
        let task: TaskKind = serde_json::from_value(task.clone()).map_err(|_| {
            SimError::invalid(
                "task",
                task,
                "must be one of braking, turning, bump, ramp, ditch",
            )
        })?;
        let mut tree = serde_json::to_value(Self::for_task(task)).expect("config serialises");
        merge(&mut tree, user);
        let config: EnvConfig = crate::error::from_json_value("environment config", tree)?;
        config.validate()?;
        Ok(config)
    }

    /// The configuration as JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("config serialises")
    }

    /// Physics substeps per control step.
    pub fn substeps(&self) -> usize {
        (1.0 / (self.control_hz * self.physics_dt)).round() as usize
    }

    /// Control period, s.
    pub fn control_dt(&self) -> f64 {
        self.substeps() as f64 * self.physics_dt
    }

    /// Checks every number; errors name the field (dotted) and the value.
    pub fn validate(&self) -> Result<()> {
        self.validate_timing()?;
        self.params.validate()?;
        // The sensor chain's own limits (sample period, filter below Nyquist).
        crate::sensors::Accelerometer::for_robot(
            &self.params,
            self.physics_dt,
            self.sensor.accelerometer(),
        )?;
        self.scan.validate()?;
        self.terrain.validate()?;
        Randomizer::new(&self.randomization)?;
        crate::randomization::EffectRandomizer::new(&self.randomization.effects)?;
        self.validate_effect_draws()?;
        self.task_settings.validate()?;
        self.rewards.validate()?;
        self.termination.validate()?;
        self.sensor.noise_std.validate()
    }

    /// The sensor chain at each uniform draw's upper end and each normal draw's mean (a sensor
    /// effect's frequency must lie below the physics step's Nyquist frequency).
    fn validate_effect_draws(&self) -> Result<()> {
        use crate::randomization::EffectDistribution;
        for d in &self.randomization.effects {
            let v = match d.distribution {
                EffectDistribution::Uniform { high, .. } => high,
                EffectDistribution::Normal { mean, .. } => mean,
            };
            let mut p = self.params.clone();
            p.set_f64(&d.param, v)?;
            crate::sensors::Accelerometer::for_robot(
                &p,
                self.physics_dt,
                self.sensor.accelerometer(),
            )?;
        }
        Ok(())
    }

    /// Control rate, physics step (a whole number of substeps), time limit and settling run.
    fn validate_timing(&self) -> Result<()> {
        check_positive("control_hz", self.control_hz)?;
        check_positive("physics_dt", self.physics_dt)?;
        if self.physics_dt > 0.005 {
            return Err(SimError::invalid(
                "physics_dt",
                self.physics_dt,
                "must be <= 0.005 s (simulator and accelerometer limit)",
            ));
        }
        let n = 1.0 / (self.control_hz * self.physics_dt);
        if n < 0.5 || (n - n.round()).abs() > 1e-6 * n {
            return Err(SimError::invalid(
                "control_hz",
                self.control_hz,
                format!(
                    "1 / (control_hz * physics_dt) = {n} must be a whole number of substeps >= 1"
                ),
            ));
        }
        check_positive("time_limit", self.time_limit)?;
        check_non_negative("settle_time", self.settle_time)
    }
}

impl SensorConfig {
    /// The accelerometer chain's stages as this configuration switches them.
    pub(crate) fn accelerometer(&self) -> crate::sensors::AccelerometerConfig {
        crate::sensors::AccelerometerConfig {
            filter: self.filter,
            noise: self.noise,
            saturation: self.saturation,
            quantisation: self.quantisation,
        }
    }
}

impl ObservationNoise {
    fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("sensor.noise_std.velocity", self.velocity),
            ("sensor.noise_std.angle", self.angle),
            ("sensor.noise_std.rate", self.rate),
            ("sensor.noise_std.wheel_speed", self.wheel_speed),
            ("sensor.noise_std.suspension", self.suspension),
            ("sensor.noise_std.steer", self.steer),
            ("sensor.noise_std.scan", self.scan),
        ] {
            check_non_negative(name, v)?;
        }
        Ok(())
    }
}

impl ScanConfig {
    fn validate(&self) -> Result<()> {
        if self.rows > 32 || self.cols > 32 || (self.rows == 0) != (self.cols == 0) {
            return Err(SimError::invalid(
                "scan.rows",
                format!("{} x {}", self.rows, self.cols),
                "rows and cols must both be 0 or both lie in 1..=32",
            ));
        }
        check_finite("scan.start", self.start)?;
        check_non_negative("scan.spacing_x", self.spacing_x)?;
        check_non_negative("scan.spacing_y", self.spacing_y)?;
        check_positive("scan.clip", self.clip)
    }
}

impl TerrainConfig {
    fn validate(&self) -> Result<()> {
        check_open_interval("terrain.roughness", self.roughness, 2.0, 3.0)?;
        if self.iterations > 10 {
            return Err(SimError::invalid(
                "terrain.iterations",
                self.iterations,
                "must lie in 0..=10",
            ));
        }
        check_positive("terrain.size", self.size)?;
        check_non_negative("terrain.amplitude", self.amplitude)?;
        check_finite("terrain.origin[0]", self.origin[0])?;
        check_finite("terrain.origin[1]", self.origin[1])
    }
}

impl TaskSettings {
    fn validate(&self) -> Result<()> {
        for (name, r) in [
            ("task_settings.speed", self.speed),
            ("task_settings.obstacle_range", self.obstacle_range),
            ("task_settings.obstacle_width", self.obstacle_width),
            ("task_settings.obstacle_offset", self.obstacle_offset),
        ] {
            check_range(name, r)?;
        }
        check_positive("task_settings.speed[0]", self.speed[0])?;
        check_positive("task_settings.obstacle_range[0]", self.obstacle_range[0])?;
        check_positive("task_settings.obstacle_width[0]", self.obstacle_width[0])?;
        check_positive("task_settings.obstacle_length", self.obstacle_length)?;
        check_positive("task_settings.obstacle_height", self.obstacle_height)?;
        self.obstacles.validate()?;
        check_finite("task_settings.theta_max", self.theta_max)?;
        check_positive("task_settings.rise_time", self.rise_time)?;
        check_non_negative("task_settings.hold_time", self.hold_time)?;
        check_positive("task_settings.heading_tolerance", self.heading_tolerance)?;
        check_positive("task_settings.stop_speed", self.stop_speed)?;
        check_positive(
            "task_settings.braking_deceleration",
            self.braking_deceleration,
        )
    }
}

impl RewardWeights {
    fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("rewards.success", self.success),
            ("rewards.failure", self.failure),
            ("rewards.time", self.time),
            ("rewards.control", self.control),
            ("rewards.hazard", self.hazard),
            ("rewards.progress", self.progress),
            ("rewards.tracking", self.tracking),
            ("rewards.speed", self.speed),
            ("rewards.impact", self.impact),
        ] {
            check_finite(name, v)?;
        }
        check_positive("rewards.tracking_scale", self.tracking_scale)?;
        check_non_negative("rewards.impact_threshold_g", self.impact_threshold_g)
    }
}

impl TerminationConfig {
    fn validate(&self) -> Result<()> {
        check_open_interval(
            "termination.rollover_angle",
            self.rollover_angle,
            0.0,
            std::f64::consts::PI,
        )?;
        check_positive("termination.spin_slip_angle", self.spin_slip_angle)?;
        check_non_negative("termination.spin_min_speed", self.spin_min_speed)?;
        check_positive("termination.stuck_time", self.stuck_time)?;
        check_non_negative("termination.stuck_speed", self.stuck_speed)?;
        check_non_negative("termination.collision_margin", self.collision_margin)?;
        let a = self.area;
        for (i, v) in a.iter().enumerate() {
            check_finite(&format!("termination.area[{i}]"), *v)?;
        }
        if !(a[0] < 0.0 && a[1] > 0.0 && a[2] < 0.0 && a[3] > 0.0) {
            return Err(SimError::invalid(
                "termination.area",
                format!("{a:?}"),
                "must be [x_min < 0, x_max > 0, y_min < 0, y_max > 0] around the start",
            ));
        }
        Ok(())
    }
}

fn check_range(name: &str, r: [f64; 2]) -> Result<()> {
    check_finite(&format!("{name}[0]"), r[0])?;
    check_finite(&format!("{name}[1]"), r[1])?;
    if r[1] < r[0] {
        return Err(SimError::invalid(
            name,
            format!("[{}, {}]", r[0], r[1]),
            "must be [lo, hi] with lo <= hi",
        ));
    }
    Ok(())
}

/// Merges `patch` into `base`: objects key by key (recursively), anything else replaced.
fn merge(base: &mut Value, patch: Value) {
    match (base, patch) {
        (Value::Object(b), Value::Object(p)) => {
            for (k, v) in p {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, p) => *slot = p,
    }
}

/// Choices for one reset (Gymnasium's `options`); each pins what would otherwise be sampled.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ResetOptions {
    /// Approach speed, m/s.
    pub speed: Option<f64>,
    /// Terrain roughness D (overrides the randomised value).
    pub roughness: Option<f64>,
    /// Factor values by name (`crate::randomization::thesis_factors`), overriding the sampled ones.
    pub factors: BTreeMap<String, f64>,
    /// Robot parameters by dotted name, applied last (`RobotParams::set`).
    pub params: BTreeMap<String, Value>,
    /// Obstacle range, m.
    pub obstacle_range: Option<f64>,
    /// Obstacle width, m.
    pub obstacle_width: Option<f64>,
    /// Obstacle lateral offset, m.
    pub obstacle_offset: Option<f64>,
    /// Turn direction (`left` or `right`).
    pub turn_direction: Option<TurnDirection>,
    /// Terrain seed.
    pub terrain_seed: Option<u64>,
}

impl ResetOptions {
    /// Parses a JSON object (`null` or empty: no options); unknown keys are errors.
    pub fn from_json(text: &str) -> Result<Self> {
        let v: Value = serde_json::from_str(text).map_err(|e| SimError::Parse {
            what: "reset options".into(),
            detail: e.to_string(),
        })?;
        if v.is_null() {
            return Ok(Self::default());
        }
        let o: ResetOptions = crate::error::from_json_value("reset options", v)?;
        o.validate()?;
        Ok(o)
    }

    /// Checks the numbers (finite; speed, obstacle range and width > 0; D in (2, 3)).
    pub fn validate(&self) -> Result<()> {
        if let Some(v) = self.speed {
            check_positive("options.speed", v)?;
        }
        if let Some(d) = self.roughness {
            check_open_interval("options.roughness", d, 2.0, 3.0)?;
        }
        for (k, v) in &self.factors {
            check_finite(&format!("options.factors.{k}"), *v)?;
            factor_index(k)?;
        }
        if let Some(v) = self.obstacle_range {
            // A leading edge at or behind the robot's front would count as already passed.
            check_positive("options.obstacle_range", v)?;
        }
        if let Some(v) = self.obstacle_width {
            check_positive("options.obstacle_width", v)?;
        }
        if let Some(v) = self.obstacle_offset {
            check_finite("options.obstacle_offset", v)?;
        }
        if self.turn_direction == Some(TurnDirection::Random) {
            return Err(SimError::invalid(
                "options.turn_direction",
                "random",
                "pin left or right",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_task_default_is_valid_and_round_trips() {
        for task in TaskKind::ALL {
            let c = EnvConfig::for_task(task);
            c.validate().unwrap();
            let dt = match task {
                TaskKind::Braking | TaskKind::Turning => crate::vehicle::DEFAULT_DT,
                _ => crate::env::tasks::OBSTACLE_PHYSICS_DT,
            };
            assert_eq!(c.physics_dt, dt);
            assert_eq!(c.substeps(), (0.02 / dt).round() as usize);
            let back = EnvConfig::from_json(&c.to_json()).unwrap();
            assert_eq!(back, c);
        }
    }

    #[test]
    fn merge_changes_only_what_is_given() {
        let c = EnvConfig::from_json(
            r#"{"task": "braking", "params": {"tire": {"friction": 0.8}}, "control_hz": 25}"#,
        )
        .unwrap();
        let d = EnvConfig::for_task(TaskKind::Braking);
        assert_eq!(c.params.tire.friction, 0.8);
        assert_eq!(c.params.tire.stiffness, d.params.tire.stiffness);
        assert_eq!(
            c.substeps() as f64,
            (0.04 / crate::vehicle::DEFAULT_DT).round()
        );
        assert_eq!(c.rewards, d.rewards);
    }

    #[test]
    fn bad_configs_name_the_field() {
        for (text, field) in [
            (r#"{"task": "drifting"}"#, "task"),
            (r#"{}"#, "task"),
            (r#"{"task": "bump", "contol_hz": 50}"#, "contol_hz"),
            (r#"{"task": "bump", "control_hz": 30}"#, "control_hz"),
            (r#"{"task": "bump", "physics_dt": 0.01}"#, "physics_dt"),
            (
                r#"{"task": "bump", "terrain": {"roughness": 3.5}}"#,
                "terrain.roughness",
            ),
            (
                r#"{"task": "bump", "task_settings": {"speed": [4, 3]}}"#,
                "task_settings.speed",
            ),
            (
                r#"{"task": "bump", "params": {"body": {"mass": -2}}}"#,
                "body.mass",
            ),
            (
                r#"{"task": "bump", "randomization": {"distribution": {"kind": "normal", "uncertainty": 2}}}"#,
                "uncertainty",
            ),
        ] {
            let err = EnvConfig::from_json(text).unwrap_err().to_string();
            assert!(err.contains(field), "{text}: {err}");
        }
    }

    #[test]
    fn reset_options_reject_unknown_keys_and_bad_numbers() {
        assert_eq!(
            ResetOptions::from_json("null").unwrap(),
            ResetOptions::default()
        );
        let o = ResetOptions::from_json(r#"{"speed": 3.5, "factors": {"ground_friction": 0.7}}"#)
            .unwrap();
        assert_eq!(o.speed, Some(3.5));
        for (text, field) in [
            (r#"{"sped": 3}"#, "sped"),
            (r#"{"speed": -1}"#, "options.speed"),
            (r#"{"roughness": 2.0}"#, "options.roughness"),
            (r#"{"factors": {"friction": 1}}"#, "friction"),
        ] {
            let err = ResetOptions::from_json(text).unwrap_err().to_string();
            assert!(err.contains(field), "{text}: {err}");
        }
    }
}
