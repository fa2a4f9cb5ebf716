//! Determinism contracts: same inputs give the same bits; snapshot-restore-step equals never
//! having stopped; a batch equals its cases run one by one, whatever the thread count; and a
//! diverging run is reported, never returned as NaN.

use std::sync::Arc;

use rough_terrain_core::actuators::DriveCommand;
use rough_terrain_core::batch::{run_batch, run_case, Case, ManeuverSpec, TerrainSpec};
use rough_terrain_core::maneuvers::{BrakingConfig, TurningConfig};
use rough_terrain_core::params::RobotParams;
use rough_terrain_core::terrain::{midpoint_displacement, Terrain};
use rough_terrain_core::vehicle::{Effects, Simulator, Snapshot};
use rough_terrain_core::SimError;
use serde_json::json;

fn fractal_terrain(seed: u64) -> Arc<Terrain> {
    let hf = midpoint_displacement(7, 2.3, 8.0, 0.05, seed).unwrap();
    Arc::new(Terrain::on_heightfield(
        hf.with_origin([-1.0, -4.0]).unwrap(),
    ))
}

fn drive(sim: &mut Simulator<Terrain>, steps: usize) -> Vec<u64> {
    let mut bits = Vec::new();
    for k in 0..steps {
        sim.set_steer(0.2 * ((sim.time() * 3.0).sin())).unwrap();
        sim.step().unwrap();
        if k % 50 == 0 {
            bits.extend(sim.state().0.iter().map(|v| v.to_bits()));
        }
    }
    bits
}

fn rough_sim(seed: u64) -> Simulator<Terrain> {
    let mut sim = Simulator::new(
        &RobotParams::default(),
        Effects::default(),
        fractal_terrain(seed),
        1e-3,
    )
    .unwrap();
    sim.place(0.0, 0.0, 0.0, 2.0).unwrap();
    sim.set_drive(DriveCommand::SpeedControl { v_des: 3.0 })
        .unwrap();
    sim
}

#[test]
fn same_inputs_same_bits_different_terrain_different_bits() {
    let a = drive(&mut rough_sim(1), 1500);
    let b = drive(&mut rough_sim(1), 1500);
    let c = drive(&mut rough_sim(2), 1500);
    assert_eq!(a, b);
    assert_ne!(a, c);
}

#[test]
fn snapshot_restore_reproduces_the_uninterrupted_run() {
    let mut straight = rough_sim(3);
    drive(&mut straight, 700);
    let snap: Snapshot = straight.snapshot();
    // Rolling, the default scheme keeps the previous step's derivative: the snapshot holds it.
    assert!(snap.history.is_some());
    let text = serde_json::to_string(&snap).unwrap();
    let tail = drive(&mut straight, 800);

    let mut resumed = rough_sim(3);
    resumed
        .restore(&serde_json::from_str(&text).unwrap())
        .unwrap();
    assert_eq!(drive(&mut resumed, 800), tail);

    // A snapshot without it (written before the field existed) restores, and the scheme
    // starts again with a midpoint step: the run goes on within 1 mm of the original.
    let mut old: serde_json::Value = serde_json::from_str(&text).unwrap();
    old.as_object_mut().unwrap().remove("history");
    let mut restarted = rough_sim(3);
    restarted
        .restore(&serde_json::from_value(old).unwrap())
        .unwrap();
    let x_end = |sim: &Simulator<Terrain>| sim.state().0[0];
    drive(&mut restarted, 800);
    assert!((x_end(&restarted) - x_end(&straight)).abs() < 1e-3);
}

fn cases() -> Vec<Case> {
    let p = RobotParams::default();
    (0..6)
        .map(|k| Case {
            params: p
                .with_overrides([("tire.friction", json!(0.7 + 0.05 * k as f64))])
                .unwrap(),
            effects: Effects::default(),
            terrain: TerrainSpec::Midpoint {
                iterations: 7,
                fractal_dimension: 2.2 + 0.1 * k as f64,
                size: 8.0,
                amplitude: 0.05,
                seed: k,
                origin: [-1.0, -4.0],
            },
            maneuver: if k % 2 == 0 {
                ManeuverSpec::Braking(BrakingConfig {
                    speed: 3.0,
                    ..BrakingConfig::default()
                })
            } else {
                ManeuverSpec::Turning(TurningConfig {
                    speed: 3.0,
                    samples: 50,
                    ..TurningConfig::default()
                })
            },
        })
        .collect()
}

#[test]
fn batch_equals_one_by_one_for_any_thread_count() {
    let cases = cases();
    let one_by_one: Vec<_> = cases.iter().map(|c| run_case(c).unwrap()).collect();
    for threads in [Some(1), Some(2), Some(3), None] {
        let batch: Vec<_> = run_batch(&cases, threads)
            .unwrap()
            .into_iter()
            .map(Result::unwrap)
            .collect();
        // Serialised text compares every float to the last bit (serde_json round-trips f64).
        assert_eq!(
            serde_json::to_string(&batch).unwrap(),
            serde_json::to_string(&one_by_one).unwrap()
        );
    }
    // A sub-batch gives the same results for its cases.
    let sub = run_batch(&cases[2..5], Some(2)).unwrap();
    for (r, expected) in sub.into_iter().zip(&one_by_one[2..5]) {
        assert_eq!(&r.unwrap(), expected);
    }
}

#[test]
fn divergence_is_reported_with_step_and_cause_and_leaves_a_valid_state() {
    // A tire 1000x stiffer than measured at the largest allowed step: the integrator is unstable.
    let p = RobotParams::default()
        .with_overrides([("tire.stiffness", json!(6.0e6))])
        .unwrap();
    let mut sim = Simulator::new(&p, Effects::default(), Arc::new(Terrain::flat()), 0.005).unwrap();
    let mut st = *sim.state();
    st.0[2] += 0.001;
    sim.set_state(st).unwrap();
    let err = (0..1000)
        .find_map(|_| sim.step().err())
        .expect("must diverge");
    match &err {
        SimError::Diverged { step, cause, .. } => {
            assert!(*step > 0);
            assert!(!cause.is_empty());
        }
        other => panic!("unexpected error {other}"),
    }
    assert!(sim.state().is_finite());
    // The state stays at the last good step: stepping again reports divergence again.
    assert!(matches!(sim.step(), Err(SimError::Diverged { .. })));
}

#[test]
fn bad_commands_are_rejected_without_changing_state() {
    let mut sim = rough_sim(4);
    let before = *sim.state();
    let e = sim.set_drive(DriveCommand::Throttle(f64::NAN)).unwrap_err();
    assert!(e.to_string().contains("throttle"), "{e}");
    let e = sim.set_steer(f64::INFINITY).unwrap_err();
    assert!(e.to_string().contains("steer_command"), "{e}");
    assert_eq!(sim.state(), &before);
}
