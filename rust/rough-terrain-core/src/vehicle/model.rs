//! Constants of the 15-DOF model derived once from a [`RobotParams`].
//!
//! Geometry in the body frame (x forward, y left, z up, origin at the body CG): the suspension
//! of wheel i acts along the body z axis through the static wheel-centre position
//! `a_i = (x_i, y_i, -h)`, with x = L - b for the front axle and -b for the rear, y = ±T/2
//! minus the CG's lateral offset. The suspension travel coordinate s_i is the compression from
//! static equilibrium, so the wheel centre sits at `a_i + s_i ẑ`.

use nalgebra::{Matrix3, Vector3};

use crate::actuators::DriveEffects;
use crate::error::Result;
use crate::params::{RobotParams, GRAVITY};
use crate::tire::MagicFormula;
use crate::vehicle::state::{FL, FR, RL, RR, WHEELS};

/// Penetration over which contact damping builds up from zero to its full value, m.
///
/// A spring-damper contact F = k δ + c δ̇ jumps from 0 to c δ̇ at first touch: a discontinuity
/// that drops any Runge-Kutta scheme to first order at every impact (at the bump, halving a
/// 1 ms step then still moved the peak acceleration by 3 %). Scaling the damping by
/// min(1, δ / δ_ramp), in the spirit of Hunt and Crossley's δ-proportional damping, makes the
/// force continuous. **ASSUMPTION** δ_ramp = 1 mm: below the tire's 1.24-1.29 mm static
/// deflection, so the measured damping of Table A.5 acts in full at rest, and small against the
/// 5-25 mm deflections of the impacts.
pub const DAMPING_RAMP: f64 = 1.0e-3;

/// Damping weight min(1, δ / [`DAMPING_RAMP`]) for a penetration or stop overrun δ >= 0.
#[inline]
pub fn damping_ramp(depth: f64) -> f64 {
    (depth / DAMPING_RAMP).min(1.0)
}

/// Effects that can be switched off, for validation (energy conservation, closed forms) and for
/// the sim-to-real studies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Effects {
    /// Suspension damping (linear and quadratic terms, stop damping).
    pub suspension_damping: bool,
    /// Tire vertical damping.
    pub tire_damping: bool,
    /// Tangential tire forces (Magic Formula); off = frictionless ground.
    pub tire_friction: bool,
    /// Transient slip (contact-patch relaxation); off = steady-state slip.
    pub transient_slip: bool,
    /// Chassis-terrain collision forces.
    pub chassis_contact: bool,
    /// The Magic Formula's combined-slip weights: lateral force falling with longitudinal slip
    /// (G_yκ) and longitudinal force with slip angle (G_xα). Off, both weights are 1 (RBX1 =
    /// RBY1 = 0 make B_xα = B_yκ = 0, so G = cos 0 / cos 0 exactly; the κ-induced side force
    /// S_Vyκ stays): a locked tire keeps its full lateral grip, as in a pure-slip tire model.
    pub combined_slip: bool,
    /// `tire.friction` scales the Magic Formula's peaks only (LMUX, LMUY), as MF-Tyre's
    /// friction factors do. Off, it scales the slip stiffnesses too (LKX, LKY times μ): a
    /// slipperier ground gives proportionally less force at every slip, the reading of
    /// "friction" in which it matters well below the grip limit.
    pub friction_peak_only: bool,
}

impl Default for Effects {
    fn default() -> Self {
        Self {
            suspension_damping: true,
            tire_damping: true,
            tire_friction: true,
            transient_slip: true,
            chassis_contact: true,
            combined_slip: true,
            friction_peak_only: true,
        }
    }
}

/// The robot's tire ([`MagicFormula::for_robot`]), without its combined-slip weights when
/// that effect is off, with its slip stiffnesses scaled by μ when `friction_peak_only` is.
fn robot_tire(p: &RobotParams, effects: Effects) -> Result<MagicFormula> {
    let tire = MagicFormula::for_robot(p)?;
    if effects.combined_slip && effects.friction_peak_only {
        return Ok(tire);
    }
    let mut c = tire.coefficients().clone();
    if !effects.combined_slip {
        c.set("RBX1", 0.0)?;
        c.set("RBY1", 0.0)?;
    }
    if !effects.friction_peak_only {
        let mu = p.tire.friction;
        c.set("LKX", c.lkx * mu)?;
        c.set("LKY", c.lky * mu)?;
    }
    MagicFormula::new(c)
}

/// Everything the equations of motion need, precomputed.
#[derive(Debug, Clone)]
pub struct VehicleModel {
    /// The parameters it was built from.
    pub params: RobotParams,
    /// Switchable effects.
    pub effects: Effects,
    /// Body mass, kg.
    pub body_mass: f64,
    /// Body inertia about its CG, body axes, kg·m².
    pub body_inertia: Matrix3<f64>,
    /// Wheel mass, kg.
    pub wheel_mass: f64,
    /// Wheel spin inertia, kg·m².
    pub spin_inertia: f64,
    /// Wheel transverse inertia, kg·m².
    pub transverse_inertia: f64,
    /// Static wheel-centre positions in body axes, m.
    pub attach: [Vector3<f64>; WHEELS],
    /// Spring compression from free length at static equilibrium, m.
    pub spring_preload: [f64; WHEELS],
    /// Static tire deflection of each wheel on flat ground, m.
    pub static_tire_deflection: [f64; WHEELS],
    /// Chassis collision points in body axes, m.
    pub chassis_points: Vec<Vector3<f64>>,
    /// The Magic Formula tire scaled to the robot (nominal load, radius, friction).
    pub tire: MagicFormula,
    /// The drive's unmodelled effects (all zero: the nominal drive).
    pub(crate) drive_effects: DriveEffects,
    /// Where the accelerometer's specific force is taken, body axes relative to the CG, m:
    /// `accelerometer.mount` plus the unmodelled lever arm.
    pub accel_mount: [f64; 3],
    /// ½ ρ C_d A of the unmodelled aerodynamic drag, kg/m (0: none).
    pub aero_coefficient: f64,
    /// Which unmodelled hooks of the force evaluation are on (bits of [`hook`]): one word
    /// tested per hook, so the nominal model pays a bit test for each.
    pub(crate) hooks: u16,
}

/// Bits of [`VehicleModel::hooks`].
pub(crate) mod hook {
    /// Free play or progressive rate in the spring.
    pub const SPRING: u16 = 1;
    /// Damper friction.
    pub const DAMPER_FRICTION: u16 = 1 << 1;
    /// Drivetrain drag.
    pub const DRIVETRAIN_DRAG: u16 = 1 << 2;
    /// Aerodynamic drag.
    pub const AERO: u16 = 1 << 3;
    /// Wheel runout.
    pub const RUNOUT: u16 = 1 << 4;
    /// Tire stiffening or a compliance in series.
    pub const TIRE_LAW: u16 = 1 << 5;
    /// Rolling resistance.
    pub const ROLLING: u16 = 1 << 6;
    /// Steering offset.
    pub const STEER_OFFSET: u16 = 1 << 7;
    /// The drive's effects (constant-throttle blend, battery sag).
    pub const DRIVE: u16 = 1 << 8;
}

/// The [`hook`] bits of a parameter set's unmodelled effects.
fn hooks_of(u: &crate::params::UnmodelledParams) -> u16 {
    let on = |b: bool, bit: u16| if b { bit } else { 0 };
    on(
        u.suspension_free_play.gap != 0.0 || u.progressive_spring.beta != 0.0,
        hook::SPRING,
    ) | on(u.damper_friction.force != 0.0, hook::DAMPER_FRICTION)
        | on(
            u.drivetrain_drag.coulomb != 0.0 || u.drivetrain_drag.viscous != 0.0,
            hook::DRIVETRAIN_DRAG,
        )
        | on(u.aero_drag.cda != 0.0, hook::AERO)
        | on(u.wheel_out_of_round.runout != 0.0, hook::RUNOUT)
        | on(
            u.tire_stiffening.gamma != 0.0
                || u.ground_compliance.compliance != 0.0
                || u.obstacle_compliance.compliance != 0.0,
            hook::TIRE_LAW,
        )
        | on(u.rolling_resistance.coefficient != 0.0, hook::ROLLING)
        | on(u.steering_offset.angle != 0.0, hook::STEER_OFFSET)
        | on(
            u.constant_throttle.blend != 0.0 || u.battery_sag.fraction != 0.0,
            hook::DRIVE,
        )
}

impl VehicleModel {
    /// Builds the model; fails if the parameters are invalid.
    pub fn new(params: &RobotParams, effects: Effects) -> Result<Self> {
        params.validate()?;
        let p = params;
        let l = p.geometry.wheelbase;
        let b = p.body.cg_b;
        let h = p.body.cg_h;
        let half_track = 0.5 * p.geometry.track;
        let yc = p.body.cg_lateral;
        let mut attach = [Vector3::zeros(); WHEELS];
        attach[FL] = Vector3::new(l - b, half_track - yc, -h);
        attach[FR] = Vector3::new(l - b, -half_track - yc, -h);
        attach[RL] = Vector3::new(-b, half_track - yc, -h);
        attach[RR] = Vector3::new(-b, -half_track - yc, -h);

        // Static loads: the body weight splits over the axles by the lever rule (front share
        // b / L), and over the sides by the lateral CG position.
        let w_body = p.body.mass * GRAVITY;
        let front = w_body * b / l;
        let rear = w_body - front;
        let left_share = 0.5 + yc / p.geometry.track;
        let spring_load = [
            front * left_share,
            front * (1.0 - left_share),
            rear * left_share,
            rear * (1.0 - left_share),
        ];
        let k = p.suspension.stiffness;
        let spring_preload = spring_load.map(|f| f / k);
        let w_wheel = p.wheel.mass * GRAVITY;
        let un = &p.unmodelled;
        let (gamma, c_ground) = (un.tire_stiffening.gamma, un.ground_compliance.compliance);
        let static_tire_deflection = if gamma == 0.0 && c_ground == 0.0 {
            spring_load.map(|f| (f + w_wheel) / p.tire.stiffness)
        } else {
            // The unmodelled tire laws on flat ground: k_eff d (1 + γ d / d_ref) = F.
            let k = crate::unmodelled::tire_normal_stiffness(p.tire.stiffness, c_ground);
            let a = k * gamma / crate::unmodelled::TIRE_STIFFENING_REFERENCE;
            spring_load.map(|f| {
                let load = f + w_wheel;
                if a == 0.0 {
                    load / k
                } else {
                    2.0 * load / (k + (k * k + 4.0 * a * load).sqrt())
                }
            })
        };

        // Collision box: a 3 x 3 grid of points on the underside plus the two front and two rear
        // lower corners raised by half the clearance (so the nose meets a wall before the floor).
        let c = &p.chassis;
        let floor = -(h + p.wheel.radius - c.ground_clearance);
        let mut chassis_points = Vec::with_capacity(13);
        for &fx in &[-1.0, 0.0, 1.0] {
            for &fy in &[-1.0, 0.0, 1.0] {
                chassis_points.push(Vector3::new(fx * c.half_length, fy * c.half_width, floor));
            }
        }
        let raised = floor + 0.5 * c.ground_clearance;
        for &fx in &[-1.0, 1.0] {
            for &fy in &[-1.0, 1.0] {
                chassis_points.push(Vector3::new(fx * c.half_length, fy * c.half_width, raised));
            }
        }

        let j = p.body.inertia;
        let mean_deflection = static_tire_deflection.iter().sum::<f64>() / WHEELS as f64;
        let lever = &un.accel_lever_arm;
        let mount = p.accelerometer.mount;
        let accel_mount = if lever.dx == 0.0 && lever.dy == 0.0 && lever.dz == 0.0 {
            mount
        } else {
            [
                mount[0] + lever.dx,
                mount[1] + lever.dy,
                mount[2] + lever.dz,
            ]
        };
        Ok(Self {
            params: p.clone(),
            effects,
            body_mass: p.body.mass,
            body_inertia: Matrix3::from_fn(|r, c| j[r][c]),
            wheel_mass: p.wheel.mass,
            spin_inertia: p.wheel.spin_inertia,
            transverse_inertia: p.wheel.transverse_inertia,
            attach,
            spring_preload,
            static_tire_deflection,
            chassis_points,
            tire: robot_tire(p, effects)?,
            drive_effects: DriveEffects::new(p, mean_deflection),
            accel_mount,
            aero_coefficient: 0.5 * crate::unmodelled::AIR_DENSITY * un.aero_drag.cda,
            hooks: hooks_of(un),
        })
    }

    /// Total mass M = m_v + 4 m_t, kg.
    pub fn total_mass(&self) -> f64 {
        self.body_mass + WHEELS as f64 * self.wheel_mass
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn combined_slip_off_leaves_each_force_at_its_pure_slip_value() {
        let p = RobotParams::default();
        let on = VehicleModel::new(&p, Effects::default()).unwrap();
        let pure = Effects {
            combined_slip: false,
            ..Effects::default()
        };
        let off = VehicleModel::new(&p, pure).unwrap();
        let fz = on.tire.nominal_load();
        for kappa in [-1.0, -0.3, 0.1] {
            for alpha in [0.05, 0.2, -0.1] {
                let (f_on, f_off) = (
                    on.tire.forces(fz, kappa, alpha, 0.0),
                    off.tire.forces(fz, kappa, alpha, 0.0),
                );
                // G_xα = 1: Fx does not feel the slip angle.
                let fx0 = off.tire.forces(fz, kappa, 0.0, 0.0).fx;
                assert!((f_off.fx - fx0).abs() < 1e-12 * fz, "{kappa} {alpha}");
                assert!(f_on.fx.abs() < f_off.fx.abs());
                // G_yκ = 1: the lateral force departs from its pure-slip value by S_Vyκ only,
                // which the weighted force shares.
                let fy0 = off.tire.forces(fz, 0.0, alpha, 0.0).fy;
                let svyk = f_off.fy - fy0;
                assert!(
                    (f_on.fy - svyk).abs() < (f_off.fy - svyk).abs(),
                    "{kappa} {alpha}"
                );
            }
        }
    }

    #[test]
    fn friction_on_the_whole_curve_scales_the_slip_stiffness_and_keeps_the_peak() {
        let whole = Effects {
            friction_peak_only: false,
            ..Effects::default()
        };
        // At μ = 1 the two readings are the same tire, bit for bit.
        let p = RobotParams::default();
        let (a, b) = (
            VehicleModel::new(&p, Effects::default()).unwrap(),
            VehicleModel::new(&p, whole).unwrap(),
        );
        let fz = a.tire.nominal_load();
        assert_eq!(
            a.tire.forces(fz, -0.05, 0.03, 0.0),
            b.tire.forces(fz, -0.05, 0.03, 0.0)
        );
        let mut slippery = RobotParams::default();
        slippery.tire.friction = 0.8;
        let (peak, curve) = (
            VehicleModel::new(&slippery, Effects::default()).unwrap(),
            VehicleModel::new(&slippery, whole).unwrap(),
        );
        let (kx0, ky0) = peak.tire.slip_stiffness(fz, 0.0);
        let (kx1, ky1) = curve.tire.slip_stiffness(fz, 0.0);
        assert!((kx1 / kx0 - 0.8).abs() < 1e-12 && (ky1 / ky0 - 0.8).abs() < 1e-12);
        // Well below the limit the force follows μ; the peaks are μ Fz in both readings.
        let small = |m: &VehicleModel| m.tire.forces(fz, 0.0, 0.01, 0.0).fy;
        let base = small(&a);
        assert!(
            (small(&curve) / base - 0.8).abs() < 0.01,
            "{}",
            small(&curve) / base
        );
        assert!(
            (small(&peak) / base - 1.0).abs() < 0.05,
            "{}",
            small(&peak) / base
        );
        assert_eq!(
            peak.tire.peak_friction(fz, 0.0),
            curve.tire.peak_friction(fz, 0.0)
        );
    }
}
