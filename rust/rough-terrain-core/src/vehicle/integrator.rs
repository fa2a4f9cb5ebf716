//! Fixed-step integration of the 15-DOF model and divergence detection.
//!
//! The default ([`Integrator::AdamsBashforth2`]) is the two-step Adams-Bashforth scheme at
//! 2 ms while every wheel rolls, x_{n+1} = x_n + dt (3/2 f_n - 1/2 f_{n-1}): second order with
//! one derivative evaluation per step (the previous one is kept, and carried by snapshots),
//! about 0.68 of the midpoint rule's instructions per step on the reference workload
//! (`throughput`), since the midpoint rule's second evaluation replays the contacts but
//! evaluates every tire again. Below a speed, at rest and when a step starts afresh (after a
//! placement, a new state or a restored snapshot without it), it takes explicit midpoint
//! steps; the explicit midpoint rule and the classical fourth-order Runge-Kutta scheme are the
//! alternatives.
//!
//! The model is mildly stiff: its fastest modes are the wheel hop on the tire (√(k_t / m_t) ≈
//! 175 rad/s, damped by the tire), the bump stops (≈ 320 rad/s), the tire's slip states
//! (time constant at least 2 ms, `tire::transient`), the wheel-lock brake (K / I_s = 1250
//! 1/s) and, at standstill, the tire's low-speed damping (a mode of about -600 1/s on the
//! body's roll and the wheels' spin). On the real axis the midpoint rule needs |λ| dt < 2
//! (RK4 2.78, Adams-Bashforth 2 only 1). The brake and the damper's quadratic term act at the
//! end of the step over the scheme's horizon ([`Integrator::horizon`], `numerics::unresolved_slope`),
//! and the slip states' response time is floored at it, which keeps those modes at |λ| dt <= 1/2
//! under Adams-Bashforth 2 and <= 1 under the one-step schemes; the low-speed damping, the one
//! left, is why the two-step scheme gives way to midpoint steps below [`AB2_MIN_SPEED`] times
//! the tire's VXLOW (with it, a robot at rest buzzes under Adams-Bashforth 2 where the
//! midpoint rule settles). Neither the midpoint rule's region nor Adams-Bashforth 2's covers
//! the imaginary axis, so an undamped oscillation grows by (ω dt)⁴/8 or about (ω dt)⁴/4 per
//! step: the tire and suspension damping absorb it, and the energy-conservation test, with
//! damping off, uses RK4.
//!
//! Why second order: the terrain is a bilinear heightfield and the contact forces have kinks
//! wherever a slice crosses a cell or a wheel touches down, and past a kink any scheme is low
//! order, so a second-order step at 2 ms is converged for the maneuvers (the figures, which
//! `tests/convergence.rs` asserts, are in `docs/validation.md`). The obstacles' sharp edges need
//! finer steps and a one-step scheme, whose derivative does not carry across an impact's kink:
//! the midpoint rule at 0.25 ms for the traverse maneuver's accelerations
//! (`maneuvers::TRAVERSE_DT`) and at 1 ms for the obstacle environments
//! (`env::config::OBSTACLE_PHYSICS_DT`).
//!
//! By default ([`ContactUpdate::PerStep`]) a midpoint or RK4 step searches the wheel contacts
//! at its first stage and replays them at the later ones (`terrain::contact`, "record and
//! replay"), except near an obstacle's edges: it moves the results by a fraction of the step's
//! own error (`docs/validation.md`). Adams-Bashforth 2's own steps search at their one
//! evaluation.

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::terrain::Surface;
use crate::vehicle::dynamics::{derivatives, Inputs, Outputs};
use crate::vehicle::model::VehicleModel;
use crate::vehicle::state::{
    State, OMEGA, POS, QUAT, SPIN_RATE, STEER, SUSP, SUSP_RATE, TIRE, VEL,
};
use crate::vehicle::wheel::{chassis_may_touch, ContactPass, ContactScratch, ContactUpdate};

/// Explicit fixed-step scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Two-step Adams-Bashforth while every wheel rolls forward faster than
    /// `AB2_MIN_SPEED` times the tire's VXLOW (second order, one derivative evaluation per
    /// step: the previous step's derivative is kept), the midpoint rule otherwise (module docs).
    #[default]
    AdamsBashforth2,
    /// Explicit midpoint rule: second order, two derivative evaluations per step.
    Midpoint,
    /// Classical Runge-Kutta: fourth order, four derivative evaluations per step.
    RungeKutta4,
}

impl Integrator {
    /// Horizon of the end-of-step terms (`numerics::unresolved_slope`, and the floor of the tire's
    /// slip-state response time) for a step `dt`, s: a treated mode's rate becomes
    /// 1 / horizon. One step for the one-step schemes; two for Adams-Bashforth 2, whose
    /// real-axis stability limit is |λ| dt < 1 (one step would put the mode on it, where the
    /// scheme's second root is -1 and the mode rings undamped), so that the mode sits at
    /// |λ| dt = 1/2 (roots 0.64 and -0.39).
    pub fn horizon(self, dt: f64) -> f64 {
        match self {
            Integrator::AdamsBashforth2 => 2.0 * dt,
            Integrator::Midpoint | Integrator::RungeKutta4 => dt,
        }
    }
}

/// [`Integrator::AdamsBashforth2`] takes its one-evaluation steps while the forward velocity
/// of every wheel centre exceeds this multiple of the tire's VXLOW (0.42 m/s for the robot),
/// where the tire's low-speed treatment (module docs of `tire::transient`) is off with a
/// margin: at standstill its damping is a mode of about -600 1/s on the body's roll and the
/// wheels' spin, outside the scheme's stability region at 2 ms, and its non-smooth terms make
/// a robot at rest buzz under the two-step scheme where the midpoint rule settles.
pub const AB2_MIN_SPEED: f64 = 2.0;

/// Whether every wheel centre moves forward faster than [`AB2_MIN_SPEED`]·VXLOW (body axes;
/// the steering angle is ignored, which the margin covers).
fn all_wheels_rolling(model: &VehicleModel, x: &State) -> bool {
    let v_min = AB2_MIN_SPEED * model.tire.coefficients().vxlow;
    let (wy, wz) = (x.0[OMEGA + 1], x.0[OMEGA + 2]);
    model.attach.iter().enumerate().all(|(i, a)| {
        let cz = a.z + x.0[SUSP + i];
        x.0[VEL] + wy * cz - wz * a.y > v_min
    })
}

/// Advances `x` by one step of `dt` of `scheme` in place; returns the outputs at the step's
/// start. Commands are held over the step. `history` is Adams-Bashforth 2's derivative at the
/// previous step's start, kept across steps while the scheme takes its one-evaluation steps:
/// `None` makes the step a midpoint step, which starts the scheme again.
#[allow(clippy::too_many_arguments)]
pub fn step<S: Surface + ?Sized>(
    scheme: Integrator,
    model: &VehicleModel,
    terrain: &S,
    x: &mut State,
    inputs: &Inputs,
    dt: f64,
    scratch: &mut ContactScratch,
    history: &mut Option<State>,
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
    // Adams-Bashforth 2 while every wheel rolls; its steps and the midpoint steps that start
    // it use its horizon, its midpoint steps below the speed the midpoint rule's.
    let two_step = scheme == Integrator::AdamsBashforth2 && all_wheels_rolling(model, x);
    let this_step = match scheme {
        Integrator::AdamsBashforth2 if !two_step => Integrator::Midpoint,
        other => other,
    };
    scratch.dt = this_step.horizon(dt);
    if let (true, Some(prev)) = (two_step, history.as_ref()) {
        // One evaluation, so nothing to replay: the contacts are searched.
        scratch.pass = ContactPass::Search;
        let out = derivatives(model, terrain, x, inputs, scratch, &mut k1);
        for k in 0..x.0.len() {
            x.0[k] += dt * (1.5 * k1.0[k] - 0.5 * prev.0[k]);
        }
        *history = Some(k1);
        x.normalise_quaternion();
        return out;
    }
    let per_step = scratch.update == ContactUpdate::PerStep;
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
    *history = two_step.then_some(k1);
    match scheme {
        Integrator::Midpoint | Integrator::AdamsBashforth2 => {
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
const MAX_SUSPENSION_RATE: f64 = 100.0;
/// Every step renormalises the quaternion; the margin admits a restored state written with
/// rounded components, and nothing corrupt.
const MAX_QUATERNION_NORM_ERROR: f64 = 1e-3;

/// Checks a state after a step or before a restore: every entry finite, a unit quaternion, and
/// speeds, rates and excursions within the model's range; the error names the step, time and
/// cause.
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
    let q = &x.0[QUAT..QUAT + 4];
    let q_norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if (q_norm - 1.0).abs() > MAX_QUATERNION_NORM_ERROR {
        return fail(format!("orientation quaternion norm {q_norm:.6e} is not 1"));
    }
    for i in 0..4 {
        let r = x.0[SUSP_RATE + i];
        if r.abs() > MAX_SUSPENSION_RATE {
            return fail(format!(
                "suspension {i} rate {r:.3e} m/s exceeds {MAX_SUSPENSION_RATE} m/s"
            ));
        }
    }
    let steer = x.0[STEER];
    if steer.abs() > std::f64::consts::PI {
        return fail(format!("steering angle {steer:.3e} rad exceeds pi"));
    }
    Ok(())
}
