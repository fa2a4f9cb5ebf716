//! Validation of the equations of motion against closed forms: static sag and pitch, free fall
//! of the system's centre of mass, and conservation of energy with damping and friction off.

use std::sync::Arc;

use nalgebra::{UnitQuaternion, Vector3};
use rough_terrain_core::actuators::DriveCommand;
use rough_terrain_core::closed_form::static_equilibrium;
use rough_terrain_core::params::{RobotParams, GRAVITY};
use rough_terrain_core::terrain::Terrain;
use rough_terrain_core::vehicle::mechanical_energy;
use rough_terrain_core::vehicle::state::{
    OMEGA, POS, QUAT, SPIN_RATE, SUSP, SUSP_RATE, VEL, WHEELS,
};
use rough_terrain_core::vehicle::ContactScratch;
use rough_terrain_core::vehicle::DEFAULT_DT;
use rough_terrain_core::vehicle::{Effects, Integrator, Simulator, State};

fn flat_sim(effects: Effects, dt: f64) -> Simulator<Terrain> {
    Simulator::new(
        &RobotParams::default(),
        effects,
        Arc::new(Terrain::flat()),
        dt,
    )
    .unwrap()
}

/// System centre of mass (body and wheels), world.
fn system_cg(sim: &Simulator<Terrain>) -> Vector3<f64> {
    let m = sim.model();
    let st = sim.state();
    let q = sim.orientation();
    let p = Vector3::from(st.position());
    let mut sum = p * m.body_mass;
    for i in 0..WHEELS {
        let c = m.attach[i] + Vector3::z() * st.0[SUSP + i];
        sum += (p + q * c) * m.wheel_mass;
    }
    sum / m.total_mass()
}

#[test]
fn static_sag_and_pitch_equal_the_closed_form() {
    // The closed form is the equilibrium of vertical forces. With tangential tire forces on, a
    // tire at rest can keep a shear deflection from how it settled (its transient slip state),
    // and that shear, acting at ground level, shifts the pitch by a history-dependent amount;
    // so the comparison is made with frictionless ground.
    let mut sim = flat_sim(
        Effects {
            tire_friction: false,
            ..Effects::default()
        },
        1e-3,
    );
    // Start away from equilibrium: 1 cm high, suspensions drooped 8 mm.
    let mut st = *sim.state();
    st.0[POS + 2] += 0.01;
    for i in 0..WHEELS {
        st.0[SUSP + i] = -0.008;
    }
    sim.set_state(st).unwrap();
    sim.set_drive(DriveCommand::Coast).unwrap();
    for _ in 0..6000 {
        sim.step().unwrap();
    }
    let pose = static_equilibrium(&RobotParams::default()).unwrap();
    let m = sim.model();
    for i in 0..WHEELS {
        let axle = i / 2;
        // Sag = spring compression from free length = preload + travel coordinate.
        let sag = m.spring_preload[i] + sim.state().0[SUSP + i];
        assert!(
            (sag - pose.sag[axle]).abs() < 1e-9,
            "wheel {i}: sag {sag} vs {}",
            pose.sag[axle]
        );
        let load = sim.outputs().normal_force[i];
        assert!(
            (load - pose.tire_load[axle]).abs() < 1e-6,
            "wheel {i}: load {load} vs {}",
            pose.tire_load[axle]
        );
    }
    let (_, sim_pitch, _) = sim.euler_angles();
    assert!(
        (sim_pitch - pose.pitch).abs() < 1e-8,
        "pitch {sim_pitch} vs closed form {}",
        pose.pitch
    );
    let sim_z = sim.state().0[POS + 2];
    assert!(
        (sim_z - pose.cg_height).abs() < 1e-8,
        "CG height {sim_z} vs closed form {}",
        pose.cg_height
    );
    // And the tire loads carry the weight.
    let total: f64 = sim.outputs().normal_force.iter().sum();
    let weight = RobotParams::default().total_mass() * GRAVITY;
    assert!((total / weight - 1.0).abs() < 1e-4, "{total} vs {weight}");
}

/// Largest distance over 1 s of free fall between the system CG and the parabola through its
/// start and its position at 0.5 s, with `integrator` (samples every 0.1 s), and the distance
/// at 1 s.
fn free_fall_error(integrator: Integrator) -> (f64, f64) {
    // Ground 100 m below: nothing touches it. The springs drive the wheels to their droop
    // stops and the wheels spin, but internal forces cannot move the system's CG.
    let terrain = Arc::new(Terrain::plane(-100.0, [0.0, 0.0]).unwrap());
    let mut sim =
        Simulator::new(&RobotParams::default(), Effects::default(), terrain, 1e-3).unwrap();
    let mut st = State::default();
    st.0[POS + 2] = 1.0;
    let q = UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3);
    st.0[QUAT] = q.w;
    st.0[QUAT + 1] = q.i;
    st.0[QUAT + 2] = q.j;
    st.0[QUAT + 3] = q.k;
    st.0[VEL] = 1.5;
    st.0[VEL + 2] = 0.7;
    st.0[OMEGA] = 0.4;
    st.0[OMEGA + 1] = -1.0;
    for i in 0..WHEELS {
        st.0[SPIN_RATE + i] = 20.0 * (i as f64 + 1.0);
        st.0[SUSP_RATE + i] = 0.1;
    }
    sim.set_state(st).unwrap();
    sim.set_drive(DriveCommand::Coast).unwrap();
    sim.set_integrator(integrator);
    let c0 = system_cg(&sim);
    let mut samples = Vec::new();
    for k in 0..=1000 {
        if k % 100 == 0 {
            samples.push((sim.time(), system_cg(&sim)));
        }
        if k < 1000 {
            sim.step().unwrap();
        }
    }
    // The parabola c0 + v0 t + a t²/2 with a = (0, 0, -g) through c0 and the sample at 0.5 s
    // must hold every other sample too.
    let (t1, c1) = samples[5];
    let a = Vector3::new(0.0, 0.0, -GRAVITY);
    let v0 = (c1 - c0) / t1 - a * (0.5 * t1);
    let error = |&(t, c): &(f64, Vector3<f64>)| (c - (c0 + v0 * t + a * (0.5 * t * t))).norm();
    let worst = samples.iter().map(error).fold(0.0, f64::max);
    (worst, error(samples.last().unwrap()))
}

#[test]
fn free_fall_of_the_system_cg_is_a_parabola() {
    // A property of the equations of motion, so checked with the fourth-order scheme: within
    // 3.2e-13 m (the README's "to 1e-7 m" is a loose bound). The midpoint rule, which the
    // default scheme takes in free fall, is off by the README's 1.2e-6 m after 1 s.
    let (worst, _) = free_fall_error(Integrator::RungeKutta4);
    eprintln!("RK4: largest distance from the parabola {worst:.2e} m");
    assert!(worst < 1e-11, "RK4: {worst} m");
    let (_, at_one_second) = free_fall_error(Integrator::Midpoint);
    eprintln!("midpoint rule: {at_one_second:.3e} m at 1 s");
    assert!(
        (at_one_second - 1.2e-6).abs() <= 0.05e-6,
        "midpoint rule: {at_one_second} m at 1 s, the README says 1.2e-6 m"
    );
}

#[test]
fn energy_is_conserved_without_damping_and_friction() {
    let effects = Effects {
        suspension_damping: false,
        tire_damping: false,
        tire_friction: false,
        chassis_contact: false,
        ..Effects::default()
    };
    // The tire contact switches on and off at every wheel hop (undamped, the wheels bounce
    // for the whole run), and each switch is a kink in the force where RK4 loses order; at the
    // obstacle runs' 0.25 ms step the drift over 10 s is well inside the bound. A property of
    // the equations of motion, so checked with the fourth-order scheme: the midpoint rule,
    // whose stability region leaves out the imaginary axis, pumps 1.8e-3 of energy into these
    // undamped oscillations over the 10 s (any damping of the model absorbs it).
    let mut sim = flat_sim(effects, 2.5e-4);
    let mut st = *sim.state();
    st.0[POS + 2] += 0.02;
    st.0[VEL] = 1.0;
    st.0[VEL + 1] = 0.3;
    st.0[OMEGA] = 0.5;
    st.0[OMEGA + 1] = -0.4;
    st.0[OMEGA + 2] = 0.8;
    for i in 0..WHEELS {
        st.0[SPIN_RATE + i] = 15.0 + i as f64;
    }
    sim.set_state(st).unwrap();
    sim.set_drive(DriveCommand::Coast).unwrap();
    sim.set_integrator(Integrator::RungeKutta4);
    let mut scratch = ContactScratch::default();
    let e0 = mechanical_energy(sim.model(), &**sim.terrain(), sim.state(), &mut scratch);
    let mut worst: f64 = 0.0;
    for _ in 0..40_000 {
        sim.step().unwrap();
        let e = mechanical_energy(sim.model(), &**sim.terrain(), sim.state(), &mut scratch);
        worst = worst.max(((e - e0) / e0).abs());
    }
    assert!(worst < 1e-3, "energy drift {worst:.2e} of {e0:.4} J");
}

#[test]
fn a_wheel_kicked_at_speed_settles_at_the_default_step() {
    // A wheel moving at 3 m/s along its travel: the quadratic damper's slope is
    // 41 + 148 * 3 = 485 N s/m on a 0.2 kg wheel, a rate 4.8 times the 2 ms step's inverse,
    // where the explicit damper diverges within a few steps. The linearly implicit share of
    // the damping keeps the mode at the step's rate, and the travel settles.
    let mut sim = flat_sim(Effects::default(), DEFAULT_DT);
    let mut st = *sim.state();
    st.0[SUSP_RATE] = 3.0;
    sim.set_state(st).unwrap();
    let mut fastest: f64 = 0.0;
    for _ in 0..250 {
        sim.step().unwrap();
        fastest = fastest.max(sim.state().0[SUSP_RATE].abs());
    }
    assert!(fastest < 3.0, "{fastest}");
    assert!(
        sim.state().0[SUSP_RATE].abs() < 1e-3,
        "{:?}",
        sim.state().0[SUSP_RATE]
    );
}

#[test]
fn the_default_scheme_takes_midpoint_steps_at_rest_and_its_own_while_rolling() {
    let sim = |integrator: Integrator, speed: f64| {
        let mut s = flat_sim(Effects::default(), DEFAULT_DT);
        s.set_integrator(integrator);
        s.place(0.0, 0.0, 0.0, speed).unwrap();
        s.set_drive(DriveCommand::SpeedControl { v_des: speed })
            .unwrap();
        for _ in 0..200 {
            s.step().unwrap();
        }
        s
    };
    let bits = |s: &Simulator<Terrain>| s.state().0.map(f64::to_bits);
    // At rest the tire's low-speed terms are on: midpoint steps, the same bits as the rule.
    let (a, b) = (
        sim(Integrator::default(), 0.0),
        sim(Integrator::Midpoint, 0.0),
    );
    assert_eq!(bits(&a), bits(&b));
    assert!(a.snapshot().history.is_none());
    // Rolling at 3 m/s: Adams-Bashforth 2's one-evaluation steps, the same motion to 1e-6 m.
    let (a, b) = (
        sim(Integrator::default(), 3.0),
        sim(Integrator::Midpoint, 3.0),
    );
    assert!(a.snapshot().history.is_some());
    assert_ne!(bits(&a), bits(&b));
    assert!((a.state().0[POS] - b.state().0[POS]).abs() < 1e-6);
}
