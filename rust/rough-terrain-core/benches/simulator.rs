//! Whole-simulator benchmarks: one integrator step of the reference workload (`throughput`:
//! eq. 3.2 speed control at 3 m/s with a steering sweep on MPD terrain of D = 2.3, the default
//! 2 ms step) with the default scheme (Adams-Bashforth 2 while the wheels roll, which they do
//! throughout), the midpoint rule and RK4, and one complete emergency-braking run on that
//! terrain.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rough_terrain_core::maneuvers::{braking, BrakingConfig};
use rough_terrain_core::params::RobotParams;
use rough_terrain_core::throughput::{reference_simulator, reference_step, reference_terrain};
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

criterion_group!(benches, step, braking_run);
criterion_main!(benches);
