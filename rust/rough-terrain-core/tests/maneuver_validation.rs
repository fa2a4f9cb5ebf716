//! Validation of the maneuvers against closed forms and the README's findings: braking on flat
//! ground with stiff springs against the rigid-car stopping distance, a slow turn against the
//! Ackermann radius, the spin of a rear-locked stop with the measured inertia tensor, the
//! right-side tires' mirroring, and the ramp's saturating accelerometer.

use std::sync::Arc;

use rough_terrain_core::actuators::kinematic_turn_radius;
use rough_terrain_core::actuators::DriveCommand;
use rough_terrain_core::maneuvers::{
    braking, obstacle_terrain, traverse, BrakingConfig, ObstacleKind, TraverseConfig,
};
use rough_terrain_core::params::{ObstacleParams, RobotParams, GRAVITY};
use rough_terrain_core::terrain::{midpoint_displacement, Terrain};
use rough_terrain_core::validation::braking_closed_form;
use rough_terrain_core::vehicle::{Effects, Simulator};

#[test]
fn stiff_braking_matches_the_closed_form_over_friction_and_speed() {
    // README: "within 2 % ... (0.92-1.98 %, always longer ...), and its deceleration while
    // sliding (0.8 to 0.2 V0) within 0.6 % (0.08-0.57 %)". The runs are deterministic, so the
    // ranges are asserted to their printed digits.
    let rows =
        braking_closed_form(&RobotParams::default(), &[0.6, 0.9, 1.2], &[2.0, 4.0, 6.0]).unwrap();
    assert_eq!(rows.len(), 9);
    let (mut lo, mut hi, mut dlo, mut dhi) = (f64::INFINITY, 0.0_f64, f64::INFINITY, 0.0_f64);
    for r in &rows {
        eprintln!(
            "peak μ {}, V {}: stop {:+.3} %, sliding deceleration {:+.3} %",
            r.peak_friction,
            r.v0,
            100.0 * r.relative_error,
            100.0 * r.deceleration_error
        );
        assert!(
            r.relative_error > 0.0 && r.relative_error < 0.02,
            "peak μ {}, V {}: sim {} vs closed form {} (μ {:.4}): {:+.4}, must be longer by < 2 %",
            r.peak_friction,
            r.v0,
            r.simulated,
            r.closed_form,
            r.mu,
            r.relative_error
        );
        // Past the brake's application transient (`validation::braking_closed_form`).
        assert!(
            r.deceleration_error.abs() < 0.006,
            "peak μ {}, V {}: sliding deceleration {} vs closed form {}",
            r.peak_friction,
            r.v0,
            r.simulated_deceleration,
            r.closed_form_deceleration
        );
        lo = lo.min(r.relative_error);
        hi = hi.max(r.relative_error);
        dlo = dlo.min(r.deceleration_error.abs());
        dhi = dhi.max(r.deceleration_error.abs());
    }
    let printed = |v: f64, percent: f64| (100.0 * v - percent).abs() <= 0.005 + 1e-12;
    assert!(printed(lo, 0.92) && printed(hi, 1.98), "stops {lo} to {hi}");
    assert!(
        printed(dlo, 0.08) && printed(dhi, 0.57),
        "decelerations {dlo} to {dhi}"
    );
}

#[test]
fn slow_turn_follows_the_ackermann_radius() {
    let p = RobotParams::default();
    let mut sim = Simulator::new(&p, Effects::default(), Arc::new(Terrain::flat()), 1e-3).unwrap();
    let v = 0.6;
    let delta = 0.25;
    sim.place(0.0, 0.0, 0.0, v).unwrap();
    sim.set_drive(DriveCommand::SpeedControl { v_des: v })
        .unwrap();
    sim.set_steer(delta).unwrap();
    // Let the servo and the speed settle, then record one full circle.
    let r_rear = kinematic_turn_radius(delta, &p.geometry);
    let period = std::f64::consts::TAU * r_rear / v;
    for _ in 0..2000 {
        sim.step().unwrap();
    }
    let mut pts = Vec::new();
    let steps = (period / sim.dt()) as usize;
    let b = p.body.cg_b;
    for k in 0..steps {
        sim.step().unwrap();
        if k % 20 == 0 {
            // Rear-axle midpoint: b behind the CG along the body x axis.
            let q = sim.orientation();
            let c = nalgebra::Vector3::from(sim.state().position())
                + q * nalgebra::Vector3::new(-b, 0.0, 0.0);
            pts.push((c.x, c.y));
        }
    }
    // Least-squares circle (Kåsa fit).
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let (mut suu, mut svv, mut suv, mut suuu, mut svvv, mut suvv, mut svuu) =
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for &(x, y) in &pts {
        let (u, w) = (x - mx, y - my);
        suu += u * u;
        svv += w * w;
        suv += u * w;
        suuu += u * u * u;
        svvv += w * w * w;
        suvv += u * w * w;
        svuu += w * u * u;
    }
    let m = nalgebra::Matrix2::new(suu, suv, suv, svv);
    let rhs = nalgebra::Vector2::new(0.5 * (suuu + suvv), 0.5 * (svvv + svuu));
    let c = m.lu().solve(&rhs).unwrap();
    let radius = (c.x * c.x + c.y * c.y + (suu + svv) / n).sqrt();
    let err = radius / r_rear - 1.0;
    eprintln!(
        "turn radius {radius} m, Ackermann {r_rear} m: {:+.3} %",
        100.0 * err
    );
    // README: within 2 %. Measured +0.233 %: the tires' slip angles widen the turn a little
    // (the sign is physical, the size the measured one with a margin).
    assert!(
        err > 0.0 && err < 0.003,
        "radius {radius} vs Ackermann {r_rear}: {err:+.4}"
    );
}

#[test]
fn locked_rear_wheels_spin_the_robot_only_with_the_combined_slip_weights() {
    // Rear lock from 4 m/s on fractal ground (D = 2.5, the study terrain): with the Magic
    // Formula's G_yκ the sliding rear tires hold little side force and the stop turns into a
    // spin (over seeds 1000-1149, 144 of 150 terrains turned the robot by more than 0.5 rad;
    // the README gives the run); with the combined-slip weights off the locked tires keep
    // their lateral grip and the robot stops straight (0 of 150). Three seeds are checked here.
    let yaw_change = |seed: u64, combined_slip: bool| {
        let hf = midpoint_displacement(8, 2.5, 8.0, 0.05, seed).unwrap();
        let terrain = Arc::new(Terrain::on_heightfield(
            hf.with_origin([-1.0, -4.0]).unwrap(),
        ));
        let effects = Effects {
            combined_slip,
            ..Effects::default()
        };
        let cfg = BrakingConfig {
            record_every: 10,
            ..BrakingConfig::default()
        };
        let r = braking(&RobotParams::default(), effects, terrain, &cfg).unwrap();
        let yaw = r.history.channel("yaw").unwrap();
        (yaw[yaw.len() - 1] - yaw[0]).abs()
    };
    for seed in [1000, 1001, 1002] {
        let (with, without) = (yaw_change(seed, true), yaw_change(seed, false));
        eprintln!("seed {seed}: yaw change {with:.3} rad with G_yκ, {without:.3} without");
        assert!(
            with > 0.5 && without < 0.1,
            "seed {seed}: {with} vs {without}"
        );
    }
}

/// Heading change from the first sample of a history's `yaw` (unwrapped: yaw is recorded
/// continuously in (-π, π], and a spin may pass ±π).
fn yaw_changes(yaw: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(yaw.len());
    let mut total = 0.0;
    for (k, w) in yaw.iter().enumerate() {
        if k > 0 {
            let mut d = w - yaw[k - 1];
            d -= std::f64::consts::TAU * (d / std::f64::consts::TAU).round();
            total += d;
        }
        out.push(total);
    }
    out
}

#[test]
fn a_rear_locked_stop_on_flat_ground_yaws_away_within_about_a_second() {
    // README: with the measured inertia tensor (eq. A.6), whose products couple pitch into yaw,
    // braking on locked rear wheels turns into a spin within about a second even on flat
    // ground. From 4 m/s the yaw diverges within about a second (0.25 rad), but the stop ends
    // before it becomes a spin (0.58 rad). With the two products I_xy, I_yz zeroed (left-right symmetric) the same stop
    // stays straight: the coupling, not an asymmetry of the tires, starts the spin.
    let run = |p: &RobotParams| {
        let cfg = BrakingConfig {
            record_every: 5,
            ..BrakingConfig::default()
        };
        let r = braking(p, Effects::default(), Arc::new(Terrain::flat()), &cfg).unwrap();
        let t = r.history.channel("t").unwrap().to_vec();
        (t, yaw_changes(r.history.channel("yaw").unwrap()))
    };
    let full = RobotParams::default();
    let (t, yaw) = run(&full);
    let onset = |threshold: f64| {
        t.iter()
            .zip(&yaw)
            .find(|(_, y)| y.abs() > threshold)
            .map(|(t, _)| *t)
    };
    let (onset, end) = (onset(0.25), yaw.last().copied().unwrap());
    eprintln!(
        "full tensor: yaw passes 0.25 rad at {onset:?} s; {end:.3} rad at the stop ({:.2} s)",
        t.last().unwrap()
    );
    // Measured: 0.25 rad at 0.99 s, 0.58 rad (33°) when it stops at 1.71 s.
    let onset = onset.expect("the robot yaws by more than 0.25 rad");
    assert!((0.8..1.2).contains(&onset), "0.25 rad of yaw at {onset} s");
    assert!(end.abs() > 0.5, "{end} rad at the stop");
    let i = full.body.inertia;
    let symmetric = full
        .with_overrides([(
            "body.inertia",
            serde_json::json!([
                [i[0][0], 0.0, i[0][2]],
                [0.0, i[1][1], 0.0],
                [i[2][0], 0.0, i[2][2]],
            ]),
        )])
        .unwrap();
    let (_, yaw) = run(&symmetric);
    let worst = yaw.iter().fold(0.0_f64, |m, y| m.max(y.abs()));
    eprintln!("symmetric tensor: largest yaw change {worst:.2e} rad");
    assert!(worst < 0.01, "symmetric robot yawed by {worst} rad");
}

#[test]
fn right_side_tires_mirror_the_sets_ply_steer_and_conicity() {
    // README: the set's ply-steer and conicity offsets (PHY1, PVY1) must be mirrored on the
    // right-side tires (MF-Tyre's TYRESIDE) or the robot drifts sideways when running straight.
    // Running straight at 3 m/s on flat ground with the inertia products zeroed (a left-right
    // symmetric robot): with the mirroring, each tire carries its offsets' side force, equal and
    // opposite between left and right (a tire without the mirroring would push the same way as
    // its left partner), and the robot neither drifts nor turns.
    let full = RobotParams::default();
    let i = full.body.inertia;
    let p = full
        .with_overrides([(
            "body.inertia",
            serde_json::json!([
                [i[0][0], 0.0, i[0][2]],
                [0.0, i[1][1], 0.0],
                [i[2][0], 0.0, i[2][2]],
            ]),
        )])
        .unwrap();
    let mut sim = Simulator::new(&p, Effects::default(), Arc::new(Terrain::flat()), 2e-3).unwrap();
    let v = 3.0;
    sim.place(0.0, 0.0, 0.0, v).unwrap();
    sim.set_drive(DriveCommand::SpeedControl { v_des: v })
        .unwrap();
    for _ in 0..1500 {
        sim.step().unwrap();
    }
    let f = sim.outputs().tire_force;
    let fz = sim.outputs().normal_force;
    // Wheels FL, FR, RL, RR; lateral force in each contact frame (y to the left, world-aligned
    // when running straight on flat ground).
    for (left, right) in [(0, 1), (2, 3)] {
        let (fl, fr) = (f[left][1], f[right][1]);
        eprintln!("axle {left}/{right}: lateral tire forces {fl:+.5} N, {fr:+.5} N");
        assert!(
            fl.abs() > 0.01 * fz[left],
            "the offsets act on the tire: {fl} N at {} N",
            fz[left]
        );
        assert!(
            (fl + fr).abs() < 1e-3 * fl.abs(),
            "left {fl} N and right {fr} N must cancel"
        );
    }
    let st = sim.state();
    let (_, _, yaw) = sim.euler_angles();
    let (x, y) = (st.position()[0], st.position()[1]);
    eprintln!("after 3 s: x {x:.3} m, y {y:.2e} m, yaw {yaw:.2e} rad");
    assert!(x > 8.0, "{x}");
    assert!(
        y.abs() < 1e-4 && yaw.abs() < 1e-4,
        "drift {y} m, yaw {yaw} rad"
    );
}

#[test]
fn the_ramp_saturates_the_4_g_accelerometer_at_the_thesis_speeds() {
    // README: bump and ramp are cleared at the mean speeds of Tables 3.3-3.4 with the ±4 g
    // sensor saturating (section 3.5); `tests/traverse.rs` checks the bump's saturation.
    let full_scale = 4.0 * GRAVITY;
    for v in [2.5, 2.8, 3.5] {
        let terrain = Arc::new(
            obstacle_terrain(ObstacleKind::Ramp, 0.0, &ObstacleParams::default()).unwrap(),
        );
        let cfg = TraverseConfig {
            speed: v,
            ..TraverseConfig::default()
        };
        let r = traverse(&RobotParams::default(), Effects::default(), terrain, &cfg).unwrap();
        assert!(r.success, "ramp at {v} m/s: {:?}", r.failure);
        let peak = r.accel_z.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
        eprintln!("ramp at {v} m/s: peak |a_z| {:.2} g", peak / GRAVITY);
        assert!(
            peak <= full_scale + 0.03,
            "ramp at {v} m/s: reads {peak} beyond full scale"
        );
        assert!(
            peak > 0.95 * full_scale,
            "ramp at {v} m/s: peak {peak} should saturate"
        );
    }
}
