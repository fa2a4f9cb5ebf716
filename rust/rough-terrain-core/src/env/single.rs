//! One environment: a [`Simulator`] on a [`Terrain`], the task's state and its own RNG streams.
//!
//! # Episodes
//! [`Env::reset`] draws, from the environment's ChaCha8 stream and in this fixed order, the
//! Table 4.1 factor values ([`Randomizer::sample`]), the approach speed, the obstacle's range,
//! width and lateral offset, the turn direction, the terrain seed and the seed of the sensor
//! noise stream; every draw is made even when pinned, so pinning one value does not shift the
//! others. The unmodelled-effect parameters of `randomization.effects` are drawn last, in the
//! list's order, from their own stream (the noise seed's ChaCha8 stream number 1, the noise
//! being stream 0), so configuring them leaves every other draw of every episode as it was.
//! Options then pin what they name (`params` also the drawn effect parameters). The robot is
//! placed at the start (the world origin, heading +x) moving at the approach speed, runs
//! straight for `settle_time` under the eq. 3.2 speed controller (the suspension and tires
//! reach their rolling equilibrium, the sensor chain fills), and is then handed over to the
//! agent: that instant is time 0 of the episode.
//!
//! # Seeding
//! `reset(Some(seed))` restarts the stream from `seed`; `reset(None)` continues it, so a
//! sequence of episodes after one seeded reset is reproducible (Gymnasium's semantics). No
//! global RNG is used anywhere.
//!
//! # Steps
//! [`Env::step`] clips the action to [-1, 1]² (out-of-range values are legal and clipped; NaN
//! or infinite values are errors), maps it through the actuator models (drive:
//! `DriveCommand::Throttle` or the lock brake, see [`DriveMapping`]; steering:
//! `steer_command_from_normalized`), holds it for the physics substeps of one control period,
//! then evaluates the reward terms (the common ones here, the task's own from its unit in
//! [`super::tasks`]) and the end tests in this order: divergence (truncation), obstacle
//! collision, rollover, chassis strike, leaving the area, spin, the task's own success or
//! failure, the time limit (truncation).

use std::sync::Arc;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::config::{DriveMapping, EnvConfig, GroundKind, ResetOptions, TurnDirection};
use super::footprint::Footprint;
use super::observation::{ObservationLayout, LATERAL_BOUND, SCAN_OFFSET, TASK_OFFSET};
use super::outcome::{
    EndReason, NUM_TERMS, TERM_CONTROL, TERM_FAILURE, TERM_IMPACT, TERM_SUCCESS, TERM_TIME,
};
use super::tasks::{self, NominalCache, ObsView, Scene, Start, StepView, TaskState};
use crate::actuators::{steer_command_from_normalized, DriveCommand};
use crate::error::{Result, SimError};
use crate::maneuvers::{Integration, RunUp};
use crate::numerics::{uniform_in, unit_uniform, wrap_angle};
use crate::params::{RobotParams, GRAVITY};
use crate::randomization::{
    apply, factor_index, EffectRandomizer, Randomizer, TerrainMode, NUM_FACTORS,
};
use crate::sensors::Accelerometer;
use crate::terrain::{midpoint_displacement_in, Heightfield, Surface, Terrain};
use crate::unmodelled::NUM_UNMODELLED_PARAMS;
use crate::vehicle::state::{OMEGA, SPIN_RATE, STEER, SUSP, VEL, WHEELS};
use crate::vehicle::Simulator;

/// What was drawn (and pinned) for one episode; reported in `info` at reset.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EpisodeSample {
    /// Table 4.1 factor values, in `thesis_factors()` order (D last).
    pub factors: [f64; NUM_FACTORS],
    /// Approach speed, m/s.
    pub speed: f64,
    /// Nominal gap from the robot's front to the obstacle at the hand-over, m.
    pub obstacle_range: f64,
    /// Width of the Braking/Turning obstacle, m.
    pub obstacle_width: f64,
    /// Lateral offset of that obstacle, m.
    pub obstacle_offset: f64,
    /// +1 for a left turn, -1 for a right turn.
    pub turn_direction: f64,
    /// Seed of the fractal terrain.
    pub terrain_seed: u64,
    /// The episode's unmodelled-effect parameters (drawn or as configured), in registry order
    /// (`unmodelled::UnmodelledParams::values`).
    pub effects: [f64; NUM_UNMODELLED_PARAMS],
}

/// Outcome of one control step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepResult {
    /// Sum of the reward terms.
    pub reward: f64,
    /// The episode reached a terminal state.
    pub terminated: bool,
    /// The episode was cut short (time limit, divergence).
    pub truncated: bool,
    /// Why it ended (`Running` if it did not).
    pub end: EndReason,
}

/// Running measures of the current episode, for `info`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeStatus {
    /// Control steps since the hand-over.
    pub steps: u64,
    /// Time since the hand-over, s.
    pub time: f64,
    /// Horizontal distance travelled by the CG since the hand-over (path length), m.
    pub distance: f64,
    /// Heading change since the hand-over, rad (unwrapped).
    pub heading_change: f64,
    /// Turning: the normalised RMS path error of eq. 4.1 over the control instants so far;
    /// NaN for the other tasks.
    pub path_error: f64,
    /// Largest specific-force magnitude at the accelerometer mount so far (ideal), g.
    pub peak_g: f64,
    /// Why the episode ended.
    pub end: EndReason,
    /// The divergence message, when the episode was truncated by one.
    pub divergence: Option<String>,
}

/// Robot and scene geometry for rendering.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RenderState {
    /// CG position, m.
    pub position: [f64; 3],
    /// Roll, pitch, yaw, rad.
    pub euler: [f64; 3],
    /// Steering servo angle, rad.
    pub steer: f64,
    /// Footprint corners (front left, front right, rear right, rear left), m.
    pub footprint: [[f64; 2]; 4],
    /// Wheel centres in the world, m.
    pub wheels: [[f64; 3]; WHEELS],
    /// Wheel radius, m.
    pub wheel_radius: f64,
    /// Obstacle footprints `[x0, x1, y0, y1]` and heights (negative for a ditch), m.
    pub obstacles: Vec<([f64; 4], f64)>,
    /// Allowed area `[x0, x1, y0, y1]`, m.
    pub area: [f64; 4],
    /// Turning: the nominal path in the world, m.
    pub nominal_path: Vec<[f64; 2]>,
    /// Time since the hand-over, s.
    pub time: f64,
}

struct Episode {
    sim: Simulator<Terrain>,
    sensor: Accelerometer,
    sample: EpisodeSample,
    footprint: Footprint,
    /// The obstacle's leading and trailing edges (x) and the rectangle the footprint must not
    /// touch (Braking, Turning).
    obstacle_x: [f64; 2],
    block: Option<super::footprint::Rect>,
    task: TaskState,
    /// Hand-over pose: x, y, yaw.
    origin: [f64; 3],
    steps: u64,
    prev_action: [f64; 2],
    accel: [f64; 3],
    xy_prev: [f64; 2],
    yaw_prev: f64,
    heading: f64,
    distance: f64,
    peak_g: f64,
    terms: [f64; NUM_TERMS],
    end: EndReason,
    divergence: Option<String>,
}

/// One environment (see the module docs).
pub struct Env {
    config: Arc<EnvConfig>,
    layout: Arc<ObservationLayout>,
    randomizer: Randomizer,
    effect_randomizer: EffectRandomizer,
    nominals: Arc<NominalCache>,
    substeps: usize,
    control_dt: f64,
    rng: ChaCha8Rng,
    noise_rng: ChaCha8Rng,
    raw: Vec<f64>,
    /// The last observation written (zeros before the first), for a reset that diverges.
    last_obs: Vec<f32>,
    heightfield: Option<(u64, u64, Arc<Heightfield>)>,
    ep: Option<Episode>,
    /// The episode whose run-up diverged at the last reset (there is no `ep` then).
    failed_start: Option<FailedStart>,
    /// How the current episode (or failed start) came about, for [`Env::state`].
    log: Option<EpisodeLog>,
}

/// The position of a ChaCha stream: seed, stream and word position (as two halves, high first,
/// since JSON numbers stop at 64 bits).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
struct RngPosition {
    seed: [u8; 32],
    stream: u64,
    word_pos: [u64; 2],
}

impl RngPosition {
    fn of(rng: &ChaCha8Rng) -> Self {
        let w = rng.get_word_pos();
        Self {
            seed: rng.get_seed(),
            stream: rng.get_stream(),
            word_pos: [(w >> 64) as u64, w as u64],
        }
    }

    fn build(&self) -> ChaCha8Rng {
        let mut rng = ChaCha8Rng::from_seed(self.seed);
        rng.set_stream(self.stream);
        rng.set_word_pos(((self.word_pos[0] as u128) << 64) | self.word_pos[1] as u128);
        rng
    }
}

/// The current episode as the reset that started it and the steps taken since: replaying them
/// rebuilds the simulator, sensor chain, task state, counters and noise stream bit for bit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct EpisodeLog {
    /// The episode stream just before the reset's draws (after its seeding).
    rng: RngPosition,
    options: ResetOptions,
    /// The last observation before the reset (what a diverged run-up writes).
    obs_before: Vec<f32>,
    actions: Vec<[f32; 2]>,
}

/// A complete, serialisable state of an [`Env`] ([`Env::state`], [`Env::from_state`]): the
/// configuration, the episode stream's position, and the current episode as its reset and
/// actions. The terrain and the nominal turn are rebuilt from their seeds, not stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvState {
    config: EnvConfig,
    rng: RngPosition,
    last_obs: Vec<f32>,
    episode: Option<EpisodeLog>,
}

impl EnvState {
    /// JSON text of the state.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("an env state serialises")
    }

    /// Parses [`EnvState::to_json`]'s text.
    pub fn from_json(text: &str) -> Result<Self> {
        crate::error::parse_json("env state", text)
    }
}

/// A reset whose run-up diverged: what it drew and the divergence.
#[derive(Debug, Clone)]
struct FailedStart {
    sample: EpisodeSample,
    divergence: String,
}

impl std::fmt::Debug for Env {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Env")
            .field("task", &self.config.task)
            .field("obs_dim", &self.layout.dim())
            .field("steps", &self.ep.as_ref().map(|e| e.steps))
            .finish()
    }
}

impl Env {
    /// An environment for `config` (validated). Call [`Env::reset`] before stepping.
    pub fn new(config: EnvConfig) -> Result<Self> {
        config.validate()?;
        let layout = Arc::new(ObservationLayout::new(&config));
        Self::with_shared(Arc::new(config), layout, Arc::new(NominalCache::default()))
    }

    /// An environment sharing a validated configuration, layout and nominal-turn cache (the
    /// vector engine builds its sub-environments this way).
    pub(crate) fn with_shared(
        config: Arc<EnvConfig>,
        layout: Arc<ObservationLayout>,
        nominals: Arc<NominalCache>,
    ) -> Result<Self> {
        let randomizer = Randomizer::new(&config.randomization)?;
        let effect_randomizer = EffectRandomizer::new(&config.randomization.effects)?;
        let substeps = config.substeps();
        let control_dt = config.control_dt();
        let dim = layout.dim();
        Ok(Self {
            config,
            layout,
            randomizer,
            effect_randomizer,
            nominals,
            substeps,
            control_dt,
            rng: ChaCha8Rng::seed_from_u64(0),
            noise_rng: ChaCha8Rng::seed_from_u64(0),
            raw: vec![0.0; dim],
            last_obs: vec![0.0; dim],
            heightfield: None,
            ep: None,
            failed_start: None,
            log: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// The observation layout.
    pub fn layout(&self) -> &ObservationLayout {
        &self.layout
    }

    /// Length of the observation vector.
    pub fn obs_dim(&self) -> usize {
        self.layout.dim()
    }

    /// Control period, s.
    pub fn control_dt(&self) -> f64 {
        self.control_dt
    }

    /// Starts an episode (see the module docs) and writes its first observation into `obs`
    /// (length [`Env::obs_dim`]). A divergence during the run-up is an error
    /// (`SimError::Diverged`); the environment then has no episode, [`Env::status`] reports
    /// the divergence, `obs` holds the last valid observation (zeros before the first), and the
    /// next reset continues the RNG stream.
    pub fn reset(
        &mut self,
        seed: Option<u64>,
        options: &ResetOptions,
        obs: &mut [f32],
    ) -> Result<()> {
        self.check_obs_len(obs)?;
        options.validate()?;
        if let Some(s) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(s);
        }
        let rng_at_reset = RngPosition::of(&self.rng);
        let c = self.config.clone();
        let ts = &c.task_settings;
        let mut factors = self
            .randomizer
            .sample(&c.params, c.terrain.roughness, &mut self.rng)?;
        let mut speed = uniform_in(&mut self.rng, ts.speed);
        let mut range = uniform_in(&mut self.rng, ts.obstacle_range);
        let mut width = uniform_in(&mut self.rng, ts.obstacle_width);
        let mut offset = uniform_in(&mut self.rng, ts.obstacle_offset);
        let dir_draw = unit_uniform(&mut self.rng);
        let mut terrain_seed = self.rng.next_u64();
        let noise_seed = self.rng.next_u64();
        let mut direction = match ts.turn_direction {
            TurnDirection::Left => 1.0,
            TurnDirection::Right => -1.0,
            TurnDirection::Random => {
                if dir_draw < 0.5 {
                    1.0
                } else {
                    -1.0
                }
            }
        };
        if let TerrainMode::Fixed { seed } = c.randomization.terrain {
            terrain_seed = seed;
        }
        for (name, v) in &options.factors {
            factors[factor_index(name)?] = *v;
        }
        if let Some(d) = options.roughness {
            factors[NUM_FACTORS - 1] = d;
        }
        speed = options.speed.unwrap_or(speed);
        range = options.obstacle_range.unwrap_or(range);
        width = options.obstacle_width.unwrap_or(width);
        offset = options.obstacle_offset.unwrap_or(offset);
        if let Some(d) = options.turn_direction {
            direction = if d == TurnDirection::Right { -1.0 } else { 1.0 };
        }
        terrain_seed = options.terrain_seed.unwrap_or(terrain_seed);
        let (mut params, roughness) = apply(&c.params, c.terrain.roughness, &factors)?;
        if !self.effect_randomizer.is_empty() {
            let mut effect_rng = ChaCha8Rng::seed_from_u64(noise_seed);
            effect_rng.set_stream(1);
            self.effect_randomizer
                .sample(&mut params, &mut effect_rng)?;
        }
        for (name, value) in &options.params {
            params.set(name, value.clone())?;
        }
        self.noise_rng = ChaCha8Rng::seed_from_u64(noise_seed);
        let sample = EpisodeSample {
            factors,
            speed,
            obstacle_range: range,
            obstacle_width: width,
            obstacle_offset: offset,
            turn_direction: direction,
            terrain_seed,
            effects: params.unmodelled.values(),
        };
        debug_assert_eq!(roughness, factors[NUM_FACTORS - 1]);
        self.ep = None;
        self.failed_start = None;
        let max_steps = (c.time_limit / self.control_dt).ceil() as usize + 1;
        let log = EpisodeLog {
            rng: rng_at_reset,
            options: options.clone(),
            obs_before: self.last_obs.clone(),
            actions: Vec::with_capacity(max_steps),
        };
        self.log = None;
        match self.start_episode(&params, sample) {
            Ok(ep) => {
                self.ep = Some(ep);
                self.log = Some(log);
                self.observe(obs);
                Ok(())
            }
            Err(e @ SimError::Diverged { .. }) => {
                self.log = Some(log);
                // No episode: `status` reports the divergence, `obs` keeps the last valid
                // observation, and the next reset continues the stream.
                self.failed_start = Some(FailedStart {
                    sample,
                    divergence: e.to_string(),
                });
                obs.copy_from_slice(&self.last_obs);
                Err(e)
            }
            Err(e) => Err(e),
        }
    }

    fn ground(&mut self, roughness: f64, seed: u64) -> Result<Terrain> {
        let tc = &self.config.terrain;
        match tc.ground {
            GroundKind::Flat => Ok(Terrain::flat()),
            GroundKind::Fractal => {
                let key = (roughness.to_bits(), seed);
                let hf = match self.heightfield.take() {
                    Some((d, s, hf)) if (d, s) == key => hf,
                    last => {
                        // The last episode's terrain, if nothing else holds it any more (its
                        // simulator is gone), lends its arrays to the new one.
                        let storage = last
                            .and_then(|(_, _, hf)| Arc::try_unwrap(hf).ok())
                            .map(Heightfield::into_storage)
                            .unwrap_or_default();
                        let hf = midpoint_displacement_in(
                            storage,
                            tc.iterations,
                            roughness,
                            tc.size,
                            tc.amplitude,
                            seed,
                        )?;
                        Arc::new(hf.with_origin(tc.origin)?)
                    }
                };
                self.heightfield = Some((key.0, key.1, hf.clone()));
                Ok(Terrain::on_shared_heightfield(hf))
            }
        }
    }

    fn start_episode(&mut self, params: &RobotParams, sample: EpisodeSample) -> Result<Episode> {
        let c = self.config.clone();
        let footprint = Footprint::of(params);
        let mut terrain = self.ground(sample.factors[NUM_FACTORS - 1], sample.terrain_seed)?;
        // Where the robot's front will be at the hand-over on flat ground.
        let front = sample.speed * c.settle_time + footprint.front;
        let x_obs = front + sample.obstacle_range;
        let scene: Scene = tasks::scene(&c, &sample, x_obs)?;
        let obstacle_x = [scene.obstacle.x_start(), scene.obstacle.x_end()];
        terrain.push_obstacle(scene.obstacle);
        let mut sensor = Accelerometer::for_robot(params, c.physics_dt, c.sensor.accelerometer())?;
        sensor.reset([0.0, 0.0, GRAVITY]);
        let mut accel = [0.0, 0.0, GRAVITY];
        let run_up = RunUp {
            start: [0.0; 3],
            speed: sample.speed,
            steer: 0.0,
            time: c.settle_time,
        };
        let integration = Integration {
            integrator: c.integrator,
            ..Integration::at(c.physics_dt)
        };
        let noise_rng = &mut self.noise_rng;
        let sim = run_up.simulate(params, c.effects, Arc::new(terrain), integration, |out| {
            if let Some(s) = sensor.step(out.specific_force, noise_rng) {
                accel = s.specific_force;
            }
        })?;
        let p = sim.state().position();
        let yaw = sim.euler_angles().2;
        let origin = [p[0], p[1], yaw];
        let task = TaskState::start(&Start {
            config: &c,
            sample: &sample,
            sim: &sim,
            footprint: &footprint,
            scene: &scene,
            origin,
            nominals: &self.nominals,
        })?;
        Ok(Episode {
            sim,
            sensor,
            sample,
            footprint,
            obstacle_x,
            block: scene.block,
            task,
            origin,
            steps: 0,
            prev_action: [0.0, 0.0],
            accel,
            xy_prev: [p[0], p[1]],
            yaw_prev: yaw,
            heading: 0.0,
            distance: 0.0,
            peak_g: 0.0,
            terms: [0.0; NUM_TERMS],
            end: EndReason::Running,
            divergence: None,
        })
    }

    fn check_obs_len(&self, obs: &[f32]) -> Result<()> {
        if obs.len() != self.layout.dim() {
            return Err(SimError::invalid(
                "obs",
                format!("length {}", obs.len()),
                format!("must have obs_dim = {} entries", self.layout.dim()),
            ));
        }
        Ok(())
    }

    /// Checks an action: two finite numbers (out-of-range values are clipped by `step`).
    pub fn check_action(action: &[f32]) -> Result<()> {
        if action.len() != 2 {
            return Err(SimError::invalid(
                "action",
                format!("{} values", action.len()),
                "must have 2 entries (drive, steering)",
            ));
        }
        check_action_values(action, |k| format!("action[{k}]"))
    }

    /// Advances one control step with `action` = (drive, steering) and writes the next
    /// observation into `obs`. Errors: a non-finite action, a wrong `obs` length, or a step
    /// after the episode ended (call [`Env::reset`]).
    pub fn step(&mut self, action: [f32; 2], obs: &mut [f32]) -> Result<StepResult> {
        Self::check_action(&action)?;
        self.check_obs_len(obs)?;
        let c = self.config.clone();
        let substeps = self.substeps;
        let ep = match self.ep.as_mut() {
            Some(ep) if ep.end == EndReason::Running => ep,
            Some(_) => {
                return Err(SimError::invalid(
                    "step",
                    "after the episode ended",
                    "call reset() first",
                ))
            }
            None => {
                let when = if self.failed_start.is_some() {
                    "after a reset whose run-up diverged"
                } else {
                    "before the first reset"
                };
                return Err(SimError::invalid("step", when, "call reset() first"));
            }
        };
        let a = [
            (action[0] as f64).clamp(-1.0, 1.0),
            (action[1] as f64).clamp(-1.0, 1.0),
        ];
        let drive = match c.drive {
            DriveMapping::Throttle => DriveCommand::Throttle(a[0]),
            DriveMapping::LockBrake if a[0] < 0.0 => DriveCommand::LockRear,
            DriveMapping::LockBrake => DriveCommand::Throttle(a[0]),
        };
        let steer = steer_command_from_normalized(a[1], &ep.sim.model().params.steering);
        ep.sim.set_drive(drive)?;
        ep.sim.set_steer(steer)?;
        let mut strike = false;
        let mut peak: f64 = 0.0;
        for _ in 0..substeps {
            match ep.sim.step() {
                Ok(out) => {
                    let out = *out;
                    strike |= out.chassis_force > 0.0;
                    let f = out.specific_force;
                    peak = peak.max((f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt());
                    if let Some(s) = ep.sensor.step(f, &mut self.noise_rng) {
                        ep.accel = s.specific_force;
                    }
                    ep.task.substep(&ep.sim);
                }
                Err(e) => {
                    ep.divergence = Some(e.to_string());
                    break;
                }
            }
        }
        ep.steps += 1;
        let w = &c.rewards;
        let mut terms = [0.0; NUM_TERMS];
        terms[TERM_TIME] = -w.time;
        terms[TERM_CONTROL] =
            -w.control * ((a[0] - ep.prev_action[0]).powi(2) + (a[1] - ep.prev_action[1]).powi(2));
        ep.prev_action = a;
        // After a divergence the substeps' forces are meaningless: no impact term.
        if ep.divergence.is_none() {
            let peak_g = peak / GRAVITY;
            ep.peak_g = ep.peak_g.max(peak_g);
            terms[TERM_IMPACT] = -w.impact * (peak_g - w.impact_threshold_g).max(0.0);
        }

        let st = *ep.sim.state();
        let p = st.position();
        let q = ep.sim.orientation();
        let yaw = ep.sim.euler_angles().2;
        ep.heading += wrap_angle(yaw - ep.yaw_prev);
        ep.yaw_prev = yaw;
        let step_len = (p[0] - ep.xy_prev[0]).hypot(p[1] - ep.xy_prev[1]);
        ep.distance += step_len;
        ep.xy_prev = [p[0], p[1]];
        let v = st.velocity_body();
        let vw = tasks::world_velocity(&q, v);
        let t = ep.steps as f64 * self.control_dt;
        let view = StepView {
            config: &c,
            sim: &ep.sim,
            footprint: &ep.footprint,
            position: p,
            orientation: q,
            yaw,
            velocity: v,
            step_len,
            steps: ep.steps,
            heading: ep.heading,
            control_dt: self.control_dt,
        };
        ep.task.reward(&view, &mut terms);

        // Episode ends: the common ones, then the task's own, then the time limit.
        let term = &c.termination;
        let up_z = (q * Vector3::z()).z;
        let area = term.area;
        let hs = vw.x.hypot(vw.y);
        let end = if ep.divergence.is_some() {
            EndReason::Diverged
        } else if ep.block.is_some_and(|r| {
            ep.footprint
                .overlaps(p[0], p[1], yaw, term.collision_margin, &r)
        }) {
            EndReason::Collision
        } else if up_z < term.rollover_angle.cos() {
            EndReason::Rollover
        } else if strike && term.chassis_strike {
            EndReason::ChassisStrike
        } else if p[0] < area[0] || p[0] > area[1] || p[1] < area[2] || p[1] > area[3] {
            EndReason::LeftArea
        } else if hs > term.spin_min_speed && (v[1].abs().atan2(v[0].abs())) > term.spin_slip_angle
        {
            EndReason::Spin
        } else {
            match ep.task.end(&view) {
                EndReason::Running if t >= c.time_limit - 1e-9 => EndReason::TimeLimit,
                own => own,
            }
        };
        if end.is_success() {
            terms[TERM_SUCCESS] = w.success;
        }
        if end.is_failure() {
            terms[TERM_FAILURE] = -w.failure;
        }
        ep.terms = terms;
        ep.end = end;
        let reward = terms.iter().sum();
        self.observe(obs);
        if let Some(log) = self.log.as_mut() {
            log.actions.push(action);
        }
        Ok(StepResult {
            reward,
            terminated: end.is_termination(),
            truncated: end.is_truncation(),
            end,
        })
    }

    /// The environment's complete state: restored by [`Env::from_state`], it continues with the
    /// same bits as this one.
    pub fn state(&self) -> EnvState {
        EnvState {
            config: (*self.config).clone(),
            rng: RngPosition::of(&self.rng),
            last_obs: self.last_obs.clone(),
            episode: self.log.clone(),
        }
    }

    /// An environment in `state` ([`Env::state`]): built from the configuration, its current
    /// episode replayed from the logged reset and actions (the physics is deterministic), then
    /// the episode stream put where it was.
    pub fn from_state(state: &EnvState) -> Result<Self> {
        let mut env = Self::new(state.config.clone())?;
        let dim = env.obs_dim();
        for (field, len) in [
            ("env state last_obs", state.last_obs.len()),
            (
                "env state episode.obs_before",
                state.episode.as_ref().map_or(dim, |l| l.obs_before.len()),
            ),
        ] {
            if len != dim {
                return Err(SimError::invalid(
                    field,
                    format!("length {len}"),
                    format!("must have obs_dim = {dim} entries"),
                ));
            }
        }
        if let Some(log) = &state.episode {
            env.rng = log.rng.build();
            env.last_obs.copy_from_slice(&log.obs_before);
            let mut obs = vec![0f32; dim];
            match env.reset(None, &log.options, &mut obs) {
                Ok(()) | Err(SimError::Diverged { .. }) => {}
                Err(e) => return Err(e),
            }
            for a in &log.actions {
                env.step(*a, &mut obs)?;
            }
        }
        env.rng = state.rng.build();
        env.last_obs.copy_from_slice(&state.last_obs);
        Ok(env)
    }

    /// Assembles the observation of the current state into `obs`.
    fn observe(&mut self, obs: &mut [f32]) {
        let c = &*self.config;
        let ep = self.ep.as_ref().expect("observe after reset");
        let raw = &mut self.raw;
        let st = ep.sim.state();
        let x = &st.0;
        let (roll, pitch, yaw) = ep.sim.euler_angles();
        raw[0..3].copy_from_slice(&x[VEL..VEL + 3]);
        raw[3] = roll;
        raw[4] = pitch;
        raw[5..8].copy_from_slice(&x[OMEGA..OMEGA + 3]);
        raw[8..11].copy_from_slice(&ep.accel);
        raw[11..15].copy_from_slice(&x[SPIN_RATE..SPIN_RATE + 4]);
        raw[15..19].copy_from_slice(&x[SUSP..SUSP + 4]);
        raw[19] = x[STEER];
        let p = st.position();
        let front = ep
            .footprint
            .corners(p[0], p[1], yaw, 0.0)
            .iter()
            .map(|c| c[0])
            .fold(f64::NEG_INFINITY, f64::max);
        let task = &mut raw[TASK_OFFSET..SCAN_OFFSET];
        task[0] = ep.obstacle_x[0] - front;
        match ep.block {
            Some(r) => {
                task[1] = r.y1 - p[1];
                task[2] = r.y0 - p[1];
            }
            None => {
                task[1] = LATERAL_BOUND;
                task[2] = -LATERAL_BOUND;
            }
        }
        let path = ep.task.observe_path(&ObsView {
            position: p,
            yaw,
            steps: ep.steps,
            heading: ep.heading,
            origin: ep.origin,
        });
        task[3..6].copy_from_slice(&path);
        task[6] = (ep.steps as f64 * self.control_dt / c.time_limit).min(1.0);
        let sc = &c.scan;
        if sc.rows > 0 {
            let (s, co) = yaw.sin_cos();
            let terrain = ep.sim.terrain();
            let z0 = terrain.height(p[0], p[1]);
            let mid = 0.5 * (sc.cols as f64 - 1.0);
            for r in 0..sc.rows {
                let bx = sc.start + r as f64 * sc.spacing_x;
                for col in 0..sc.cols {
                    let by = (mid - col as f64) * sc.spacing_y;
                    let wx = p[0] + co * bx - s * by;
                    let wy = p[1] + s * bx + co * by;
                    raw[SCAN_OFFSET + r * sc.cols + col] = terrain.height(wx, wy) - z0;
                }
            }
        }
        self.layout
            .write(&self.raw, c.sensor.noise, &mut self.noise_rng, obs);
        self.last_obs.copy_from_slice(obs);
    }

    /// What the current episode drew, or the episode whose run-up diverged at the last reset
    /// (`None` before the first reset).
    pub fn sample(&self) -> Option<&EpisodeSample> {
        match (&self.ep, &self.failed_start) {
            (Some(e), _) => Some(&e.sample),
            (None, Some(f)) => Some(&f.sample),
            (None, None) => None,
        }
    }

    /// The reward terms of the last step (zeros right after a reset).
    pub fn reward_terms(&self) -> [f64; NUM_TERMS] {
        self.ep.as_ref().map_or([0.0; NUM_TERMS], |e| e.terms)
    }

    /// Running measures of the current episode; after a reset whose run-up diverged, an
    /// episode of no steps that ended `Diverged` with the divergence message.
    pub fn status(&self) -> Option<EpisodeStatus> {
        if let (None, Some(f)) = (&self.ep, &self.failed_start) {
            return Some(EpisodeStatus {
                steps: 0,
                time: 0.0,
                distance: 0.0,
                heading_change: 0.0,
                path_error: f64::NAN,
                peak_g: 0.0,
                end: EndReason::Diverged,
                divergence: Some(f.divergence.clone()),
            });
        }
        let ep = self.ep.as_ref()?;
        let path_error = ep.task.path_error(ep.steps);
        Some(EpisodeStatus {
            steps: ep.steps,
            time: ep.steps as f64 * self.control_dt,
            distance: ep.distance,
            heading_change: ep.heading,
            path_error,
            peak_g: ep.peak_g,
            end: ep.end,
            divergence: ep.divergence.clone(),
        })
    }

    /// The simulator of the current episode.
    pub fn simulator(&self) -> Option<&Simulator<Terrain>> {
        self.ep.as_ref().map(|e| &e.sim)
    }

    /// Geometry for drawing the scene.
    pub fn render_state(&self) -> Option<RenderState> {
        let ep = self.ep.as_ref()?;
        let sim = &ep.sim;
        let p = sim.state().position();
        let (roll, pitch, yaw) = sim.euler_angles();
        let q = sim.orientation();
        let model = sim.model();
        let mut wheels = [[0.0; 3]; WHEELS];
        for (i, w) in wheels.iter_mut().enumerate() {
            let a = model.attach[i] + Vector3::z() * sim.state().suspension(i);
            let c = q * a;
            *w = [p[0] + c.x, p[1] + c.y, p[2] + c.z];
        }
        let obstacles = sim
            .terrain()
            .obstacles()
            .iter()
            .map(|o| {
                let [y0, y1] = o
                    .lateral_extent()
                    .unwrap_or([-LATERAL_BOUND, LATERAL_BOUND]);
                let h = match o.shape() {
                    crate::terrain::ObstacleShape::Bump { height, .. }
                    | crate::terrain::ObstacleShape::Ramp { height, .. } => height,
                    crate::terrain::ObstacleShape::Ditch { depth, .. } => -depth,
                };
                ([o.x_start(), o.x_end(), y0, y1], h)
            })
            .collect();
        let nominal_path = ep.task.nominal_path();
        let a = self.config.termination.area;
        Some(RenderState {
            position: p,
            euler: [roll, pitch, yaw],
            steer: sim.state().steer(),
            footprint: ep.footprint.corners(p[0], p[1], yaw, 0.0),
            wheels,
            wheel_radius: model.params.wheel.radius,
            obstacles,
            area: a,
            nominal_path,
            time: ep.steps as f64 * self.control_dt,
        })
    }
}

/// Checks that every action value is finite, the one check of actions (NaN or infinite values
/// are errors; out-of-range ones are legal and clipped by [`Env::step`]); `field` names value
/// k in the error.
pub(crate) fn check_action_values(actions: &[f32], field: impl Fn(usize) -> String) -> Result<()> {
    match actions.iter().position(|a| !a.is_finite()) {
        Some(k) => Err(SimError::invalid(
            field(k),
            actions[k],
            "must be finite (not NaN or infinite)",
        )),
        None => Ok(()),
    }
}
