//! The field-trial maneuver: placement a lead time before contact, the ideal events of a
//! crossing, the logger's own clock and rate, replayed commands, free driving, validation, and
//! batches of trials under different effect parameters equal to the trials one by one.

use std::sync::Arc;

use rough_terrain_core::batch::{run_batch, run_case, Case, CaseResult, ManeuverSpec, TerrainSpec};
use rough_terrain_core::maneuvers::{
    braking, field_trial, obstacle_terrain, turning, BrakingConfig, CommandSeries,
    FieldTrialConfig, FieldTrialResult, LoggerConfig, ObstacleKind, TrialDrive, TurningConfig,
};
use rough_terrain_core::params::{ObstacleParams, RobotParams};
use rough_terrain_core::terrain::Terrain;
use rough_terrain_core::vehicle::Effects;

fn bump() -> Arc<Terrain> {
    Arc::new(obstacle_terrain(ObstacleKind::Bump, 0.0, &ObstacleParams::default()).unwrap())
}

fn run(params: &RobotParams, terrain: Arc<Terrain>, cfg: &FieldTrialConfig) -> FieldTrialResult {
    field_trial(params, Effects::default(), terrain, cfg).unwrap()
}

#[test]
fn a_bump_trial_touches_at_the_lead_time_and_its_events_come_in_order() {
    let cfg = FieldTrialConfig::default();
    let r = run(&RobotParams::default(), bump(), &cfg);
    let e = r.events;
    let touch = e.front_touch.unwrap();
    // Placed to touch at 0.6 s at 2.9 m/s; the speed hold keeps the speed within 1 %.
    assert!((touch - 0.6).abs() < 0.006, "{touch}");
    let v = r.contact_speed.unwrap();
    assert!((v - 2.9).abs() < 0.03, "{v}");
    assert!((r.approach_speed.unwrap() - 2.9).abs() < 0.03);
    let order = [
        e.front_touch,
        e.front_leave,
        e.rear_touch,
        e.rear_leave,
        e.landing,
    ]
    .map(Option::unwrap);
    assert!(order.windows(2).all(|w| w[0] <= w[1]), "{e:?}");
    // The rear wheels meet the bump a wheelbase after the front ones.
    let lag = e.rear_touch.unwrap() - touch;
    assert!((lag - 0.25 / v).abs() < 0.01, "{lag}");
    // The run ends 1.5 s after contact; 200 Hz samples from the logger's start at 0.
    assert!((r.end_time - touch - 1.5).abs() < 1e-9, "{}", r.end_time);
    assert_eq!(r.t.len(), r.az.len());
    assert!((r.t[1] - r.t[0] - 0.005).abs() < 1e-12);
    assert!(r.gx.is_empty());
    assert!(!r.rolled_over && r.chassis_strike.is_none());
    // The impact shows in az (saturated at 4 g) after contact, not before.
    let peak_before =
        r.t.iter()
            .zip(&r.az)
            .filter(|(t, _)| **t < touch)
            .map(|(_, a)| (a - 9.81).abs())
            .fold(0.0, f64::max);
    let peak = r.az.iter().cloned().fold(0.0, f64::max);
    assert!(peak_before < 1.0 && peak > 35.0, "{peak_before} {peak}");
}

#[test]
fn the_logger_keeps_its_own_clock_rate_and_noise_streams() {
    let mut cfg = FieldTrialConfig {
        logger: LoggerConfig {
            start: 0.1234,
            sample_rate_hz: Some(500.0),
            gyro: true,
            gyro_noise_rms: 0.01,
            seed: 5,
            ..LoggerConfig::default()
        },
        ..FieldTrialConfig::default()
    };
    let r = run(&RobotParams::default(), bump(), &cfg);
    assert!((r.t[0] - 0.1234).abs() < 1e-12, "{}", r.t[0]);
    for (k, t) in r.t.iter().enumerate() {
        assert!((t - (0.1234 + k as f64 / 500.0)).abs() < 1e-9);
    }
    assert_eq!(r.gx.len(), r.t.len());
    // The gyro's noise has its own stream: switching it off leaves the accelerometer's bits.
    cfg.logger.gyro_noise_rms = 0.0;
    let quiet = run(&RobotParams::default(), bump(), &cfg);
    assert_eq!(quiet.az, r.az);
    assert_ne!(quiet.gx, r.gx);
    // Before contact the ideal pitch rate is near zero; the noise is 0.01 rad/s rms.
    let n = r.t.iter().filter(|t| **t < 0.5).count();
    let rms = (r.gy[..n]
        .iter()
        .zip(&quiet.gy[..n])
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        / n as f64)
        .sqrt();
    assert!((rms / 0.01 - 1.0).abs() < 0.2, "{rms}");
    cfg.logger.seed = 6;
    assert_ne!(run(&RobotParams::default(), bump(), &cfg).az, r.az);
}

#[test]
fn free_driving_replays_the_logged_commands_with_a_zero_order_hold() {
    let cfg = FieldTrialConfig {
        speed: 2.0,
        duration: 2.0,
        drive: TrialDrive::Replay {
            throttle: None,
            target_speed: Some(CommandSeries {
                t: vec![0.0, 1.0],
                value: vec![2.0, 3.0],
            }),
            steer: Some(CommandSeries {
                t: vec![0.0, 0.5],
                value: vec![0.0, 0.2],
            }),
        },
        logger: LoggerConfig {
            gyro: true,
            noise: false,
            ..LoggerConfig::default()
        },
        ..FieldTrialConfig::default()
    };
    let r = run(&RobotParams::default(), Arc::new(Terrain::flat()), &cfg);
    assert_eq!(r.events, Default::default());
    assert!(r.contact_speed.is_none() && r.approach_speed.is_none());
    assert!((r.end_time - 2.0).abs() < 1e-9);
    let at = |t: f64| r.t.iter().position(|s| *s >= t).unwrap();
    // Straight until the steering step at 0.5 s (a left turn: yaw rate > 0 after it).
    assert!(r.gz[at(0.45)].abs() < 1e-3, "{}", r.gz[at(0.45)]);
    assert!(r.gz[at(0.9)] > 0.5, "{}", r.gz[at(0.9)]);
    // A lateral (centripetal) specific force to the left in the turn.
    assert!(r.ay[at(0.9)] > 1.0, "{}", r.ay[at(0.9)]);
}

/// A quiet logger with the gyro, for comparing a field trial with its maneuver.
fn ideal_logger() -> LoggerConfig {
    LoggerConfig {
        gyro: true,
        noise: false,
        quantisation: false,
        saturation: false,
        ..LoggerConfig::default()
    }
}

#[test]
fn a_braked_trial_stops_as_the_braking_maneuver_does() {
    let p = RobotParams::default();
    let flat = Arc::new(Terrain::flat());
    let at = 0.6;
    let cfg = FieldTrialConfig {
        speed: 4.0,
        duration: 3.0,
        drive: TrialDrive::Brake { at },
        logger: ideal_logger(),
        ..FieldTrialConfig::default()
    };
    let r = run(&p, flat.clone(), &cfg);
    let stop = r.events.stop.expect("stopped") - at;
    let reference = braking(&p, Effects::default(), flat, &BrakingConfig::default()).unwrap();
    // Same stop within 2 % (a placement at speed against a run-up; the midpoint rule at
    // 0.25 ms against the braking maneuver's step).
    assert!(
        (stop / reference.stopping_time - 1.0).abs() < 0.02,
        "{stop} against {}",
        reference.stopping_time
    );
    assert!(r.steer.is_empty() && r.events.front_touch.is_none());
    // Decelerating between brake and stop: the accelerometer reads a negative ax of about the
    // mean deceleration; at rest again it reads gravity alone.
    let mean_ax = |t0: f64, t1: f64| {
        let v: Vec<f64> =
            r.t.iter()
                .zip(&r.ax)
                .filter(|(t, _)| (t0..t1).contains(*t))
                .map(|(_, a)| *a)
                .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let decel = 4.0 / reference.stopping_time;
    let braking_ax = mean_ax(at + 0.1, at + stop - 0.1);
    assert!((braking_ax + decel).abs() < 0.2 * decel, "{braking_ax}");
    assert!(mean_ax(at - 0.3, at).abs() < 0.1);
    assert!(mean_ax(at + stop + 0.4, 3.0).abs() < 0.1);
}

#[test]
fn a_field_turn_turns_as_the_turning_maneuver_does() {
    let p = RobotParams::default();
    let flat = Arc::new(Terrain::flat());
    let at = 0.5;
    let cfg = FieldTrialConfig {
        speed: 4.0,
        duration: 2.4,
        drive: TrialDrive::Turn {
            at,
            theta_max: TurningConfig::default().theta_max,
            rise_time: TurningConfig::default().rise_time,
            hold_time: TurningConfig::default().hold_time,
        },
        logger: ideal_logger(),
        ..FieldTrialConfig::default()
    };
    let r = run(&p, flat.clone(), &cfg);
    let reference = turning(&p, Effects::default(), flat, &TurningConfig::default()).unwrap();
    // The yaw rate integrated over the log: the heading change of the maneuver within 2 %.
    let yaw: f64 = r.gz.iter().sum::<f64>() * (r.t[1] - r.t[0]);
    assert!(
        (yaw / reference.heading_change - 1.0).abs() < 0.02,
        "{yaw} against {}",
        reference.heading_change
    );
    // The steer command is logged per sample: zero before the step, the peak in the hold.
    assert_eq!(r.steer.len(), r.t.len());
    let at_time = |t: f64| r.steer[r.t.iter().position(|s| *s >= t).unwrap()];
    assert_eq!(at_time(at - 0.05), 0.0);
    assert!((at_time(at + 0.8) - 0.07).abs() < 1e-12);
    assert!(r.events.stop.is_none());
}

#[test]
fn bad_trial_settings_name_the_field() {
    let t = bump();
    let p = RobotParams::default();
    for (cfg, field) in [
        (
            FieldTrialConfig {
                lead_time: -1.0,
                ..FieldTrialConfig::default()
            },
            "lead_time",
        ),
        (
            FieldTrialConfig {
                logger: LoggerConfig {
                    sample_rate_hz: Some(0.0),
                    ..LoggerConfig::default()
                },
                ..FieldTrialConfig::default()
            },
            "logger.sample_rate_hz",
        ),
        (
            FieldTrialConfig {
                drive: TrialDrive::Replay {
                    throttle: Some(CommandSeries {
                        t: vec![0.0, 0.0],
                        value: vec![0.1, 0.2],
                    }),
                    target_speed: None,
                    steer: None,
                },
                ..FieldTrialConfig::default()
            },
            "drive.throttle.t[1]",
        ),
        (
            FieldTrialConfig {
                drive: TrialDrive::Replay {
                    throttle: Some(CommandSeries {
                        t: vec![0.0],
                        value: vec![1.5],
                    }),
                    target_speed: None,
                    steer: None,
                },
                ..FieldTrialConfig::default()
            },
            "drive.throttle.value[0]",
        ),
        (
            FieldTrialConfig {
                drive: TrialDrive::Brake { at: -0.1 },
                ..FieldTrialConfig::default()
            },
            "drive.at",
        ),
        (
            FieldTrialConfig {
                drive: TrialDrive::Turn {
                    at: 0.5,
                    theta_max: f64::NAN,
                    rise_time: 0.2,
                    hold_time: 1.0,
                },
                ..FieldTrialConfig::default()
            },
            "drive.theta_max",
        ),
    ] {
        let err = field_trial(&p, Effects::default(), t.clone(), &cfg).unwrap_err();
        assert!(err.to_string().contains(field), "{field}: {err}");
    }
    // Unknown keys in a case name the key.
    let case = Case {
        params: p,
        effects: Effects::default(),
        terrain: TerrainSpec::Flat,
        maneuver: ManeuverSpec::FieldTrial(FieldTrialConfig::default()),
    };
    let mut tree = serde_json::to_value(&case).unwrap();
    tree["maneuver"]["config"]["lead"] = serde_json::json!(1.0);
    let err = rough_terrain_core::error::parse_json::<Case>("case", &tree.to_string()).unwrap_err();
    assert!(err.to_string().contains("lead"), "{err}");
    // A turn given only its start takes the turning maneuver's command.
    tree["maneuver"]["config"] = serde_json::json!({"drive": {"kind": "turn", "at": 0.4}});
    let case: Case = rough_terrain_core::error::parse_json("case", &tree.to_string()).unwrap();
    let ManeuverSpec::FieldTrial(cfg) = case.maneuver else {
        panic!("a field trial")
    };
    let turn = TurningConfig::default();
    assert_eq!(
        cfg.drive,
        TrialDrive::Turn {
            at: 0.4,
            theta_max: turn.theta_max,
            rise_time: turn.rise_time,
            hold_time: turn.hold_time
        }
    );
}

#[test]
fn a_batch_of_trials_under_different_effects_equals_the_trials_one_by_one() {
    let terrain = TerrainSpec::Obstacle {
        obstacle: ObstacleKind::Bump,
        x: 0.0,
        sizes: ObstacleParams::default(),
    };
    let mut cases = Vec::new();
    for (k, effect) in [
        "drive_latency",
        "constant_throttle",
        "accel_misalignment",
        "mount_resonance",
        "battery_sag",
        "accel_bias",
    ]
    .iter()
    .enumerate()
    {
        let mut params = RobotParams::default();
        params.unmodelled = params.unmodelled.with_default(effect).unwrap();
        cases.push(Case {
            params,
            effects: Effects::default(),
            terrain: terrain.clone(),
            maneuver: ManeuverSpec::FieldTrial(FieldTrialConfig {
                speed: 2.5 + 0.1 * k as f64,
                after_contact: 0.6,
                logger: LoggerConfig {
                    seed: k as u64,
                    start: 0.001 * k as f64,
                    ..LoggerConfig::default()
                },
                ..FieldTrialConfig::default()
            }),
        });
    }
    let one_by_one: Vec<String> = cases
        .iter()
        .map(|c| serde_json::to_string(&run_case(c).unwrap()).unwrap())
        .collect();
    for threads in [1, 2, 3] {
        let batch: Vec<String> = run_batch(&cases, Some(threads))
            .unwrap()
            .into_iter()
            .map(|r| serde_json::to_string(&r.unwrap()).unwrap())
            .collect();
        assert_eq!(batch, one_by_one, "{threads} threads");
    }
    // Each effect changed its trial (the cases differ, and so do the results).
    let CaseResult::FieldTrial(first) = run_case(&cases[0]).unwrap() else {
        panic!("a field trial")
    };
    assert!(first.events.front_touch.is_some());
    let mut distinct = one_by_one.clone();
    distinct.sort();
    distinct.dedup();
    assert_eq!(distinct.len(), cases.len());
}
