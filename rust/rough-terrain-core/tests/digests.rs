//! Same seed, same bits, across machines and across refactors: digests of long seeded runs of
//! every environment, the vector engine, a study batch, a prediction band and the terrains,
//! committed here. A libm, compiler or code change that moves one bit fails this test rather
//! than surfacing in a user's comparison; a deliberate change of behaviour updates the digests
//! (run with `DIGESTS_PRINT=1 cargo test --release --test digests -- --nocapture` and paste).

use rough_terrain_core::batch::{run_batch, Case, ManeuverSpec, TerrainSpec};
use rough_terrain_core::env::{EnvConfig, ResetOptions, TaskKind, VectorBuffers, VectorEnv};
use rough_terrain_core::maneuvers::{BrakingConfig, ObstacleKind, TraverseConfig, TurningConfig};
use rough_terrain_core::params::{ObstacleParams, RobotParams};
use rough_terrain_core::terrain::{midpoint_displacement, spectral_surface, Surface};
use rough_terrain_core::vehicle::Effects;
use serde_json::json;

/// FNV-1a, 64 bit: stable across platforms and Rust versions (unlike `DefaultHasher`).
#[derive(Debug, Clone, Copy)]
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= u64::from(x);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn u64(&mut self, v: u64) {
        self.bytes(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn f32s(&mut self, v: &[f32]) {
        for x in v {
            self.bytes(&x.to_bits().to_le_bytes());
        }
    }
}

/// A deterministic action sequence that exercises throttle, braking and steering.
fn action(k: u64, i: u64) -> [f32; 2] {
    let t = k as f32 * 0.02 + i as f32 * 0.37;
    let drive = if k % 97 < 20 {
        -0.8
    } else {
        0.6 + 0.4 * (1.3 * t).sin()
    };
    [drive, 0.7 * (0.9 * t).sin() + 0.2 * (5.1 * t).cos()]
}

fn randomized(task: TaskKind) -> EnvConfig {
    let mut tree = serde_json::to_value(EnvConfig::for_task(task)).unwrap();
    tree["randomization"] = json!({"distribution": {"kind": "normal", "uncertainty": 0.3}});
    tree["sensor"]["noise"] = json!(true);
    EnvConfig::from_value(tree).unwrap()
}

/// One environment, seeded once, `steps` control steps with resets at each episode end.
fn env_digest(config: EnvConfig, seed: u64, steps: u64) -> (u64, u64) {
    let mut env = rough_terrain_core::env::Env::new(config).unwrap();
    let mut obs = vec![0f32; env.obs_dim()];
    let mut h = Fnv::new();
    env.reset(Some(seed), &ResetOptions::default(), &mut obs)
        .unwrap();
    h.f32s(&obs);
    let mut episodes = 1;
    for k in 0..steps {
        let r = env.step(action(k, 0), &mut obs).unwrap();
        h.f32s(&obs);
        h.f64(r.reward);
        h.u64(r.end as u64);
        for t in env.reward_terms() {
            h.f64(t);
        }
        let s = env.status().unwrap();
        for v in [s.time, s.distance, s.heading_change, s.path_error, s.peak_g] {
            h.f64(v);
        }
        if r.terminated || r.truncated {
            env.reset(None, &ResetOptions::default(), &mut obs).unwrap();
            let sample = env.sample().unwrap();
            for f in sample.factors {
                h.f64(f);
            }
            h.f64(sample.speed);
            h.u64(sample.terrain_seed);
            h.f32s(&obs);
            episodes += 1;
        }
    }
    (h.0, episodes)
}

fn vector_digest() -> u64 {
    let n = 5;
    let mut venv = VectorEnv::new(randomized(TaskKind::Braking), n, Some(2)).unwrap();
    let dim = venv.obs_dim();
    let terms_per = rough_terrain_core::env::REWARD_TERMS.len();
    let factors_per = rough_terrain_core::randomization::thesis_factors().len();
    let (mut obs, mut reward, mut term, mut trunc) = (
        vec![0f32; n * dim],
        vec![0.0; n],
        vec![false; n],
        vec![false; n],
    );
    let (mut terms, mut reset, mut factors, mut end) = (
        vec![0.0; n * terms_per],
        vec![false; n],
        vec![0.0; n * factors_per],
        vec![0u8; n],
    );
    let mut h = Fnv::new();
    let seeds: Vec<Option<u64>> = (0..n as u64).map(|i| Some(100 + i)).collect();
    let mut buf = VectorBuffers {
        obs: &mut obs,
        reward: &mut reward,
        terminated: &mut term,
        truncated: &mut trunc,
        terms: &mut terms,
        reset: &mut reset,
        factors: &mut factors,
        end: &mut end,
    };
    venv.reset(&seeds, &ResetOptions::default(), None, &mut buf)
        .unwrap();
    h.f32s(buf.obs);
    let mut actions = vec![0f32; 2 * n];
    for k in 0..400u64 {
        for i in 0..n {
            let a = action(k, i as u64);
            actions[2 * i] = a[0];
            actions[2 * i + 1] = a[1];
        }
        venv.step(&actions, &mut buf).unwrap();
        h.f32s(buf.obs);
        for v in buf
            .reward
            .iter()
            .chain(buf.terms.iter())
            .chain(buf.factors.iter())
        {
            h.f64(*v);
        }
        for (i, e) in buf.end.iter().enumerate() {
            h.u64(u64::from(*e) | (u64::from(buf.reset[i]) << 8));
        }
    }
    h.0
}

fn batch_digest(p: RobotParams) -> u64 {
    let mut soft = p.clone();
    soft.set_f64("tire.friction", 0.8).unwrap();
    let rough = |seed| TerrainSpec::Midpoint {
        iterations: 8,
        fractal_dimension: 2.4,
        size: 10.0,
        amplitude: 0.05,
        seed,
        origin: [-1.0, -5.0],
    };
    let obstacles = ObstacleParams::default();
    let cases = vec![
        Case {
            params: p.clone(),
            effects: Effects::default(),
            terrain: rough(11),
            maneuver: ManeuverSpec::Braking(BrakingConfig {
                speed: 4.0,
                ..BrakingConfig::default()
            }),
        },
        Case {
            params: soft,
            effects: Effects {
                combined_slip: false,
                ..Effects::default()
            },
            terrain: rough(12),
            maneuver: ManeuverSpec::Braking(BrakingConfig::default()),
        },
        Case {
            params: p.clone(),
            effects: Effects::default(),
            terrain: rough(13),
            maneuver: ManeuverSpec::Turning(TurningConfig::default()),
        },
        Case {
            params: p.clone(),
            effects: Effects::default(),
            terrain: TerrainSpec::Obstacle {
                obstacle: ObstacleKind::Bump,
                x: 1.0,
                sizes: obstacles.clone(),
            },
            maneuver: ManeuverSpec::Traverse(TraverseConfig {
                obstacle_x: 1.0,
                speed: 2.5,
                ..TraverseConfig::default()
            }),
        },
        Case {
            params: p,
            effects: Effects::default(),
            terrain: TerrainSpec::Obstacle {
                obstacle: ObstacleKind::Ramp,
                x: 1.0,
                sizes: obstacles,
            },
            maneuver: ManeuverSpec::Traverse(TraverseConfig {
                obstacle_x: 1.0,
                speed: 3.0,
                ..TraverseConfig::default()
            }),
        },
    ];
    let results = run_batch(&cases, Some(2)).unwrap();
    let mut h = Fnv::new();
    for r in results {
        // serde_json with float_roundtrip writes every f64 exactly.
        h.bytes(serde_json::to_string(&r.unwrap()).unwrap().as_bytes());
    }
    h.0
}

fn terrain_digest() -> u64 {
    let mut h = Fnv::new();
    let a = midpoint_displacement(8, 2.3, 10.0, 0.05, 5).unwrap();
    let b = spectral_surface(129, 2.4, 8.0, 0.02, 6).unwrap();
    for hf in [&a, &b] {
        for i in 0..200 {
            let x = 0.037 * i as f64;
            let y = 0.029 * i as f64;
            h.f64(hf.height(x, y));
        }
    }
    h.0
}

/// The committed digests: (name, digest).
const EXPECTED: [(&str, u64); 13] = [
    ("braking", 0xea6af7734e2e06e0),
    ("turning", 0x5072e59f73faa0e6),
    ("bump", 0x38256d2aab476cb9),
    ("ramp", 0xdec7d6feb45c20ce),
    ("ditch", 0x33b00e5a61db8a25),
    ("braking_randomized", 0x2ab6db9bf302064e),
    ("turning_randomized", 0x06df80101dd424eb),
    ("bump_randomized", 0x55a63f272bc197c7),
    ("ramp_randomized", 0x234be7c86301b785),
    ("ditch_randomized", 0x012f1cd3a84a9463),
    ("vector_braking", 0xb9932f8cfb987a85),
    ("batch", 0x16f86cb0b9729812),
    ("terrain", 0x02c984a7bfb64a7c),
];

#[test]
fn seeded_runs_give_the_committed_bits() {
    let mut got = Vec::new();
    for task in TaskKind::ALL {
        let (d, episodes) = env_digest(EnvConfig::for_task(task), 42, 2000);
        // Long enough to cross several episode ends and resets.
        assert!(episodes >= 4, "{task:?}: {episodes} episodes");
        got.push((format!("{task:?}").to_lowercase(), d));
    }
    for task in TaskKind::ALL {
        let (d, episodes) = env_digest(randomized(task), 43, 2000);
        assert!(episodes >= 4, "{task:?} randomized: {episodes} episodes");
        got.push((format!("{task:?}_randomized").to_lowercase(), d));
    }
    // The digest sees the seed: another seed moves it.
    assert_ne!(
        env_digest(EnvConfig::for_task(TaskKind::Braking), 41, 50).0,
        env_digest(EnvConfig::for_task(TaskKind::Braking), 42, 50).0
    );
    got.push(("vector_braking".into(), vector_digest()));
    got.push(("batch".into(), batch_digest(RobotParams::default())));
    got.push(("terrain".into(), terrain_digest()));
    if std::env::var_os("DIGESTS_PRINT").is_some() {
        for (name, d) in &got {
            println!("    (\"{name}\", 0x{d:016x}),");
        }
    }
    let mismatches: Vec<String> = got
        .iter()
        .zip(EXPECTED)
        .filter(|((_, d), (_, e))| d != e)
        .map(|((name, d), (_, e))| format!("{name}: got 0x{d:016x}, committed 0x{e:016x}"))
        .collect();
    assert!(
        mismatches.is_empty(),
        "digests moved (same seed must give the same bits):\n{}",
        mismatches.join("\n")
    );
}

/// The default robot with every unmodelled-effect parameter set explicitly to -0.0 (off, and
/// the zero most likely to leak through an unguarded hook).
fn effects_explicitly_off() -> RobotParams {
    let mut p = RobotParams::default();
    for e in rough_terrain_core::unmodelled::registry() {
        for q in e.params {
            *p.unmodelled.value_mut(e.name, q.name).unwrap() = -0.0;
        }
    }
    p.validate().unwrap();
    p
}

#[test]
fn every_unmodelled_effect_at_zero_gives_the_committed_bits() {
    let p = effects_explicitly_off();
    let expected = |name: &str| EXPECTED.iter().find(|(n, _)| *n == name).unwrap().1;
    let with = |mut c: EnvConfig| {
        c.params = p.clone();
        c
    };
    let mut mismatches = Vec::new();
    for task in TaskKind::ALL {
        let name = format!("{task:?}").to_lowercase();
        let (d, _) = env_digest(with(EnvConfig::for_task(task)), 42, 2000);
        if d != expected(&name) {
            mismatches.push(name.clone());
        }
        let (d, _) = env_digest(with(randomized(task)), 43, 2000);
        if d != expected(&format!("{name}_randomized")) {
            mismatches.push(format!("{name}_randomized"));
        }
    }
    if batch_digest(p) != expected("batch") {
        mismatches.push("batch".into());
    }
    assert!(
        mismatches.is_empty(),
        "moved with the effects at 0: {mismatches:?}"
    );
}
