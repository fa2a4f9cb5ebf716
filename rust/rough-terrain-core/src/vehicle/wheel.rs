//! Forces between the robot and the ground: tire normal force (linear spring-damper along the
//! local contact normal, section 2.2), tire tangential forces (Magic Formula, section 2.3.1),
//! chassis-terrain collision, and the steering geometry that orients the front wheels.
//!
//! Unmodelled effects here (`crate::unmodelled`, each skipped at 0): the wheel's runout in its
//! contact radius (and the radius's rate in the penetration rate), the stiffening tire and the
//! ground's and obstacles' compliances in the normal force, rolling resistance as a moment on
//! the spin, and the steering offset before the linkage.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::actuators::{ackermann_direction_cosines, servo_rate};
use crate::numerics::fastmath;
use crate::terrain::{PatchFeatures, WheelProbe};
use crate::terrain::{Surface, WheelContact};
use crate::tire::{ContactVelocity, SlipState};
use crate::unmodelled::{
    runout, smooth_sign, stiffening_force, tire_normal_stiffness, SPIN_SIGN_SCALE,
};
use crate::vehicle::model::{damping_ramp, hook, VehicleModel};
use crate::vehicle::state::{FL, FR, RR, WHEELS};

/// How often the wheel contacts are searched within one integrator step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactUpdate {
    /// A fresh exact search at every derivative evaluation (two per midpoint step, four per
    /// RK4 step).
    EveryEvaluation,
    /// An exact search at the step's first evaluation, which records each slice's surface
    /// element; the later evaluations replay those elements at the stage's pose
    /// ([`WheelProbe::contact_replayed`]), except near an obstacle's sharp edges, which are
    /// searched afresh. `tests/convergence.rs` bounds the effect on the maneuver metrics.
    #[default]
    PerStep,
}

/// Which contact search the current derivative evaluation does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactPass {
    /// Exact search, nothing recorded.
    Search,
    /// Exact search, recording each wheel's elements.
    Record,
    /// Replay of the recorded elements where allowed.
    Replay,
}

/// Reusable per-simulator working state of the force evaluation (no allocation once warm).
#[derive(Debug, Clone)]
pub struct ContactScratch {
    /// Probe for the wheels and the chassis points (owns its section buffer).
    pub probe: WheelProbe,
    /// The chassis points that may touch the terrain during the current step (a bit mask);
    /// set once per step by `chassis_may_touch`, so the step's stages skip the points well
    /// clear of the ground.
    pub chassis_near: u32,
    /// How often the integrator searches the wheel contacts.
    pub update: ContactUpdate,
    /// The pass of the current evaluation (set by the integrator).
    pub pass: ContactPass,
    /// Integrator step, s: sets the reach of a recording (a wheel moves |v|·dt in a step).
    pub dt: f64,
    /// Whether the current evaluation's outputs are reported (the step's first evaluation;
    /// the later stages skip what only the outputs need).
    pub report: bool,
    /// Each wheel's recorded elements, and whether they may be replayed.
    features: [PatchFeatures; WHEELS],
    replayable: [bool; WHEELS],
}

impl Default for ContactScratch {
    fn default() -> Self {
        Self {
            probe: WheelProbe::default(),
            chassis_near: u32::MAX,
            update: ContactUpdate::default(),
            pass: ContactPass::Search,
            dt: 0.0,
            report: true,
            features: [PatchFeatures::default(); WHEELS],
            replayable: [false; WHEELS],
        }
    }
}

impl ContactScratch {
    /// The contact of wheel `wheel` (centre velocity `vel`, world axes) in the current pass.
    #[allow(clippy::too_many_arguments)]
    fn wheel_contact<S: Surface + ?Sized>(
        &mut self,
        terrain: &S,
        wheel: usize,
        centre: Vector3<f64>,
        axle: Vector3<f64>,
        vel: &Vector3<f64>,
        radius: f64,
        width: f64,
    ) -> Option<WheelContact> {
        match self.pass {
            ContactPass::Search => self.probe.contact(terrain, centre, axle, radius, width),
            ContactPass::Record => {
                // Twice the step's travel, plus 0.1 mm: the slices' reach over the step.
                let margin = 2.0 * vel.norm() * self.dt + 1e-4;
                self.replayable[wheel] =
                    !terrain.sharp_features_within(centre.x, centre.y, radius + width + margin);
                self.probe.contact_recorded(
                    terrain,
                    centre,
                    axle,
                    radius,
                    width,
                    margin,
                    &mut self.features[wheel],
                )
            }
            ContactPass::Replay if self.replayable[wheel] => {
                self.probe
                    .contact_replayed(&self.features[wheel], centre, axle, radius, width)
            }
            ContactPass::Replay => self.probe.contact(terrain, centre, axle, radius, width),
        }
    }
}

/// Radius of the small sphere each chassis collision point is (so that walls push back
/// horizontally), m.
const POINT_RADIUS: f64 = 0.005;

/// The chassis points that may touch the terrain during a step of `dt` from this pose, as a
/// bit mask (bit k: point k of `model.chassis_points`). A point is left out when its height
/// above the ground under it exceeds its sphere's diameter plus four times its travel in the
/// step, (|v| + |ω|·|r|)·dt: twice the travel for the point's own fall, twice for the ground's
/// rise under it on slopes up to 45°. Plus 1 mm.
pub fn chassis_may_touch<S: Surface + ?Sized>(
    model: &VehicleModel,
    terrain: &S,
    pos: &Vector3<f64>,
    rot: &Matrix3<f64>,
    v: &Vector3<f64>,
    w: &Vector3<f64>,
    dt: f64,
) -> u32 {
    let (speed, rate) = (v.norm(), w.norm());
    model
        .chassis_points
        .iter()
        .enumerate()
        .fold(0, |mask, (k, r)| {
            let p = pos + rot * r;
            let reach = 2.0 * POINT_RADIUS + 4.0 * (speed + rate * r.norm()) * dt + 1e-3;
            if p.z - terrain.height(p.x, p.y) < reach {
                mask | (1 << k)
            } else {
                mask
            }
        })
}

/// Orientation of each wheel's axle in body axes, the wheels' steering rates, and the servo
/// rate.
#[derive(Debug, Clone, Copy)]
pub struct SteerGeometry {
    /// Unit axle direction of each wheel, body axes.
    pub axle: [Vector3<f64>; WHEELS],
    /// Steering rate of each wheel about the body z axis, rad/s.
    pub wheel_rate: [f64; WHEELS],
    /// Rate of the servo angle, rad/s.
    pub servo_rate: f64,
}

/// Steering geometry at servo angle `delta` with servo command `command`.
pub fn steer_geometry(model: &VehicleModel, delta: f64, command: f64) -> SteerGeometry {
    let p = &model.params;
    let rate = servo_rate(delta, command, &p.steering);
    // The linkage sees the servo angle plus the trim error (unmodelled.steering_offset).
    let linkage = if model.hooks & hook::STEER_OFFSET == 0 {
        delta
    } else {
        delta + p.unmodelled.steering_offset.angle
    };
    let (left, right) = ackermann_direction_cosines(linkage, &p.geometry);
    let mut axle = [Vector3::y(); WHEELS];
    axle[FL] = Vector3::new(-left[0], left[1], 0.0);
    axle[FR] = Vector3::new(-right[0], right[1], 0.0);
    let mut wheel_rate = [0.0; WHEELS];
    wheel_rate[FL] = left[2] * rate;
    wheel_rate[FR] = right[2] * rate;
    SteerGeometry {
        axle,
        wheel_rate,
        servo_rate: rate,
    }
}

/// The ground's action on one wheel.
#[derive(Debug, Clone, Copy, Default)]
pub struct GroundForce {
    /// Resultant force on the wheel, world axes, N.
    pub force: Vector3<f64>,
    /// Moment about the wheel centre, world axes, N·m.
    pub moment: Vector3<f64>,
    /// Normal force, N.
    pub normal_force: f64,
    /// Longitudinal and lateral force in the contact frame, N.
    pub tangential: [f64; 2],
    /// Slip ratio and slip angle the Magic Formula saw.
    pub slip: [f64; 2],
    /// Rates of the two contact-patch deflection states.
    pub deflection_rate: [f64; 2],
    /// Contact point, world axes, m (zeros when airborne).
    pub point: [f64; 3],
}

/// Tire forces on a wheel with centre `centre`, axle `axle` (unit), centre velocity `vel` and
/// wheel angular velocity `omega`, all world axes; `slip_state` holds the tire's transient
/// slips (κ′, tan α′), `spin` the wheel's spin angle and rate (rad, rad/s: the runout's phase
/// and the rolling resistance's sign), `hooks` the model's unmodelled hooks
/// (`VehicleModel::hooks`, read once per evaluation).
///
/// Contact frame (ISO-W): x̂ = normalize(â × n) along the wheel heading in the ground plane,
/// ŷ = n × x̂, n the contact normal. The slip velocities are those of the wheel material at the
/// contact point, V + W × (P - C), which puts the rolling radius at the loaded radius |P - C|.
/// Camber γ = asin(â·n): positive when the top of the wheel leans to the right of its heading,
/// the MF 5.2 / ISO-W inclination sign.
///
/// A right-side wheel (FR, RR) mirrors the tire's lateral characteristics, as MF-Tyre's TYRESIDE = RIGHT does
/// in ADAMS: a property file describes a left-side tire, and a right-side tire is its mirror
/// image, Fy_R(α, γ) = -Fy_L(-α, -γ), Mz_R(α, γ) = -Mz_L(-α, -γ), Fx_R(κ, α, γ) = Fx_L(κ, -α, -γ).
/// Without it the set's ply-steer and conicity offsets (PHY1, PVY1) push all four tires the same
/// way, and a robot braking with locked rear wheels, which is yaw-unstable, spins out on flat
/// ground. The lateral slip state of a right-side tire is kept in the mirrored convention.
#[allow(clippy::too_many_arguments)]
pub fn wheel_ground_force<S: Surface + ?Sized>(
    model: &VehicleModel,
    terrain: &S,
    wheel: usize,
    centre: &Vector3<f64>,
    axle: &Vector3<f64>,
    vel: &Vector3<f64>,
    omega: &Vector3<f64>,
    slip_state: &[f64; 2],
    spin: [f64; 2],
    hooks: u16,
    scratch: &mut ContactScratch,
) -> GroundForce {
    let p = &model.params;
    let un = &p.unmodelled;
    // An out-of-round wheel meets the ground with the radius r0 + e cos(θ + φ), which moves at
    // -e sin(θ + φ) Ω.
    let runs_out = hooks & hook::RUNOUT != 0;
    let (radius, radius_rate) = if runs_out {
        runout_radius(model, wheel, spin)
    } else {
        (p.wheel.radius, 0.0)
    };
    let state = SlipState {
        kappa: slip_state[0],
        tan_alpha: slip_state[1],
    };
    let mut out = GroundForce::default();
    let airborne = |out: &mut GroundForce| {
        // Unloaded: the slip states relax back to zero (the tire module's law for Fz <= 0).
        let (_, rate) = model
            .tire
            .transient(&state, 0.0, 0.0, &ContactVelocity::default());
        out.deflection_rate = [rate.kappa, rate.tan_alpha];
    };
    let right_side = wheel == FR || wheel == RR;
    let Some(c) = scratch.wheel_contact(terrain, wheel, *centre, *axle, vel, radius, p.wheel.width)
    else {
        airborne(&mut out);
        return out;
    };
    let n = c.normal;
    let pen_rate = if runs_out {
        radius_rate - vel.dot(&n)
    } else {
        -vel.dot(&n)
    };
    let damping = if model.effects.tire_damping {
        p.tire.damping
    } else {
        0.0
    };
    let spring = if hooks & hook::TIRE_LAW != 0 {
        unmodelled_tire_spring(model, terrain, &c)
    } else {
        p.tire.stiffness * c.penetration
    };
    let fz = (spring + damping_ramp(c.penetration) * damping * pen_rate).max(0.0);
    out.normal_force = fz;
    out.point = [c.point.x, c.point.y, c.point.z];
    let lever = c.point - centre;
    let mut force = n * fz;
    let mut moment = lever.cross(&force);
    if hooks & hook::ROLLING != 0 {
        let f_r = un.rolling_resistance.coefficient;
        // The rolling resistance: a moment -f_r F_z r0 sgn(Ω) about the axle.
        moment -= axle * (f_r * fz * p.wheel.radius * smooth_sign(spin[1], SPIN_SIGN_SCALE).0);
    }
    if !(model.effects.tire_friction && fz > 0.0) {
        airborne(&mut out);
    } else {
        let e_long = axle.cross(&n).normalize();
        let e_lat = n.cross(&e_long);
        let v_patch = vel + omega.cross(&lever);
        let side = if right_side { -1.0 } else { 1.0 };
        let cv = ContactVelocity {
            vx: vel.dot(&e_long),
            vsx: v_patch.dot(&e_long),
            vsy: side * v_patch.dot(&e_lat),
        };
        let gamma = side * fastmath::asin(axle.dot(&n).clamp(-1.0, 1.0));
        // The slip angle the outputs report (an arctangent the later stages need not take).
        let angle = |tan_alpha: f64| {
            if scratch.report {
                fastmath::atan(tan_alpha)
            } else {
                0.0
            }
        };
        let (f, rate, slip) = if model.effects.transient_slip {
            let (f, rate) = model
                .tire
                .transient_resolved(&state, fz, gamma, &cv, scratch.dt);
            (
                f,
                [rate.kappa, rate.tan_alpha],
                [state.kappa, angle(state.tan_alpha)],
            )
        } else {
            // Steady state: the states follow the instantaneous slips.
            let steady = SlipState::steady(&cv);
            let f = model.tire.transient_forces(&steady, fz, gamma, &cv);
            (f, [0.0; 2], [steady.kappa, angle(steady.tan_alpha)])
        };
        out.deflection_rate = rate;
        let (fy, mz) = (side * f.fy, side * f.mz);
        out.tangential = [f.fx, fy];
        out.slip = [slip[0], side * slip[1]];
        let ft = e_long * f.fx + e_lat * fy;
        force += ft;
        moment += lever.cross(&ft) + n * mz;
    }
    out.force = force;
    out.moment = moment;
    out
}

/// The normal spring force of the unmodelled tire laws at contact `c`: the ground's (and an
/// obstacle's surface's, under the contact) compliance in series with the tire, then the
/// stiffening law on the effective stiffness. Out of line: the nominal model never calls it.
#[cold]
#[inline(never)]
fn unmodelled_tire_spring<S: Surface + ?Sized>(
    model: &VehicleModel,
    terrain: &S,
    c: &WheelContact,
) -> f64 {
    let un = &model.params.unmodelled;
    let (gamma, c_ground, c_obstacle) = (
        un.tire_stiffening.gamma,
        un.ground_compliance.compliance,
        un.obstacle_compliance.compliance,
    );
    let compliance = if c_obstacle != 0.0 && terrain.on_obstacle(c.point.x, c.point.y) {
        c_ground + c_obstacle
    } else {
        c_ground
    };
    let k = tire_normal_stiffness(model.params.tire.stiffness, compliance);
    if gamma == 0.0 {
        k * c.penetration
    } else {
        stiffening_force(k, c.penetration, gamma)
    }
}

/// The contact radius of an out-of-round wheel and its rate (out of line, as
/// [`unmodelled_tire_spring`]).
#[cold]
#[inline(never)]
fn runout_radius(model: &VehicleModel, wheel: usize, spin: [f64; 2]) -> (f64, f64) {
    let e = model.params.unmodelled.wheel_out_of_round.runout;
    let (dr, rate) = runout(e, wheel, spin[0], spin[1]);
    (model.params.wheel.radius + dr, rate)
}

/// Chassis-terrain collision: penalty spring-damper normal force and regularised Coulomb
/// friction at each collision point. Returns (force on the body, moment about the CG, both
/// body axes; largest normal force).
pub fn chassis_contact<S: Surface + ?Sized>(
    model: &VehicleModel,
    terrain: &S,
    pos: &Vector3<f64>,
    rot: &Matrix3<f64>,
    v: &Vector3<f64>,
    w: &Vector3<f64>,
    scratch: &mut ContactScratch,
) -> (Vector3<f64>, Vector3<f64>, f64) {
    let c = &model.params.chassis;
    // Velocity scale of the friction regularisation, m/s.
    const SLIP_EPS: f64 = 0.01;
    let axle = rot * Vector3::y();
    let mut force = Vector3::zeros();
    let mut moment = Vector3::zeros();
    let mut peak: f64 = 0.0;
    let heading = rot * Vector3::x();
    for (k, r) in model.chassis_points.iter().enumerate() {
        if scratch.chassis_near & (1 << k) == 0 {
            continue;
        }
        let world = pos + rot * r;
        // Quick reject: well above the ground here and a sphere radius ahead and behind.
        let ground = [0.0, -POINT_RADIUS, POINT_RADIUS]
            .map(|s| terrain.height(world.x + s * heading.x, world.y + s * heading.y))
            .into_iter()
            .fold(f64::NEG_INFINITY, f64::max);
        if world.z - ground > 2.0 * POINT_RADIUS {
            continue;
        }
        let Some(k) = scratch
            .probe
            .contact(terrain, world, axle, POINT_RADIUS, 0.0)
        else {
            continue;
        };
        let vel_body = v + w.cross(r);
        let vel = rot * vel_body;
        let pen_rate = -vel.dot(&k.normal);
        let fn_ = (c.contact_stiffness * k.penetration
            + damping_ramp(k.penetration) * c.contact_damping * pen_rate)
            .max(0.0);
        if fn_ <= 0.0 {
            continue;
        }
        let vt = vel - k.normal * vel.dot(&k.normal);
        let ft =
            -vt * (c.contact_friction * fn_ / (vt.norm_squared() + SLIP_EPS * SLIP_EPS).sqrt());
        let f_world = k.normal * fn_ + ft;
        let f_body = rot.transpose() * f_world;
        force += f_body;
        moment += r.cross(&f_body);
        peak = peak.max(fn_);
    }
    (force, moment, peak)
}
