//! Criterion benchmarks of the terrain hot paths (queries made every physics substep) and of
//! terrain generation (made once per episode).
//!
//! The fractal ground is a 257 x 257 midpoint-displacement grid, D = 2.3, over 8 m x 8 m
//! (3.1 cm spacing), amplitude 0.05 m; the wheel is the robot's (r = 0.061 m, w = 0.066 m).
//! Query points come from a fixed-seed generator (`terrain_query`, `wheel_contact`) or follow a
//! straight path at 4 mm per call (`wheel_contact_path`: a wheel at 4 m/s with 1 ms steps).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rough_terrain_core::terrain::{
    midpoint_displacement, midpoint_displacement_in, spectral_surface, GridStorage, Heightfield,
    Obstacle, Surface, Terrain, WheelProbe,
};

const R: f64 = 0.061;
const W: f64 = 0.066;
const SIZE: f64 = 8.0;
const BATCH: usize = 1024;

fn fractal() -> Heightfield {
    midpoint_displacement(8, 2.3, SIZE, 0.05, 1).unwrap()
}

fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Points inside the grid, away from its edges.
fn points(n: usize) -> Vec<[f64; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    (0..n)
        .map(|_| {
            [
                0.5 + (SIZE - 1.0) * uniform(&mut rng),
                0.5 + (SIZE - 1.0) * uniform(&mut rng),
            ]
        })
        .collect()
}

fn headings(n: usize) -> Vec<[f64; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    (0..n)
        .map(|_| {
            let a = std::f64::consts::TAU * uniform(&mut rng);
            [a.cos(), a.sin()]
        })
        .collect()
}

fn queries(c: &mut Criterion) {
    let hf = fractal();
    let terrain = Terrain::on_heightfield(hf.clone());
    let pts = points(BATCH);
    let dirs = headings(BATCH);
    let mut g = c.benchmark_group("terrain_query");
    g.throughput(Throughput::Elements(BATCH as u64));
    g.bench_function("heightfield_height_gradient_257", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for p in &pts {
                let (z, [gx, gy]) = hf.height_gradient(black_box(p[0]), black_box(p[1]));
                acc += z + gx + gy;
            }
            acc
        })
    });
    g.bench_function("terrain_height_gradient_257", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for p in &pts {
                let (z, [gx, gy]) = terrain.height_gradient(black_box(p[0]), black_box(p[1]));
                acc += z + gx + gy;
            }
            acc
        })
    });
    let mut buf = Vec::with_capacity(128);
    g.bench_function("heightfield_section_2r", |b| {
        b.iter(|| {
            let mut n = 0;
            for (p, d) in pts.iter().zip(&dirs) {
                buf.clear();
                hf.section(black_box(*p), *d, -R, R, &mut buf);
                n += buf.len();
            }
            n
        })
    });
    g.finish();
}

fn contact(c: &mut Criterion) {
    let hf = fractal();
    let fractal_terrain = Terrain::on_heightfield(hf.clone());
    let pts = points(BATCH);
    let dirs = headings(BATCH);
    // Centres 2-8 mm into the ground under them, axles horizontal and random in yaw.
    let wheels: Vec<(Vector3<f64>, Vector3<f64>)> = pts
        .iter()
        .zip(&dirs)
        .enumerate()
        .map(|(k, (p, d))| {
            let sink = 0.002 + 0.006 * (k % 7) as f64 / 6.0;
            (
                Vector3::new(p[0], p[1], hf.height(p[0], p[1]) + R - sink),
                Vector3::new(-d[1], d[0], 0.0),
            )
        })
        .collect();
    // Bump (the 2x4) on flat ground; wheels driving over it along +x, at every phase.
    let bump = Terrain::flat().with_obstacle(Obstacle::bump(1.0, 0.089, 0.038).unwrap());
    let bump_wheels: Vec<Vector3<f64>> = (0..BATCH)
        .map(|k| Vector3::new(0.9 + 0.3 * k as f64 / BATCH as f64, 0.0, R - 0.003))
        .collect();
    let mut probe = WheelProbe::default();
    let mut g = c.benchmark_group("wheel_contact");
    g.throughput(Throughput::Elements(BATCH as u64));
    g.bench_function("fractal_257_3_slices", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for (centre, axle) in &wheels {
                if let Some(c) = probe.contact(&fractal_terrain, black_box(*centre), *axle, R, W) {
                    acc += c.penetration;
                }
            }
            acc
        })
    });
    g.bench_function("bump_on_flat_3_slices", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for centre in &bump_wheels {
                if let Some(c) = probe.contact(&bump, black_box(*centre), Vector3::y(), R, W) {
                    acc += c.penetration;
                }
            }
            acc
        })
    });
    g.finish();
}

/// Centres along a straight path: 4 mm per call (a wheel at 4 m/s, 1 ms steps), starting at
/// (1, 1.3) on a heading of 0.4 rad (oblique to the grid, so cells are twisted along it), 3 mm
/// into the ground under the centre; axle horizontal, perpendicular to the heading.
fn path(hf: &Heightfield) -> (Vec<Vector3<f64>>, Vector3<f64>) {
    let psi: f64 = 0.4;
    let (hx, hy) = (psi.cos(), psi.sin());
    let centres = (0..BATCH)
        .map(|k| {
            let s = 0.004 * k as f64;
            let (x, y) = (1.0 + s * hx, 1.3 + s * hy);
            Vector3::new(x, y, hf.height(x, y) + R - 0.003)
        })
        .collect();
    (centres, Vector3::new(-hy, hx, 0.0))
}

fn contact_path(c: &mut Criterion) {
    let hf = fractal();
    let terrain = Terrain::on_heightfield(hf.clone());
    let (centres, axle) = path(&hf);
    // A chassis point (a 5 mm sphere, width 0) 2 mm into the ground along the same path.
    let points: Vec<Vector3<f64>> = centres
        .iter()
        .map(|c| Vector3::new(c.x, c.y, hf.height(c.x, c.y) + 0.003))
        .collect();
    let mut probe = WheelProbe::default();
    let mut g = c.benchmark_group("wheel_contact_path");
    g.throughput(Throughput::Elements(BATCH as u64));
    g.bench_function("fractal_257_3_slices", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for centre in &centres {
                if let Some(c) = probe.contact(&terrain, black_box(*centre), axle, R, W) {
                    acc += c.penetration;
                }
            }
            acc
        })
    });
    g.bench_function("fractal_257_chassis_point", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for p in &points {
                if let Some(c) = probe.contact(&terrain, black_box(*p), axle, 0.005, 0.0) {
                    acc += c.penetration;
                }
            }
            acc
        })
    });
    g.finish();
}

fn generation(c: &mut Criterion) {
    let mut g = c.benchmark_group("terrain_generation");
    g.sample_size(10);
    g.bench_function("midpoint_displacement_257", |b| {
        b.iter(|| midpoint_displacement(8, black_box(2.3), SIZE, 0.05, 1).unwrap())
    });
    // A new terrain in the last one's arrays, as every episode and every study case builds it.
    g.bench_function("midpoint_displacement_257_reused", |b| {
        let mut storage = GridStorage::default();
        b.iter(|| {
            let taken = std::mem::take(&mut storage);
            let hf = midpoint_displacement_in(taken, 8, black_box(2.3), SIZE, 0.05, 1).unwrap();
            storage = hf.into_storage();
        })
    });
    g.bench_function("spectral_surface_257", |b| {
        b.iter(|| spectral_surface(257, black_box(2.3), SIZE, 0.02, 1).unwrap())
    });
    g.finish();
}

criterion_group!(benches, queries, contact, contact_path, generation);
criterion_main!(benches);
