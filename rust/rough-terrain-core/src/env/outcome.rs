//! What a control step reports: why an episode ended ([`EndReason`], with its
//! classification as success, failure or truncation) and the named reward terms
//! ([`REWARD_TERMS`]) whose sum is the reward.

use serde::{Deserialize, Serialize};

/// Why an episode ended (or `Running`). The numeric code is what the vector engine writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum EndReason {
    /// Not ended.
    Running = 0,
    /// Braking: the robot stopped before the obstacle (success).
    Stopped = 1,
    /// Braking: the robot passed the obstacle without touching it (success).
    Avoided = 2,
    /// Traverse: the rear axle cleared the obstacle (success).
    Cleared = 3,
    /// Turning: the turn ended with the nominal heading change within tolerance (success).
    TurnCompleted = 4,
    /// The robot's footprint touched the Braking/Turning obstacle (failure).
    Collision = 5,
    /// The body tilted beyond the rollover angle (failure).
    Rollover = 6,
    /// The chassis struck the terrain (failure).
    ChassisStrike = 7,
    /// The sideslip angle exceeded the spin limit (failure).
    Spin = 8,
    /// Traverse: slower than the stuck speed for the stuck time (failure).
    Stuck = 9,
    /// The CG left the allowed area (failure).
    LeftArea = 10,
    /// Turning: the turn ended with the heading change out of tolerance (ended, no bonus).
    TurnIncomplete = 11,
    /// Time limit (truncation).
    TimeLimit = 12,
    /// The integration diverged; the observation is the last valid state (truncation).
    Diverged = 13,
}

impl EndReason {
    /// Every reason, by code.
    pub const ALL: [EndReason; 14] = [
        EndReason::Running,
        EndReason::Stopped,
        EndReason::Avoided,
        EndReason::Cleared,
        EndReason::TurnCompleted,
        EndReason::Collision,
        EndReason::Rollover,
        EndReason::ChassisStrike,
        EndReason::Spin,
        EndReason::Stuck,
        EndReason::LeftArea,
        EndReason::TurnIncomplete,
        EndReason::TimeLimit,
        EndReason::Diverged,
    ];

    /// Snake-case name, as in `info["end_reason"]`.
    pub fn name(self) -> &'static str {
        match self {
            EndReason::Running => "running",
            EndReason::Stopped => "stopped",
            EndReason::Avoided => "avoided",
            EndReason::Cleared => "cleared",
            EndReason::TurnCompleted => "turn_completed",
            EndReason::Collision => "collision",
            EndReason::Rollover => "rollover",
            EndReason::ChassisStrike => "chassis_strike",
            EndReason::Spin => "spin",
            EndReason::Stuck => "stuck",
            EndReason::LeftArea => "left_area",
            EndReason::TurnIncomplete => "turn_incomplete",
            EndReason::TimeLimit => "time_limit",
            EndReason::Diverged => "diverged",
        }
    }

    /// A success (earns the success bonus).
    pub fn is_success(self) -> bool {
        matches!(
            self,
            EndReason::Stopped | EndReason::Avoided | EndReason::Cleared | EndReason::TurnCompleted
        )
    }

    /// A failure (earns the failure penalty).
    pub fn is_failure(self) -> bool {
        matches!(
            self,
            EndReason::Collision
                | EndReason::Rollover
                | EndReason::ChassisStrike
                | EndReason::Spin
                | EndReason::Stuck
                | EndReason::LeftArea
        )
    }

    /// Ends the episode as a truncation (time limit, divergence): the state is not terminal.
    pub fn is_truncation(self) -> bool {
        matches!(self, EndReason::TimeLimit | EndReason::Diverged)
    }

    /// Ends the episode as a termination.
    pub fn is_termination(self) -> bool {
        self != EndReason::Running && !self.is_truncation()
    }
}

/// Names of the reward terms, in the order of the term arrays.
pub const REWARD_TERMS: [&str; 9] = [
    "success", "failure", "time", "control", "hazard", "progress", "tracking", "speed", "impact",
];
/// Number of reward terms.
pub const NUM_TERMS: usize = REWARD_TERMS.len();
/// Index of the success bonus.
pub const TERM_SUCCESS: usize = 0;
/// Index of the failure penalty.
pub const TERM_FAILURE: usize = 1;
/// Index of the per-step time penalty.
pub const TERM_TIME: usize = 2;
/// Index of the action-change penalty.
pub const TERM_CONTROL: usize = 3;
/// Index of the braking hazard shaping.
pub const TERM_HAZARD: usize = 4;
/// Index of the progress reward.
pub const TERM_PROGRESS: usize = 5;
/// Index of the path tracking penalty.
pub const TERM_TRACKING: usize = 6;
/// Index of the speed tracking penalty.
pub const TERM_SPEED: usize = 7;
/// Index of the impact penalty.
pub const TERM_IMPACT: usize = 8;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn end_reasons_partition() {
        for (code, r) in EndReason::ALL.iter().enumerate() {
            assert_eq!(*r as u8 as usize, code);
            let kinds = [r.is_success(), r.is_failure(), r.is_truncation()];
            assert!(kinds.iter().filter(|k| **k).count() <= 1, "{r:?}");
        }
    }
}
