//! Convergence study of the integrator step: halving the step must change the stopping
//! distance (the default scheme, Adams-Bashforth 2 while the wheels roll, at 2 ms; and the
//! midpoint rule at 2 ms) and the bump's peak acceleration (the traverse maneuver's midpoint
//! rule at its 0.25 ms step, `TRAVERSE_DT`) by less than 0.5 %.
//!
//! The peak acceleration is read through the accelerometer's 100 Hz filter and 200 Hz sampling
//! (noise, saturation and quantisation off), so both steps are compared at the same instants
//! on the same band-limited signal the thesis plots.

use std::sync::Arc;

use rayon::prelude::*;

use rough_terrain_core::maneuvers::{
    braking, traverse, turning, BrakingConfig, ObstacleKind, TraverseConfig, TurningConfig,
};
use rough_terrain_core::maneuvers::{obstacle_terrain, TRAVERSE_DT};
use rough_terrain_core::maneuvers::{path_error, TurningResult};
use rough_terrain_core::params::{ObstacleParams, RobotParams};
use rough_terrain_core::terrain::{midpoint_displacement, Terrain};
use rough_terrain_core::vehicle::DEFAULT_DT;
use rough_terrain_core::vehicle::{ContactUpdate, Effects, Integrator};

fn stopping_distance(
    terrain: Arc<Terrain>,
    speed: f64,
    dt: f64,
    integrator: Integrator,
    effects: Effects,
) -> f64 {
    let cfg = BrakingConfig {
        speed,
        dt,
        integrator,
        ..BrakingConfig::default()
    };
    braking(&RobotParams::default(), effects, terrain, &cfg)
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

/// The study terrain (`params::STUDY_TERRAIN_*`: 257² points over 8 m, 5 cm amplitude), D = 2.3.
fn rough_terrain_seeded(seed: u64) -> Arc<Terrain> {
    let hf = midpoint_displacement(8, 2.3, 8.0, 0.05, seed).unwrap();
    Arc::new(Terrain::on_heightfield(
        hf.with_origin([-1.0, -4.0]).unwrap(),
    ))
}

fn rough_terrain() -> Arc<Terrain> {
    rough_terrain_seeded(11)
}

/// The default robot's turn on [`rough_terrain`].
fn turn_on_rough_ground(cfg: TurningConfig) -> TurningResult {
    turning(
        &RobotParams::default(),
        Effects::default(),
        rough_terrain(),
        &cfg,
    )
    .unwrap()
}

fn no_combined_slip() -> Effects {
    Effects {
        combined_slip: false,
        ..Effects::default()
    }
}

/// Mean stopping distance from 4 m/s with the default effects (the robot spins) on the
/// terrains of seeds 1-100, at step `dt` with contact update `update`.
fn mean_spinning_stop(dt: f64, update: ContactUpdate) -> f64 {
    let stops: Vec<f64> = (1..=100u64)
        .into_par_iter()
        .map(|seed| {
            let cfg = BrakingConfig {
                speed: 4.0,
                dt,
                contact_update: update,
                ..BrakingConfig::default()
            };
            braking(
                &RobotParams::default(),
                Effects::default(),
                rough_terrain_seeded(seed),
                &cfg,
            )
            .unwrap()
            .stopping_distance
        })
        .collect();
    stops.iter().sum::<f64>() / stops.len() as f64
}

/// Stopping distances with `integrator` at the default step and half of it on the terrains of
/// seeds 1-8.
fn halving_on_rough_ground(
    speed: f64,
    effects: Effects,
    integrator: Integrator,
) -> Vec<(f64, f64)> {
    (1..=8u64)
        .into_par_iter()
        .map(|seed| {
            let t = rough_terrain_seeded(seed);
            let run = |dt| stopping_distance(t.clone(), speed, dt, integrator, effects);
            (run(DEFAULT_DT), run(DEFAULT_DT / 2.0))
        })
        .collect()
}

#[test]
fn halving_the_step_changes_the_metrics_by_under_half_a_percent() {
    let flat = Arc::new(Terrain::flat());
    let on_flat = |dt| {
        stopping_distance(
            flat.clone(),
            4.0,
            dt,
            Integrator::default(),
            Effects::default(),
        )
    };
    let (a, b) = (on_flat(DEFAULT_DT), on_flat(DEFAULT_DT / 2.0));
    assert!(
        (a / b - 1.0).abs() < 0.005,
        "flat stopping distance {a} vs {b}"
    );

    // Rough ground, run by run: at 2 m/s, and at 4 m/s without the combined-slip weights, for
    // the default scheme and the midpoint rule. (On 20 terrains the largest change is
    // 0.086 % / 0.076 % / 0.062 % for the default, 0.17 % / 0.21 % at 2 / 4 m/s for the
    // midpoint rule.)
    for integrator in [Integrator::default(), Integrator::Midpoint] {
        for (speed, effects) in [
            (2.0, Effects::default()),
            (2.0, no_combined_slip()),
            (4.0, no_combined_slip()),
        ] {
            for (seed, (a, b)) in (1..).zip(halving_on_rough_ground(speed, effects, integrator)) {
                assert!(
                    (a / b - 1.0).abs() < 0.005,
                    "{integrator:?}, {speed} m/s, combined slip {}, terrain {seed}: {a} vs {b}",
                    effects.combined_slip
                );
            }
        }
    }
    // At 4 m/s with the combined-slip weights the locked rear axle loses its side grip and the
    // robot spins, and the outcome of a spin is sensitive to everything, the step included: run
    // by run, halving the default's step moves the stop by up to 6.4 % (12 of 20 terrains over
    // 0.5 %; from 1 ms to 0.5 ms: 0.95 %, 1 of 20; the midpoint rule and RK4 are no better).
    // The studies use the distribution, whose mean over the 100 terrains moves by less than
    // 0.5 %.
    let (a, b) = (
        mean_spinning_stop(DEFAULT_DT, ContactUpdate::PerStep),
        mean_spinning_stop(DEFAULT_DT / 2.0, ContactUpdate::PerStep),
    );
    eprintln!("4 m/s with combined slip, mean stop over 100 terrains: {a} vs {b}");
    assert!((a / b - 1.0).abs() < 0.005, "mean stop {a} vs {b}");

    let (a, b) = (bump_peak(TRAVERSE_DT), bump_peak(TRAVERSE_DT / 2.0));
    eprintln!("bump peak: {a} vs {b}");
    assert!((a / b - 1.0).abs() < 0.005, "bump peak {a} vs {b}");
}

/// Why the environments keep 2 ms (ten steps per 50 Hz control step) although 4 ms would nearly
/// double their throughput: against the midpoint rule at 0.5 ms on the terrains of seeds 1-20,
/// the default scheme's stops move several times more at 4 ms than at 2 ms, and the spinning
/// ones (4 m/s with the combined-slip weights) by percents. A study (`--ignored --nocapture`
/// prints the README's figures).
#[test]
#[ignore]
fn a_4_ms_step_is_several_times_less_accurate() {
    for (speed, effects) in [
        (2.0, Effects::default()),
        (2.0, no_combined_slip()),
        (4.0, no_combined_slip()),
        (4.0, Effects::default()),
    ] {
        let errors: Vec<[f64; 2]> = (1..=20u64)
            .into_par_iter()
            .map(|seed| {
                let t = rough_terrain_seeded(seed);
                let run =
                    |dt, integrator| stopping_distance(t.clone(), speed, dt, integrator, effects);
                let reference = run(0.5e-3, Integrator::Midpoint);
                [2e-3, 4e-3].map(|dt| (run(dt, Integrator::default()) / reference - 1.0).abs())
            })
            .collect();
        let worst = |k: usize| errors.iter().map(|e| e[k]).fold(0.0, f64::max);
        let mean = |k: usize| errors.iter().map(|e| e[k]).sum::<f64>() / errors.len() as f64;
        eprintln!(
            "{speed} m/s, combined slip {}: 2 ms worst {:.3} % mean {:.3} %; 4 ms worst {:.3} % \
             mean {:.3} %",
            effects.combined_slip,
            100.0 * worst(0),
            100.0 * mean(0),
            100.0 * worst(1),
            100.0 * mean(1)
        );
        assert!(worst(1) > 2.0 * worst(0) && mean(1) > 1.5 * mean(0));
    }
}

#[test]
fn the_second_order_schemes_agree_with_rk4() {
    // Where the runs converge (no spin), the second-order schemes (the default and the midpoint
    // rule) and the fourth-order one give the same stops at the default step, and the same
    // turn. The midpoint rule is within 0.2 % of RK4; the default
    // within 0.5 % (0.36 % on 20 terrains): its stiff terms (the brake, the damper's excess,
    // the slip states' floor) act over its two-step horizon, 4 ms against RK4's 2 ms.
    for speed in [2.0, 4.0] {
        for seed in [1, 2, 3] {
            let t = rough_terrain_seeded(seed);
            let run = |integrator| {
                stopping_distance(t.clone(), speed, DEFAULT_DT, integrator, no_combined_slip())
            };
            let rk4 = run(Integrator::RungeKutta4);
            for (integrator, tol) in [
                (Integrator::default(), 0.005),
                (Integrator::Midpoint, 0.002),
            ] {
                let a = run(integrator);
                assert!(
                    (a / rk4 - 1.0).abs() < tol,
                    "{integrator:?}, {speed} m/s, terrain {seed}: {a} vs {rk4}"
                );
            }
        }
    }
    let turn = |integrator| {
        turn_on_rough_ground(TurningConfig {
            integrator,
            ..TurningConfig::default()
        })
    };
    let rk4 = turn(Integrator::RungeKutta4);
    for integrator in [Integrator::default(), Integrator::Midpoint] {
        let a = turn(integrator);
        let e = path_error(&a.path_x, &a.path_y, &rk4.path_x, &rk4.path_y).unwrap();
        eprintln!("turn on rough ground: {integrator:?} against RK4, path error {e}");
        assert!(e < 0.005, "{e}");
    }
}

#[test]
fn replaying_the_contacts_within_a_step_changes_the_metrics_by_under_half_a_percent() {
    // The default searches the contacts once per step and replays them at the step's later
    // stage; the reference searches at every stage. Run by run where the stop converges (no
    // spin), by the mean over terrains where the robot spins (see the step-halving test).
    let run = |terrain: Arc<Terrain>, speed: f64, update: ContactUpdate| {
        let cfg = BrakingConfig {
            speed,
            contact_update: update,
            ..BrakingConfig::default()
        };
        braking(&RobotParams::default(), no_combined_slip(), terrain, &cfg)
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
    let (a, b) = (
        mean_spinning_stop(DEFAULT_DT, ContactUpdate::PerStep),
        mean_spinning_stop(DEFAULT_DT, ContactUpdate::EveryEvaluation),
    );
    eprintln!(
        "4 m/s with combined slip, mean stop over 100 terrains: per step {a}, every evaluation {b}"
    );
    assert!((a / b - 1.0).abs() < 0.005, "mean stop {a} vs {b}");
    let turn = |update: ContactUpdate| {
        turn_on_rough_ground(TurningConfig {
            contact_update: update,
            ..TurningConfig::default()
        })
    };
    let (a, b) = (
        turn(ContactUpdate::PerStep),
        turn(ContactUpdate::EveryEvaluation),
    );
    let e = path_error(&a.path_x, &a.path_y, &b.path_x, &b.path_y).unwrap();
    eprintln!("turn on rough ground: path error between the two {e}");
    assert!(e < 0.005, "{e}");
}
