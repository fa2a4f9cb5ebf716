//! `Bump-v0`, `Ramp-v0`, `Ditch-v0`: cross a validation obstacle of sections 3.5.1-3.5.3 on
//! flat ground (Table 3.2's outcomes). Reward: progress along the path. Ends: the rear axle
//! cleared the obstacle, or the robot is stuck.

use super::{Scene, Start, StepView, Task};
use crate::env::config::{EnvConfig, GroundKind, TaskKind};
use crate::env::outcome::{EndReason, NUM_TERMS, TERM_PROGRESS};
use crate::error::Result;
use crate::terrain::Obstacle;
use crate::vehicle::Integrator;

/// Physics step of the obstacle tasks (bump, ramp, ditch), s. The wheels strike the
/// obstacles' sharp edges, which the fractal ground's default step
/// ([`crate::vehicle::DEFAULT_DT`]) resolves less well: the filtered peak acceleration at
/// the validation bump (2.9 m/s), which the impact reward term reads, is 53.2 m/s² at 2 ms,
/// 55.6 at 1 ms and 59.8 at the converged 0.25 ms of the traverse maneuver
/// (`maneuvers::TRAVERSE_DT`). At 1 ms the tasks reproduce Table 3.2's outcomes
/// (`env::tests`) at a quarter of the 0.25 ms step's cost.
pub(crate) const OBSTACLE_PHYSICS_DT: f64 = 1.0e-3;

/// A traverse's state: the x of the CG at the last step, the obstacle's trailing edge, and how
/// long the robot has been slower than the stuck speed.
#[derive(Debug, Clone)]
pub(crate) struct Traverse {
    x_prev: f64,
    trailing_edge: f64,
    slow_time: f64,
}

/// The task's validation obstacle with its leading edge at `x_obs`, across the whole path.
pub(crate) fn scene(c: &EnvConfig, x_obs: f64) -> Result<Scene> {
    let o = &c.task_settings.obstacles;
    let obstacle = match c.task {
        TaskKind::Bump => Obstacle::from_bump_params(x_obs, &o.bump)?,
        TaskKind::Ramp => Obstacle::from_ramp_params(x_obs, &o.ramp)?,
        _ => Obstacle::from_ditch_params(x_obs, &o.ditch)?,
    };
    Ok(Scene {
        obstacle,
        block: None,
    })
}

impl Task for Traverse {
    fn defaults(c: &mut EnvConfig) {
        // Speeds spanning the validation runs (Tables 3.2-3.4).
        let s = &mut c.task_settings;
        s.speed = match c.task {
            TaskKind::Bump => [1.5, 4.0],
            TaskKind::Ramp => [2.0, 4.0],
            _ => [1.0, 8.0],
        };
        s.obstacle_range = [1.0, 2.5];
        c.physics_dt = OBSTACLE_PHYSICS_DT;
        c.integrator = Integrator::Midpoint;
        c.rewards.time = 0.02;
        c.rewards.progress = 1.0;
        c.terrain.ground = GroundKind::Flat;
        c.termination.area = [-1.0, 8.0, -1.5, 1.5];
    }

    fn start(start: &Start<'_>) -> Result<Self> {
        Ok(Self {
            x_prev: start.sim.state().position()[0],
            trailing_edge: start.scene.obstacle.x_end(),
            slow_time: 0.0,
        })
    }

    fn reward(&mut self, view: &StepView<'_>, terms: &mut [f64; NUM_TERMS]) {
        let x = view.position[0];
        terms[TERM_PROGRESS] = view.config.rewards.progress * (x - self.x_prev);
        self.x_prev = x;
    }

    /// Cleared (the rear axle 5 cm past the trailing edge) or stuck (slower than
    /// `stuck_speed` for `stuck_time`).
    fn end(&mut self, view: &StepView<'_>) -> EndReason {
        let term = &view.config.termination;
        let b = view.sim.model().params.body.cg_b;
        let rear_axle_x =
            view.position[0] + (view.orientation * nalgebra::Vector3::new(-b, 0.0, 0.0)).x;
        self.slow_time = if view.velocity[0] < term.stuck_speed {
            self.slow_time + view.control_dt
        } else {
            0.0
        };
        if rear_axle_x > self.trailing_edge + 0.05 {
            EndReason::Cleared
        } else if self.slow_time >= term.stuck_time - 1e-9 {
            EndReason::Stuck
        } else {
            EndReason::Running
        }
    }
}
