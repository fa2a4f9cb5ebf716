//! Validation of the maneuvers against closed forms: braking on flat ground with stiff springs
//! against the rigid-car stopping distance, and a slow turn against the Ackermann radius.

use std::sync::Arc;

use rough_terrain_core::actuators::kinematic_turn_radius;
use rough_terrain_core::actuators::DriveCommand;
use rough_terrain_core::maneuvers::{braking, BrakingConfig};
use rough_terrain_core::params::RobotParams;
use rough_terrain_core::terrain::{midpoint_displacement, Terrain};
use rough_terrain_core::validation::braking_closed_form;
use rough_terrain_core::vehicle::{Effects, Simulator};

#[test]
fn stiff_braking_matches_the_closed_form_over_friction_and_speed() {
    let rows =
        braking_closed_form(&RobotParams::default(), &[0.6, 0.9, 1.2], &[2.0, 4.0, 6.0]).unwrap();
    assert_eq!(rows.len(), 9);
    for r in rows {
        assert!(
            r.relative_error.abs() < 0.02,
            "peak μ {}, V {}: sim {} vs closed form {} (μ {:.4}): {:+.4}",
            r.peak_friction,
            r.v0,
            r.simulated,
            r.closed_form,
            r.mu,
            r.relative_error
        );
        // Past the brake's application transient (`validation::braking_closed_form`).
        assert!(
            r.deceleration_error.abs() < 0.01,
            "peak μ {}, V {}: sliding deceleration {} vs closed form {}",
            r.peak_friction,
            r.v0,
            r.simulated_deceleration,
            r.closed_form_deceleration
        );
    }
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
    assert!(
        err.abs() < 0.02,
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
