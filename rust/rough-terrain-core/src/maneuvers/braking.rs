//! Emergency braking (thesis section 4.2.1, figure 4.1): from speed V_i the rear wheels are
//! locked by a proportional controller on their spin rate; the robot skids to a stop and the
//! stopping distance is recorded.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::actuators::DriveCommand;
use crate::error::{check_finite, check_positive, Result};
use crate::maneuvers::history::History;
use crate::maneuvers::run_up::{Integration, RunUp};
use crate::params::RobotParams;
use crate::terrain::Surface;
use crate::vehicle::{ContactUpdate, Effects, Integrator, Simulator};

/// Settings of one braking run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BrakingConfig {
    /// Initial speed V_i, m/s (section 4.3.3: 4 m/s).
    pub speed: f64,
    /// Start position of the CG, m.
    pub start: [f64; 2],
    /// Heading, rad.
    pub heading: f64,
    /// Time spent under the eq. 3.2 speed controller at V_i before the brakes lock, so that the
    /// suspension and tires reach their rolling equilibrium, s.
    pub settle_time: f64,
    /// The run ends when the CG's horizontal velocity along its direction at brake application
    /// falls below this, m/s: the forward motion has ended. (Not the speed itself: on a slope
    /// the robot, braked on its rear wheels only, can roll back after stopping, and whether its
    /// speed dips below a threshold at the turnaround is then a matter of a few mm/s of
    /// sideways drift, which made the stopping distance jump by the roll-back.)
    pub stop_speed: f64,
    /// Longest braking time before the run is declared unfinished, s.
    pub max_time: f64,
    /// Integrator step, s.
    pub dt: f64,
    /// Integration scheme (`tests/convergence.rs` justifies the default at `dt`).
    pub integrator: Integrator,
    /// How often the wheel contacts are searched within a step.
    pub contact_update: ContactUpdate,
    /// Record a history row every this many steps (0: no history).
    pub record_every: usize,
}

impl Default for BrakingConfig {
    fn default() -> Self {
        Self {
            speed: 4.0,
            start: [0.0, 0.0],
            heading: 0.0,
            settle_time: 0.3,
            stop_speed: 0.01,
            max_time: 10.0,
            dt: crate::vehicle::DEFAULT_DT,
            integrator: Integrator::default(),
            contact_update: ContactUpdate::default(),
            record_every: 0,
        }
    }
}

/// Outcome of a braking run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BrakingResult {
    /// Horizontal distance of the CG from brake application to stop, m.
    pub stopping_distance: f64,
    /// Time from brake application to stop, s.
    pub stopping_time: f64,
    /// Whether the robot stopped within `max_time`.
    pub stopped: bool,
    /// Whether the chassis struck the terrain.
    pub chassis_strike: bool,
    /// Ideal channels (empty unless `record_every > 0`); time 0 is brake application.
    pub history: History,
}

/// Runs one emergency stop.
pub fn braking<S: Surface + ?Sized>(
    params: &RobotParams,
    effects: Effects,
    terrain: Arc<S>,
    cfg: &BrakingConfig,
) -> Result<BrakingResult> {
    check_positive("speed", cfg.speed)?;
    check_finite("start[0]", cfg.start[0])?;
    check_finite("start[1]", cfg.start[1])?;
    check_positive("stop_speed", cfg.stop_speed)?;
    check_positive("max_time", cfg.max_time)?;
    crate::error::check_non_negative("settle_time", cfg.settle_time)?;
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
    let t0 = sim.time();
    let p0 = sim.state().position();
    let stop = ForwardStop::at(&sim);
    sim.set_drive(DriveCommand::LockRear)?;
    let mut history = History::default();
    let max_steps = (cfg.max_time / cfg.dt).ceil() as u64;
    let mut stopped = false;
    let mut strike = false;
    for k in 0..max_steps {
        if cfg.record_every > 0 && k % cfg.record_every as u64 == 0 {
            history.record(&sim);
        }
        sim.step()?;
        strike |= sim.outputs().chassis_force > 0.0;
        if stop.reached(&sim, cfg.stop_speed) {
            stopped = true;
            break;
        }
    }
    if let Some(t) = history.columns.first_mut() {
        t.iter_mut().for_each(|v| *v -= t0);
    }
    let p1 = sim.state().position();
    Ok(BrakingResult {
        stopping_distance: (p1[0] - p0[0]).hypot(p1[1] - p0[1]),
        stopping_time: sim.time() - t0,
        stopped,
        chassis_strike: strike,
        history,
    })
}

/// The CG's horizontal velocity in world axes, m/s.
pub fn horizontal_velocity<S: Surface + ?Sized>(sim: &Simulator<S>) -> nalgebra::Vector2<f64> {
    let v = sim.state().velocity_body();
    let vw = sim.orientation() * nalgebra::Vector3::new(v[0], v[1], v[2]);
    nalgebra::Vector2::new(vw.x, vw.y)
}

/// The end of a stop: the CG's horizontal velocity along its direction of travel when the
/// brakes were applied falls below a threshold (see [`BrakingConfig::stop_speed`]).
#[derive(Debug, Clone, Copy)]
pub struct ForwardStop {
    ahead: nalgebra::Vector2<f64>,
}

impl ForwardStop {
    /// Takes the direction of travel of `sim` now.
    pub fn at<S: Surface + ?Sized>(sim: &Simulator<S>) -> Self {
        let travel = horizontal_velocity(sim);
        Self {
            ahead: travel / travel.norm().max(f64::MIN_POSITIVE),
        }
    }

    /// Whether the forward motion of `sim` has fallen below `stop_speed`, m/s.
    pub fn reached<S: Surface + ?Sized>(&self, sim: &Simulator<S>, stop_speed: f64) -> bool {
        horizontal_velocity(sim).dot(&self.ahead) < stop_speed
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::Terrain;
    use crate::vehicle::state::VEL;

    #[test]
    fn the_stop_is_the_end_of_the_forward_motion() {
        let mut sim = Simulator::new(
            &RobotParams::default(),
            Effects::default(),
            Arc::new(Terrain::flat()),
            1e-3,
        )
        .unwrap();
        // Heading 30°, moving forward: the direction of travel is the heading.
        sim.place(0.0, 0.0, std::f64::consts::FRAC_PI_6, 2.0)
            .unwrap();
        let stop = ForwardStop::at(&sim);
        let with_velocity = |sim: &mut Simulator<Terrain>, v: [f64; 3]| {
            let mut st = *sim.state();
            st.0[VEL..VEL + 3].copy_from_slice(&v);
            sim.set_state(st).unwrap();
        };
        assert!(!stop.reached(&sim, 0.01));
        with_velocity(&mut sim, [0.05, 0.0, 0.0]);
        assert!(!stop.reached(&sim, 0.01));
        // Rolling back at 0.5 m/s, or sliding sideways at 0.5 m/s: the forward motion has
        // ended although the speed is well above the threshold.
        with_velocity(&mut sim, [-0.5, 0.0, 0.0]);
        assert!(stop.reached(&sim, 0.01));
        with_velocity(&mut sim, [0.0, 0.5, 0.0]);
        assert!(stop.reached(&sim, 0.01));
        assert!((horizontal_velocity(&sim).norm() - 0.5).abs() < 1e-12);
    }
}
