//! `Turning-v0`: the 90° hard turn of section 4.2.2 past a short-range obstacle, tracking the
//! nominal path (the nominal robot's turn under the open-loop cubic steer command, computed
//! once per speed and shared). Reward: path tracking and speed tracking. Ends: at the end of
//! the nominal command, turn completed (heading change within tolerance) or incomplete.

use std::sync::{Arc, Mutex};

use super::{ObsView, Start, StepView, Task};
use crate::actuators::step_steer_command;
use crate::env::config::{EnvConfig, TurnDirection};
use crate::env::outcome::{EndReason, NUM_TERMS, TERM_SPEED, TERM_TRACKING};
use crate::error::{Result, SimError};
use crate::maneuvers::{Integration, RunUp};
use crate::numerics::wrap_angle;
use crate::params::RobotParams;
use crate::terrain::Terrain;
use crate::vehicle::Effects;

/// Turning's state: the nominal turn, the hand-over pose it is laid from and its direction,
/// the approach speed, and the sums of eq. 4.1's path error.
#[derive(Debug, Clone)]
pub(crate) struct Turning {
    nominal: Arc<NominalTurn>,
    origin: [f64; 3],
    direction: f64,
    speed: f64,
    path_sq: f64,
    path_len: f64,
}

impl Turning {
    /// The nominal path's point k in the world (hand-over pose and turn direction applied).
    #[inline]
    fn nominal_point(&self, k: usize) -> [f64; 2] {
        let [x0, y0, yaw0] = self.origin;
        let (s, c) = yaw0.sin_cos();
        let (nx, ny) = (self.nominal.x[k], self.direction * self.nominal.y[k]);
        [x0 + c * nx - s * ny, y0 + s * nx + c * ny]
    }
}

impl Task for Turning {
    fn defaults(c: &mut EnvConfig) {
        // Section 4.3.3: V_o = 4 m/s; the nominal turn clears an obstacle 3 m ahead.
        let s = &mut c.task_settings;
        s.speed = [4.0, 4.0];
        s.obstacle_range = [3.0, 3.0];
        s.obstacle_width = [0.8, 0.8];
        s.obstacle_offset = [0.0, 0.0];
        s.turn_direction = TurnDirection::Random;
        c.rewards.tracking = 1.0;
        c.rewards.speed = 0.2;
        c.time_limit = 2.5;
        c.terrain.size = 11.0;
        c.terrain.origin = [-1.0, -5.5];
        c.termination.area = [-0.5, 9.5, -5.0, 5.0];
    }

    fn start(start: &Start<'_>) -> Result<Self> {
        let c = start.config;
        let speed = start.sample.speed;
        let nominal = start
            .nominals
            .get(&c.params, c.effects, &TurnSpec::of(c, speed))?;
        Ok(Self {
            nominal,
            origin: start.origin,
            direction: start.sample.turn_direction,
            speed,
            path_sq: 0.0,
            path_len: 0.0,
        })
    }

    fn reward(&mut self, view: &StepView<'_>, terms: &mut [f64; NUM_TERMS]) {
        let w = &view.config.rewards;
        let p = view.position;
        let k = (view.steps as usize).min(self.nominal.steps());
        let target = self.nominal_point(k);
        let e2 = (p[0] - target[0]).powi(2) + (p[1] - target[1]).powi(2);
        self.path_sq += e2;
        self.path_len += view.step_len;
        terms[TERM_TRACKING] = -w.tracking * e2 / (w.tracking_scale * w.tracking_scale);
        let vs = self.speed;
        terms[TERM_SPEED] = -w.speed * ((view.velocity[0] - vs) / vs).powi(2);
    }

    fn end(&mut self, view: &StepView<'_>) -> EndReason {
        if (view.steps as usize) < self.nominal.steps() {
            return EndReason::Running;
        }
        let target = self.direction * self.nominal.heading_change();
        if (view.heading - target).abs() < view.config.task_settings.heading_tolerance {
            EndReason::TurnCompleted
        } else {
            EndReason::TurnIncomplete
        }
    }

    /// The next nominal path point in body axes and the nominal heading there minus the
    /// heading.
    #[inline]
    fn observe_path(&self, view: &ObsView) -> [f64; 3] {
        let k = (view.steps as usize + 1).min(self.nominal.steps());
        let target = self.nominal_point(k);
        let (bx, by) = view.to_body(target[0] - view.position[0], target[1] - view.position[1]);
        let heading = self.direction * self.nominal.heading[k];
        [bx, by, wrap_angle(heading - view.heading)]
    }

    /// Eq. 4.1 over the N = steps + 1 control instants so far (the first has zero error).
    fn path_error(&self, steps: u64) -> f64 {
        if steps > 0 && self.path_len > 0.0 {
            (self.path_sq / (steps + 1) as f64).sqrt() / self.path_len
        } else {
            f64::NAN
        }
    }

    fn nominal_path(&self) -> Vec<[f64; 2]> {
        (0..=self.nominal.steps())
            .map(|k| self.nominal_point(k))
            .collect()
    }
}

/// The nominal turn of section 4.2.2 for one speed: the nominal robot on flat ground under the
/// eq. 3.2 speed controller at V_i, steered open loop by the cubic step (figure 4.3), sampled
/// at the control instants after the hand-over. Positions and headings are relative to the
/// hand-over pose, for a left turn (mirror y and heading for a right one).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct NominalTurn {
    /// Speed V_i, m/s.
    pub speed: f64,
    /// Path x at control instant k = 0..=K, m.
    pub x: Vec<f64>,
    /// Path y, m.
    pub y: Vec<f64>,
    /// Heading change since the hand-over, rad (unwrapped).
    pub heading: Vec<f64>,
}

impl NominalTurn {
    /// Control steps K of the steer command.
    pub fn steps(&self) -> usize {
        self.x.len() - 1
    }

    /// Heading change at the end of the turn, rad.
    pub fn heading_change(&self) -> f64 {
        *self.heading.last().expect("non-empty")
    }

    /// Length of the nominal path, m.
    #[cfg(test)]
    pub fn length(&self) -> f64 {
        self.x
            .windows(2)
            .zip(self.y.windows(2))
            .map(|(x, y)| (x[1] - x[0]).hypot(y[1] - y[0]))
            .sum()
    }
}

/// Settings of a nominal turn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TurnSpec {
    /// Speed, m/s.
    pub speed: f64,
    /// Settling run before the hand-over, s.
    pub settle_time: f64,
    /// Physics step, s.
    pub physics_dt: f64,
    /// Physics steps per control step.
    pub substeps: usize,
    /// Peak steer angle, rad.
    pub theta_max: f64,
    /// Rise (and fall) time, s.
    pub rise_time: f64,
    /// Hold time, s.
    pub hold_time: f64,
}

impl TurnSpec {
    /// The nominal turn of `c`'s settings at `speed`.
    pub(crate) fn of(c: &EnvConfig, speed: f64) -> Self {
        let s = &c.task_settings;
        Self {
            speed,
            settle_time: c.settle_time,
            physics_dt: c.physics_dt,
            substeps: c.substeps(),
            theta_max: s.theta_max,
            rise_time: s.rise_time,
            hold_time: s.hold_time,
        }
    }
}

/// Simulates the nominal turn (see [`NominalTurn`]).
pub(crate) fn nominal_turn(
    params: &RobotParams,
    effects: Effects,
    spec: &TurnSpec,
) -> Result<NominalTurn> {
    let run_up = RunUp {
        start: [0.0; 3],
        speed: spec.speed,
        steer: 0.0,
        time: spec.settle_time,
    };
    let terrain = Arc::new(Terrain::flat());
    let mut sim = run_up.simulate(
        params,
        effects,
        terrain,
        Integration::at(spec.physics_dt),
        |_| {},
    )?;
    let control_dt = spec.substeps as f64 * spec.physics_dt;
    let duration = 2.0 * spec.rise_time + spec.hold_time.max(0.0);
    let k_max = (duration / control_dt).round().max(1.0) as usize;
    let p0 = sim.state().position();
    let yaw0 = sim.euler_angles().2;
    let (s0, c0) = yaw0.sin_cos();
    let mut x = vec![0.0];
    let mut y = vec![0.0];
    let mut heading = vec![0.0];
    let mut yaw_prev = yaw0;
    let mut psi = 0.0;
    let mut n = 0u64;
    for _ in 0..k_max {
        for _ in 0..spec.substeps {
            let t = n as f64 * spec.physics_dt;
            sim.set_steer(step_steer_command(
                t,
                spec.theta_max,
                0.0,
                spec.rise_time,
                spec.hold_time,
            ))?;
            sim.step()?;
            n += 1;
        }
        let p = sim.state().position();
        let (dx, dy) = (p[0] - p0[0], p[1] - p0[1]);
        x.push(c0 * dx + s0 * dy);
        y.push(-s0 * dx + c0 * dy);
        let yaw = sim.euler_angles().2;
        psi += wrap_angle(yaw - yaw_prev);
        yaw_prev = yaw;
        heading.push(psi);
    }
    Ok(NominalTurn {
        speed: spec.speed,
        x,
        y,
        heading,
    })
}

/// Nominal turns by speed, computed once and shared by the sub-environments of a vector env.
#[derive(Debug, Default)]
pub(crate) struct NominalCache {
    entries: Mutex<Vec<(u64, Arc<NominalTurn>)>>,
}

impl NominalCache {
    /// The nominal turn for `spec` (keyed by its speed; the other settings must not change
    /// between calls on one cache), computed on first use.
    pub fn get(
        &self,
        params: &RobotParams,
        effects: Effects,
        spec: &TurnSpec,
    ) -> Result<Arc<NominalTurn>> {
        let key = spec.speed.to_bits();
        let mut entries = self
            .entries
            .lock()
            .map_err(|_| SimError::invalid("nominal_cache", "poisoned", "a worker panicked"))?;
        if let Some((_, n)) = entries.iter().find(|(k, _)| *k == key) {
            return Ok(n.clone());
        }
        let n = Arc::new(nominal_turn(params, effects, spec)?);
        entries.push((key, n.clone()));
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuators::kinematic_turn_radius;
    use crate::maneuvers::TurningConfig;

    #[test]
    fn nominal_turn_turns_90_degrees_on_the_kinematic_radius() {
        // Section 4.2.2: the command was designed for a 90° heading change at 4 m/s. The hold
        // part of the path must lie near the kinematic circle of radius L / tan(θ_max).
        let p = RobotParams::default();
        let tc = TurningConfig::default();
        let spec = TurnSpec {
            speed: 4.0,
            settle_time: 0.2,
            physics_dt: 1e-3,
            substeps: 20,
            theta_max: tc.theta_max,
            rise_time: tc.rise_time,
            hold_time: tc.hold_time,
        };
        let n = nominal_turn(&p, Effects::default(), &spec).unwrap();
        assert_eq!(n.steps(), 80);
        let dpsi = n.heading_change();
        assert!((dpsi - std::f64::consts::FRAC_PI_2).abs() < 0.25, "{dpsi}");
        // Path length ~ V T.
        let len = n.length();
        assert!((len - 4.0 * 1.6).abs() < 0.3, "{len}");
        // Yaw rate during the hold against V / R (kinematic, no slip): within 20 %.
        let r = kinematic_turn_radius(tc.theta_max, &p.geometry);
        let k0 = 25; // 0.5 s: rise done
        let k1 = 65; // 1.3 s: before the fall
        let rate = (n.heading[k1] - n.heading[k0]) / ((k1 - k0) as f64 * 0.02);
        assert!(
            (rate / (4.0 / r) - 1.0).abs() < 0.2,
            "{rate} vs {}",
            4.0 / r
        );
    }
}
