//! Property-based tests (proptest): configuration parsing, the tire under random valid
//! coefficient sets, and the simulator step under random valid inputs, which is finite or a
//! typed divergence, never NaN. `PROPTEST_CASES=N` runs more cases than the defaults below.

use std::sync::Arc;

use proptest::prelude::*;
use rough_terrain_core::actuators::DriveCommand;
use rough_terrain_core::params::RobotParams;
use rough_terrain_core::terrain::{midpoint_displacement, Terrain};
use rough_terrain_core::tire::{parse_tir, to_tir_string, MagicFormula, Pac2002, SlipInput};
use rough_terrain_core::vehicle::state::{OMEGA, POS, SPIN_RATE, SUSP_RATE, VEL, WHEELS};
use rough_terrain_core::vehicle::{Effects, Simulator};
use rough_terrain_core::SimError;
use serde_json::Value;

/// Cases per property unless `PROPTEST_CASES` says otherwise.
fn config(cases: u32) -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(cases);
    ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// Paths (key lists) of every numeric leaf of a JSON tree, array elements included.
fn numeric_leaves(v: &Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        Value::Number(_) => out.push(path.clone()),
        Value::Object(m) => {
            for (k, x) in m {
                path.push(k.clone());
                numeric_leaves(x, path, out);
                path.pop();
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                path.push(i.to_string());
                numeric_leaves(x, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn leaf_mut<'a>(v: &'a mut Value, path: &[String]) -> &'a mut Value {
    path.iter().fold(v, |v, k| match v {
        Value::Object(m) => m.get_mut(k).unwrap(),
        Value::Array(a) => &mut a[k.parse::<usize>().unwrap()],
        _ => unreachable!(),
    })
}

/// Numbers a parser must cope with: ordinary, signed zero, tiny, huge, integral.
fn any_number() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e3..1e3f64,
        Just(0.0),
        Just(-0.0),
        Just(1e-310),
        Just(-1e300),
        Just(1e300),
        (-1_000_000i64..1_000_000).prop_map(|i| i as f64),
    ]
}

proptest! {
    #![proptest_config(config(256))]

    /// One numeric parameter set to any number: the set parses and is valid (and round-trips),
    /// or the error is an `InvalidValue` naming a parameter (the one set, or for a rule between
    /// two parameters, such as body.cg_b < geometry.wheelbase, the one it constrains) and its
    /// value.
    #[test]
    fn robot_params_accept_or_name_the_field(pick in any::<prop::sample::Index>(), x in any_number()) {
        let mut tree = serde_json::to_value(RobotParams::default()).unwrap();
        let mut leaves = Vec::new();
        numeric_leaves(&tree, &mut Vec::new(), &mut leaves);
        let path = pick.get(&leaves).clone();
        *leaf_mut(&mut tree, &path) = serde_json::json!(x);
        match RobotParams::from_json(&tree.to_string()) {
            Ok(p) => {
                p.validate().unwrap();
                let back = RobotParams::from_json(&serde_json::to_string(&p).unwrap()).unwrap();
                prop_assert_eq!(back, p);
            }
            Err(e) => {
                let dotted: Vec<String> = leaves
                    .iter()
                    .map(|p| {
                        p.iter()
                            .filter(|k| k.parse::<usize>().is_err())
                            .cloned()
                            .collect::<Vec<_>>()
                            .join(".")
                    })
                    .collect();
                match &e {
                    SimError::InvalidValue { field, value, .. } => {
                        // Array elements are named `name[i][j]`.
                        let name = field.split('[').next().unwrap().to_string();
                        prop_assert!(dotted.contains(&name), "{:?} = {}: {} names no parameter", path, x, e);
                        prop_assert!(!value.is_empty());
                    }
                    // A number of the wrong kind (a fraction for an integer) names the path.
                    SimError::Parse { detail, .. } => {
                        let name = path.iter().filter(|k| k.parse::<usize>().is_err())
                            .cloned().collect::<Vec<_>>().join(".");
                        prop_assert!(detail.contains(&name), "{:?} = {}: {}", path, x, e);
                    }
                    other => prop_assert!(false, "{:?} = {}: untyped {}", path, x, other),
                }
            }
        }
    }

    /// Every sedan coefficient scaled by a factor in [0.5, 1.5]: a set that passes validation
    /// gives finite forces at any finite operating point, and round-trips through `.tir` text.
    #[test]
    fn valid_tire_sets_give_finite_forces(
        factors in prop::collection::vec(0.5f64..1.5, Pac2002::KEYS.len()),
        points in prop::collection::vec(
            (1e-3f64..1e5, -10.0f64..10.0, -10.0f64..10.0, -1.0f64..1.0, -1.0f64..1.0), 16),
    ) {
        let base = Pac2002::sedan();
        let mut c = base.clone();
        for ((_, key), f) in Pac2002::KEYS.iter().zip(&factors) {
            // Keep the set a physical one by construction where a factor cannot break it.
            let _ = c.set(key, base.get(key).unwrap() * f);
        }
        let mf = MagicFormula::new(c.clone()).unwrap();
        for (fz, kappa, tan_alpha, gamma, rolling) in points {
            let f = mf.evaluate(&SlipInput { fz, kappa, tan_alpha, gamma, rolling });
            prop_assert!(f.fx.is_finite() && f.fy.is_finite() && f.mz.is_finite(),
                "{:?} at {} {} {} {} {}", f, fz, kappa, tan_alpha, gamma, rolling);
            // A tire never pushes harder than a few times its load (peak friction ~1).
            prop_assert!(f.fx.abs() < 5.0 * fz && f.fy.abs() < 5.0 * fz, "{:?} at Fz {}", f, fz);
        }
        prop_assert_eq!(parse_tir(&to_tir_string(&c), "round trip").unwrap(), c);
    }
}

/// A random valid start: placement, velocities, spins, commands and terrain.
#[derive(Debug, Clone)]
struct Start {
    speed: f64,
    yaw: f64,
    lift: f64,
    lateral: f64,
    rates: [f64; 3],
    spins: [f64; WHEELS],
    susp_rate: f64,
    steer: f64,
    drive: u8,
    drive_value: f64,
    rough: Option<(f64, f64, u64)>,
}

fn start() -> impl Strategy<Value = Start> {
    (
        (-3.0f64..8.0, -3.2f64..3.2, -0.01f64..0.08, -1.0f64..1.0),
        prop::array::uniform3(-3.0f64..3.0),
        prop::array::uniform4(-300.0f64..300.0),
        (-2.0f64..2.0, -0.6f64..0.6, 0u8..5, -1.0f64..1.0),
        prop::option::of((2.05f64..2.95, 0.0f64..0.1, any::<u64>())),
    )
        .prop_map(
            |((speed, yaw, lift, lateral), rates, spins, (susp_rate, steer, drive, v), rough)| {
                Start {
                    speed,
                    yaw,
                    lift,
                    lateral,
                    rates,
                    spins,
                    susp_rate,
                    steer,
                    drive,
                    drive_value: v,
                    rough,
                }
            },
        )
}

proptest! {
    #![proptest_config(config(48))]

    /// 0.4 s from a random valid start: every step returns a finite state and outputs, or a
    /// `SimError::Diverged` (after which the run stops); never NaN, never another error.
    #[test]
    fn the_step_is_finite_or_a_typed_divergence(s in start()) {
        let terrain = match s.rough {
            None => Arc::new(Terrain::flat()),
            Some((d, amplitude, seed)) => {
                let hf = midpoint_displacement(6, d, 6.0, amplitude.max(1e-6), seed).unwrap();
                Arc::new(Terrain::on_heightfield(hf.with_origin([-3.0, -3.0]).unwrap()))
            }
        };
        let p = RobotParams::default();
        let mut sim = Simulator::new(&p, Effects::default(), terrain, 2e-3).unwrap();
        sim.place(0.0, 0.0, s.yaw, s.speed).unwrap();
        let mut st = *sim.state();
        st.0[POS + 2] += s.lift;
        st.0[VEL + 1] += s.lateral;
        for k in 0..3 {
            st.0[OMEGA + k] = s.rates[k];
        }
        for i in 0..WHEELS {
            st.0[SPIN_RATE + i] = s.spins[i];
            st.0[SUSP_RATE + i] = s.susp_rate;
        }
        sim.set_state(st).unwrap();
        let drive = match s.drive {
            0 => DriveCommand::SpeedControl { v_des: 4.0 * s.drive_value + 2.0 },
            1 => DriveCommand::Throttle(s.drive_value),
            2 => DriveCommand::LockRear,
            3 => DriveCommand::Coast,
            _ => DriveCommand::Torque(s.drive_value),
        };
        sim.set_drive(drive).unwrap();
        sim.set_steer(s.steer).unwrap();
        for k in 0..200 {
            match sim.step() {
                Ok(out) => {
                    let finite = out.specific_force.iter().chain(out.normal_force.iter())
                        .chain(out.tire_force.iter().flatten())
                        .all(|v| v.is_finite());
                    prop_assert!(finite, "step {}: outputs {:?}", k, out);
                    prop_assert!(sim.state().0.iter().all(|v| v.is_finite()),
                        "step {}: state {:?}", k, sim.state());
                }
                Err(SimError::Diverged { .. }) => break,
                Err(e) => prop_assert!(false, "step {}: untyped failure {}", k, e),
            }
        }
    }
}
