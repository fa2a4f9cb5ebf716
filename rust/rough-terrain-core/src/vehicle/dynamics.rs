//! Equations of motion of the 15-DOF model by Kane's method.
//!
//! # Bodies and speeds
//! Five rigid bodies: the robot body (mass m_b, inertia J_b about its CG) and four wheels (mass
//! m_w, spin inertia I_s about the axle â_i, transverse inertia I_t). Generalised speeds, all in
//! body axes: u = (v, ω, ṡ_1..4, Ω_1..4), v the body CG velocity, ω the body angular velocity,
//! ṡ_i the suspension compression rates along the body z axis ẑ and Ω_i the wheel spin rates.
//! The steering angle δ is kinematic (first-order servo), its rate δ̇ known.
//!
//! With wheel centre c_i = a_i + s_i ẑ (body axes), the velocities are
//! ```text
//!   body CG:       V_0 = v                         W_0 = ω
//!   wheel centre:  V_i = v + ω × c_i + ṡ_i ẑ       W_i = ω + δ̇_i ẑ + Ω_i â_i
//! ```
//! so the partial velocities are: ∂V/∂v = I for every body; ∂V_i/∂ω = -\[c_i\]×, ∂W/∂ω = I;
//! ∂V_i/∂ṡ_i = ẑ; ∂W_i/∂Ω_i = â_i. Accelerations (inertial, in body components, the frame
//! rotating with ω) split into a part linear in u̇ and a bias part:
//! ```text
//!   A_0 = v̇ + ω × v
//!   A_i = v̇ + ω̇ × c_i + s̈_i ẑ + [ω × (ṡ_i ẑ) + ω × V_i]
//!   α_i = ω̇ + Ω̇_i â_i + [Ω_i δ̇_i (ẑ × â_i) + ω × W_i]      (δ̈_i ẑ neglected, see below)
//! ```
//! Kane's equations Σ_k (F_k - m_k A_k)·∂V_k/∂u_r + (T_k - J_k α_k - W_k × J_k W_k)·∂W_k/∂u_r = 0
//! give M u̇ = f with the mass matrix
//! ```text
//!   M_vv = M I                 M_vω = -m_w [Σ c_i]×          M_ωω = J_b + Σ (J_i + m_w [c_i]×ᵀ[c_i]×)
//!   M_v,s_i = m_w ẑ            M_ω,s_i = m_w c_i × ẑ          M_s_i,s_i = m_w
//!   M_ω,Ω_i = I_s â_i          M_Ω_i,Ω_i = I_s                (all other blocks zero)
//! ```
//! and, writing F̃_k = F_k - m_k A_k^bias and T̃_k = T_k - J_k α_k^bias - W_k × J_k W_k,
//! ```text
//!   f_v = F̃_0 + Σ F̃_i       f_ω = T̃_0 + Σ (c_i × F̃_i + T̃_i)
//!   f_s_i = F̃_i·ẑ + Q_i     f_Ω_i = T̃_i·â_i + τ_i
//! ```
//! where Q_i is the suspension force (spring, damper, stops) and τ_i the drive or brake torque:
//! both act between body and wheel, so their contributions to the body equations cancel.
//!
//! # Solving
//! M is an arrowhead: a 6 x 6 body block coupled to eight scalar DOFs with diagonal mass. The
//! Schur complement eliminates the eight (A' = A - Σ B_j B_jᵀ / d_j), a 6 x 6 Cholesky gives
//! (v̇, ω̇), and back substitution the rest: no 14 x 14 factorisation, no allocation.
//!
//! # What is neglected, and why
//! The wheel's steering acceleration δ̈_i ẑ: its reaction is I_t δ̈ ≤ 0.0003 kg·m² × ~150 rad/s²
//! ≈ 5e-5 N·m on the body, below the resolution of anything the thesis measures. Rolling
//! resistance is neglected as in section 2.2 (it is an unmodelled effect, off by default).
//!
//! # Unmodelled effects
//! The hooks of `crate::unmodelled`, each skipped when its parameters are 0: the spring's free
//! play and progressive rate and the damper's friction in the suspension force (the friction's
//! slope with the damper's through the implicit treatment), drivetrain drag on each spin (an
//! internal torque between wheel and body, like the drive), aerodynamic drag on the body at
//! its CG, the drive's effects in the rear-wheel torques, and the lever arm in the point the
//! specific force is taken at; the tire, terrain and steering effects act in `vehicle::wheel`.

use std::ops::SubAssign;

use nalgebra::{Cholesky, Matrix3, Matrix6, UnitQuaternion, Vector3, Vector6};

use crate::actuators::{rear_wheel_torques, DriveCommand, SpinLead};
use crate::numerics::unresolved_slope;
use crate::params::GRAVITY;
use crate::sensors::specific_force_at_point;
use crate::terrain::Surface;
use crate::unmodelled::{
    smooth_sign, spring_energy, spring_force, SPIN_SIGN_SCALE, TRAVEL_SIGN_SCALE,
};
use crate::vehicle::model::{damping_ramp, hook, VehicleModel};
use crate::vehicle::state::{
    State, NX, OMEGA, POS, QUAT, RL, RR, SPIN, SPIN_RATE, STEER, SUSP, SUSP_RATE, TIRE, VEL, WHEELS,
};
use crate::vehicle::wheel::{
    chassis_contact, steer_geometry, wheel_ground_force, ContactScratch, GroundForce, SteerGeometry,
};

/// Commands held constant over one integrator step. The controllers behind them (eq. 3.2,
/// the wheel-lock brake, the servo) are continuous-time laws evaluated at every derivative
/// evaluation, as in ADAMS, not sampled once per step; the brake acts on the spin rate at the
/// end of the step (`actuators::drivetrain::lock_brake_torque`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inputs {
    /// Rear-axle command.
    pub drive: DriveCommand,
    /// Steering servo command (virtual centre wheel angle), rad.
    pub steer_command: f64,
}

impl Default for Inputs {
    fn default() -> Self {
        Self {
            drive: DriveCommand::Coast,
            steer_command: 0.0,
        }
    }
}

/// Quantities computed while evaluating the derivatives, reported to sensors and recorders.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Outputs {
    /// Specific force (acceleration minus gravity) at the accelerometer mount, body axes, m/s².
    pub specific_force: [f64; 3],
    /// Tire normal force of each wheel, N (0 when airborne).
    pub normal_force: [f64; WHEELS],
    /// Longitudinal and lateral tire force of each wheel in its contact frame, N.
    pub tire_force: [[f64; 2]; WHEELS],
    /// Longitudinal slip and slip angle each tire saw (after relaxation), -, rad.
    pub slip: [[f64; 2]; WHEELS],
    /// Contact point of each wheel, world axes, m (zeros when airborne).
    pub contact_point: [[f64; 3]; WHEELS],
    /// Largest chassis-terrain normal force, N (0 without contact).
    pub chassis_force: f64,
    /// Suspension force (spring + damper + stops) on each wheel, N.
    pub suspension_force: [f64; WHEELS],
}

#[inline]
fn skew(c: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -c.z, c.y, c.z, 0.0, -c.x, -c.y, c.x, 0.0)
}

/// Suspension force on the wheel along -ẑ... expressed as the generalised force Q on s (the
/// compression): negative when the spring pushes the wheel down. Returns Q and its damping
/// slope -∂Q/∂ṡ ≥ 0 (damper and stop damping), N·s/m.
#[inline]
fn suspension_generalised_force(
    model: &VehicleModel,
    hooks: u16,
    i: usize,
    s: f64,
    sdot: f64,
) -> (f64, f64) {
    let p = &model.params.suspension;
    let un = &model.params.unmodelled;
    let damping = model.effects.suspension_damping;
    // A coil spring seated at both ends cannot pull: the force stops at zero at free length.
    // (With the free play and the progressive rate, `spring_force`; without, the same bits.)
    let spring = if hooks & hook::SPRING != 0 {
        unmodelled_spring(model, i, s)
    } else {
        (p.stiffness * (s + model.spring_preload[i])).max(0.0)
    };
    let (mut damper, mut slope) = if damping {
        (
            p.damping_linear * sdot + p.damping_quadratic * sdot * sdot.abs(),
            p.damping_linear + 2.0 * p.damping_quadratic * sdot.abs(),
        )
    } else {
        (0.0, 0.0)
    };
    if damping && hooks & hook::DAMPER_FRICTION != 0 {
        let friction = un.damper_friction.force;
        let (sign, rate) = smooth_sign(sdot, TRAVEL_SIGN_SCALE);
        damper += friction * sign;
        slope += friction * rate;
    }
    let stop_c = if damping { p.stop_damping } else { 0.0 };
    let mut stop = 0.0;
    let over = if s > p.travel_compression {
        s - p.travel_compression
    } else if s < -p.travel_extension {
        s + p.travel_extension
    } else {
        0.0
    };
    if over != 0.0 {
        let c = damping_ramp(over.abs()) * stop_c;
        let push = p.stop_stiffness * over + c * sdot;
        // The stop only pushes (outwards from its limit); while it does, its damping adds.
        if push * over > 0.0 {
            stop = push;
            slope += c;
        }
    }
    (-(spring + damper + stop), slope)
}

/// The spring force with the unmodelled free play and progressive rate (out of line: the
/// nominal model never calls it).
#[cold]
#[inline(never)]
fn unmodelled_spring(model: &VehicleModel, i: usize, s: f64) -> f64 {
    let (p, un) = (&model.params.suspension, &model.params.unmodelled);
    spring_force(
        p.stiffness,
        model.spring_preload[i],
        s,
        un.suspension_free_play.gap,
        un.progressive_spring.beta,
        p.travel_compression,
    )
}

/// The body's pose and speeds read from the state: rotation body -> world, CG position
/// (world), CG velocity and angular velocity (body axes), and gravity in body axes.
struct BodyFrame {
    rmat: Matrix3<f64>,
    pos: Vector3<f64>,
    v: Vector3<f64>,
    w: Vector3<f64>,
    g_body: Vector3<f64>,
}

impl BodyFrame {
    #[inline(always)]
    fn of(st: &[f64; NX]) -> Self {
        let q = UnitQuaternion::new_normalize(nalgebra::Quaternion::new(
            st[QUAT],
            st[QUAT + 1],
            st[QUAT + 2],
            st[QUAT + 3],
        ));
        let rmat = *q.to_rotation_matrix().matrix();
        Self {
            rmat,
            pos: Vector3::new(st[POS], st[POS + 1], st[POS + 2]),
            v: Vector3::new(st[VEL], st[VEL + 1], st[VEL + 2]),
            w: Vector3::new(st[OMEGA], st[OMEGA + 1], st[OMEGA + 2]),
            g_body: rmat.transpose() * Vector3::new(0.0, 0.0, -GRAVITY),
        }
    }
}

/// One wheel's share of Kane's equations (module docs): its centre c_i and axle â_i in body
/// axes, F̃_i and T̃_i, their projections f_s_i (with the suspension force Q_i) and f_Ω_i
/// (before the drive torque), the travel DOF's mass with the implicit damping's share, and
/// the ground force (for the outputs).
struct WheelTerms {
    centre: Vector3<f64>,
    axle: Vector3<f64>,
    f_tilde: Vector3<f64>,
    t_tilde: Vector3<f64>,
    f_travel: f64,
    f_spin: f64,
    travel_mass: f64,
    suspension_force: f64,
    ground: GroundForce,
}

/// Wheel `i`'s terms at the body frame `body`: its velocities, the ground force (which also
/// writes the tire deflection rates into `dx`), the inertial bias terms and the suspension
/// force.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn wheel_terms<S: Surface + ?Sized>(
    model: &VehicleModel,
    terrain: &S,
    body: &BodyFrame,
    st: &[f64; NX],
    steer: &SteerGeometry,
    hooks: u16,
    i: usize,
    scratch: &mut ContactScratch,
    dx: &mut State,
) -> WheelTerms {
    let ez = Vector3::z();
    let (mw, is, it) = (
        model.wheel_mass,
        model.spin_inertia,
        model.transverse_inertia,
    );
    let (rmat, v, w) = (&body.rmat, body.v, body.w);
    let s = st[SUSP + i];
    let sdot = st[SUSP_RATE + i];
    let spin = st[SPIN_RATE + i];
    let c = model.attach[i] + ez * s;
    let axle = steer.axle[i];
    let steer_rate = steer.wheel_rate[i];
    let vi = v + w.cross(&c) + ez * sdot;
    let wi = w + ez * steer_rate + axle * spin;
    // Wheel inertia tensor in body axes: I_t on the transverse plane, I_s along the axle.
    // J_i v = I_t v + (I_s - I_t)(â·v) â, without forming the tensor.
    let ji = |u: &Vector3<f64>| u * it + axle * ((is - it) * axle.dot(u));
    let a_bias = w.cross(&(ez * sdot)) + w.cross(&vi);
    let alpha_bias = w.cross(&wi) + ez.cross(&axle) * (spin * steer_rate);
    let gyro_torque = wi.cross(&ji(&wi));

    // Ground force on the wheel, in body axes, and its moment about the wheel centre.
    let centre_world = body.pos + rmat * c;
    let axle_world = rmat * axle;
    let vel_world = rmat * vi;
    let omega_world = rmat * wi;
    let ground = wheel_ground_force(
        model,
        terrain,
        i,
        &centre_world,
        &axle_world,
        &vel_world,
        &omega_world,
        &[st[TIRE + 2 * i], st[TIRE + 2 * i + 1]],
        [st[SPIN + i], spin],
        hooks,
        scratch,
    );
    dx.0[TIRE + 2 * i] = ground.deflection_rate[0];
    dx.0[TIRE + 2 * i + 1] = ground.deflection_rate[1];
    let f_ground = rmat.transpose() * ground.force;
    let t_ground = rmat.transpose() * ground.moment;

    let f_tilde = f_ground + body.g_body * mw - a_bias * mw;
    let t_tilde = t_ground - ji(&alpha_bias) - gyro_torque;
    let (q_susp, damping_slope) = suspension_generalised_force(model, hooks, i, s, sdot);
    let mut f_spin = t_tilde.dot(&axle);
    if hooks & hook::DRIVETRAIN_DRAG != 0 {
        let drag = &model.params.unmodelled.drivetrain_drag;
        f_spin -= drag.coulomb * smooth_sign(spin, SPIN_SIGN_SCALE).0 + drag.viscous * spin;
    }
    WheelTerms {
        centre: c,
        axle,
        f_tilde,
        t_tilde,
        f_travel: f_tilde.dot(&ez) + q_susp,
        f_spin,
        // The damper's quadratic term makes the travel mode stiff at speed: its rate
        // (41 + 148 |ṡ|) / m_w passes 1 / dt (2 ms, 0.2 kg wheel) above |ṡ| = 0.4 m/s and the
        // midpoint rule's limit 2 / dt above 1.1 m/s, which a wheel leaving fractal ground
        // reaches; the unresolved part is taken at the end of the step.
        travel_mass: mw + scratch.dt * unresolved_slope(damping_slope, mw, scratch.dt),
        suspension_force: -q_susp,
        ground,
    }
}

/// The eight scalar DOFs of M u̇ = f, by wheel: the centre c_i and axle â_i (their coupling
/// to the body), the travel rows f_s_i and masses (with the implicit damping's share), and the
/// spin rows f_Ω_i (with the drive torques once they are added).
struct WheelRows {
    centre: [Vector3<f64>; WHEELS],
    axle: [Vector3<f64>; WHEELS],
    f_travel: [f64; WHEELS],
    travel_mass: [f64; WHEELS],
    f_spin: [f64; WHEELS],
}

/// What the body rows of M u̇ = f collect from the wheels and the body: M_ωω, Σ c_i (for
/// M_vω), and the rows f_v and f_ω.
struct BodyRows {
    m_ww: Matrix3<f64>,
    sum_c: Vector3<f64>,
    f_v: Vector3<f64>,
    f_w: Vector3<f64>,
}

/// Solves M u̇ = f (module docs, "Solving") for the body's accelerations (v̇, ω̇) and writes
/// the eight scalar DOFs' accelerations (s̈_i, Ω̇_i) into `dx`.
#[inline(always)]
fn solve_arrowhead(
    model: &VehicleModel,
    wheels: &WheelRows,
    rows: &BodyRows,
    dx: &mut State,
) -> (Vector3<f64>, Vector3<f64>) {
    let (mut m_ww, sum_c, f_v, mut f_w) = (rows.m_ww, rows.sum_c, rows.f_v, rows.f_w);
    let ez = Vector3::z();
    let (mw, is) = (model.wheel_mass, model.spin_inertia);
    // Schur complement of the eight scalar DOFs: with B_j = b_j u_j (u_s = (ẑ, c_i × ẑ) for a
    // suspension, b = m_w; u_Ω = (0, â_i) for a spin, b = I_s) and diagonal mass d_j (b_j,
    // plus the implicit damping's share on a travel DOF), B_j B_jᵀ / d_j = (b_j² / d_j) u_j u_jᵀ
    // and B_j f_j / d_j = (b_j / d_j) u_j f_j. Only the z row and column of the translational
    // block and the rotational block change, so they are accumulated as such.
    let mut travel_ratio = [1.0; WHEELS];
    let (mut m_z, mut m_zw) = (0.0, Vector3::zeros());
    let mut rhs_z = f_v.z;
    for (i, ratio) in travel_ratio.iter_mut().enumerate() {
        let cz = wheels.centre[i].cross(&ez);
        if wheels.travel_mass[i] != mw {
            *ratio = mw / wheels.travel_mass[i];
        }
        let (m, f) = (mw * *ratio, wheels.f_travel[i] * *ratio);
        let a = wheels.axle[i];
        m_z += m;
        m_zw += cz * m;
        m_ww -= cz * (cz.transpose() * m) + a * (a.transpose() * is);
        rhs_z -= f;
        f_w -= cz * f + a * wheels.f_spin[i];
    }
    let mut m_vw = -skew(&sum_c) * mw;
    m_vw.row_mut(2).sub_assign(&m_zw.transpose());
    let mut a_block = Matrix6::zeros();
    a_block
        .fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(Matrix3::identity() * model.total_mass()));
    a_block[(2, 2)] -= m_z;
    a_block.fixed_view_mut::<3, 3>(0, 3).copy_from(&m_vw);
    a_block
        .fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&m_vw.transpose());
    a_block.fixed_view_mut::<3, 3>(3, 3).copy_from(&m_ww);
    let rhs = Vector6::new(f_v.x, f_v.y, rhs_z, f_w.x, f_w.y, f_w.z);
    let body_acc = Cholesky::new_unchecked(a_block).solve(&rhs);
    let vdot = Vector3::new(body_acc[0], body_acc[1], body_acc[2]);
    let wdot = Vector3::new(body_acc[3], body_acc[4], body_acc[5]);
    for (i, ratio) in travel_ratio.iter().enumerate() {
        let cz = wheels.centre[i].cross(&ez);
        dx.0[SUSP_RATE + i] = (wheels.f_travel[i] / mw - vdot.z - cz.dot(&wdot)) * ratio;
        dx.0[SPIN_RATE + i] = wheels.f_spin[i] / is - wheels.axle[i].dot(&wdot);
    }
    (vdot, wdot)
}

/// Writes the body's kinematic rates into `dx`: ṗ = R v (world), q̇ = q ⊗ (0, ω) / 2, and
/// the accelerations v̇, ω̇.
#[inline(always)]
fn write_body_rates(
    st: &[f64; NX],
    body: &BodyFrame,
    vdot: &Vector3<f64>,
    wdot: &Vector3<f64>,
    dx: &mut State,
) {
    let w = body.w;
    let pdot = body.rmat * body.v;
    let qv = nalgebra::Quaternion::new(0.0, w.x, w.y, w.z);
    let qdot =
        nalgebra::Quaternion::new(st[QUAT], st[QUAT + 1], st[QUAT + 2], st[QUAT + 3]) * qv * 0.5;
    for k in 0..3 {
        dx.0[POS + k] = pdot[k];
        dx.0[VEL + k] = vdot[k];
        dx.0[OMEGA + k] = wdot[k];
    }
    dx.0[QUAT] = qdot.w;
    dx.0[QUAT + 1] = qdot.i;
    dx.0[QUAT + 2] = qdot.j;
    dx.0[QUAT + 3] = qdot.k;
}

/// Evaluates the state derivative `dx` at state `x`. Returns the outputs of the evaluation.
pub fn derivatives<S: Surface + ?Sized>(
    model: &VehicleModel,
    terrain: &S,
    x: &State,
    inputs: &Inputs,
    scratch: &mut ContactScratch,
    dx: &mut State,
) -> Outputs {
    let st = &x.0;
    let body = BodyFrame::of(st);
    let (v, w) = (body.v, body.w);
    let mw = model.wheel_mass;
    let is = model.spin_inertia;
    let it = model.transverse_inertia;
    let steer = steer_geometry(model, st[STEER], inputs.steer_command);
    let hooks = model.hooks;
    let mut out = Outputs::default();

    // The wheels' terms, summed into the body rows of f and the body block of M.
    let mut f_v = Vector3::zeros();
    let mut f_w = Vector3::zeros();
    let mut sum_c = Vector3::zeros();
    let mut m_ww = model.body_inertia;
    let mut wheels = WheelRows {
        centre: [Vector3::zeros(); WHEELS],
        axle: [Vector3::zeros(); WHEELS],
        f_travel: [0.0; WHEELS],
        travel_mass: [mw; WHEELS],
        f_spin: [0.0; WHEELS],
    };
    for i in 0..WHEELS {
        let wheel = wheel_terms(model, terrain, &body, st, &steer, hooks, i, scratch, dx);
        let ground = &wheel.ground;
        out.normal_force[i] = ground.normal_force;
        out.tire_force[i] = ground.tangential;
        out.slip[i] = ground.slip;
        out.contact_point[i] = ground.point;
        out.suspension_force[i] = wheel.suspension_force;
        let (c, axle) = (wheel.centre, wheel.axle);
        f_v += wheel.f_tilde;
        f_w += c.cross(&wheel.f_tilde) + wheel.t_tilde;
        wheels.travel_mass[i] = wheel.travel_mass;
        wheels.f_travel[i] = wheel.f_travel;
        wheels.f_spin[i] = wheel.f_spin;
        sum_c += c;
        m_ww += axle * axle.transpose() * (is - it)
            + Matrix3::identity() * (it + c.norm_squared() * mw)
            - c * c.transpose() * mw;
        wheels.axle[i] = axle;
        wheels.centre[i] = c;
        dx.0[SUSP + i] = st[SUSP_RATE + i];
        dx.0[SPIN + i] = st[SPIN_RATE + i];
    }

    // Drive or brake torques on the rear wheels; the brake sees the wheels' other torques.
    let f_spin = &mut wheels.f_spin;
    let lead = |i: usize| SpinLead {
        other_torque: f_spin[i],
        inertia: is,
        horizon: scratch.dt,
    };
    let omega_rear = [st[SPIN_RATE + RL], st[SPIN_RATE + RR]];
    let leads = [lead(RL), lead(RR)];
    let [t_rl, t_rr] = if hooks & hook::DRIVE != 0 {
        model.drive_effects.rear_wheel_torques(
            inputs.drive,
            omega_rear,
            st[VEL],
            &leads,
            &model.params.drive,
        )
    } else {
        rear_wheel_torques(
            inputs.drive,
            omega_rear,
            st[VEL],
            &leads,
            &model.params.drive,
        )
    };
    f_spin[RL] += t_rl;
    f_spin[RR] += t_rr;

    // Body: gravity, chassis contact, and its own bias terms.
    let (f_chassis, t_chassis, chassis_peak) = if model.effects.chassis_contact {
        chassis_contact(model, terrain, &body.pos, &body.rmat, &v, &w, scratch)
    } else {
        (Vector3::zeros(), Vector3::zeros(), 0.0)
    };
    out.chassis_force = chassis_peak;
    f_v += body.g_body * model.body_mass + f_chassis - w.cross(&v) * model.body_mass;
    f_w += t_chassis - w.cross(&(model.body_inertia * w));
    if hooks & hook::AERO != 0 {
        f_v -= v * (model.aero_coefficient * v.norm());
    }

    let rows = BodyRows {
        m_ww,
        sum_c,
        f_v,
        f_w,
    };
    let (vdot, wdot) = solve_arrowhead(model, &wheels, &rows, dx);
    write_body_rates(st, &body, &vdot, &wdot, dx);
    dx.0[STEER] = steer.servo_rate;

    // Accelerometer: specific force at the mount point.
    if !scratch.report {
        return out;
    }
    let a_cg = vdot + w.cross(&v);
    let g = body.g_body;
    out.specific_force = specific_force_at_point(
        [a_cg.x, a_cg.y, a_cg.z],
        [w.x, w.y, w.z],
        [wdot.x, wdot.y, wdot.z],
        [g.x, g.y, g.z],
        model.accel_mount,
    );
    out
}

/// Mechanical energy of the robot, J: kinetic energy of the five bodies plus the potential of
/// gravity, the suspension springs (with their free play and progressive rate) and stops, and
/// the tire springs (the conserved quantity of the undamped, frictionless model, checked by
/// the energy test; the tire's potential is the linear spring's, without the unmodelled
/// stiffening, compliances or runout).
pub fn mechanical_energy<S: Surface + ?Sized>(
    model: &VehicleModel,
    terrain: &S,
    x: &State,
    scratch: &mut ContactScratch,
) -> f64 {
    let st = &x.0;
    let BodyFrame {
        rmat, pos, v, w, ..
    } = BodyFrame::of(st);
    let ez = Vector3::z();
    let p = &model.params;
    let steer = steer_geometry(model, st[STEER], st[STEER]);
    let mut e = 0.5 * model.body_mass * v.norm_squared()
        + 0.5 * w.dot(&(model.body_inertia * w))
        + model.body_mass * GRAVITY * pos.z;
    for i in 0..WHEELS {
        let s = st[SUSP + i];
        let c = model.attach[i] + ez * s;
        let axle = steer.axle[i];
        let vi = v + w.cross(&c) + ez * st[SUSP_RATE + i];
        let wi = w + axle * st[SPIN_RATE + i];
        let ji = Matrix3::identity() * model.transverse_inertia
            + axle * axle.transpose() * (model.spin_inertia - model.transverse_inertia);
        let centre = pos + rmat * c;
        e += 0.5 * model.wheel_mass * vi.norm_squared() + 0.5 * wi.dot(&(ji * wi));
        e += model.wheel_mass * GRAVITY * centre.z;
        let un = &p.unmodelled;
        e += spring_energy(
            p.suspension.stiffness,
            model.spring_preload[i],
            s,
            un.suspension_free_play.gap,
            un.progressive_spring.beta,
            p.suspension.travel_compression,
        );
        let over = (s - p.suspension.travel_compression).max(0.0)
            + (-p.suspension.travel_extension - s).max(0.0);
        e += 0.5 * p.suspension.stop_stiffness * over * over;
        if let Some(k) =
            scratch
                .probe
                .contact(terrain, centre, rmat * axle, p.wheel.radius, p.wheel.width)
        {
            e += 0.5 * p.tire.stiffness * k.mean_square_penetration;
        }
    }
    e
}
