//! The 15-DOF robot of thesis section 2.2: body, four suspensions, four wheel spins, steering.
//!
//! - [`state`]: the flat state vector and its layout;
//! - `model`: constants derived from the parameter set, switchable effects;
//! - `dynamics`: the equations of motion (Kane's method) and their structured solution;
//! - `wheel`: tire and chassis forces, steering geometry;
//! - `integrator`: the fixed-step integrators (midpoint, RK4) and divergence detection;
//! - `sim`: the [`Simulator`] that owns a robot on a terrain and steps it.

mod dynamics;
mod integrator;
mod model;
mod sim;
pub mod state;
mod wheel;

pub use dynamics::{mechanical_energy, Inputs, Outputs};
pub use integrator::Integrator;
pub use model::{Effects, VehicleModel};
pub use sim::{Simulator, Snapshot, DEFAULT_DT};
pub use state::State;
pub use wheel::{ContactScratch, ContactUpdate};
