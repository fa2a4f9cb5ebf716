//! Criterion benchmarks of the Magic Formula tire: one combined-slip evaluation (Fx, Fy, Mz),
//! and the transient pair (forces and slip-state rate, `MagicFormula::transient`) that the
//! vehicle calls per wheel per derivative evaluation, below VXLOW (0.3 m/s: low-speed damping,
//! the slowest path) and at speed (3 m/s).
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use rough_terrain_core::tire::{ContactVelocity, MagicFormula, SlipInput, SlipState};
use rough_terrain_core::RobotParams;

fn tire(c: &mut Criterion) {
    let mf = MagicFormula::for_robot(&RobotParams::default()).unwrap();
    let input = SlipInput {
        fz: 8.3,
        kappa: -0.07,
        tan_alpha: 0.05,
        gamma: 0.02,
        rolling: 1.0,
    };
    c.bench_function("tire_combined_slip_evaluate", |b| {
        b.iter(|| mf.evaluate(black_box(&input)))
    });

    let state = SlipState {
        kappa: -0.05,
        tan_alpha: 0.03,
    };
    let slow = ContactVelocity {
        vx: 0.3,
        vsx: 0.02,
        vsy: -0.01,
    };
    c.bench_function("tire_transient_rate_and_forces", |b| {
        b.iter(|| mf.transient(black_box(&state), 8.3, 0.02, black_box(&slow)))
    });

    let fast = ContactVelocity {
        vx: 3.0,
        vsx: 0.15,
        vsy: -0.09,
    };
    c.bench_function("tire_transient_rate_and_forces_at_speed", |b| {
        b.iter(|| mf.transient(black_box(&state), 8.3, 0.02, black_box(&fast)))
    });
}

criterion_group!(benches, tire);
criterion_main!(benches);
