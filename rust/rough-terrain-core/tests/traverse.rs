//! The validation obstacles of chapter 3: Table 3.2's ditch outcomes with the documented
//! geometry, clean bump and ramp traverses at the thesis's mean speeds, and the logged traces'
//! alignment, sampling and saturation.

use std::sync::Arc;

use rough_terrain_core::maneuvers::obstacle_terrain;
use rough_terrain_core::maneuvers::{traverse, FailureCause, ObstacleKind, TraverseConfig};
use rough_terrain_core::params::{ObstacleParams, RobotParams, GRAVITY};
use rough_terrain_core::vehicle::Effects;

fn run(kind: ObstacleKind, speed: f64) -> rough_terrain_core::maneuvers::TraverseResult {
    let terrain = Arc::new(obstacle_terrain(kind, 0.0, &ObstacleParams::default()).unwrap());
    let cfg = TraverseConfig {
        speed,
        ..TraverseConfig::default()
    };
    traverse(&RobotParams::default(), Effects::default(), terrain, &cfg).unwrap()
}

#[test]
fn ditch_reproduces_table_3_2() {
    let slow = run(ObstacleKind::Ditch, 1.4);
    assert!(slow.success, "1.4 m/s: {:?}", slow.failure);
    let mid = run(ObstacleKind::Ditch, 3.2);
    assert!(!mid.success, "3.2 m/s must fail");
    assert!(
        matches!(
            mid.failure,
            Some(FailureCause::Rollover | FailureCause::ChassisStrike)
        ),
        "{:?}",
        mid.failure
    );
    let fast = run(ObstacleKind::Ditch, 7.4);
    assert!(fast.success, "7.4 m/s: {:?}", fast.failure);
}

#[test]
fn bump_and_ramp_are_traversed_at_the_thesis_speeds() {
    // Mean approach speeds of Tables 3.3 and 3.4.
    for (kind, speeds) in [
        (ObstacleKind::Bump, [1.8, 2.9, 3.7]),
        (ObstacleKind::Ramp, [2.5, 2.8, 3.5]),
    ] {
        for v in speeds {
            let r = run(kind, v);
            assert!(r.success, "{kind:?} at {v} m/s: {:?}", r.failure);
            assert!(
                (r.contact_speed / v - 1.0).abs() < 0.03,
                "{kind:?}: approach {} vs {v}",
                r.contact_speed
            );
        }
    }
}

#[test]
fn traces_are_aligned_sampled_and_saturated_like_the_logger() {
    let r = run(ObstacleKind::Bump, 3.7);
    // 200 Hz samples over the 0.5 s + 1.5 s window, first contact at 0.5 s.
    assert!(
        (r.accel_t.len() as i64 - 400).abs() <= 1,
        "{} samples",
        r.accel_t.len()
    );
    for w in r.accel_t.windows(2) {
        assert!((w[1] - w[0] - 0.005).abs() < 1e-9);
    }
    assert!(r.accel_t[0] >= 0.0 && r.accel_t[0] < 0.005 + 1e-9);
    // Before contact the robot runs level: vertical specific force about +1 g.
    let before: Vec<f64> = r
        .accel_t
        .iter()
        .zip(&r.accel_z)
        .filter(|(t, _)| **t < 0.45)
        .map(|(_, a)| *a)
        .collect();
    let mean = before.iter().sum::<f64>() / before.len() as f64;
    assert!(
        (mean / GRAVITY - 1.0).abs() < 0.02,
        "level running reads {mean} m/s²"
    );
    // The impact saturates the ±4 g sensor (section 3.5.2) and never reads beyond it.
    let full_scale = 4.0 * GRAVITY;
    let peak = r.accel_z.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
    assert!(peak <= full_scale + 0.03, "peak {peak}");
    assert!(peak > 0.95 * full_scale, "peak {peak} should saturate");
}
