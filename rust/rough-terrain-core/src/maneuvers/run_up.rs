//! The run-up that starts every maneuver and every episode: the robot placed over a start pose
//! moving at the approach speed with rolling wheels (`Simulator::place`), then held at that
//! speed by the eq. 3.2 controller for a settling time, so that the suspension, the tire slip
//! states and a sensor chain fed from the steps reach their rolling equilibrium. Braking,
//! turning, the environments' reset and nominal turn, and the outcome-band snapshots all start
//! this way.

use std::sync::Arc;

use crate::actuators::DriveCommand;
use crate::error::Result;
use crate::params::RobotParams;
use crate::terrain::Surface;
use crate::vehicle::{ContactUpdate, Effects, Integrator, Outputs, Simulator};

/// How a simulator integrates: its step, scheme and contact search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Integration {
    /// Integrator step, s.
    pub dt: f64,
    /// Integration scheme.
    pub integrator: Integrator,
    /// How often the wheel contacts are searched within a step.
    pub contact_update: ContactUpdate,
}

impl Integration {
    /// The default scheme and contact search at step `dt`.
    pub fn at(dt: f64) -> Self {
        Self {
            dt,
            integrator: Integrator::default(),
            contact_update: ContactUpdate::default(),
        }
    }
}

/// One run-up (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RunUp {
    /// Start pose: CG x and y, m, and heading, rad.
    pub start: [f64; 3],
    /// Approach speed, held by the speed controller, m/s.
    pub speed: f64,
    /// Steering servo command held during the run-up, rad.
    pub steer: f64,
    /// Duration, s (rounded to whole steps).
    pub time: f64,
}

impl RunUp {
    /// A new simulator of `params` and `effects` on `terrain`, run up; `on_step` sees the
    /// outputs of every step of the run-up (the environments feed their accelerometer from
    /// them). Errors: invalid settings, or a divergence during the run-up.
    pub fn simulate<S: Surface + ?Sized>(
        &self,
        params: &RobotParams,
        effects: Effects,
        terrain: Arc<S>,
        integration: Integration,
        on_step: impl FnMut(&Outputs),
    ) -> Result<Simulator<S>> {
        let mut sim = Simulator::new(params, effects, terrain, integration.dt)?;
        sim.set_integrator(integration.integrator);
        sim.set_contact_update(integration.contact_update);
        self.run(&mut sim, on_step)?;
        Ok(sim)
    }

    /// Places `sim` at the start and runs it up (see [`RunUp::simulate`]).
    pub fn run<S: Surface + ?Sized>(
        &self,
        sim: &mut Simulator<S>,
        mut on_step: impl FnMut(&Outputs),
    ) -> Result<()> {
        sim.place(self.start[0], self.start[1], self.start[2], self.speed)?;
        sim.set_drive(DriveCommand::SpeedControl { v_des: self.speed })?;
        sim.set_steer(self.steer)?;
        for _ in 0..(self.time / sim.dt()).round() as u64 {
            on_step(sim.step()?);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::Terrain;

    #[test]
    fn a_run_up_ends_at_speed_after_its_steps() {
        let run_up = RunUp {
            start: [0.5, -0.2, 0.3],
            speed: 3.0,
            steer: 0.0,
            time: 0.1,
        };
        let mut steps = 0;
        let sim = run_up
            .simulate(
                &RobotParams::default(),
                Effects::default(),
                Arc::new(Terrain::flat()),
                Integration::at(2e-3),
                |_| steps += 1,
            )
            .unwrap();
        assert_eq!(steps, 50);
        assert_eq!(sim.steps(), 50);
        assert!(
            (sim.forward_speed() - 3.0).abs() < 0.05,
            "{}",
            sim.forward_speed()
        );
        let yaw = sim.euler_angles().2;
        assert!((yaw - 0.3).abs() < 1e-3, "{yaw}");
        assert_eq!(
            sim.inputs().drive,
            DriveCommand::SpeedControl { v_des: 3.0 }
        );
    }
}
