//! The tasks, each a unit of its own behind one trait ([`Task`]), as Playground's per-task
//! reward and `default_config()` or Brax's per-env `step`:
//!
//! - [`braking`]: stop before, or steer past, an obstacle that appears at short range
//!   (`Braking-v0`);
//! - [`turning`]: the 90° hard turn of section 4.2.2 along the nominal path (`Turning-v0`);
//! - [`traverse`]: cross a validation obstacle, bump, ramp or ditch (`Bump-v0`, `Ramp-v0`,
//!   `Ditch-v0`).
//!
//! A task says how its configuration differs from the common defaults, lays out its scene (the
//! obstacle, and the rectangle a collision is tested against), starts its own state at the
//! hand-over, adds its reward terms at every control step, tests its own episode ends and
//! writes the path part of the observation. `Env::step` runs the substeps and the ends common
//! to every task and asks the task for the rest; [`TaskState`] dispatches by `match`, with no
//! allocation per step.

mod braking;
mod traverse;
mod turning;

#[cfg(test)]
pub(crate) use traverse::OBSTACLE_PHYSICS_DT;
pub(crate) use turning::NominalCache;

use nalgebra::{UnitQuaternion, Vector3};

use super::config::{EnvConfig, TaskKind};
use super::footprint::{Footprint, Rect};
use super::outcome::{
    EndReason, NUM_TERMS, TERM_CONTROL, TERM_FAILURE, TERM_HAZARD, TERM_IMPACT, TERM_PROGRESS,
    TERM_SPEED, TERM_SUCCESS, TERM_TIME, TERM_TRACKING,
};
use super::single::EpisodeSample;
use crate::error::Result;
use crate::numerics::wrap_angle;
use crate::terrain::{Obstacle, Terrain};
use crate::vehicle::Simulator;

/// What a task is, for the bindings (Python reads it instead of keeping its own copy).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TaskInfo {
    /// The task.
    pub kind: TaskKind,
    /// Its name in configurations, e.g. `"braking"`.
    pub name: &'static str,
    /// The Gymnasium name without namespace, e.g. `"Braking-v0"`.
    pub id: &'static str,
    /// Indices into [`super::REWARD_TERMS`] of the terms its reward can have (the common ones
    /// and its own), in term order.
    pub reward_terms: &'static [usize],
    /// The reasons its episodes can end with, by code.
    pub end_reasons: &'static [EndReason],
}

impl TaskInfo {
    /// The end reasons that are successes.
    pub fn successes(&self) -> impl Iterator<Item = EndReason> + '_ {
        self.end_reasons.iter().copied().filter(|r| r.is_success())
    }
}

use EndReason::*;

static INFO: [TaskInfo; 5] = [
    TaskInfo {
        kind: TaskKind::Braking,
        name: "braking",
        id: "Braking-v0",
        reward_terms: &[
            TERM_SUCCESS,
            TERM_FAILURE,
            TERM_TIME,
            TERM_CONTROL,
            TERM_HAZARD,
            TERM_IMPACT,
        ],
        end_reasons: &[
            Stopped,
            Avoided,
            Collision,
            Rollover,
            ChassisStrike,
            Spin,
            LeftArea,
            TimeLimit,
            Diverged,
        ],
    },
    TaskInfo {
        kind: TaskKind::Turning,
        name: "turning",
        id: "Turning-v0",
        reward_terms: &[
            TERM_SUCCESS,
            TERM_FAILURE,
            TERM_TIME,
            TERM_CONTROL,
            TERM_TRACKING,
            TERM_SPEED,
            TERM_IMPACT,
        ],
        end_reasons: &[
            TurnCompleted,
            Collision,
            Rollover,
            ChassisStrike,
            Spin,
            LeftArea,
            TurnIncomplete,
            TimeLimit,
            Diverged,
        ],
    },
    TaskInfo {
        kind: TaskKind::Bump,
        name: "bump",
        id: "Bump-v0",
        reward_terms: &[
            TERM_SUCCESS,
            TERM_FAILURE,
            TERM_TIME,
            TERM_CONTROL,
            TERM_PROGRESS,
            TERM_IMPACT,
        ],
        end_reasons: &[
            Cleared,
            Rollover,
            ChassisStrike,
            Spin,
            Stuck,
            LeftArea,
            TimeLimit,
            Diverged,
        ],
    },
    TaskInfo {
        kind: TaskKind::Ramp,
        name: "ramp",
        id: "Ramp-v0",
        reward_terms: &[
            TERM_SUCCESS,
            TERM_FAILURE,
            TERM_TIME,
            TERM_CONTROL,
            TERM_PROGRESS,
            TERM_IMPACT,
        ],
        end_reasons: &[
            Cleared,
            Rollover,
            ChassisStrike,
            Spin,
            Stuck,
            LeftArea,
            TimeLimit,
            Diverged,
        ],
    },
    TaskInfo {
        kind: TaskKind::Ditch,
        name: "ditch",
        id: "Ditch-v0",
        reward_terms: &[
            TERM_SUCCESS,
            TERM_FAILURE,
            TERM_TIME,
            TERM_CONTROL,
            TERM_PROGRESS,
            TERM_IMPACT,
        ],
        end_reasons: &[
            Cleared,
            Rollover,
            ChassisStrike,
            Spin,
            Stuck,
            LeftArea,
            TimeLimit,
            Diverged,
        ],
    },
];

/// What `kind` is (see [`TaskInfo`]).
pub(crate) fn info(kind: TaskKind) -> &'static TaskInfo {
    &INFO[kind as usize]
}

/// The task's changes to the common defaults of [`EnvConfig::for_task`].
pub(crate) fn apply_defaults(c: &mut EnvConfig) {
    match c.task {
        TaskKind::Braking => braking::Braking::defaults(c),
        TaskKind::Turning => turning::Turning::defaults(c),
        TaskKind::Bump | TaskKind::Ramp | TaskKind::Ditch => traverse::Traverse::defaults(c),
    }
}

/// An episode's scene: the obstacle added to the ground, and the rectangle the footprint must
/// not touch (Braking, Turning: the obstacle is a wall; the traverse obstacles are crossed).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Scene {
    pub obstacle: Obstacle,
    pub block: Option<Rect>,
}

/// The scene of an episode of `c`'s task with the obstacle's leading edge at `x_obs`.
pub(crate) fn scene(c: &EnvConfig, sample: &EpisodeSample, x_obs: f64) -> Result<Scene> {
    match c.task {
        TaskKind::Braking | TaskKind::Turning => braking::wall(c, sample, x_obs),
        TaskKind::Bump | TaskKind::Ramp | TaskKind::Ditch => traverse::scene(c, x_obs),
    }
}

/// The episode at the hand-over, as a task starts from it.
pub(crate) struct Start<'a> {
    pub config: &'a EnvConfig,
    pub sample: &'a EpisodeSample,
    pub sim: &'a Simulator<Terrain>,
    pub footprint: &'a Footprint,
    pub scene: &'a Scene,
    /// Hand-over pose: x, y, yaw.
    pub origin: [f64; 3],
    /// The nominal turns shared by the environment's copies (Turning).
    pub nominals: &'a NominalCache,
}

/// The robot after a control step's substeps, as a task reads it.
pub(crate) struct StepView<'a> {
    pub config: &'a EnvConfig,
    pub sim: &'a Simulator<Terrain>,
    pub footprint: &'a Footprint,
    /// CG position, m.
    pub position: [f64; 3],
    /// Body orientation.
    pub orientation: UnitQuaternion<f64>,
    /// Yaw, rad.
    pub yaw: f64,
    /// CG velocity, body axes, m/s.
    pub velocity: [f64; 3],
    /// Horizontal distance the CG moved in this step, m.
    pub step_len: f64,
    /// Control steps since the hand-over (this one included).
    pub steps: u64,
    /// Heading change since the hand-over, rad (unwrapped).
    pub heading: f64,
    /// Control period, s.
    pub control_dt: f64,
}

/// The pose the observation is taken at.
pub(crate) struct ObsView {
    /// CG position, m.
    pub position: [f64; 3],
    /// Yaw, rad.
    pub yaw: f64,
    /// Control steps since the hand-over.
    pub steps: u64,
    /// Heading change since the hand-over, rad (unwrapped).
    pub heading: f64,
    /// Hand-over pose: x, y, yaw.
    pub origin: [f64; 3],
}

impl ObsView {
    /// World offset (dx, dy) in body axes (horizontal, by the yaw).
    #[inline]
    pub fn to_body(&self, dx: f64, dy: f64) -> (f64, f64) {
        let (s, c) = self.yaw.sin_cos();
        (c * dx + s * dy, -s * dx + c * dy)
    }
}

/// One task (see the module docs).
pub(crate) trait Task: Sized {
    /// The task's changes to the common defaults.
    fn defaults(c: &mut EnvConfig);

    /// The task's state at the hand-over.
    fn start(start: &Start<'_>) -> Result<Self>;

    /// Called after every physics substep that did not diverge.
    #[inline]
    fn substep(&mut self, _sim: &Simulator<Terrain>) {}

    /// Adds the task's reward terms for the step to `terms`.
    fn reward(&mut self, view: &StepView<'_>, terms: &mut [f64; NUM_TERMS]);

    /// The task's own end of the episode after this step, or `Running`; asked only when no
    /// common end applies.
    fn end(&mut self, view: &StepView<'_>) -> EndReason;

    /// The observation's path features `[path_dx, path_dy, heading_error]`: by default the
    /// offset to the start line in body axes and minus the yaw (keep the heading).
    #[inline]
    fn observe_path(&self, view: &ObsView) -> [f64; 3] {
        let (bx, by) = view.to_body(0.0, view.origin[1] - view.position[1]);
        [bx, by, wrap_angle(-view.yaw)]
    }

    /// The normalised RMS path error of eq. 4.1 so far (Turning), else NaN.
    fn path_error(&self, _steps: u64) -> f64 {
        f64::NAN
    }

    /// The nominal path in the world, for rendering (Turning), else empty.
    fn nominal_path(&self) -> Vec<[f64; 2]> {
        Vec::new()
    }
}

/// The state of the episode's task, dispatched by `match`.
#[derive(Debug, Clone)]
pub(crate) enum TaskState {
    Braking(braking::Braking),
    Turning(turning::Turning),
    Traverse(traverse::Traverse),
}

macro_rules! dispatch {
    ($self:ident, $t:ident => $e:expr) => {
        match $self {
            TaskState::Braking($t) => $e,
            TaskState::Turning($t) => $e,
            TaskState::Traverse($t) => $e,
        }
    };
}

impl TaskState {
    /// The state of `start.config`'s task at the hand-over.
    pub fn start(start: &Start<'_>) -> Result<Self> {
        Ok(match start.config.task {
            TaskKind::Braking => Self::Braking(braking::Braking::start(start)?),
            TaskKind::Turning => Self::Turning(turning::Turning::start(start)?),
            TaskKind::Bump | TaskKind::Ramp | TaskKind::Ditch => {
                Self::Traverse(traverse::Traverse::start(start)?)
            }
        })
    }

    #[inline]
    pub fn substep(&mut self, sim: &Simulator<Terrain>) {
        dispatch!(self, t => t.substep(sim))
    }

    #[inline]
    pub fn reward(&mut self, view: &StepView<'_>, terms: &mut [f64; NUM_TERMS]) {
        dispatch!(self, t => t.reward(view, terms))
    }

    #[inline]
    pub fn end(&mut self, view: &StepView<'_>) -> EndReason {
        dispatch!(self, t => t.end(view))
    }

    #[inline]
    pub fn observe_path(&self, view: &ObsView) -> [f64; 3] {
        dispatch!(self, t => t.observe_path(view))
    }

    pub fn path_error(&self, steps: u64) -> f64 {
        dispatch!(self, t => t.path_error(steps))
    }

    pub fn nominal_path(&self) -> Vec<[f64; 2]> {
        dispatch!(self, t => t.nominal_path())
    }
}

/// The CG's velocity in the world, m/s, from its body components.
#[inline]
pub(crate) fn world_velocity(q: &UnitQuaternion<f64>, v: [f64; 3]) -> Vector3<f64> {
    q * Vector3::new(v[0], v[1], v[2])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::outcome::REWARD_TERMS;

    /// Ends every task has (a collision only where the scene has a wall).
    const COMMON_ENDS: [EndReason; 6] =
        [Rollover, ChassisStrike, Spin, LeftArea, TimeLimit, Diverged];
    /// Reward terms every task has.
    const COMMON_TERMS: [usize; 5] = [
        TERM_SUCCESS,
        TERM_FAILURE,
        TERM_TIME,
        TERM_CONTROL,
        TERM_IMPACT,
    ];

    #[test]
    fn task_facts_are_consistent() {
        for (k, kind) in TaskKind::ALL.into_iter().enumerate() {
            let i = info(kind);
            assert_eq!(i.kind, kind);
            assert_eq!(i.id, kind.id());
            assert_eq!(serde_json::to_value(kind).unwrap(), i.name);
            assert_eq!(INFO[k].kind, kind);
            // Every task has the common terms and ends; codes and term indices ascend.
            assert!(COMMON_TERMS.iter().all(|t| i.reward_terms.contains(t)));
            assert!(COMMON_ENDS.iter().all(|r| i.end_reasons.contains(r)));
            assert!(i.reward_terms.windows(2).all(|w| w[0] < w[1]));
            assert!(i.reward_terms.iter().all(|t| *t < REWARD_TERMS.len()));
            assert!(i
                .end_reasons
                .windows(2)
                .all(|w| (w[0] as u8) < (w[1] as u8)));
            assert!(i.successes().count() >= 1);
        }
    }
}
