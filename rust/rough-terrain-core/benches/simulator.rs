//! Whole-simulator benchmarks: one integrator step of the reference workload (`throughput`:
//! eq. 3.2 speed control at 3 m/s with a steering sweep on MPD terrain of D = 2.3, the default
//! 2 ms step) with the default scheme (Adams-Bashforth 2 while the wheels roll, which they do
//! throughout), the midpoint rule and RK4, one complete emergency-braking run on that
//! terrain, and one field trial (the bump at 2.9 m/s, 0.25 ms step, placed 0.6 s before
//! contact and run to 1.5 s after it), nominal and with every unmodelled effect at its
//! default.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::sync::Arc;

use rough_terrain_core::maneuvers::{
    braking, field_trial, obstacle_terrain, BrakingConfig, FieldTrialConfig, ObstacleKind,
};
use rough_terrain_core::params::ObstacleParams;
use rough_terrain_core::params::RobotParams;
use rough_terrain_core::throughput::{reference_simulator, reference_step, reference_terrain};
use rough_terrain_core::unmodelled::UnmodelledParams;
use rough_terrain_core::vehicle::{Effects, Integrator};

fn step(c: &mut Criterion) {
    let terrain = reference_terrain().unwrap();
    let mut g = c.benchmark_group("simulator");
    g.throughput(Throughput::Elements(1));
    for (name, integrator) in [
        ("default_step_2ms_fractal_d23", Integrator::default()),
        ("midpoint_step_2ms_fractal_d23", Integrator::Midpoint),
        ("rk4_step_2ms_fractal_d23", Integrator::RungeKutta4),
    ] {
        let mut sim = reference_simulator(terrain.clone()).unwrap();
        sim.set_integrator(integrator);
        let mut k = 0u64;
        g.bench_function(name, |b| {
            b.iter(|| {
                reference_step(black_box(&mut sim), k).unwrap();
                k += 1;
            })
        });
    }
    g.finish();
}

fn braking_run(c: &mut Criterion) {
    let terrain = reference_terrain().unwrap();
    let params = RobotParams::default();
    let cfg = BrakingConfig {
        speed: 4.0,
        ..BrakingConfig::default()
    };
    let mut g = c.benchmark_group("maneuver");
    g.sample_size(20);
    g.bench_function("braking_from_4mps_fractal_d23", |b| {
        b.iter(|| {
            braking(
                &params,
                Effects::default(),
                terrain.clone(),
                black_box(&cfg),
            )
            .unwrap()
            .stopping_distance
        })
    });
    g.finish();
}

fn field_trial_run(c: &mut Criterion) {
    let terrain =
        Arc::new(obstacle_terrain(ObstacleKind::Bump, 0.0, &ObstacleParams::default()).unwrap());
    let cfg = FieldTrialConfig::default();
    let nominal = RobotParams::default();
    let mut all = nominal.clone();
    all.unmodelled = UnmodelledParams::all_at_defaults();
    let mut g = c.benchmark_group("maneuver");
    g.sample_size(20);
    for (name, params) in [
        ("field_trial_bump_2p9mps", &nominal),
        ("field_trial_bump_2p9mps_all_effects", &all),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                field_trial(params, Effects::default(), terrain.clone(), black_box(&cfg))
                    .unwrap()
                    .end_time
            })
        });
    }
    g.finish();
}

criterion_group!(benches, step, braking_run, field_trial_run);
criterion_main!(benches);
