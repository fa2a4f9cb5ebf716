//! The thesis's maneuvers as batchable functions: emergency braking (section 4.2.1),
//! constant-speed turning (section 4.2.2) and obstacle traversal (sections 3.2-3.5), and the
//! field trial: a crossing or free drive logged as a real robot's logger records it.
//!
//! Each takes the robot's parameters, the switchable effects, a terrain and a configuration,
//! and returns metrics plus time histories. Each is a pure function of its inputs: the same
//! inputs give the same bits, on any thread.

mod braking;
mod field_trial;
mod history;
mod run_up;
mod traverse;
mod turning;

pub use braking::{braking, BrakingConfig, BrakingResult};
pub use field_trial::{
    field_trial, CommandSeries, FieldTrialConfig, FieldTrialResult, LoggerConfig, TrialDrive,
    TrialEvents, APPROACH_WINDOW,
};
pub use history::{History, CHANNELS};
pub use traverse::{
    obstacle_terrain, traverse, DriveMode, FailureCause, ObstacleKind, TraverseConfig,
    TraverseResult, TRAVERSE_DT,
};
pub use turning::{path_error, turning, TurningConfig, TurningResult};

pub(crate) use braking::{horizontal_velocity, ForwardStop};
pub(crate) use run_up::{Integration, RunUp};
