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

// ---------------------------------------------------------------------------------------------
// The effects in the equations of motion, at their defaults, through the field trial.

use rough_terrain_core::maneuvers::{
    field_trial, obstacle_terrain, FieldTrialConfig, FieldTrialResult, LoggerConfig, ObstacleKind,
};
use rough_terrain_core::params::ObstacleParams;

fn bump() -> Arc<Terrain> {
    Arc::new(obstacle_terrain(ObstacleKind::Bump, 0.0, &ObstacleParams::default()).unwrap())
}

/// An ideal 1 kHz logger with the ideal channels recorded every step.
fn ideal() -> FieldTrialConfig {
    FieldTrialConfig {
        logger: LoggerConfig {
            sample_rate_hz: Some(1000.0),
            filter: false,
            noise: false,
            saturation: false,
            quantisation: false,
            gyro: true,
            ..LoggerConfig::default()
        },
        record_every: 1,
        ..FieldTrialConfig::default()
    }
}

fn trial(p: &RobotParams, terrain: Arc<Terrain>, cfg: &FieldTrialConfig) -> FieldTrialResult {
    field_trial(p, Effects::default(), terrain, cfg).unwrap()
}

/// Amplitude of the component of `x` (sampled at times `t`) at `f` Hz, over samples with
/// t in [t0, t1): |2/N Σ x e^{-iωt}|, the mean removed.
fn amplitude(t: &[f64], x: &[f64], f: f64, t0: f64, t1: f64) -> f64 {
    let idx: Vec<usize> = (0..t.len()).filter(|&k| t[k] >= t0 && t[k] < t1).collect();
    let n = idx.len() as f64;
    let mean = idx.iter().map(|&k| x[k]).sum::<f64>() / n;
    let w = std::f64::consts::TAU * f;
    let (mut c, mut s) = (0.0, 0.0);
    for &k in &idx {
        c += (x[k] - mean) * (w * t[k]).cos();
        s += (x[k] - mean) * (w * t[k]).sin();
    }
    2.0 * (c * c + s * s).sqrt() / n
}

/// Root-sum-square of [`amplitude`] over [f0, f1] in steps of `df`.
fn band(t: &[f64], x: &[f64], f0: f64, f1: f64, t0: f64, t1: f64) -> f64 {
    let mut f = f0;
    let mut sum = 0.0;
    while f <= f1 + 1e-9 {
        sum += amplitude(t, x, f, t0, t1).powi(2);
        f += 1.0;
    }
    sum.sqrt()
}

fn same_states(a: &FieldTrialResult, b: &FieldTrialResult) -> bool {
    a.history.columns.len() == b.history.columns.len()
        && a.history.columns[..22]
            .iter()
            .zip(&b.history.columns[..22])
            .all(|(x, y)| x.iter().zip(y).all(|(u, v)| u.to_bits() == v.to_bits()))
}

#[test]
fn sensor_effects_change_the_log_and_no_state() {
    // The chain's low-pass on, so that its bandwidth matters too.
    let mut cfg = ideal();
    cfg.logger.filter = true;
    let nominal = trial(&RobotParams::default(), bump(), &cfg);
    for e in registry()
        .iter()
        .filter(|e| e.kind == rough_terrain_core::unmodelled::EffectKind::Sensor)
    {
        let r = trial(&with_effect(e.name), bump(), &cfg);
        assert!(same_states(&nominal, &r), "{}: the state moved", e.name);
        assert!(r.az != nominal.az, "{}: the log did not change", e.name);
    }
}

#[test]
fn the_lever_arm_adds_the_rotational_terms_at_the_offset_point() {
    let cfg = ideal();
    let nominal = trial(&RobotParams::default(), bump(), &cfg);
    let p1 = with_effect("accel_lever_arm");
    let mut p2 = p1.clone();
    let l = &mut p2.unmodelled.accel_lever_arm;
    (l.dx, l.dy, l.dz) = (2.0 * l.dx, 2.0 * l.dy, 2.0 * l.dz);
    let (r1, r2) = (trial(&p1, bump(), &cfg), trial(&p2, bump(), &cfg));
    let h = |r: &FieldTrialResult, c: &str| r.history.channel(c).unwrap().to_vec();
    // The ideal ax channel (history) at the step's start: the difference is w x (w x r) +
    // wdot x r, linear in r, and along the (non-rotating) offset nothing else changes.
    let (a0, a1, a2) = (h(&nominal, "ax"), h(&r1, "ax"), h(&r2, "ax"));
    let mut largest: f64 = 0.0;
    for k in 1..a0.len() {
        let d1 = a1[k] - a0[k];
        let d2 = a2[k] - a0[k];
        assert!(
            (d2 - 2.0 * d1).abs() < 1e-9 * (1.0 + d2.abs()),
            "{k}: {d1} {d2}"
        );
        largest = largest.max(d1.abs());
    }
    // At the bump's pitch accelerations (hundreds of rad/s^2) 2 cm move ax by metres/s^2.
    assert!(largest > 1.0, "{largest}");
    assert!(same_states(&nominal, &r1));
    // Before contact (only the placement's small pitching) the readings nearly agree.
    let quiet = (0.3 / cfg.dt) as usize;
    assert!(
        (a1[quiet] - a0[quiet]).abs() < 0.01,
        "{}",
        a1[quiet] - a0[quiet]
    );
}

#[test]
fn obstacle_compliance_lowers_the_bump_peak_and_leaves_flat_runs_unchanged() {
    let cfg = ideal();
    let p = with_effect("obstacle_compliance");
    let peak = |r: &FieldTrialResult| r.az.iter().cloned().fold(f64::MIN, f64::max);
    let (n, c) = (
        trial(&RobotParams::default(), bump(), &cfg),
        trial(&p, bump(), &cfg),
    );
    assert!(peak(&c) < 0.97 * peak(&n), "{} vs {}", peak(&c), peak(&n));
    let free = FieldTrialConfig {
        duration: 1.0,
        ..ideal()
    };
    let flat = Arc::new(Terrain::flat());
    let (a, b) = (
        trial(&RobotParams::default(), flat.clone(), &free),
        trial(&p, flat, &free),
    );
    assert!(same_states(&a, &b));
    assert!(a.az == b.az);
}

#[test]
fn ground_compliance_is_the_tire_stiffness_in_series_bit_for_bit() {
    // Structurally confounded on purpose: k_t with a ground compliance c is a tire of
    // stiffness k_t / (1 + k_t c).
    let p = with_effect("ground_compliance");
    let mut q = RobotParams::default();
    let k = q.tire.stiffness;
    q.tire.stiffness = k / (1.0 + k * p.unmodelled.ground_compliance.compliance);
    let cfg = ideal();
    let (a, b) = (trial(&p, bump(), &cfg), trial(&q, bump(), &cfg));
    assert!(same_states(&a, &b));
    assert!(
        trial(&RobotParams::default(), bump(), &cfg).az != a.az,
        "ground compliance must move the run"
    );
}

#[test]
fn damper_friction_lowers_the_crossing_s_mid_band_and_sticks_the_suspension_after_it() {
    let cfg = ideal();
    let (n, f) = (
        trial(&RobotParams::default(), bump(), &cfg),
        trial(&with_effect("damper_friction"), bump(), &cfg),
    );
    let t0 = n.events.front_touch.unwrap();
    let ratio = |a: f64, b: f64| {
        band(&f.t, &f.az, 10.0, 30.0, t0 + a, t0 + b)
            / band(&n.t, &n.az, 10.0, 30.0, t0 + a, t0 + b)
    };
    // Over the crossing the seal friction takes energy out of the wheel hop (measured 0.989
    // at 0.8 N, 0.958 at 2 N) ...
    assert!(ratio(0.0, 1.5) < 0.995, "{}", ratio(0.0, 1.5));
    // ... and once the motion is small it sticks the suspension: the body rides on its
    // tires, a stiffer and lightly damped mode in the same band (measured 1.165).
    assert!(ratio(0.5, 1.5) > 1.1, "{}", ratio(0.5, 1.5));
}

#[test]
fn out_of_round_wheels_shake_az_at_the_rotation_frequency() {
    let free = FieldTrialConfig {
        duration: 3.0,
        ..ideal()
    };
    let flat = Arc::new(Terrain::flat());
    let (n, r) = (
        trial(&RobotParams::default(), flat.clone(), &free),
        trial(&with_effect("wheel_out_of_round"), flat, &free),
    );
    let p = RobotParams::default();
    let f_rot = 2.9 / (std::f64::consts::TAU * p.wheel.radius);
    // Over whole seconds after the placement's transient: the rotation frequency stands out.
    let at = amplitude(&r.t, &r.az, f_rot, 1.0, 3.0);
    let off = [0.6, 0.75, 1.35, 1.5].map(|m| amplitude(&r.t, &r.az, m * f_rot, 1.0, 3.0));
    assert!(off.iter().all(|&a| a < 0.3 * at), "{at} {off:?}");
    assert!(at > 10.0 * amplitude(&n.t, &n.az, f_rot, 1.0, 3.0));
    // A few tenths of m/s^2 for half a millimetre.
    assert!(at > 0.05, "{at}");
}

#[test]
fn free_play_shows_as_a_dead_band_in_the_spring_force_over_the_travel() {
    let p = with_effect("suspension_free_play");
    let gap = p.unmodelled.suspension_free_play.gap;
    let mut sim = Simulator::new(
        &p,
        Effects {
            suspension_damping: false,
            ..Effects::default()
        },
        bump(),
        2.5e-4,
    )
    .unwrap();
    sim.set_integrator(Integrator::Midpoint);
    sim.place(-0.6, 0.0, 0.0, 2.0).unwrap();
    sim.set_drive(DriveCommand::SpeedControl { v_des: 2.0 })
        .unwrap();
    let m = sim.model().clone();
    let (mut inside, mut outside) = (0, 0);
    for _ in 0..4000 {
        let s = sim.state().0[rough_terrain_core::vehicle::state::SUSP];
        let out = *sim.step().unwrap();
        let f = out.suspension_force[0];
        let static_force = p.suspension.stiffness * m.spring_preload[0];
        if s.abs() < gap {
            inside += 1;
            assert_eq!(f, static_force, "s {s}");
        } else if s.abs() < p.suspension.travel_extension {
            outside += 1;
            // Beyond the band the spring is compressed by the travel past it (down to free
            // length, where it stops pushing).
            let expect =
                (p.suspension.stiffness * (s - gap * s.signum() + m.spring_preload[0])).max(0.0);
            assert!((f - expect).abs() < 1e-9, "s {s}: {f} vs {expect}");
        }
    }
    assert!(inside > 50 && outside > 50, "{inside} {outside}");
}

#[test]
fn the_progressive_spring_stiffens_in_compression_only() {
    let p = with_effect("progressive_spring");
    let beta = p.unmodelled.progressive_spring.beta;
    let mut sim = Simulator::new(
        &p,
        Effects {
            suspension_damping: false,
            ..Effects::default()
        },
        bump(),
        2.5e-4,
    )
    .unwrap();
    sim.set_integrator(Integrator::Midpoint);
    sim.place(-0.6, 0.0, 0.0, 2.0).unwrap();
    sim.set_drive(DriveCommand::SpeedControl { v_des: 2.0 })
        .unwrap();
    let (k, pre) = (p.suspension.stiffness, sim.model().spring_preload[0]);
    let travel = p.suspension.travel_compression;
    let mut deepest: f64 = 0.0;
    for _ in 0..4000 {
        let s = sim.state().0[rough_terrain_core::vehicle::state::SUSP];
        let f = sim.step().unwrap().suspension_force[0];
        if s > 0.0 && s < travel {
            // F = k (s + preload) + k beta s^2 / (2 travel): local stiffness k (1 + beta s / T).
            let expect = k * (s + pre + 0.5 * beta * s * s / travel);
            assert!((f - expect).abs() < 1e-9, "s {s}: {f} vs {expect}");
            deepest = deepest.max(s);
        } else if s < 0.0 && s > -p.suspension.travel_extension {
            assert!((f - (k * (s + pre)).max(0.0)).abs() < 1e-9, "s {s}");
        }
    }
    assert!(deepest > 0.005, "{deepest}");
}

#[test]
fn chassis_tire_and_drive_effects_move_their_channels_the_right_way() {
    let flat = Arc::new(Terrain::flat());
    // Coasting from 3 m/s for 1.5 s: every resistance slows the robot more.
    let coast = |p: &RobotParams| {
        let mut sim = sim_on(p, Terrain::flat(), 1e-3);
        sim.place(0.0, 0.0, 0.0, 3.0).unwrap();
        sim.set_drive(DriveCommand::Coast).unwrap();
        for _ in 0..1500 {
            sim.step().unwrap();
        }
        sim.forward_speed()
    };
    let v0 = coast(&RobotParams::default());
    for e in ["aero_drag", "drivetrain_drag", "rolling_resistance"] {
        let v = coast(&with_effect(e));
        assert!(v < v0 - 0.01, "{e}: {v} vs {v0}");
    }
    // Full throttle from rest: the sagging battery accelerates less.
    let launch = |p: &RobotParams| {
        let mut sim = sim_on(p, Terrain::flat(), 1e-3);
        sim.set_drive(DriveCommand::Throttle(1.0)).unwrap();
        for _ in 0..500 {
            sim.step().unwrap();
        }
        sim.forward_speed()
    };
    assert!(launch(&with_effect("battery_sag")) < 0.97 * launch(&RobotParams::default()));
    // The steering offset turns a straight run left (positive angle).
    let free = FieldTrialConfig {
        duration: 1.5,
        ..ideal()
    };
    let drift = trial(&with_effect("steering_offset"), flat.clone(), &free);
    let yaw = drift.history.channel("yaw").unwrap();
    assert!(*yaw.last().unwrap() > 0.02, "{}", yaw.last().unwrap());
    // The stiffening tire and the progressive spring sharpen the bump's peak (the tire by
    // more: the impact goes through it; the spring is compressed by 10 of its 27 mm).
    let cfg = ideal();
    let peak = |r: &FieldTrialResult| r.az.iter().cloned().fold(f64::MIN, f64::max);
    let n = peak(&trial(&RobotParams::default(), bump(), &cfg));
    for (e, rise) in [("tire_stiffening", 1.01), ("progressive_spring", 1.001)] {
        let p = peak(&trial(&with_effect(e), bump(), &cfg));
        assert!(p > rise * n, "{e}: {p} vs {n}");
    }
    // The constant throttle holds the target on flat ground, but does not correct a speed
    // error: placed 0.5 m/s slow, eq. 3.2 recovers within 0.3 s, the trigger much later.
    let slow = |p: &RobotParams| {
        let mut sim = sim_on(p, Terrain::flat(), 1e-3);
        sim.place(0.0, 0.0, 0.0, 2.4).unwrap();
        sim.set_drive(DriveCommand::SpeedControl { v_des: 2.9 })
            .unwrap();
        for _ in 0..300 {
            sim.step().unwrap();
        }
        sim.forward_speed()
    };
    let held = slow(&RobotParams::default());
    let trigger = slow(&with_effect("constant_throttle"));
    assert!((held - 2.9).abs() < 0.05, "{held}");
    assert!(trigger < 2.8, "{trigger}");
    let steady = FieldTrialConfig {
        duration: 3.0,
        ..ideal()
    };
    let r = trial(&with_effect("constant_throttle"), flat, &steady);
    let vx = r.history.channel("vx").unwrap();
    assert!(
        (vx.last().unwrap() - 2.9).abs() < 0.05,
        "{}",
        vx.last().unwrap()
    );
}

#[test]
fn snapshot_restore_is_exact_with_every_effect_on() {
    let p = RobotParams {
        unmodelled: UnmodelledParams::all_at_defaults(),
        ..RobotParams::default()
    };
    let mut sim = sim_on(
        &p,
        Terrain::flat()
            .with_obstacle(rough_terrain_core::terrain::Obstacle::bump(0.5, 0.089, 0.025).unwrap()),
        2.5e-4,
    );
    sim.place(0.0, 0.0, 0.0, 2.9).unwrap();
    sim.set_drive(DriveCommand::SpeedControl { v_des: 2.9 })
        .unwrap();
    for _ in 0..1200 {
        sim.step().unwrap();
    }
    let snap = sim.snapshot();
    let text = serde_json::to_string(&snap).unwrap();
    let mut other = sim_on(
        &p,
        Terrain::flat()
            .with_obstacle(rough_terrain_core::terrain::Obstacle::bump(0.5, 0.089, 0.025).unwrap()),
        2.5e-4,
    );
    other
        .restore(&serde_json::from_str(&text).unwrap())
        .unwrap();
    for _ in 0..2000 {
        let (a, b) = (*sim.step().unwrap(), *other.step().unwrap());
        assert_eq!(bits(sim.state()), bits(other.state()));
        assert_eq!(
            a.specific_force.map(f64::to_bits),
            b.specific_force.map(f64::to_bits)
        );
    }
}

#[test]
fn no_effect_at_its_bounds_or_any_mix_within_them_gives_nan() {
    use rand::{Rng, SeedableRng};
    let mut sets = Vec::new();
    for e in registry() {
        for pick_max in [false, true] {
            let mut u = UnmodelledParams::default();
            for q in e.params {
                *u.value_mut(e.name, q.name).unwrap() = if pick_max { q.max } else { q.min };
            }
            sets.push((
                format!("{} at {}", e.name, if pick_max { "max" } else { "min" }),
                u,
            ));
        }
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2024);
    for k in 0..12 {
        let mut u = UnmodelledParams::default();
        for e in registry() {
            for q in e.params {
                *u.value_mut(e.name, q.name).unwrap() =
                    q.min + (q.max - q.min) * ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64);
            }
        }
        sets.push((format!("random mix {k}"), u));
    }
    let cfg = FieldTrialConfig {
        after_contact: 1.0,
        ..FieldTrialConfig::default()
    };
    let mut diverged = Vec::new();
    for (name, u) in sets {
        let p = RobotParams {
            unmodelled: u,
            ..RobotParams::default()
        };
        match field_trial(&p, Effects::default(), bump(), &cfg) {
            Ok(r) => {
                for x in [&r.t, &r.ax, &r.ay, &r.az] {
                    assert!(x.iter().all(|v| v.is_finite()), "{name}");
                }
                assert!(r.end_time.is_finite());
            }
            Err(rough_terrain_core::SimError::Diverged { cause, .. }) => {
                diverged.push(format!("{name}: {cause}"))
            }
            Err(e) => panic!("{name}: {e}"),
        }
    }
    // A divergence is typed and named; report which, so a new one is seen.
    println!("diverged: {diverged:?}");
}
