//! Task pieces shared by every environment: how episodes end, the reward terms, the robot's
//! footprint and its collision test, and the nominal 90° turn of section 4.2.2.

use std::sync::{Arc, Mutex};

use serde::{Deserialize, Serialize};

use crate::actuators::step_steer_command;
use crate::error::{Result, SimError};
use crate::maneuvers::{Integration, RunUp};
use crate::numerics::wrap_angle;
use crate::params::RobotParams;
use crate::terrain::Terrain;
use crate::vehicle::Effects;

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

/// An axis-aligned rectangle in the ground plane, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rect {
    /// Smallest x.
    pub x0: f64,
    /// Largest x.
    pub x1: f64,
    /// Smallest y.
    pub y0: f64,
    /// Largest y.
    pub y1: f64,
}

/// The robot's plan-view outline about its CG, body axes: from the rear wheels' trailing edge
/// to the front wheels' leading edge, and across the outer wheel faces. (The 0.30 m body of
/// Table 3.1 lies inside it.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// Distance of the front edge ahead of the CG, m: L - b + r.
    pub front: f64,
    /// Distance of the rear edge behind the CG, m: b + r.
    pub rear: f64,
    /// Half width, m: T/2 + w/2.
    pub half_width: f64,
}

impl Footprint {
    /// The footprint of a parameter set (static geometry; the suspension is not followed).
    pub fn of(params: &RobotParams) -> Self {
        let l = params.geometry.wheelbase;
        let b = params.body.cg_b;
        let r = params.wheel.radius;
        Self {
            front: (l - b + r).max(params.chassis.half_length),
            rear: (b + r).max(params.chassis.half_length),
            half_width: (0.5 * params.geometry.track + 0.5 * params.wheel.width)
                .max(params.chassis.half_width),
        }
    }

    /// The four corners in the world for the CG at (x, y) with heading `yaw`, each edge moved
    /// out by `margin`: front left, front right, rear right, rear left.
    pub fn corners(&self, x: f64, y: f64, yaw: f64, margin: f64) -> [[f64; 2]; 4] {
        let (s, c) = yaw.sin_cos();
        let f = self.front + margin;
        let r = -(self.rear + margin);
        let w = self.half_width + margin;
        [[f, w], [f, -w], [r, -w], [r, w]]
            .map(|[bx, by]| [x + c * bx - s * by, y + s * bx + c * by])
    }

    /// Whether the footprint (enlarged by `margin`) overlaps `rect`: separating-axis test on
    /// the rectangle's two axes and the footprint's two axes.
    pub fn overlaps(&self, x: f64, y: f64, yaw: f64, margin: f64, rect: &Rect) -> bool {
        let corners = self.corners(x, y, yaw, margin);
        let (mut xmin, mut xmax, mut ymin, mut ymax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for [cx, cy] in corners {
            xmin = xmin.min(cx);
            xmax = xmax.max(cx);
            ymin = ymin.min(cy);
            ymax = ymax.max(cy);
        }
        if xmax < rect.x0 || xmin > rect.x1 || ymax < rect.y0 || ymin > rect.y1 {
            return false;
        }
        // The footprint's own axes: project the rectangle's corners.
        let (s, c) = yaw.sin_cos();
        let rc = [
            [rect.x0, rect.y0],
            [rect.x1, rect.y0],
            [rect.x1, rect.y1],
            [rect.x0, rect.y1],
        ];
        let bounds = [
            (c, s, -(self.rear + margin), self.front + margin),
            (-s, c, -(self.half_width + margin), self.half_width + margin),
        ];
        for (ax, ay, lo, hi) in bounds {
            let mut pmin = f64::MAX;
            let mut pmax = f64::MIN;
            for [px, py] in rc {
                let p = (px - x) * ax + (py - y) * ay;
                pmin = pmin.min(p);
                pmax = pmax.max(p);
            }
            if pmax < lo || pmin > hi {
                return false;
            }
        }
        true
    }
}

/// The nominal turn of section 4.2.2 for one speed: the nominal robot on flat ground under the
/// eq. 3.2 speed controller at V_i, steered open loop by the cubic step (figure 4.3), sampled
/// at the control instants after the hand-over. Positions and headings are relative to the
/// hand-over pose, for a left turn (mirror y and heading for a right one).
#[derive(Debug, Clone, PartialEq)]
pub struct NominalTurn {
    /// Speed V_i, m/s.
    pub speed: f64,
    /// Path x at control instant k = 0..=K, m.
    pub x: Vec<f64>,
    /// Path y, m.
    pub y: Vec<f64>,
    /// Heading change since the hand-over, rad (unwrapped).
    pub heading: Vec<f64>,
}

impl NominalTurn {
    /// Control steps K of the steer command.
    pub fn steps(&self) -> usize {
        self.x.len() - 1
    }

    /// Heading change at the end of the turn, rad.
    pub fn heading_change(&self) -> f64 {
        *self.heading.last().expect("non-empty")
    }

    /// Length of the nominal path, m.
    #[cfg(test)]
    pub fn length(&self) -> f64 {
        self.x
            .windows(2)
            .zip(self.y.windows(2))
            .map(|(x, y)| (x[1] - x[0]).hypot(y[1] - y[0]))
            .sum()
    }
}

/// Settings of a nominal turn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurnSpec {
    /// Speed, m/s.
    pub speed: f64,
    /// Settling run before the hand-over, s.
    pub settle_time: f64,
    /// Physics step, s.
    pub physics_dt: f64,
    /// Physics steps per control step.
    pub substeps: usize,
    /// Peak steer angle, rad.
    pub theta_max: f64,
    /// Rise (and fall) time, s.
    pub rise_time: f64,
    /// Hold time, s.
    pub hold_time: f64,
}

/// Simulates the nominal turn (see [`NominalTurn`]).
pub fn nominal_turn(
    params: &RobotParams,
    effects: Effects,
    spec: &TurnSpec,
) -> Result<NominalTurn> {
    let run_up = RunUp {
        start: [0.0; 3],
        speed: spec.speed,
        steer: 0.0,
        time: spec.settle_time,
    };
    let terrain = Arc::new(Terrain::flat());
    let mut sim = run_up.simulate(
        params,
        effects,
        terrain,
        Integration::at(spec.physics_dt),
        |_| {},
    )?;
    let control_dt = spec.substeps as f64 * spec.physics_dt;
    let duration = 2.0 * spec.rise_time + spec.hold_time.max(0.0);
    let k_max = (duration / control_dt).round().max(1.0) as usize;
    let p0 = sim.state().position();
    let yaw0 = sim.euler_angles().2;
    let (s0, c0) = yaw0.sin_cos();
    let mut x = vec![0.0];
    let mut y = vec![0.0];
    let mut heading = vec![0.0];
    let mut yaw_prev = yaw0;
    let mut psi = 0.0;
    let mut n = 0u64;
    for _ in 0..k_max {
        for _ in 0..spec.substeps {
            let t = n as f64 * spec.physics_dt;
            sim.set_steer(step_steer_command(
                t,
                spec.theta_max,
                0.0,
                spec.rise_time,
                spec.hold_time,
            ))?;
            sim.step()?;
            n += 1;
        }
        let p = sim.state().position();
        let (dx, dy) = (p[0] - p0[0], p[1] - p0[1]);
        x.push(c0 * dx + s0 * dy);
        y.push(-s0 * dx + c0 * dy);
        let yaw = sim.euler_angles().2;
        psi += wrap_angle(yaw - yaw_prev);
        yaw_prev = yaw;
        heading.push(psi);
    }
    Ok(NominalTurn {
        speed: spec.speed,
        x,
        y,
        heading,
    })
}

/// Nominal turns by speed, computed once and shared by the sub-environments of a vector env.
#[derive(Debug, Default)]
pub struct NominalCache {
    entries: Mutex<Vec<(u64, Arc<NominalTurn>)>>,
}

impl NominalCache {
    /// The nominal turn for `spec` (keyed by its speed; the other settings must not change
    /// between calls on one cache), computed on first use.
    pub fn get(
        &self,
        params: &RobotParams,
        effects: Effects,
        spec: &TurnSpec,
    ) -> Result<Arc<NominalTurn>> {
        let key = spec.speed.to_bits();
        let mut entries = self
            .entries
            .lock()
            .map_err(|_| SimError::invalid("nominal_cache", "poisoned", "a worker panicked"))?;
        if let Some((_, n)) = entries.iter().find(|(k, _)| *k == key) {
            return Ok(n.clone());
        }
        let n = Arc::new(nominal_turn(params, effects, spec)?);
        entries.push((key, n.clone()));
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuators::kinematic_turn_radius;
    use crate::maneuvers::TurningConfig;

    /// Area of the footprint polygon clipped to the rectangle (Sutherland-Hodgman): an
    /// independent exact overlap test.
    fn clipped_area(poly: &[[f64; 2]], rect: &Rect) -> f64 {
        let mut pts: Vec<[f64; 2]> = poly.to_vec();
        // Half-planes as (axis, bound, keep-if-greater).
        for (axis, bound, greater) in [
            (0, rect.x0, true),
            (0, rect.x1, false),
            (1, rect.y0, true),
            (1, rect.y1, false),
        ] {
            let inside = |p: &[f64; 2]| {
                if greater {
                    p[axis] >= bound
                } else {
                    p[axis] <= bound
                }
            };
            let mut out = Vec::new();
            for i in 0..pts.len() {
                let a = pts[i];
                let b = pts[(i + 1) % pts.len()];
                let cut = |a: [f64; 2], b: [f64; 2]| {
                    let t = (bound - a[axis]) / (b[axis] - a[axis]);
                    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
                };
                match (inside(&a), inside(&b)) {
                    (true, true) => out.push(b),
                    (true, false) => out.push(cut(a, b)),
                    (false, true) => {
                        out.push(cut(a, b));
                        out.push(b);
                    }
                    (false, false) => {}
                }
            }
            pts = out;
            if pts.is_empty() {
                return 0.0;
            }
        }
        let mut area = 0.0;
        for i in 0..pts.len() {
            let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
            area += a[0] * b[1] - b[0] * a[1];
        }
        0.5 * area.abs()
    }

    #[test]
    fn footprint_overlap_matches_polygon_clipping() {
        let fp = Footprint {
            front: 0.19,
            rear: 0.18,
            half_width: 0.15,
        };
        let rect = Rect {
            x0: 1.0,
            x1: 1.3,
            y0: -0.2,
            y1: 0.4,
        };
        let (mut hits, mut misses) = (0, 0);
        for i in 0..60 {
            for j in 0..50 {
                for k in 0..9 {
                    // Off-grid positions, so that exact edge contact (area 0) does not occur.
                    let x = 0.4013 + i as f64 * 0.0197;
                    let y = -0.9011 + j as f64 * 0.0331;
                    let yaw = 0.05 + k as f64 * 0.71;
                    let area = clipped_area(&fp.corners(x, y, yaw, 0.0), &rect);
                    let sat = fp.overlaps(x, y, yaw, 0.0, &rect);
                    assert_eq!(sat, area > 0.0, "at ({x}, {y}, {yaw}): area {area}");
                    if sat {
                        hits += 1
                    } else {
                        misses += 1
                    }
                }
            }
        }
        assert!(hits > 1000 && misses > 1000, "{hits} {misses}");
        // The margin grows the footprint on every side.
        assert!(!fp.overlaps(1.0 - 0.19 - 0.005, 0.0, 0.0, 0.0, &rect));
        assert!(fp.overlaps(1.0 - 0.19 - 0.005, 0.0, 0.0, 0.01, &rect));
    }

    #[test]
    fn nominal_turn_turns_90_degrees_on_the_kinematic_radius() {
        // Section 4.2.2: the command was designed for a 90° heading change at 4 m/s. The hold
        // part of the path must lie near the kinematic circle of radius L / tan(θ_max).
        let p = RobotParams::default();
        let tc = TurningConfig::default();
        let spec = TurnSpec {
            speed: 4.0,
            settle_time: 0.2,
            physics_dt: 1e-3,
            substeps: 20,
            theta_max: tc.theta_max,
            rise_time: tc.rise_time,
            hold_time: tc.hold_time,
        };
        let n = nominal_turn(&p, Effects::default(), &spec).unwrap();
        assert_eq!(n.steps(), 80);
        let dpsi = n.heading_change();
        assert!((dpsi - std::f64::consts::FRAC_PI_2).abs() < 0.25, "{dpsi}");
        // Path length ~ V T.
        let len = n.length();
        assert!((len - 4.0 * 1.6).abs() < 0.3, "{len}");
        // Yaw rate during the hold against V / R (kinematic, no slip): within 20 %.
        let r = kinematic_turn_radius(tc.theta_max, &p.geometry);
        let k0 = 25; // 0.5 s: rise done
        let k1 = 65; // 1.3 s: before the fall
        let rate = (n.heading[k1] - n.heading[k0]) / ((k1 - k0) as f64 * 0.02);
        assert!(
            (rate / (4.0 / r) - 1.0).abs() < 0.2,
            "{rate} vs {}",
            4.0 / r
        );
    }

    #[test]
    fn end_reasons_partition() {
        for (code, r) in EndReason::ALL.iter().enumerate() {
            assert_eq!(*r as u8 as usize, code);
            let kinds = [r.is_success(), r.is_failure(), r.is_truncation()];
            assert!(kinds.iter().filter(|k| **k).count() <= 1, "{r:?}");
        }
    }
}
