//! Reinforcement-learning environments over the simulator: the mid-level "reactive behaviour"
//! layer of the thesis's control architecture (section 1.2), which picks an emergency maneuver
//! when a short-range obstacle appears.
//!
//! - `config`: tasks, control rate, sensors, terrain, rewards, episode ends ([`EnvConfig`]);
//!   its domain randomisation is [`crate::randomization`]'s, shared with the studies;
//! - `observation`: the observation vector's layout, bounds and assembly;
//! - `task`: end reasons, reward terms, the footprint collision test, the nominal turn;
//! - `single`: one environment ([`Env`]): simulator, task state, RNG streams;
//! - `vector`: N environments stepped in one call over rayon ([`VectorEnv`]).
//!
//! The crate has no Gymnasium in it: `rough_terrain_env.envs` wraps these types.

mod config;
mod observation;
mod single;
mod task;
mod vector;

pub use config::{
    DriveMapping, EnvConfig, GroundKind, ObservationNoise, ResetOptions, RewardWeights, ScanConfig,
    SensorConfig, TaskKind, TaskSettings, TerminationConfig, TerrainConfig, TurnDirection,
};
pub use observation::ObservationLayout;
pub use single::{Env, EpisodeSample, EpisodeStatus, RenderState, StepResult};
pub use task::{EndReason, NUM_TERMS, REWARD_TERMS};
pub use vector::{VectorBuffers, VectorEnv};

#[cfg(test)]
mod tests;
