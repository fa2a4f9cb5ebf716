//! Convergence study of the integrator step: halving the step changes the stopping distance
//! (the default scheme, Adams-Bashforth 2 while the wheels roll, at 2 ms; and the midpoint rule
//! at 2 ms) and the bump's peak acceleration (the traverse maneuver's midpoint rule at its
//! 0.25 ms step, `TRAVERSE_DT`) by the README's figures (asserted to their printed digits: the
//! runs are deterministic, so the figures are exact for this code), and a 4 ms step is the
//! README's 3-5x less accurate.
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
/// seeds 1-20 (the README's sample).
fn halving_on_rough_ground(
    speed: f64,
    effects: Effects,
    integrator: Integrator,
) -> Vec<(f64, f64)> {
    (1..=20u64)
        .into_par_iter()
        .map(|seed| {
            let t = rough_terrain_seeded(seed);
            let run = |dt| stopping_distance(t.clone(), speed, dt, integrator, effects);
            (run(DEFAULT_DT), run(DEFAULT_DT / 2.0))
        })
        .collect()
}

/// `value` (a fraction) equals the README's `percent` to its printed digits: within half a
/// unit of its last digit (`unit`, in percent).
fn is_readme_figure(value: f64, percent: f64, unit: f64) -> bool {
    (100.0 * value - percent).abs() <= 0.5 * unit + 1e-12
}

#[test]
fn halving_the_step_moves_the_metrics_by_the_readme_figures() {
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
    eprintln!(
        "flat, 4 m/s: halving moves the stop by {:.4} %",
        100.0 * (a / b - 1.0)
    );
    // The flat stop from 4 m/s spins too (README), but always the same way: 0.098 %.
    assert!(
        (a / b - 1.0).abs() < 0.0015,
        "flat stopping distance {a} vs {b}"
    );

    // Rough ground, run by run on 20 terrains: at 2 m/s, and at 4 m/s without the combined-slip
    // weights, for the default scheme and the midpoint rule. README: the default's largest
    // change 0.086 % at 2 m/s (0.076 % without the weights) and 0.062 % at 4 m/s; the midpoint
    // rule's 0.17 % and 0.21 %.
    for (integrator, readme) in [
        (Integrator::default(), [0.086, 0.076, 0.062]),
        (Integrator::Midpoint, [0.17, 0.17, 0.21]),
    ] {
        for ((speed, effects), figure) in [
            (2.0, Effects::default()),
            (2.0, no_combined_slip()),
            (4.0, no_combined_slip()),
        ]
        .into_iter()
        .zip(readme)
        {
            let worst = halving_on_rough_ground(speed, effects, integrator)
                .iter()
                .map(|(a, b)| (a / b - 1.0).abs())
                .fold(0.0, f64::max);
            eprintln!(
                "{integrator:?}, {speed} m/s, combined slip {}: largest change {:.4} %",
                effects.combined_slip,
                100.0 * worst
            );
            let unit = if figure < 0.1 { 0.001 } else { 0.01 };
            assert!(
                100.0 * worst <= figure + 0.5 * unit,
                "{integrator:?}, {speed} m/s, combined slip {}: {:.4} % over the README's \
                 {figure} %",
                effects.combined_slip,
                100.0 * worst
            );
        }
    }
    // At 4 m/s with the combined-slip weights the locked rear axle loses its side grip and the
    // robot spins, and the outcome of a spin is sensitive to everything, the step included: run
    // by run no step is converged (README). The studies use the distribution, whose mean over
    // the 100 terrains moves by 0.09 % (README).
    let (a, b) = (
        mean_spinning_stop(DEFAULT_DT, ContactUpdate::PerStep),
        mean_spinning_stop(DEFAULT_DT / 2.0, ContactUpdate::PerStep),
    );
    eprintln!(
        "4 m/s with combined slip, mean stop over 100 terrains: {a} vs {b} ({:.3} %)",
        100.0 * (a / b - 1.0)
    );
    assert!(
        is_readme_figure((a / b - 1.0).abs(), 0.09, 0.01),
        "mean stop {a} vs {b}"
    );

    let (a, b) = (bump_peak(TRAVERSE_DT), bump_peak(TRAVERSE_DT / 2.0));
    eprintln!("bump peak: {a} vs {b} ({:.3} %)", 100.0 * (a / b - 1.0));
    assert!(
        is_readme_figure((a / b - 1.0).abs(), 0.11, 0.01),
        "bump peak {a} vs {b}"
    );
}

/// Why the environments keep 2 ms (ten steps per 50 Hz control step) although 4 ms would nearly
/// double their throughput: against the midpoint rule at 0.5 ms on the terrains of seeds 1-20,
/// the default scheme's stops move 3-5x more at 4 ms than at 2 ms (their largest change; about
/// 2x on average), and the spinning ones (4 m/s with the combined-slip weights) by 8x on
/// average. The README's figures: the largest change where the robot does not spin 0.74 %
/// (2 ms: 0.21 %; at 4 m/s without the weights 0.14 %), where it spins 7.7 % on average (2 ms:
/// 0.9 %). About 10 s in release mode.
#[test]
fn a_4_ms_step_is_3_to_5_times_less_accurate() {
    let mut largest = [0.0_f64; 2];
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
        let spins = speed == 4.0 && effects.combined_slip;
        if spins {
            assert!(is_readme_figure(mean(1), 7.7, 0.1), "{}", mean(1));
            assert!(is_readme_figure(mean(0), 0.9, 0.1), "{}", mean(0));
            let ratio = mean(1) / mean(0);
            assert!((7.0..10.0).contains(&ratio), "spinning mean ratio {ratio}");
        } else {
            let (ratio, mean_ratio) = (worst(1) / worst(0), mean(1) / mean(0));
            assert!(
                (3.0..5.1).contains(&ratio) && (1.9..2.4).contains(&mean_ratio),
                "{speed} m/s: largest {ratio}x, mean {mean_ratio}x"
            );
            largest = [largest[0].max(worst(0)), largest[1].max(worst(1))];
            if speed == 4.0 {
                assert!(is_readme_figure(worst(0), 0.14, 0.01), "{}", worst(0));
            }
        }
    }
    assert!(is_readme_figure(largest[0], 0.21, 0.01), "{}", largest[0]);
    assert!(is_readme_figure(largest[1], 0.74, 0.01), "{}", largest[1]);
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
