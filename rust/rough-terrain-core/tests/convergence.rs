//! Convergence study of the integrator step: halving the step must change the stopping
//! distance (default 1 ms step) and the bump's peak acceleration (the obstacle runs' 0.25 ms
//! step, `TRAVERSE_DT`) by less than 0.5 %.
//!
//! The peak acceleration is read through the accelerometer's 100 Hz filter and 200 Hz sampling
//! (noise, saturation and quantisation off), so both steps are compared at the same instants
//! on the same band-limited signal the thesis plots.

use std::sync::Arc;

use rough_terrain_core::maneuvers::traverse::{obstacle_terrain, TRAVERSE_DT};
use rough_terrain_core::maneuvers::turning::path_error;
use rough_terrain_core::maneuvers::{
    braking, traverse, turning, BrakingConfig, ObstacleKind, TraverseConfig, TurningConfig,
};
use rough_terrain_core::params::{ObstacleParams, RobotParams};
use rough_terrain_core::terrain::{midpoint_displacement, Heightfield, Terrain};
use rough_terrain_core::vehicle::sim::DEFAULT_DT;
use rough_terrain_core::vehicle::{ContactUpdate, Effects};

fn stopping_distance(terrain: Arc<Terrain>, dt: f64) -> f64 {
    let cfg = BrakingConfig {
        speed: 4.0,
        dt,
        ..BrakingConfig::default()
    };
    braking(&RobotParams::default(), Effects::default(), terrain, &cfg)
        .unwrap()
        .stopping_distance
}

fn bump_peak(dt: f64) -> f64 {
    let terrain =
        Arc::new(obstacle_terrain(ObstacleKind::Bump, 0.0, &ObstacleParams::default()).unwrap());
    let cfg = TraverseConfig {
        speed: 2.9,
        dt,
        sensor_noise: false,
        sensor_saturation: false,
        sensor_quantisation: false,
        ..TraverseConfig::default()
    };
    let r = traverse(&RobotParams::default(), Effects::default(), terrain, &cfg).unwrap();
    r.accel_z.iter().fold(0.0_f64, |m, a| m.max(a.abs()))
}

#[test]
fn halving_the_step_changes_the_metrics_by_under_half_a_percent() {
    let flat = Arc::new(Terrain::flat());
    let (a, b) = (
        stopping_distance(flat.clone(), DEFAULT_DT),
        stopping_distance(flat, DEFAULT_DT / 2.0),
    );
    assert!(
        (a / b - 1.0).abs() < 0.005,
        "flat stopping distance {a} vs {b}"
    );

    let hf = midpoint_displacement(8, 2.3, 8.0, 0.05, 11).unwrap();
    let (nx, ny, d) = (hf.nx(), hf.ny(), hf.spacing());
    let rough = Arc::new(Terrain::on_heightfield(
        Heightfield::new(nx, ny, d, [-1.0, -4.0], hf.into_heights()).unwrap(),
    ));
    let (a, b) = (
        stopping_distance(rough.clone(), DEFAULT_DT),
        stopping_distance(rough, DEFAULT_DT / 2.0),
    );
    assert!(
        (a / b - 1.0).abs() < 0.005,
        "rough stopping distance {a} vs {b}"
    );

    let (a, b) = (bump_peak(TRAVERSE_DT), bump_peak(TRAVERSE_DT / 2.0));
    assert!((a / b - 1.0).abs() < 0.005, "bump peak {a} vs {b}");
}

fn rough_terrain() -> Arc<Terrain> {
    let hf = midpoint_displacement(8, 2.3, 8.0, 0.05, 11).unwrap();
    let (nx, ny, d) = (hf.nx(), hf.ny(), hf.spacing());
    Arc::new(Terrain::on_heightfield(
        Heightfield::new(nx, ny, d, [-1.0, -4.0], hf.into_heights()).unwrap(),
    ))
}

#[test]
fn replaying_the_contacts_within_a_step_changes_the_metrics_by_under_half_a_percent() {
    // The default searches the contacts once per step and replays them at the later RK
    // stages; the reference searches at every stage.
    let run = |terrain: Arc<Terrain>, speed: f64, update: ContactUpdate| {
        let cfg = BrakingConfig {
            speed,
            contact_update: update,
            ..BrakingConfig::default()
        };
        braking(&RobotParams::default(), Effects::default(), terrain, &cfg)
            .unwrap()
            .stopping_distance
    };
    for (name, terrain) in [
        ("flat", Arc::new(Terrain::flat())),
        ("rough", rough_terrain()),
    ] {
        for speed in [2.0, 4.0] {
            let a = run(terrain.clone(), speed, ContactUpdate::PerStep);
            let b = run(terrain.clone(), speed, ContactUpdate::EveryEvaluation);
            eprintln!("{name} {speed} m/s: per step {a}, every evaluation {b}");
            assert!(
                (a / b - 1.0).abs() < 0.005,
                "{name} {speed} m/s: {a} vs {b}"
            );
        }
    }
    let turn = |update: ContactUpdate| {
        let cfg = TurningConfig {
            contact_update: update,
            ..TurningConfig::default()
        };
        turning(
            &RobotParams::default(),
            Effects::default(),
            rough_terrain(),
            &cfg,
        )
        .unwrap()
    };
    let (a, b) = (
        turn(ContactUpdate::PerStep),
        turn(ContactUpdate::EveryEvaluation),
    );
    let e = path_error(&a.path_x, &a.path_y, &b.path_x, &b.path_y).unwrap();
    eprintln!("turn on rough ground: path error between the two {e}");
    assert!(e < 0.005, "{e}");
}
