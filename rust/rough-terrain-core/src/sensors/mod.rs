//! Sensor models: the accelerometer and logger chain.
//!
//! The validation experiments (section 3.3) record body accelerations with a three-axis
//! Crossbow CXL04M3 accelerometer read by a Pace Scientific XR440-M logger (Appendix A.4).
//! `accelerometer` reproduces that chain (bandwidth, noise, range, 12-bit converter, 200 Hz
//! sampling) so that simulated and measured traces can be compared like with like, and offers
//! an ideal mode for clean channels.

mod accelerometer;

pub(crate) use accelerometer::{specific_force_at_point, Accelerometer, AccelerometerConfig};
