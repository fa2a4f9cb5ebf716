//! `Braking-v0`: an obstacle too tall to drive over appears at short range on rough ground; stop
//! before it (section 4.2.1's emergency braking) or steer past it. Reward: the hazard
//! potential's shaping (below). Ends: stopped, or the footprint passed the obstacle.

use super::{Scene, Start, StepView, Task};
use crate::env::config::EnvConfig;
use crate::env::footprint::{Footprint, Rect};
use crate::env::outcome::{EndReason, NUM_TERMS, TERM_HAZARD};
use crate::env::single::EpisodeSample;
use crate::error::Result;
use crate::terrain::{Obstacle, Terrain};
use crate::vehicle::Simulator;

/// Braking's state: the obstacle, the hazard potential at the last step and the lowest
/// horizontal speed of the current step's substeps.
#[derive(Debug, Clone)]
pub(crate) struct Braking {
    rect: Rect,
    potential: f64,
    min_speed: f64,
}

/// The Braking and Turning obstacle: a block `obstacle_length` long and `obstacle_height` tall
/// across the episode's width and offset, leading edge at `x_obs`; its footprint is the
/// collision rectangle.
pub(crate) fn wall(c: &EnvConfig, sample: &EpisodeSample, x_obs: f64) -> Result<Scene> {
    let ts = &c.task_settings;
    let y0 = sample.obstacle_offset - 0.5 * sample.obstacle_width;
    let y1 = sample.obstacle_offset + 0.5 * sample.obstacle_width;
    let obstacle = Obstacle::bump(x_obs, ts.obstacle_length, ts.obstacle_height)?
        .with_lateral_extent(y0, y1)?;
    let rect = Rect {
        x0: x_obs,
        x1: x_obs + ts.obstacle_length,
        y0,
        y1,
    };
    Ok(Scene {
        obstacle,
        block: Some(rect),
    })
}

/// The hazard potential Φ = -w · min(2, max(0, v_x² / (2 a_ref) - gap) / 1 m) while the
/// footprint is in the obstacle's lateral band and not past it, else 0: minus the overshoot of
/// a stop at deceleration a_ref beyond the obstacle, in metres (capped at 2). The hazard term
/// is Φ(s') - Φ(s), a potential-based shaping (Ng et al., 1999) that telescopes to
/// Φ(s_T) - Φ(s_0) over an episode.
fn hazard_potential(
    c: &EnvConfig,
    sim: &Simulator<Terrain>,
    footprint: &Footprint,
    rect: &Rect,
) -> f64 {
    let w = c.rewards.hazard;
    if w == 0.0 {
        return 0.0;
    }
    let p = sim.state().position();
    let yaw = sim.euler_angles().2;
    let corners = footprint.corners(p[0], p[1], yaw, 0.0);
    let (mut xmin, mut xmax, mut ymin, mut ymax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for [x, y] in corners {
        xmin = xmin.min(x);
        xmax = xmax.max(x);
        ymin = ymin.min(y);
        ymax = ymax.max(y);
    }
    if ymax < rect.y0 || ymin > rect.y1 || xmin > rect.x1 {
        return 0.0;
    }
    let v = sim.state().velocity_body();
    let vx = (sim.orientation() * nalgebra::Vector3::new(v[0], v[1], v[2]))
        .x
        .max(0.0);
    let gap = rect.x0 - xmax;
    let overshoot = vx * vx / (2.0 * c.task_settings.braking_deceleration) - gap;
    -w * overshoot.clamp(0.0, 2.0)
}

fn horizontal_speed(sim: &Simulator<Terrain>) -> f64 {
    let v = sim.state().velocity_body();
    let vw = sim.orientation() * nalgebra::Vector3::new(v[0], v[1], v[2]);
    vw.x.hypot(vw.y)
}

impl Task for Braking {
    fn defaults(c: &mut EnvConfig) {
        c.rewards.time = 0.02;
        c.rewards.hazard = 1.0;
        // Room for a 6 m range plus the obstacle and the robot passing it.
        c.terrain.size = 10.0;
        c.terrain.origin = [-1.0, -5.0];
        c.termination.area = [-0.5, 8.5, -2.5, 2.5];
    }

    fn start(start: &Start<'_>) -> Result<Self> {
        let rect = start.scene.block.expect("Braking has an obstacle");
        Ok(Self {
            rect,
            potential: hazard_potential(start.config, start.sim, start.footprint, &rect),
            min_speed: f64::INFINITY,
        })
    }

    #[inline]
    fn substep(&mut self, sim: &Simulator<Terrain>) {
        self.min_speed = self.min_speed.min(horizontal_speed(sim));
    }

    fn reward(&mut self, view: &StepView<'_>, terms: &mut [f64; NUM_TERMS]) {
        let phi = hazard_potential(view.config, view.sim, view.footprint, &self.rect);
        terms[TERM_HAZARD] = phi - self.potential;
        self.potential = phi;
    }

    /// Stopped (the horizontal speed fell below `stop_speed` during the step) or avoided (the
    /// whole footprint is past the obstacle). Starts the next step's lowest speed afresh.
    fn end(&mut self, view: &StepView<'_>) -> EndReason {
        let [x, y, _] = view.position;
        let xmin = view
            .footprint
            .corners(x, y, view.yaw, 0.0)
            .iter()
            .map(|c| c[0])
            .fold(f64::INFINITY, f64::min);
        let min_speed = std::mem::replace(&mut self.min_speed, f64::INFINITY);
        if min_speed < view.config.task_settings.stop_speed {
            EndReason::Stopped
        } else if xmin > self.rect.x1 {
            EndReason::Avoided
        } else {
            EndReason::Running
        }
    }
}
