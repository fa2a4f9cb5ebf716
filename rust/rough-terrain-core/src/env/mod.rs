//! Reinforcement-learning environments over the simulator: the mid-level "reactive behaviour"
//! layer of the thesis's control architecture (section 1.2), which picks an emergency maneuver
//! when a short-range obstacle appears.
//!
//! - `config`: tasks, control rate, sensors, terrain, rewards, episode ends ([`EnvConfig`]);
//!   its domain randomisation is [`crate::randomization`]'s, shared with the studies;
//! - `tasks`: one unit per task (braking, turning, traverse for bump/ramp/ditch) behind one
//!   trait: defaults, scene, reward terms, own ends, path features ([`TaskInfo`] says what each
//!   is);
//! - `outcome`: the end reasons and the named reward terms a step reports;
//! - `footprint`: the robot's plan-view outline and its collision test;
//! - `observation`: the observation vector's layout, bounds and assembly;
//! - `single`: one environment ([`Env`]): simulator, task state, RNG streams, the common
//!   substeps and ends;
//! - `vector`: N environments stepped in one call over rayon ([`VectorEnv`]).
//!
//! The crate has no Gymnasium in it: `rough_terrain_env.envs` wraps these types.

mod config;
mod footprint;
mod observation;
mod outcome;
mod single;
mod tasks;
mod vector;

pub use config::{
    DriveMapping, EnvConfig, GroundKind, ObservationNoise, ResetOptions, RewardWeights, ScanConfig,
    SensorConfig, TaskKind, TaskSettings, TerminationConfig, TerrainConfig, TurnDirection,
};
pub use observation::ObservationLayout;
pub use outcome::{EndReason, NUM_TERMS, REWARD_TERMS};
pub use single::{Env, EnvState, EpisodeSample, EpisodeStatus, RenderState, StepResult};
pub use tasks::TaskInfo;
pub use vector::{VectorBuffers, VectorEnv};

#[cfg(test)]
mod tests;
