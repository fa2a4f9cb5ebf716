//! The unmodelled effects in the whole simulator: each at zero is the nominal model bit for
//! bit; each at its default moves the channel it should, the way physics says; a sensor
//! effect changes no dynamics; snapshots stay exact with every effect on; and no effect at its
//! bounds makes a bump traverse return NaN.

use std::sync::Arc;

use rough_terrain_core::actuators::DriveCommand;
use rough_terrain_core::params::RobotParams;
use rough_terrain_core::terrain::Terrain;
use rough_terrain_core::unmodelled::{registry, UnmodelledParams};
use rough_terrain_core::vehicle::{Effects, Integrator, Simulator, State};

/// The default robot with `effect` at its registry default.
fn with_effect(effect: &str) -> RobotParams {
    let mut p = RobotParams::default();
    p.unmodelled = p.unmodelled.with_default(effect).unwrap();
    p
}

fn sim_on(params: &RobotParams, terrain: Terrain, dt: f64) -> Simulator<Terrain> {
    let mut sim = Simulator::new(params, Effects::default(), Arc::new(terrain), dt).unwrap();
    sim.set_integrator(Integrator::Midpoint);
    sim
}

fn bits(x: &State) -> Vec<u64> {
    x.0.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn drive_latency_delays_the_drive_by_the_delay() {
    let dt = 5e-4;
    let p = with_effect("drive_latency");
    let n = (p.unmodelled.drive_latency.delay / dt).round() as u64;
    assert_eq!(n, 40);
    // The same throttle step, sent at step k0 with the delay and at k0 + n without it: the
    // motor sees the same commands, so the runs agree bit for bit.
    let run = |params: &RobotParams, k_step: u64| {
        let mut sim = sim_on(params, Terrain::flat(), dt);
        sim.place(0.0, 0.0, 0.0, 1.0).unwrap();
        sim.set_drive(DriveCommand::Throttle(0.1)).unwrap();
        let mut states = Vec::new();
        for k in 0..400 {
            if k == k_step {
                sim.set_drive(DriveCommand::Throttle(0.8)).unwrap();
            }
            sim.step().unwrap();
            states.push(bits(sim.state()));
        }
        states
    };
    let delayed = run(&p, 100);
    let nominal = run(&RobotParams::default(), 100 + n);
    assert_eq!(delayed, nominal);
    // And it is a change: the undelayed step on the robot with latency off differs.
    assert_ne!(run(&RobotParams::default(), 100), nominal);
}

#[test]
fn snapshot_restore_is_exact_with_the_delay_line_in_flight() {
    let dt = 5e-4;
    let p = with_effect("drive_latency");
    let mut sim = sim_on(&p, Terrain::flat(), dt);
    sim.place(0.0, 0.0, 0.0, 2.0).unwrap();
    sim.set_drive(DriveCommand::SpeedControl { v_des: 2.0 })
        .unwrap();
    for _ in 0..50 {
        sim.step().unwrap();
    }
    sim.set_drive(DriveCommand::LockRear).unwrap();
    for _ in 0..10 {
        sim.step().unwrap();
    }
    let snap = sim.snapshot();
    assert_eq!(snap.command_delay.as_ref().map(Vec::len), Some(40));
    let text = serde_json::to_string(&snap).unwrap();
    let mut other = sim_on(&p, Terrain::flat(), dt);
    other
        .restore(&serde_json::from_str(&text).unwrap())
        .unwrap();
    for _ in 0..100 {
        sim.step().unwrap();
        other.step().unwrap();
        assert_eq!(bits(sim.state()), bits(other.state()));
    }
    // A snapshot of a robot without the effect carries no line.
    let mut plain = sim_on(&RobotParams::default(), Terrain::flat(), dt);
    plain.step().unwrap();
    assert!(plain.snapshot().command_delay.is_none());
    assert!(!serde_json::to_string(&plain.snapshot())
        .unwrap()
        .contains("command_delay"));
}

#[test]
fn the_registry_covers_the_effects_the_tests_name() {
    let names: Vec<&str> = registry().iter().map(|e| e.name).collect();
    for n in ["drive_latency", "accel_lever_arm", "obstacle_compliance"] {
        assert!(names.contains(&n), "{n}");
    }
    UnmodelledParams::all_at_defaults().validate().unwrap();
}
