//! Fixed-step integration of the 15-DOF model and divergence detection.
//!
//! The default is the explicit midpoint rule (second order, two derivative evaluations) at
//! 2 ms; the classical fourth-order Runge-Kutta scheme is the alternative ([`Integrator`]).
//! The model is mildly stiff: its fastest modes are the wheel hop on the tire (√(k_t / m_t) ≈
//! 175 rad/s, damped by the tire), the bump stops (≈ 320 rad/s), the tire's slip states
//! (time constant at least 2 ms, `tire::transient`) and the wheel-lock brake (K / I_s = 1250
//! 1/s). On the real axis the midpoint rule needs |λ| dt < 2 (RK4 2.78), which the brake would
//! break at 2 ms (2.5): it acts on the end-of-step spin rate instead
//! (`actuators::drivetrain::lock_brake_torque`, linearly implicit in its gain), which keeps
//! its mode stable at any step and leaves the locked wheel's equilibrium as it is. The
//! midpoint rule's region misses the imaginary axis, so an undamped oscillation grows by
//! (ω dt)⁴/8 per step: the model's tire and suspension damping absorb it, and the
//! energy-conservation test, with damping off, uses RK4.
//!
//! Why second order: the terrain is a bilinear heightfield and the contact forces have kinks
//! wherever a slice crosses a cell or a wheel touches down, and past a kink any Runge-Kutta
//! scheme is low order. The convergence study (`tests/convergence.rs`, 20 terrains of D = 2.3
//! for these figures) shows that halving the midpoint step from 2 ms changes the stopping
//! distance by at most 0.17 % at 2 m/s and, without the combined-slip weights, 0.21 % at
//! 4 m/s (RK4 at 2 ms against the midpoint rule at 1 ms: 0.12 %, 0.12 %); against the midpoint
//! rule at 0.5 ms the 2 ms stops are within 0.23 % and 0.31 %; the turn's path moves by 3e-4
//! of eq. 4.1's error between the midpoint rule and RK4. RK4 at 2 ms costs 1.5 times the
//! midpoint rule per step and its stops differ from the 0.5 ms midpoint runs by about two
//! thirds as much (0.15-0.21 % against 0.22-0.31 %): not worth it for the studies.
//! The exception is a spinning stop (4 m/s with the combined-slip weights: the locked rear
//! axle loses its side grip): its outcome is sensitive to every perturbation and run by run
//! neither scheme is converged (halving 2 ms: 13 of 20 terrains move by more than 0.5 %;
//! halving 1 ms: 5 of 20), while the mean over 100 terrains moves by 0.21 % (200 terrains:
//! 0.26 %, standard deviation 1.8 %). The obstacles' sharp edges need finer steps: 0.25 ms
//! for the traverse maneuver's accelerations (`maneuvers::traverse::TRAVERSE_DT`), 1 ms for
//! the obstacle environments (`env::config::OBSTACLE_PHYSICS_DT`).
//!
//! By default ([`ContactUpdate::PerStep`]) the wheel contacts are searched at the first stage
//! and replayed at the later ones (`terrain::contact`, "record and replay"), except near an
//! obstacle's edges; `tests/convergence.rs` shows this moves the stopping distance on flat and
//! fractal ground by under 0.5 % (flat: under 1e-15 relative; fractal D = 2.3 at 2 and 4 m/s without
//! the combined-slip weights: 0.18 % and 0.36 %; the spinning stop's mean over 100 terrains:
//! 0.13 %) and the turn's path by 2.6e-4 of eq. 4.1's error.

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::terrain::Surface;
use crate::vehicle::dynamics::{derivatives, Inputs, Outputs};
use crate::vehicle::model::VehicleModel;
use crate::vehicle::state::{State, OMEGA, POS, QUAT, SPIN_RATE, SUSP, TIRE, VEL};
use crate::vehicle::wheel::{chassis_may_touch, ContactPass, ContactScratch, ContactUpdate};

/// The part of a dissipative slope c (N·s/m or N·m·s/rad, on a DOF of mass or inertia `mass`)
/// that an explicit step of `h` cannot resolve: c - mass / h where c exceeds mass / h, else 0
/// (and 0 for h = 0, the continuous-time law).
///
/// The stiff dissipative terms (the wheel-lock brake, the suspension damper at speed) take this
/// part at the end of the step, the linearly implicit Euler step of that part alone: the DOF's
/// mass becomes mass + h·c_x with the full force on the right-hand side. The mode's rate is
/// then (mass / h + c_x) / (mass + h c_x) = 1 / h, inside every explicit scheme's stability
/// limit (midpoint rule: amplification 1/2 per step), and below the threshold nothing changes.
#[inline]
pub fn unresolved_slope(slope: f64, mass: f64, h: f64) -> f64 {
    if h > 0.0 {
        (slope - mass / h).max(0.0)
    } else {
        0.0
    }
}

/// Explicit fixed-step scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Explicit midpoint rule: second order, two derivative evaluations per step.
    #[default]
    Midpoint,
    /// Classical Runge-Kutta: fourth order, four derivative evaluations per step.
    RungeKutta4,
}

/// Advances `x` by one step of `dt` of `scheme` in place; returns the outputs at the step's
/// start. Commands are held over the step.
pub fn step<S: Surface + ?Sized>(
    scheme: Integrator,
    model: &VehicleModel,
    terrain: &S,
    x: &mut State,
    inputs: &Inputs,
    dt: f64,
    scratch: &mut ContactScratch,
) -> Outputs {
    let mut k1 = State::default();
    let mut k2 = State::default();
    let q = nalgebra::UnitQuaternion::new_normalize(nalgebra::Quaternion::new(
        x.0[QUAT],
        x.0[QUAT + 1],
        x.0[QUAT + 2],
        x.0[QUAT + 3],
    ));
    let pos = nalgebra::Vector3::new(x.0[POS], x.0[POS + 1], x.0[POS + 2]);
    scratch.chassis_near = if model.effects.chassis_contact {
        let v = nalgebra::Vector3::new(x.0[VEL], x.0[VEL + 1], x.0[VEL + 2]);
        let w = nalgebra::Vector3::new(x.0[OMEGA], x.0[OMEGA + 1], x.0[OMEGA + 2]);
        chassis_may_touch(
            model,
            terrain,
            &pos,
            q.to_rotation_matrix().matrix(),
            &v,
            &w,
            dt,
        )
    } else {
        0
    };
    let per_step = scratch.update == ContactUpdate::PerStep;
    scratch.dt = dt;
    scratch.pass = if per_step {
        ContactPass::Record
    } else {
        ContactPass::Search
    };
    let out = derivatives(model, terrain, x, inputs, scratch, &mut k1);
    scratch.report = false;
    if per_step {
        scratch.pass = ContactPass::Replay;
    }
    derivatives(
        model,
        terrain,
        &x.add_scaled(&k1, 0.5 * dt),
        inputs,
        scratch,
        &mut k2,
    );
    match scheme {
        Integrator::Midpoint => {
            for k in 0..x.0.len() {
                x.0[k] += dt * k2.0[k];
            }
        }
        Integrator::RungeKutta4 => {
            let mut k3 = State::default();
            let mut k4 = State::default();
            derivatives(
                model,
                terrain,
                &x.add_scaled(&k2, 0.5 * dt),
                inputs,
                scratch,
                &mut k3,
            );
            derivatives(
                model,
                terrain,
                &x.add_scaled(&k3, dt),
                inputs,
                scratch,
                &mut k4,
            );
            let h6 = dt / 6.0;
            for k in 0..x.0.len() {
                x.0[k] += h6 * (k1.0[k] + 2.0 * k2.0[k] + 2.0 * k3.0[k] + k4.0[k]);
            }
        }
    }
    // Outside a step every evaluation reports (`ContactScratch::report`).
    scratch.pass = ContactPass::Search;
    scratch.report = true;
    x.normalise_quaternion();
    out
}

/// Largest speeds and excursions the model is valid for; beyond them the run has diverged.
const MAX_SPEED: f64 = 60.0;
const MAX_BODY_RATE: f64 = 300.0;
const MAX_SPIN_RATE: f64 = 2000.0;
const MAX_SUSPENSION: f64 = 0.25;
/// The transient slips settle at |κ′| <= 1 and |tan α′| <= tan 80° (5.7); far beyond is runaway.
const MAX_TIRE_SLIP: f64 = 50.0;
const MAX_POSITION: f64 = 1.0e5;

/// Checks a state after a step; the error names the step, time and cause.
pub fn check_state(x: &State, step: u64, time: f64) -> Result<()> {
    let fail = |cause: String| Err(SimError::Diverged { step, time, cause });
    if let Some(k) = x.0.iter().position(|v| !v.is_finite()) {
        return fail(format!("state entry {k} is {}", x.0[k]));
    }
    let norm3 =
        |o: usize| (x.0[o] * x.0[o] + x.0[o + 1] * x.0[o + 1] + x.0[o + 2] * x.0[o + 2]).sqrt();
    let speed = norm3(VEL);
    if speed > MAX_SPEED {
        return fail(format!(
            "body speed {speed:.3e} m/s exceeds {MAX_SPEED} m/s"
        ));
    }
    let rate = norm3(OMEGA);
    if rate > MAX_BODY_RATE {
        return fail(format!(
            "body angular rate {rate:.3e} rad/s exceeds {MAX_BODY_RATE} rad/s"
        ));
    }
    for i in 0..4 {
        let w = x.0[SPIN_RATE + i];
        if w.abs() > MAX_SPIN_RATE {
            return fail(format!(
                "wheel {i} spin rate {w:.3e} rad/s exceeds {MAX_SPIN_RATE} rad/s"
            ));
        }
        let s = x.0[SUSP + i];
        if s.abs() > MAX_SUSPENSION {
            return fail(format!(
                "suspension {i} travel {s:.3e} m exceeds {MAX_SUSPENSION} m"
            ));
        }
        for j in 0..2 {
            let d = x.0[TIRE + 2 * i + j];
            if d.abs() > MAX_TIRE_SLIP {
                return fail(format!(
                    "tire {i} slip state {j} is {d:.3e}, beyond {MAX_TIRE_SLIP}"
                ));
            }
        }
    }
    for k in 0..3 {
        if x.0[POS + k].abs() > MAX_POSITION {
            return fail(format!("position component {k} is {:.3e} m", x.0[POS + k]));
        }
    }
    Ok(())
}
