//! Actuator models: steering servo and linkage, DC motor drive, brakes.
//!
//! The robot has two control inputs (section 3.2.1): a rear-wheel drive input to a DC motor
//! behind an electronic speed control and an open differential (`drivetrain`), and a steering
//! servo that sets the front wheels through an Ackermann linkage (`steering`).
//!
//! Everything here is a pure, allocation-free function of the current state and the parameter
//! groups [`crate::params::DriveParams`], [`crate::params::SteeringParams`] and
//! [`crate::params::GeometryParams`], to be called from the vehicle's integrator at every
//! substep. The servo angle is a state of its own: integrate `steering::servo_rate`.
//!
//! Not modelled: the inertia of the motor's rotor and gears reflected to the wheels (it would
//! couple the two rear wheels' spin equations through the differential), backlash and steering
//! compliance. Drivetrain friction, battery sag, a drive latency and the constant-throttle
//! drive law are unmodelled effects, off by default (`crate::unmodelled`).

mod drivetrain;
mod steering;

pub use drivetrain::DriveCommand;
pub use steering::kinematic_turn_radius;

pub(crate) use drivetrain::{rear_wheel_torques, CommandDelay, DriveEffects, SpinLead};
pub(crate) use steering::{
    ackermann_direction_cosines, servo_rate, steer_command_from_normalized, step_steer_command,
};
