//! The simulator: one robot on one terrain, stepped at a fixed integrator step.
//!
//! Deterministic by construction: the only randomness (sensor noise) comes from a ChaCha
//! stream seeded by the caller, the arithmetic is sequential, and snapshots capture every bit
//! of state including the noise stream's position, so restore-then-step reproduces the same
//! bits as never having stopped.

use std::sync::Arc;

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::actuators::{CommandDelay, DriveCommand};
use crate::error::{check_positive, Result, SimError};
use crate::params::RobotParams;
use crate::terrain::Surface;
use crate::vehicle::dynamics::{Inputs, Outputs};
use crate::vehicle::integrator::{check_state, step, Integrator};
use crate::vehicle::model::{Effects, VehicleModel};
use crate::vehicle::state::{State, POS, QUAT, RL, RR, SPIN_RATE, VEL, WHEELS};
use crate::vehicle::wheel::{ContactScratch, ContactUpdate};

/// Default integrator step, s (justified by the convergence study in `tests/convergence.rs`).
pub const DEFAULT_DT: f64 = 2.0e-3;

/// Everything needed to resume a run bit for bit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// Continuous state.
    pub state: State,
    /// Simulated time, s.
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// Commands in force.
    pub drive: DriveCommand,
    /// Steering command, rad.
    pub steer_command: f64,
    /// Time of the first chassis strike, if any.
    pub first_strike: Option<f64>,
    /// The integrator's memory: Adams-Bashforth 2's derivative at the previous step's start
    /// (absent: the next step is a midpoint step, as after a placement).
    #[serde(default)]
    pub history: Option<State>,
    /// The drive command's delay line (`unmodelled.drive_latency`), oldest first: the commands
    /// sent and not yet at the motor (absent without a delay, or before the first step).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command_delay: Option<Vec<DriveCommand>>,
}

/// One robot on one terrain.
#[derive(Debug, Clone)]
pub struct Simulator<S: Surface + ?Sized> {
    model: VehicleModel,
    terrain: Arc<S>,
    dt: f64,
    integrator: Integrator,
    state: State,
    time: f64,
    step: u64,
    inputs: Inputs,
    outputs: Outputs,
    first_strike: Option<f64>,
    scratch: ContactScratch,
    history: Option<State>,
    delay: CommandDelay,
}

impl<S: Surface + ?Sized> Simulator<S> {
    /// A robot with parameters `params` and `effects` on `terrain`, integrated at step `dt`.
    /// It starts at rest at the origin; call [`Simulator::place`] to put it somewhere.
    pub fn new(params: &RobotParams, effects: Effects, terrain: Arc<S>, dt: f64) -> Result<Self> {
        check_positive("dt", dt)?;
        if dt > 0.005 {
            return Err(SimError::invalid(
                "dt",
                dt,
                "must be <= 0.005 s for the tire and stop modes",
            ));
        }
        let model = VehicleModel::new(params, effects)?;
        let delay = CommandDelay::new(params.unmodelled.drive_latency.delay, dt);
        let mut sim = Self {
            model,
            terrain,
            dt,
            integrator: Integrator::default(),
            state: State::default(),
            time: 0.0,
            step: 0,
            inputs: Inputs::default(),
            outputs: Outputs::default(),
            first_strike: None,
            scratch: ContactScratch::default(),
            history: None,
            delay,
        };
        sim.place(0.0, 0.0, 0.0, 0.0)?;
        Ok(sim)
    }

    /// Puts the robot at static equilibrium over (x, y), heading `yaw` (rad), moving forward at
    /// `speed` (m/s) with rolling wheels. The body is aligned with the plane through the terrain
    /// heights under the four wheels; suspensions at their static travel; time reset to 0.
    pub fn place(&mut self, x: f64, y: f64, yaw: f64, speed: f64) -> Result<()> {
        for (field, v) in [("x", x), ("y", y), ("yaw", yaw), ("speed", speed)] {
            crate::error::check_finite(field, v)?;
        }
        let m = &self.model;
        let r = m.params.wheel.radius;
        let (s, c) = yaw.sin_cos();
        // Plane z = z0 + gx (x' - x) + gy (y' - y) fitted to the ground under the wheels.
        let mut pts = [[0.0; 3]; WHEELS];
        for (i, a) in m.attach.iter().enumerate() {
            let wx = x + c * a.x - s * a.y;
            let wy = y + s * a.x + c * a.y;
            pts[i] = [wx - x, wy - y, self.terrain.height(wx, wy)];
        }
        let (z0, gx, gy) = fit_plane(&pts);
        let normal = Vector3::new(-gx, -gy, 1.0).normalize();
        // Orientation: yaw about world z, then tilt ẑ onto the plane normal.
        let q_yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
        let q_tilt = UnitQuaternion::rotation_between(&Vector3::z(), &normal)
            .unwrap_or_else(UnitQuaternion::identity);
        let q = q_tilt * q_yaw;
        let mean_deflection = m.static_tire_deflection.iter().sum::<f64>() / WHEELS as f64;
        let height = r - mean_deflection + m.params.body.cg_h;
        let cg = Vector3::new(x, y, z0) + normal * height;
        let mut st = State::default();
        st.0[POS..POS + 3].copy_from_slice(cg.as_slice());
        st.0[QUAT] = q.w;
        st.0[QUAT + 1] = q.i;
        st.0[QUAT + 2] = q.j;
        st.0[QUAT + 3] = q.k;
        st.0[VEL] = speed;
        for i in 0..WHEELS {
            st.0[SPIN_RATE + i] = speed / r;
        }
        self.state = st;
        self.time = 0.0;
        self.step = 0;
        self.first_strike = None;
        self.outputs = Outputs::default();
        self.history = None;
        // Placed as if the first command given had been held for the whole delay.
        self.delay.refill();
        Ok(())
    }

    /// Sets the rear-axle command (validated: finite, throttle in [-1, 1]).
    pub fn set_drive(&mut self, drive: DriveCommand) -> Result<()> {
        drive.validate()?;
        self.inputs.drive = drive;
        Ok(())
    }

    /// Sets the integration scheme (default [`Integrator::AdamsBashforth2`]); the next step
    /// starts it afresh.
    pub fn set_integrator(&mut self, integrator: Integrator) {
        self.integrator = integrator;
        self.history = None;
    }

    /// The integration scheme.
    pub fn integrator(&self) -> Integrator {
        self.integrator
    }

    /// Sets how often the wheel contacts are searched within a step (default
    /// [`ContactUpdate::PerStep`]).
    pub fn set_contact_update(&mut self, update: ContactUpdate) {
        self.scratch.update = update;
    }

    /// How often the wheel contacts are searched within a step.
    pub fn contact_update(&self) -> ContactUpdate {
        self.scratch.update
    }

    /// Sets the steering servo command, rad (clipped to ± steering.max_angle by the servo).
    pub fn set_steer(&mut self, command: f64) -> Result<()> {
        crate::error::check_finite("steer_command", command)?;
        self.inputs.steer_command = command;
        Ok(())
    }

    /// Advances one integrator step. On divergence the state stays at the last valid step and
    /// the error names the step and the cause.
    pub fn step(&mut self) -> Result<&Outputs> {
        let mut next = self.state;
        let mut history = self.history;
        // With a drive latency the motor gets the command sent `delay` ago.
        let delayed = (!self.delay.is_empty()).then(|| {
            let sent = self.sent_drive();
            let drive = self.delay.front(sent);
            (
                sent,
                Inputs {
                    drive,
                    ..self.inputs
                },
            )
        });
        let out = step(
            self.integrator,
            &self.model,
            &*self.terrain,
            &mut next,
            delayed.as_ref().map_or(&self.inputs, |(_, i)| i),
            self.dt,
            &mut self.scratch,
            &mut history,
        );
        check_state(&next, self.step + 1, self.time + self.dt)?;
        if let Some((sent, _)) = delayed {
            self.delay.push(sent);
        }
        self.history = history;
        self.state = next;
        self.outputs = out;
        self.step += 1;
        self.time = self.step as f64 * self.dt;
        if out.chassis_force > 0.0 && self.first_strike.is_none() {
            self.first_strike = Some(self.time);
        }
        Ok(&self.outputs)
    }

    /// The drive command as it enters the delay line in this step: a speed hold resolved into
    /// its throttle when there is a delay (the controller's output travels the link), the
    /// command in force otherwise.
    fn sent_drive(&self) -> DriveCommand {
        if self.delay.is_empty() {
            return self.inputs.drive;
        }
        let st = &self.state.0;
        self.model.drive_effects.as_sent(
            self.inputs.drive,
            [st[SPIN_RATE + RL], st[SPIN_RATE + RR]],
            st[VEL],
            &self.model.params.drive,
        )
    }

    /// The drive command that reaches the motor in the next step: the one in force, or with a
    /// drive latency the one sent that many steps ago.
    pub fn drive_at_motor(&self) -> DriveCommand {
        self.delay.front(self.sent_drive())
    }

    /// Continuous state.
    pub fn state(&self) -> &State {
        &self.state
    }
    /// Replaces the continuous state (checked for validity); the integrator starts afresh.
    pub fn set_state(&mut self, state: State) -> Result<()> {
        check_state(&state, self.step, self.time)?;
        self.state = state;
        self.history = None;
        Ok(())
    }
    /// Outputs of the last step (at its start).
    pub fn outputs(&self) -> &Outputs {
        &self.outputs
    }
    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Integrator step, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// Steps taken since the last placement.
    pub fn steps(&self) -> u64 {
        self.step
    }
    /// The model.
    pub fn model(&self) -> &VehicleModel {
        &self.model
    }
    /// The terrain.
    pub fn terrain(&self) -> &Arc<S> {
        &self.terrain
    }
    /// Commands in force.
    pub fn inputs(&self) -> &Inputs {
        &self.inputs
    }
    /// Time of the first chassis-terrain strike since placement.
    pub fn first_strike(&self) -> Option<f64> {
        self.first_strike
    }

    /// Everything needed to resume bit for bit.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            state: self.state,
            time: self.time,
            step: self.step,
            drive: self.inputs.drive,
            steer_command: self.inputs.steer_command,
            first_strike: self.first_strike,
            history: self.history,
            command_delay: self.delay.contents(),
        }
    }

    /// Resumes from a snapshot (taken from a simulator with the same parameters and terrain).
    /// A drive delay line of another length keeps the newest commands (see
    /// [`CommandDelay::load`]); a snapshot without one fills the line with the next command.
    pub fn restore(&mut self, snap: &Snapshot) -> Result<()> {
        check_state(&snap.state, snap.step, snap.time)?;
        snap.drive.validate()?;
        self.delay.load(snap.command_delay.as_deref())?;
        self.state = snap.state;
        self.time = snap.time;
        self.step = snap.step;
        self.inputs = Inputs {
            drive: snap.drive,
            steer_command: snap.steer_command,
        };
        self.first_strike = snap.first_strike;
        self.history = snap.history;
        Ok(())
    }

    /// Body orientation.
    pub fn orientation(&self) -> UnitQuaternion<f64> {
        let q = self.state.quaternion();
        UnitQuaternion::new_normalize(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]))
    }

    /// Roll, pitch, yaw (ISO 8855 intrinsic z-y-x), rad.
    pub fn euler_angles(&self) -> (f64, f64, f64) {
        self.orientation().euler_angles()
    }

    /// Bytes this simulator holds, excluding the shared terrain: the struct and the collision
    /// points (the contact probe's reusable section buffer, a few hundred bytes, is not
    /// counted).
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.model.chassis_points.capacity() * std::mem::size_of::<nalgebra::Vector3<f64>>()
    }

    /// Forward speed (body x component of the CG velocity), m/s.
    pub fn forward_speed(&self) -> f64 {
        self.state.0[VEL]
    }
}

/// Least-squares plane z = z0 + gx x + gy y through points given relative to the fit origin.
fn fit_plane(pts: &[[f64; 3]; WHEELS]) -> (f64, f64, f64) {
    let mut ata = nalgebra::Matrix3::zeros();
    let mut atb = Vector3::zeros();
    for p in pts {
        let row = Vector3::new(1.0, p[0], p[1]);
        ata += row * row.transpose();
        atb += row * p[2];
    }
    let sol = ata.lu().solve(&atb).unwrap_or_else(Vector3::zeros);
    (sol[0], sol[1], sol[2])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::Terrain;
    use crate::vehicle::state::{QUAT, STEER, SUSP_RATE};

    /// Restore took a quaternion component of -1e308 or a suspension rate of -1e308 (the fuzz
    /// target's inputs), and the next step panicked in a clamp with NaN bounds.
    #[test]
    fn restore_rejects_corrupt_states() {
        let p = RobotParams::default();
        let new = || Simulator::new(&p, Effects::default(), Arc::new(Terrain::flat()), 2e-3);
        let mut sim = new().unwrap();
        sim.place(0.0, 0.0, 0.0, 3.0).unwrap();
        sim.set_drive(DriveCommand::SpeedControl { v_des: 3.0 })
            .unwrap();
        for _ in 0..150 {
            sim.step().unwrap();
        }
        let running = sim.snapshot();
        let mut cases = Vec::new();
        for (k, v, what) in [
            (QUAT, -1e308, "quaternion"),
            (QUAT, 0.0, "quaternion"),
            (QUAT + 1, 0.5, "quaternion"),
            (SUSP_RATE + 1, -1e308, "suspension 1 rate"),
            (STEER, 1e9, "steering angle"),
        ] {
            let mut s = running.clone();
            s.state.0[k] = v;
            cases.push((s, what));
        }
        let mut zero = running.clone();
        zero.state.0[QUAT..QUAT + 4].fill(0.0);
        cases.push((zero, "quaternion"));
        for (snap, what) in cases {
            let mut sim = new().unwrap();
            let before = sim.snapshot();
            let err = sim.restore(&snap).unwrap_err();
            assert!(matches!(err, SimError::Diverged { .. }), "{err}");
            assert!(err.to_string().contains(what), "{what}: {err}");
            assert_eq!(sim.snapshot(), before, "a failed restore changes nothing");
        }
        // A quaternion written with rounded components still restores and steps.
        let mut rounded = running.clone();
        for v in &mut rounded.state.0[QUAT..QUAT + 4] {
            *v = (*v * 1e4).round() / 1e4;
        }
        let mut sim = new().unwrap();
        sim.restore(&rounded).unwrap();
        sim.step().unwrap();
        assert!(sim.state().0.iter().all(|v| v.is_finite()));
    }
}
