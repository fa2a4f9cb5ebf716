//! Constant-speed turning (thesis section 4.2.2, figures 4.2-4.3): at V_i under the eq. 3.2
//! speed controller, the steering is stepped to θ_max with a cubic step, held for a fixed time
//! and returned; the path is compared with the nominal path by the normalised RMS error of
//! eq. 4.1.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::actuators::step_steer_command;
use crate::error::{check_finite, check_positive, Result, SimError};
use crate::maneuvers::history::History;
use crate::maneuvers::run_up::{Integration, RunUp};
use crate::numerics::wrap_angle;
use crate::params::RobotParams;
use crate::terrain::Surface;
use crate::vehicle::{ContactUpdate, Effects, Integrator};

/// Settings of one turn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TurningConfig {
    /// Speed V_i held by the speed controller, m/s (section 4.3.3: 4 m/s).
    pub speed: f64,
    /// Start position of the CG, m.
    pub start: [f64; 2],
    /// Initial heading, rad.
    pub heading: f64,
    /// Straight running under speed control before the steer step, s.
    pub settle_time: f64,
    /// Peak steer angle θ_max of the virtual centre wheel, rad (positive: left).
    ///
    /// **ASSUMPTION** 0.07 rad: the thesis gives no value. At 4 m/s its kinematic radius
    /// L / tan θ = 3.6 m asks 0.46 g of lateral acceleration, under the robot's static
    /// rollover threshold (T/2) / (r + h) = 0.66 g, so the nominal turn neither rolls nor
    /// spins, as section 4.2.2's "without rollover or spin" needs.
    pub theta_max: f64,
    /// Rise (and fall) time of the cubic step, s. **ASSUMPTION** 0.2 s.
    pub rise_time: f64,
    /// Hold time at θ_max, s: chosen so that the nominal robot on flat ground turns 90°
    /// (section 4.2.2); `tests` check the heading change.
    pub hold_time: f64,
    /// Path points N of eq. 4.1, equally spaced in time over the steer command.
    pub samples: usize,
    /// Integrator step, s.
    pub dt: f64,
    /// Integration scheme (`tests/convergence.rs` justifies the default at `dt`).
    pub integrator: Integrator,
    /// How often the wheel contacts are searched within a step.
    pub contact_update: ContactUpdate,
    /// Record a history row every this many steps (0: none).
    pub record_every: usize,
}

impl Default for TurningConfig {
    fn default() -> Self {
        Self {
            speed: 4.0,
            start: [0.0, 0.0],
            heading: 0.0,
            settle_time: 0.3,
            theta_max: 0.07,
            rise_time: 0.2,
            hold_time: 1.2,
            samples: 200,
            dt: crate::vehicle::DEFAULT_DT,
            integrator: Integrator::default(),
            contact_update: ContactUpdate::default(),
            record_every: 0,
        }
    }
}

impl TurningConfig {
    /// Duration of the steer command (rise, hold, fall), s.
    pub fn duration(&self) -> f64 {
        2.0 * self.rise_time + self.hold_time
    }
}

/// Outcome of a turn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TurningResult {
    /// Path of the CG at the N sample instants, relative to the position at steer start, m.
    pub path_x: Vec<f64>,
    /// See `path_x`.
    pub path_y: Vec<f64>,
    /// Heading change over the maneuver, rad.
    pub heading_change: f64,
    /// Largest |roll| during the turn, rad.
    pub max_roll: f64,
    /// Whether the robot rolled over (|roll| or |pitch| beyond 90°).
    pub rollover: bool,
    /// Ideal channels (empty unless `record_every > 0`).
    pub history: History,
}

/// Runs one turn.
pub fn turning<S: Surface + ?Sized>(
    params: &RobotParams,
    effects: Effects,
    terrain: Arc<S>,
    cfg: &TurningConfig,
) -> Result<TurningResult> {
    check_positive("speed", cfg.speed)?;
    check_finite("theta_max", cfg.theta_max)?;
    check_positive("rise_time", cfg.rise_time)?;
    crate::error::check_non_negative("hold_time", cfg.hold_time)?;
    if cfg.samples < 2 {
        return Err(SimError::invalid("samples", cfg.samples, "must be >= 2"));
    }
    let run_up = RunUp {
        start: [cfg.start[0], cfg.start[1], cfg.heading],
        speed: cfg.speed,
        steer: 0.0,
        time: cfg.settle_time,
    };
    let integration = Integration {
        dt: cfg.dt,
        integrator: cfg.integrator,
        contact_update: cfg.contact_update,
    };
    let mut sim = run_up.simulate(params, effects, terrain, integration, |_| {})?;
    let t_start = sim.time();
    let p0 = sim.state().position();
    let yaw0 = sim.euler_angles().2;
    let steps = (cfg.duration() / cfg.dt).round() as u64;
    let stride = steps as f64 / (cfg.samples - 1) as f64;
    let mut path_x = Vec::with_capacity(cfg.samples);
    let mut path_y = Vec::with_capacity(cfg.samples);
    let mut history = History::default();
    let mut max_roll: f64 = 0.0;
    let mut rollover = false;
    let mut yaw_prev = yaw0;
    let mut heading = 0.0;
    let mut next_sample = 0usize;
    for k in 0..=steps {
        if next_sample < cfg.samples && k as f64 + 1e-9 >= next_sample as f64 * stride {
            let p = sim.state().position();
            path_x.push(p[0] - p0[0]);
            path_y.push(p[1] - p0[1]);
            next_sample += 1;
        }
        if cfg.record_every > 0 && k % cfg.record_every as u64 == 0 {
            history.record(&sim);
        }
        if k == steps {
            break;
        }
        let t = sim.time() - t_start;
        sim.set_steer(step_steer_command(
            t,
            cfg.theta_max,
            0.0,
            cfg.rise_time,
            cfg.hold_time,
        ))?;
        sim.step()?;
        let (roll, pitch, yaw) = sim.euler_angles();
        max_roll = max_roll.max(roll.abs());
        rollover |=
            roll.abs() > std::f64::consts::FRAC_PI_2 || pitch.abs() > std::f64::consts::FRAC_PI_2;
        // Unwrap the yaw so that heading changes beyond ±π are counted.
        heading += wrap_angle(yaw - yaw_prev);
        yaw_prev = yaw;
    }
    Ok(TurningResult {
        path_x,
        path_y,
        heading_change: heading,
        max_roll,
        rollover,
        history,
    })
}

/// Normalised RMS path error of eq. 4.1: E = (1/S) √((1/N) Σ (x_i - x̄_i)² + (y_i - ȳ_i)²),
/// S the length of the path (x, y) and (x̄, ȳ) the nominal path at the same instants.
pub fn path_error(x: &[f64], y: &[f64], x_nom: &[f64], y_nom: &[f64]) -> Result<f64> {
    let n = x.len();
    if y.len() != n || x_nom.len() != n || y_nom.len() != n || n < 2 {
        return Err(SimError::invalid(
            "path",
            format!(
                "lengths {}, {}, {}, {}",
                n,
                y.len(),
                x_nom.len(),
                y_nom.len()
            ),
            "all four must have the same length >= 2",
        ));
    }
    let mut sq = 0.0;
    let mut length = 0.0;
    for i in 0..n {
        sq += (x[i] - x_nom[i]).powi(2) + (y[i] - y_nom[i]).powi(2);
        if i > 0 {
            length += (x[i] - x[i - 1]).hypot(y[i] - y[i - 1]);
        }
    }
    if length <= 0.0 {
        return Err(SimError::invalid("path", length, "path length must be > 0"));
    }
    Ok((sq / n as f64).sqrt() / length)
}
