//! Tire-ground forces (thesis section 2.3.1): the Pacejka Magic Formula.
//!
//! The thesis computes the tire's tractive forces with the Magic Formula ("a recent version",
//! Pacejka 1996, as ADAMS/Tire implements it), with "the MF-tire tractive force parameters
//! ... taken to be those of an automobile tire", and models vertical stiffness and damping as a
//! linear spring-damper (that part belongs to the vehicle model). This module implements:
//!
//! - `coefficients`: the PAC2002 (MF 5.2) coefficient set [`Pac2002`], the published sedan
//!   set and its similarity scaling to the robot ([`Pac2002::scaled_to_robot`]);
//! - `tir`: reading and writing ADAMS/TNO `.tir` property files;
//! - `magic_formula`: the steady-state evaluator [`MagicFormula`] (pure and combined slip,
//!   Fx, Fy, Mz, ISO-W signs);
//! - `transient`: relaxation-length slip states and the low-speed treatment that carry the
//!   forces continuously through zero speed.
//!
//! # Use from the vehicle model, per wheel and per substep
//! ```
//! use rough_terrain_core::tire::{ContactVelocity, MagicFormula, SlipState};
//! use rough_terrain_core::RobotParams;
//!
//! let tire = MagicFormula::for_robot(&RobotParams::default()).unwrap();
//! // Contact-frame velocities: Vcx, slip Vsx = Vcx − Ω·Re, lateral Vcy (ISO-W).
//! let vel = ContactVelocity { vx: 2.0, vsx: 0.1, vsy: -0.05 };
//! // One state per wheel, integrated with the vehicle: zero for a wheel at rest, or the
//! // steady state when a run starts at speed.
//! let mut state = SlipState::steady(&vel);
//! let (fz, camber) = (7.6, 0.0);
//! // Forces on the tire and d/dt of the slip states (also separately: `transient_forces`,
//! // `slip_rate`).
//! let (forces, rate) = tire.transient(&state, fz, camber, &vel);
//! let dt = 1e-3;
//! state.kappa += dt * rate.kappa; // or hand `rate` to the integrator
//! state.tan_alpha += dt * rate.tan_alpha;
//! assert!(forces.fx < 0.0); // braking slip: the ground pulls back
//! ```
//! The steady-state evaluator alone is [`MagicFormula::forces`] (or [`MagicFormula::evaluate`]
//! for reverse rolling and slip given as tan α).

mod coefficients;
mod magic_formula;
#[cfg(test)]
mod reference;
mod tir;
mod transient;

pub use coefficients::Pac2002;
pub use magic_formula::{MagicFormula, SlipInput, TireForces};
pub use tir::{load_tir, parse_tir, save_tir, to_tir_string};
pub use transient::{ContactVelocity, RelaxationLengths, SlipState, TransientParams};
