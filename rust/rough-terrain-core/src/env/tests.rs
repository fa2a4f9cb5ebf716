//! Contract tests of the environments: determinism, vector = single, the actuator mappings
//! against closed forms, the tasks' episode ends, and input errors.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::config::*;
use super::observation::{SCAN_OFFSET, TASK_OFFSET};
use super::outcome::NUM_TERMS;
use super::*;
use crate::closed_form::BrakingCase;
use crate::params::GRAVITY;
use crate::randomization::{Distribution, RandomizationConfig, TerrainMode, NUM_FACTORS};
use crate::terrain::Surface;

/// A reproducible action stream in [-1.2, 1.2]² (so that clipping is exercised).
fn actions(seed: u64, n: usize) -> Vec<[f32; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let mut a = [0f32; 2];
            for v in a.iter_mut() {
                *v = ((rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32) * 2.4 - 1.2;
            }
            // Mostly forward, so episodes last a while.
            a[0] = 0.5 * a[0] + 0.3;
            a
        })
        .collect()
}

/// Bits of a rollout: observations, rewards, (terminated, truncated) flags.
type Trace = (Vec<u32>, Vec<u64>, Vec<(bool, bool)>);

/// A rollout with manual NEXT_STEP autoreset.
fn rollout(env: &mut Env, seed: u64, acts: &[[f32; 2]]) -> Trace {
    let mut obs = vec![0f32; env.obs_dim()];
    env.reset(Some(seed), &ResetOptions::default(), &mut obs)
        .unwrap();
    let mut o = obs.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    let mut r = Vec::new();
    let mut f = Vec::new();
    let mut pending = false;
    for a in acts {
        if pending {
            env.reset(None, &ResetOptions::default(), &mut obs).unwrap();
            r.push(0f64.to_bits());
            f.push((false, false));
            pending = false;
        } else {
            let s = env.step(*a, &mut obs).unwrap();
            r.push(s.reward.to_bits());
            f.push((s.terminated, s.truncated));
            pending = s.terminated || s.truncated;
        }
        o.extend(obs.iter().map(|v| v.to_bits()));
    }
    (o, r, f)
}

fn randomized(task: TaskKind) -> EnvConfig {
    let mut c = EnvConfig::for_task(task);
    c.randomization = RandomizationConfig {
        distribution: Distribution::Normal { uncertainty: 0.2 },
        factors: None,
        terrain: TerrainMode::PerEpisode,
        effects: Vec::new(),
    };
    c.sensor.noise = true;
    // A 129² terrain: a quarter of the default's generation time (the debug-build tests).
    c.terrain.iterations = 7;
    c
}

#[test]
fn same_seed_same_bits_other_seed_other_rollout() {
    for task in TaskKind::ALL {
        let acts = actions(1, 150);
        let mut a = Env::new(randomized(task)).unwrap();
        let mut b = Env::new(randomized(task)).unwrap();
        let ra = rollout(&mut a, 42, &acts);
        let rb = rollout(&mut b, 42, &acts);
        assert_eq!(ra, rb, "{task:?}");
        // At least one episode ended and was reset within the 150 steps.
        assert!(
            ra.2.iter().any(|f| f.0 || f.1),
            "{task:?}: no episode ended"
        );
        let rc = rollout(&mut b, 43, &acts);
        assert_ne!(ra.0, rc.0, "{task:?}");
    }
}

#[test]
fn vector_env_equals_single_envs_bit_for_bit() {
    let n = 4;
    let steps = 120;
    for task in [TaskKind::Braking, TaskKind::Turning, TaskKind::Ditch] {
        let cfg = randomized(task);
        let per_env: Vec<Vec<[f32; 2]>> = (0..n).map(|i| actions(100 + i as u64, steps)).collect();
        let singles: Vec<_> = (0..n)
            .map(|i| {
                let mut e = Env::new(cfg.clone()).unwrap();
                rollout(&mut e, 7 + i as u64, &per_env[i])
            })
            .collect();
        for threads in [1, 3] {
            let mut v = VectorEnv::new(cfg.clone(), n, Some(threads)).unwrap();
            let dim = v.obs_dim();
            let mut obs = vec![0f32; n * dim];
            let mut reward = vec![0f64; n];
            let mut term = vec![false; n];
            let mut trunc = vec![false; n];
            let mut terms = vec![0f64; n * NUM_TERMS];
            let mut reset = vec![false; n];
            let mut factors = vec![0f64; n * NUM_FACTORS];
            let mut end = vec![0u8; n];
            macro_rules! buf {
                () => {
                    VectorBuffers {
                        obs: &mut obs,
                        reward: &mut reward,
                        terminated: &mut term,
                        truncated: &mut trunc,
                        terms: &mut terms,
                        reset: &mut reset,
                        factors: &mut factors,
                        end: &mut end,
                    }
                };
            }
            let seeds: Vec<Option<u64>> = (0..n).map(|i| Some(7 + i as u64)).collect();
            v.reset(&seeds, &ResetOptions::default(), None, &mut buf!())
                .unwrap();
            let mut got: Vec<Trace> = (0..n)
                .map(|i| {
                    (
                        obs[i * dim..(i + 1) * dim]
                            .iter()
                            .map(|x| x.to_bits())
                            .collect(),
                        Vec::new(),
                        Vec::new(),
                    )
                })
                .collect();
            for k in 0..steps {
                let flat: Vec<f32> = per_env.iter().flat_map(|acts| acts[k]).collect();
                v.step(&flat, &mut buf!()).unwrap();
                for (i, g) in got.iter_mut().enumerate() {
                    g.0.extend(obs[i * dim..(i + 1) * dim].iter().map(|x| x.to_bits()));
                    g.1.push(reward[i].to_bits());
                    g.2.push((term[i], trunc[i]));
                    if reset[i] {
                        assert_eq!(reward[i], 0.0);
                        assert_eq!(
                            &factors[i * NUM_FACTORS..(i + 1) * NUM_FACTORS],
                            &v.env(i).sample().unwrap().factors
                        );
                    }
                }
            }
            for i in 0..n {
                assert_eq!(
                    got[i], singles[i],
                    "{task:?}, sub-env {i}, {threads} threads"
                );
            }
        }
    }
}

fn flat_far(task: TaskKind) -> EnvConfig {
    let mut c = EnvConfig::for_task(task);
    c.terrain.ground = GroundKind::Flat;
    c.task_settings.obstacle_range = [40.0, 40.0];
    c.task_settings.obstacle_offset = [0.0, 0.0];
    c.termination.area = [-1.0, 60.0, -3.0, 3.0];
    c.time_limit = 8.0;
    c
}

fn lock_brake_distance(c: EnvConfig, v0: f64) -> (f64, f64) {
    let mut env = Env::new(c).unwrap();
    let mut obs = vec![0f32; env.obs_dim()];
    let opts = ResetOptions {
        speed: Some(v0),
        ..Default::default()
    };
    env.reset(Some(1), &opts, &mut obs).unwrap();
    let v_start = obs[0] as f64;
    let end = loop {
        let r = env.step([-1.0, 0.0], &mut obs).unwrap();
        if r.terminated || r.truncated {
            break r.end;
        }
    };
    assert_eq!(end, EndReason::Stopped, "v0 {v0}");
    (env.status().unwrap().distance, v_start)
}

#[test]
fn lock_brake_stops_within_the_closed_form_distance() {
    // Appendix B.2 (closed_form.rs): the rigid robot locking its rear wheels stops in
    // V² / (2 d). Through the environment's lock-brake mapping, the near-rigid robot of
    // section 4.3.2 (validation::stiff_robot) must agree within 3 %, with the sliding ratio
    // the Magic Formula realises for the locked tires.
    let base = crate::params::RobotParams::default();
    let stiff = crate::validation::stiff_robot(&base, 1.0).unwrap();
    for v0 in [3.0, 4.5] {
        let mut c = flat_far(TaskKind::Braking);
        c.drive = DriveMapping::LockBrake;
        c.params = stiff.clone();
        c.physics_dt = crate::validation::STIFF_DT;
        let (x, v_start) = lock_brake_distance(c, v0);
        let mu = crate::validation::realised_sliding_friction(&stiff, v_start).unwrap();
        let expect = BrakingCase::from_params(&stiff, mu, v_start)
            .stopping_distance()
            .unwrap();
        assert!(
            (x / expect - 1.0).abs() < 0.03,
            "v0 {v0}: {x} vs closed form {expect}"
        );
    }
    // The compliant robot through the environment stops like the braking maneuver
    // (section 4.2.1) from the same speed.
    let mut c = flat_far(TaskKind::Braking);
    c.drive = DriveMapping::LockBrake;
    let (x, v_start) = lock_brake_distance(c, 4.0);
    let m = crate::maneuvers::braking(
        &base,
        crate::vehicle::Effects::default(),
        std::sync::Arc::new(crate::terrain::Terrain::flat()),
        &crate::maneuvers::BrakingConfig {
            speed: v_start,
            settle_time: 0.1,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(m.stopped);
    assert!(
        (x / m.stopping_distance - 1.0).abs() < 0.03,
        "{x} vs maneuver {}",
        m.stopping_distance
    );
}

#[test]
fn throttle_runs_to_the_motor_curve_free_speed() {
    // DriveCommand::Throttle(u): the motor torque τ_stall (u - ω/ω₀) vanishes at ω = u ω₀, so
    // without rolling resistance the robot runs up to v = u ω₀ r (drive.rs closed form).
    let mut c = flat_far(TaskKind::Bump);
    c.task_settings.speed = [2.0, 2.0];
    let p = c.params.clone();
    let mut env = Env::new(c).unwrap();
    let mut obs = vec![0f32; env.obs_dim()];
    env.reset(Some(3), &ResetOptions::default(), &mut obs)
        .unwrap();
    let u = 0.4f32;
    // Linear in ω, the motor law gives M_eff dv/dt = (τ_stall / r)(u - v / (ω₀ r)), so v relaxes
    // exponentially to v_free = u ω₀ r with τ = M_eff r² ω₀ / τ_stall, M_eff = M + 4 I_s / r².
    // The wheels roll on their loaded radius r = r₀ - F_z / k_t (wheel.rs: the contact point
    // sets the rolling radius), 2 % under the unloaded 0.061 m.
    let r = p.wheel.radius - p.total_mass() * GRAVITY / 4.0 / p.tire.stiffness;
    let v_free = u as f64 * p.drive.no_load_speed * r;
    let m_eff = p.total_mass() + 4.0 * p.wheel.spin_inertia / (r * r);
    let tau = m_eff * r * r * p.drive.no_load_speed / p.drive.stall_torque;
    let v0 = obs[0] as f64;
    for k in 1..=350 {
        let res = env.step([u, 0.0], &mut obs).unwrap();
        assert!(!res.terminated && !res.truncated, "{res:?}");
        if k % 50 == 0 {
            let t = k as f64 * env.control_dt();
            let expect = v_free - (v_free - v0) * (-t / tau).exp();
            assert!(
                (obs[0] as f64 / expect - 1.0).abs() < 0.01,
                "t {t}: {} vs {expect}",
                obs[0]
            );
        }
    }
    // Wheel speeds are v / r (the drive slip is small at this torque).
    for w in &obs[11..15] {
        assert!(
            (*w as f64 * r / obs[0] as f64 - 1.0).abs() < 0.005,
            "{w} at {}",
            obs[0]
        );
    }
}

#[test]
fn steering_gives_the_kinematic_yaw_rate_at_low_speed() {
    // u = 0.5 commands δ = 0.5 · max_angle; at 1 m/s the robot turns at v tan δ / L.
    let mut c = flat_far(TaskKind::Bump);
    c.task_settings.speed = [1.0, 1.0];
    let p = c.params.clone();
    let mut env = Env::new(c).unwrap();
    let mut obs = vec![0f32; env.obs_dim()];
    env.reset(Some(3), &ResetOptions::default(), &mut obs)
        .unwrap();
    let throttle = (1.0 / (p.drive.no_load_speed * p.wheel.radius)) as f32;
    for _ in 0..50 {
        env.step([throttle, 0.5], &mut obs).unwrap();
    }
    let delta = 0.5 * p.steering.max_angle;
    assert!(
        (obs[19] as f64 - delta).abs() < 1e-3,
        "servo angle {}",
        obs[19]
    );
    let expect = obs[0] as f64 * delta.tan() / p.geometry.wheelbase;
    assert!(
        (obs[7] as f64 / expect - 1.0).abs() < 0.05,
        "{} vs {expect}",
        obs[7]
    );
}

#[test]
fn observation_at_steady_running_on_flat_ground() {
    let c = flat_far(TaskKind::Ramp);
    let mut env = Env::new(c).unwrap();
    let mut obs = vec![0f32; env.obs_dim()];
    env.reset(
        Some(0),
        &ResetOptions {
            speed: Some(3.0),
            ..Default::default()
        },
        &mut obs,
    )
    .unwrap();
    assert!((obs[0] - 3.0).abs() < 0.02);
    assert!(obs[3].abs() < 1e-3 && obs[4].abs() < 1e-3);
    // A level robot's accelerometer reads +1 g on z (to a converter count).
    assert!((obs[10] as f64 - GRAVITY).abs() < 0.05, "{}", obs[10]);
    // The ramp spans the path: lateral features at their bounds; range ~40 m clipped to 10.
    assert_eq!(obs[TASK_OFFSET], 10.0);
    assert_eq!(obs[TASK_OFFSET + 1], 10.0);
    assert_eq!(obs[TASK_OFFSET + 2], -10.0);
    // Flat ground: the whole scan reads 0.
    assert!(obs[SCAN_OFFSET..].iter().all(|h| *h == 0.0));
    // The scan sees the ramp when it is within reach: each point reads the ramp's profile
    // h (x - x0) / L at its x (flat ground, level robot, heading +x).
    let opts = ResetOptions {
        speed: Some(1.0),
        obstacle_range: Some(0.5),
        ..Default::default()
    };
    env.reset(Some(0), &opts, &mut obs).unwrap();
    let sim = env.simulator().unwrap();
    let ramp = sim.terrain().obstacles()[0];
    let (x0, x1) = (ramp.x_start(), ramp.x_end());
    let x_cg = sim.state().position()[0];
    let sc = env.config().scan.clone();
    let rp = &env.config().task_settings.obstacles.ramp;
    let mut seen = 0;
    for r in 0..sc.rows {
        let x = x_cg + sc.start + r as f64 * sc.spacing_x;
        let expect = if x >= x0 && x <= x1 {
            rp.height * (x - x0) / rp.length
        } else {
            0.0
        };
        seen += (expect > 0.0) as usize;
        for c in 0..sc.cols {
            let h = obs[SCAN_OFFSET + r * sc.cols + c] as f64;
            // The body yaws by under 1e-4 rad: lateral points move by < 0.1 mm.
            assert!(
                (h - expect).abs() < 2e-4,
                "row {r} col {c}: {h} vs {expect}"
            );
        }
    }
    assert!(seen >= 2);
}

#[test]
fn observations_stay_within_bounds_in_random_rollouts() {
    for task in TaskKind::ALL {
        let mut env = Env::new(randomized(task)).unwrap();
        let mut obs = vec![0f32; env.obs_dim()];
        let acts = actions(9, 200);
        let mut pending = true;
        let mut seed = 0;
        for a in acts {
            if pending {
                env.reset(Some(seed), &ResetOptions::default(), &mut obs)
                    .unwrap();
                seed += 1;
                pending = false;
            } else {
                let r = env.step(a, &mut obs).unwrap();
                pending = r.terminated || r.truncated;
                assert!(r.reward.is_finite());
            }
            let l = env.layout();
            for (i, v) in obs.iter().enumerate() {
                assert!(
                    v.is_finite() && *v >= l.low()[i] && *v <= l.high()[i],
                    "{task:?} {}: {v}",
                    l.names()[i]
                );
            }
        }
    }
}

#[test]
fn braking_collision_and_stop() {
    // Full throttle at a wall 1 m ahead: collision at about t = range / v.
    let mut c = EnvConfig::for_task(TaskKind::Braking);
    c.terrain.ground = GroundKind::Flat;
    let mut env = Env::new(c.clone()).unwrap();
    let mut obs = vec![0f32; env.obs_dim()];
    let opts = ResetOptions {
        speed: Some(4.0),
        obstacle_range: Some(1.0),
        obstacle_offset: Some(0.0),
        ..Default::default()
    };
    env.reset(Some(0), &opts, &mut obs).unwrap();
    let range = obs[TASK_OFFSET] as f64;
    let mut last = None;
    for _ in 0..100 {
        let r = env.step([1.0, 0.0], &mut obs).unwrap();
        if r.terminated {
            last = Some(r);
            break;
        }
    }
    let r = last.expect("ended");
    assert_eq!(r.end, EndReason::Collision);
    let t = env.status().unwrap().time;
    // At 4 m/s or faster the gap closes within range / 4 + one control step.
    assert!(
        t <= range / 4.0 + 0.02 + 1e-9 && t >= range / 6.0,
        "{t} for range {range}"
    );
    assert_eq!(
        env.reward_terms()[super::outcome::TERM_FAILURE],
        -c.rewards.failure
    );
    // Stepping after the end is an error until reset.
    let err = env.step([0.0, 0.0], &mut obs).unwrap_err();
    assert!(err.to_string().contains("reset"), "{err}");
    // The same start, braking hard through the motor, stops before a wall 4.5 m ahead. (Full
    // reverse throttle plugs the motor: the rear wheels spin backwards and slide, about
    // 2.3 m/s² from 4 m/s, so 3.5 m.)
    let opts = ResetOptions {
        obstacle_range: Some(4.5),
        ..opts
    };
    env.reset(Some(0), &opts, &mut obs).unwrap();
    let mut ret = 0.0;
    loop {
        let r = env.step([-1.0, 0.0], &mut obs).unwrap();
        ret += r.reward;
        if r.terminated || r.truncated {
            assert_eq!(r.end, EndReason::Stopped);
            break;
        }
    }
    assert!(ret > 0.0, "{ret}");
}

#[test]
fn open_loop_nominal_command_completes_the_turn_both_ways() {
    // On flat ground with the nominal robot, replaying the thesis's open-loop steer command at
    // the control rate with a free-running throttle (the nominal holds its speed with eq. 3.2)
    // must follow the nominal path (eq. 4.1 error under 2 %), clear the
    // obstacle and complete the turn, to the left and (mirrored) to the right.
    let mut c = EnvConfig::for_task(TaskKind::Turning);
    c.terrain.ground = GroundKind::Flat;
    let p = c.params.clone();
    let ts = c.task_settings.clone();
    let mut env = Env::new(c).unwrap();
    let mut obs = vec![0f32; env.obs_dim()];
    let throttle = (4.0 / (p.drive.no_load_speed * p.wheel.radius)) as f32;
    for (dir, sign) in [(TurnDirection::Left, 1.0), (TurnDirection::Right, -1.0)] {
        let opts = ResetOptions {
            turn_direction: Some(dir),
            ..Default::default()
        };
        env.reset(Some(5), &opts, &mut obs).unwrap();
        let dt = env.control_dt();
        let mut k = 0;
        let end = loop {
            // The command at the middle of the control period, held over it.
            let t = (k as f64 + 0.5) * dt;
            let delta = crate::actuators::step_steer_command(
                t,
                ts.theta_max,
                0.0,
                ts.rise_time,
                ts.hold_time,
            );
            let a = [throttle, (sign * delta / p.steering.max_angle) as f32];
            let r = env.step(a, &mut obs).unwrap();
            k += 1;
            if r.terminated || r.truncated {
                break r.end;
            }
        };
        assert_eq!(end, EndReason::TurnCompleted, "{dir:?}");
        let st = env.status().unwrap();
        assert!(
            st.path_error < 0.02,
            "{dir:?}: path error {}",
            st.path_error
        );
        assert!((st.heading_change * sign - std::f64::consts::FRAC_PI_2).abs() < 0.3);
    }
}

#[test]
fn ditch_outcomes_follow_table_3_2() {
    // Table 3.2: the negative obstacle is crossed at 1.4 and 7.4 m/s and not at 3.2 m/s. The
    // policy holds the approach speed like eq. 3.2: free-running throttle plus a proportional
    // correction, saturated (the validation runs' speed controller, through the ESC).
    let c = EnvConfig::for_task(TaskKind::Ditch);
    let p = c.params.clone();
    let mut env = Env::new(c).unwrap();
    let mut obs = vec![0f32; env.obs_dim()];
    for (v, success) in [(1.4, true), (3.2, false), (7.4, true)] {
        let opts = ResetOptions {
            speed: Some(v),
            ..Default::default()
        };
        env.reset(Some(0), &opts, &mut obs).unwrap();
        let u0 = v / (p.drive.no_load_speed * p.wheel.radius);
        let end = loop {
            let u = (u0 + 2.0 * (v - obs[0] as f64)).clamp(-1.0, 1.0) as f32;
            let r = env.step([u, 0.0], &mut obs).unwrap();
            if r.terminated || r.truncated {
                break r.end;
            }
        };
        assert_eq!(end == EndReason::Cleared, success, "{v} m/s: {end:?}");
        if !success {
            assert!(end.is_failure(), "{end:?}");
        }
    }
}

#[test]
fn time_limit_truncates_and_divergence_truncates_with_a_reason() {
    let mut c = flat_far(TaskKind::Bump);
    c.time_limit = 0.5;
    let mut env = Env::new(c).unwrap();
    let mut obs = vec![0f32; env.obs_dim()];
    env.reset(Some(0), &ResetOptions::default(), &mut obs)
        .unwrap();
    // Steps with a constant action until the episode ends: its last result and the count.
    let run_to_end = |env: &mut Env, action: [f32; 2], obs: &mut [f32]| {
        let mut n = 0;
        loop {
            let r = env.step(action, obs).unwrap();
            n += 1;
            if r.terminated || r.truncated {
                break (r, n);
            }
        }
    };
    let (r, n) = run_to_end(&mut env, [0.4, 0.0], &mut obs);
    assert!(r.truncated && !r.terminated && r.end == EndReason::TimeLimit);
    assert_eq!(n, 25);

    // A tire 10⁵ times too stiff for a 4 ms step: the integrator blows up within a few control
    // steps.
    let mut c = flat_far(TaskKind::Bump);
    c.physics_dt = 0.004;
    c.settle_time = 0.0;
    c.params.tire.stiffness = 6.0e8;
    let mut env = Env::new(c).unwrap();
    let mut obs = vec![0f32; env.obs_dim()];
    env.reset(Some(0), &ResetOptions::default(), &mut obs)
        .unwrap();
    let (r, steps) = run_to_end(&mut env, [0.5, 0.0], &mut obs);
    eprintln!("diverged after {steps} control steps");
    assert!(
        r.truncated && !r.terminated && r.end == EndReason::Diverged,
        "{r:?}"
    );
    assert!(r.reward.is_finite());
    let st = env.status().unwrap();
    assert!(st.divergence.unwrap().contains("diverged"));
    assert!(obs.iter().all(|v| v.is_finite()));
}

#[test]
fn options_pin_what_they_name_and_bad_inputs_are_errors() {
    let mut c = randomized(TaskKind::Braking);
    c.sensor.noise = false;
    let mut env = Env::new(c).unwrap();
    let mut obs = vec![0f32; env.obs_dim()];
    let mut opts = ResetOptions {
        speed: Some(3.25),
        roughness: Some(2.2),
        ..Default::default()
    };
    opts.factors.insert("ground_friction".into(), 0.6);
    opts.params
        .insert("suspension.stiffness".into(), serde_json::json!(650.0));
    env.reset(Some(4), &opts, &mut obs).unwrap();
    let s = *env.sample().unwrap();
    assert_eq!(s.speed, 3.25);
    assert_eq!(s.factors[NUM_FACTORS - 1], 2.2);
    assert_eq!(s.factors[9], 0.6);
    let params = &env.simulator().unwrap().model().params;
    assert_eq!(params.tire.friction, 0.6);
    assert_eq!(params.suspension.stiffness, 650.0);
    // The other factors were drawn as without the pins (every draw is made).
    let mut other = Env::new(randomized(TaskKind::Braking)).unwrap();
    other
        .reset(Some(4), &ResetOptions::default(), &mut obs)
        .unwrap();
    let t = other.sample().unwrap();
    assert_eq!(s.factors[..9], t.factors[..9]);
    assert_eq!(s.obstacle_range, t.obstacle_range);

    for a in [[f32::NAN, 0.0], [0.0, f32::INFINITY]] {
        let err = env.step(a, &mut obs).unwrap_err().to_string();
        assert!(err.contains("action[") && err.contains("finite"), "{err}");
    }
    let err = Env::check_action(&[0.0; 3]).unwrap_err().to_string();
    assert!(err.contains("2 entries"), "{err}");
    let mut short = vec![0f32; 3];
    assert!(env
        .step([0.0, 0.0], &mut short)
        .unwrap_err()
        .to_string()
        .contains("obs"));
    let mut bad = ResetOptions::default();
    bad.params
        .insert("body.mass".into(), serde_json::json!(-1.0));
    let err = env.reset(None, &bad, &mut obs).unwrap_err().to_string();
    assert!(err.contains("body.mass"), "{err}");
    let mut bad = ResetOptions::default();
    bad.factors.insert("terrain_roughness".into(), 3.2);
    let err = env.reset(None, &bad, &mut obs).unwrap_err().to_string();
    assert!(err.contains("terrain_roughness"), "{err}");
}

#[test]
fn fixed_terrain_mode_reuses_the_terrain() {
    let mut c = EnvConfig::for_task(TaskKind::Braking);
    c.randomization.terrain = TerrainMode::Fixed { seed: 77 };
    let mut env = Env::new(c).unwrap();
    let mut obs = vec![0f32; env.obs_dim()];
    let mut seen = Vec::new();
    for seed in 0..3 {
        env.reset(Some(seed), &ResetOptions::default(), &mut obs)
            .unwrap();
        assert_eq!(env.sample().unwrap().terrain_seed, 77);
        let t = env.simulator().unwrap().terrain().clone();
        seen.push(t.height(1.3, 0.7));
    }
    assert!(seen.iter().all(|h| h.to_bits() == seen[0].to_bits()));
    // Per-episode terrain: another seed, another terrain.
    let mut env = Env::new(EnvConfig::for_task(TaskKind::Braking)).unwrap();
    env.reset(Some(0), &ResetOptions::default(), &mut obs)
        .unwrap();
    let h0 = env.simulator().unwrap().terrain().height(1.3, 0.7);
    env.reset(Some(1), &ResetOptions::default(), &mut obs)
        .unwrap();
    let h1 = env.simulator().unwrap().terrain().height(1.3, 0.7);
    assert_ne!(h0, h1);
}

#[test]
fn vector_env_checks_its_inputs() {
    let mut v = VectorEnv::new(EnvConfig::for_task(TaskKind::Bump), 2, Some(1)).unwrap();
    let dim = v.obs_dim();
    let mut obs = vec![0f32; 2 * dim];
    let mut reward = vec![0f64; 2];
    let mut term = vec![false; 2];
    let mut trunc = vec![false; 2];
    let mut terms = vec![0f64; 2 * NUM_TERMS];
    let mut reset = vec![false; 2];
    let mut factors = vec![0f64; 2 * NUM_FACTORS];
    let mut end = vec![0u8; 2];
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
    let err = v.step(&[0.0; 4], &mut buf).unwrap_err().to_string();
    assert!(err.contains("reset"), "{err}");
    v.reset(
        &[Some(0), Some(1)],
        &ResetOptions::default(),
        None,
        &mut buf,
    )
    .unwrap();
    assert!(buf.reset.iter().all(|r| *r));
    let err = v.step(&[0.0; 3], &mut buf).unwrap_err().to_string();
    assert!(err.contains("(2, 2)"), "{err}");
    let err = v
        .step(&[0.0, 0.0, f32::NAN, 0.0], &mut buf)
        .unwrap_err()
        .to_string();
    assert!(err.contains("actions[1, 0]"), "{err}");
    // A partial reset leaves the other sub-environment alone.
    v.step(&[0.5, 0.0, 0.5, 0.0], &mut buf).unwrap();
    let before = buf.obs[dim..].to_vec();
    v.reset(
        &[Some(5), None],
        &ResetOptions::default(),
        Some(&[true, false]),
        &mut buf,
    )
    .unwrap();
    assert_eq!(buf.reset, &[true, false]);
    assert_eq!(&buf.obs[dim..], &before[..]);
    assert!(VectorEnv::new(EnvConfig::for_task(TaskKind::Bump), 0, None).is_err());
}

/// Index of `unmodelled.<effect>.<param>` in `EpisodeSample::effects` (registry order).
fn effect_slot(effect: &str, param: &str) -> usize {
    crate::unmodelled::registry()
        .iter()
        .flat_map(|e| e.params.iter().map(move |p| (e.name, p.name)))
        .position(|(e, p)| e == effect && p == param)
        .expect("a registry parameter")
}

fn with_effect_draws(task: TaskKind) -> EnvConfig {
    use crate::randomization::{EffectDistribution, EffectDraw};
    let mut c = randomized(task);
    c.randomization.effects = vec![
        EffectDraw {
            param: "unmodelled.drive_latency.delay".into(),
            distribution: EffectDistribution::Uniform {
                low: 0.01,
                high: 0.05,
            },
        },
        EffectDraw {
            param: "unmodelled.battery_sag.fraction".into(),
            distribution: EffectDistribution::Normal {
                mean: 0.15,
                std: 0.1,
            },
        },
    ];
    c
}

#[test]
fn effect_draws_leave_the_other_draws_and_are_pinned_by_params() {
    let delay = effect_slot("drive_latency", "delay");
    let sag = effect_slot("battery_sag", "fraction");
    let mut plain = Env::new(randomized(TaskKind::Bump)).unwrap();
    let mut drawn = Env::new(with_effect_draws(TaskKind::Bump)).unwrap();
    let mut again = Env::new(with_effect_draws(TaskKind::Bump)).unwrap();
    let mut obs = vec![0f32; plain.obs_dim()];
    let mut delays = Vec::new();
    for seed in 0..6 {
        plain
            .reset(Some(seed), &ResetOptions::default(), &mut obs)
            .unwrap();
        drawn
            .reset(Some(seed), &ResetOptions::default(), &mut obs)
            .unwrap();
        again
            .reset(Some(seed), &ResetOptions::default(), &mut obs)
            .unwrap();
        let (p, d, a) = (
            *plain.sample().unwrap(),
            *drawn.sample().unwrap(),
            *again.sample().unwrap(),
        );
        // Every other draw of the episode is as without effect draws.
        assert_eq!(p.factors, d.factors, "seed {seed}");
        assert_eq!(
            (
                p.speed,
                p.obstacle_range,
                p.obstacle_width,
                p.obstacle_offset
            ),
            (
                d.speed,
                d.obstacle_range,
                d.obstacle_width,
                d.obstacle_offset
            )
        );
        assert_eq!(
            (p.turn_direction, p.terrain_seed),
            (d.turn_direction, d.terrain_seed)
        );
        assert!(p.effects.iter().all(|v| *v == 0.0), "seed {seed}");
        // Only the drawn parameters moved, inside their ranges, the same for the same seed.
        for (k, v) in d.effects.iter().enumerate() {
            if k != delay && k != sag {
                assert_eq!(*v, 0.0, "seed {seed}, slot {k}");
            }
        }
        assert!(
            (0.01..=0.05).contains(&d.effects[delay]),
            "{}",
            d.effects[delay]
        );
        assert!((0.0..=2.0).contains(&d.effects[sag]), "{}", d.effects[sag]);
        assert_eq!(d.effects, a.effects);
        // The simulator runs with the drawn values.
        let model = &drawn.simulator().unwrap().model().params.unmodelled;
        assert_eq!(model.values(), d.effects);
        delays.push(d.effects[delay]);
    }
    delays.sort_by(f64::total_cmp);
    delays.dedup();
    assert_eq!(delays.len(), 6, "a new draw each episode");

    let mut opts = ResetOptions::default();
    opts.params.insert(
        "unmodelled.drive_latency.delay".into(),
        serde_json::json!(0.125),
    );
    drawn.reset(Some(3), &opts, &mut obs).unwrap();
    let pinned = *drawn.sample().unwrap();
    assert_eq!(pinned.effects[delay], 0.125);
    again
        .reset(Some(3), &ResetOptions::default(), &mut obs)
        .unwrap();
    assert_eq!(pinned.effects[sag], again.sample().unwrap().effects[sag]);
}

#[test]
fn effect_draws_are_checked_and_absent_from_a_config_without_them() {
    use crate::randomization::EffectDistribution;
    let json = serde_json::to_value(&randomized(TaskKind::Bump).randomization).unwrap();
    assert!(json.get("effects").is_none(), "{json}");
    let back: RandomizationConfig = serde_json::from_value(json).unwrap();
    assert!(back.effects.is_empty());
    let bad = |k: usize, param: &str, dist: EffectDistribution| {
        let mut c = with_effect_draws(TaskKind::Bump);
        c.randomization.effects[k].param = param.into();
        c.randomization.effects[k].distribution = dist;
        Env::new(c).map(|_| ()).unwrap_err().to_string()
    };
    let u = |low, high| EffectDistribution::Uniform { low, high };
    let err = bad(1, "unmodelled.drive_latency.lag", u(0.0, 0.1));
    assert!(
        err.contains("randomization.effects[1].param") && err.contains("lag"),
        "{err}"
    );
    let err = bad(1, "unmodelled.drive_latency.delay", u(0.0, 0.1));
    assert!(err.contains("drawn twice"), "{err}");
    let err = bad(0, "unmodelled.drive_latency.delay", u(-0.01, 0.1));
    assert!(
        err.contains("randomization.effects[0].low") && err.contains("-0.01"),
        "{err}"
    );
    let err = bad(0, "unmodelled.drive_latency.delay", u(0.1, 0.05));
    assert!(err.contains("randomization.effects[0].high"), "{err}");
    let err = bad(0, "unmodelled.drive_latency.delay", u(0.0, f64::NAN));
    assert!(
        err.contains("randomization.effects[0].high") && err.contains("NaN"),
        "{err}"
    );
    let normal = EffectDistribution::Normal {
        mean: 0.02,
        std: 0.0,
    };
    let err = bad(0, "unmodelled.drive_latency.delay", normal);
    assert!(err.contains("randomization.effects[0].std"), "{err}");
    // A sensor frequency above the physics step's Nyquist frequency at the range's upper end.
    let err = bad(0, "unmodelled.mount_resonance.frequency", u(0.0, 900.0));
    assert!(err.contains("mount_resonance"), "{err}");
}

/// The vector buffers of `n` sub-environments of `dim` entries, owned.
struct OwnedBuffers {
    obs: Vec<f32>,
    reward: Vec<f64>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    terms: Vec<f64>,
    reset: Vec<bool>,
    factors: Vec<f64>,
    end: Vec<u8>,
}

impl OwnedBuffers {
    fn new(n: usize, dim: usize) -> Self {
        Self {
            obs: vec![0.0; n * dim],
            reward: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            terms: vec![0.0; n * NUM_TERMS],
            reset: vec![false; n],
            factors: vec![0.0; n * NUM_FACTORS],
            end: vec![0; n],
        }
    }

    fn view(&mut self) -> VectorBuffers<'_> {
        VectorBuffers {
            obs: &mut self.obs,
            reward: &mut self.reward,
            terminated: &mut self.terminated,
            truncated: &mut self.truncated,
            terms: &mut self.terms,
            reset: &mut self.reset,
            factors: &mut self.factors,
            end: &mut self.end,
        }
    }
}

#[test]
fn a_diverged_autoreset_truncates_only_its_sub_environment() {
    // The issue's case: a tire damper 1000 times too strong. Seeded 3, both sub-environments
    // roll over at the first step, and both autoresets diverge in the run-up.
    let mut c = EnvConfig::for_task(TaskKind::Braking);
    c.params
        .set("tire.damping", serde_json::json!(2e4))
        .unwrap();
    let mut v = VectorEnv::new(c, 2, Some(1)).unwrap();
    let dim = v.obs_dim();
    let mut b = OwnedBuffers::new(2, dim);
    v.reset(
        &[Some(3), Some(3)],
        &ResetOptions::default(),
        None,
        &mut b.view(),
    )
    .unwrap();
    v.step(&[0.0; 4], &mut b.view()).unwrap();
    assert_eq!(b.end, [EndReason::Rollover as u8; 2]);
    let last = b.obs.clone();
    // Was an error for the whole call (DivergenceError in Python).
    v.step(&[0.0; 4], &mut b.view()).unwrap();
    assert_eq!(b.end, [EndReason::Diverged as u8; 2]);
    assert_eq!(b.truncated, [true, true]);
    assert_eq!(b.terminated, [false, false]);
    assert_eq!(b.reset, [false, false]);
    assert_eq!(b.reward, [0.0, 0.0]);
    assert!(b.terms.iter().all(|t| *t == 0.0));
    assert_eq!(b.obs, last, "the last valid observation");
    for i in 0..2 {
        let s = v.env(i).status().unwrap();
        assert_eq!(s.end, EndReason::Diverged);
        assert!(s.divergence.unwrap().contains("diverged"));
        assert!(v.needs_reset(i));
    }
    // The next call tries a fresh reset on the continued stream (not the same draws again).
    let first = *v.env(0).sample().unwrap();
    v.step(&[0.0; 4], &mut b.view()).unwrap();
    assert_ne!(v.env(0).sample().unwrap().terrain_seed, first.terrain_seed);
}

#[test]
fn a_diverged_explicit_reset_marks_its_sub_environment_for_reset() {
    let mut v = VectorEnv::new(EnvConfig::for_task(TaskKind::Braking), 2, Some(2)).unwrap();
    let dim = v.obs_dim();
    let mut b = OwnedBuffers::new(2, dim);
    v.reset(
        &[Some(1), Some(2)],
        &ResetOptions::default(),
        None,
        &mut b.view(),
    )
    .unwrap();
    v.step(&[0.5, 0.0, 0.5, 0.0], &mut b.view()).unwrap();
    let before = b.obs.clone();
    // A tire 10^5 times too stiff diverges in the first step of the run-up.
    let stiff = ResetOptions::from_json(r#"{"params": {"tire.stiffness": 1e8}}"#).unwrap();
    v.reset(
        &[Some(7), None],
        &stiff,
        Some(&[true, false]),
        &mut b.view(),
    )
    .unwrap();
    assert_eq!(b.end[0], EndReason::Diverged as u8);
    assert_eq!((b.truncated[0], b.reset[0]), (true, false));
    assert_eq!(&b.obs[..dim], &before[..dim], "the last valid observation");
    assert_eq!(&b.obs[dim..], &before[dim..], "masked out: untouched");
    assert!(v.needs_reset(0) && !v.needs_reset(1));
    let s = v.env(0).status().unwrap();
    assert_eq!((s.end, s.steps), (EndReason::Diverged, 0));
    assert!(s.divergence.unwrap().contains("diverged"));
    // The next step resets sub-environment 0 (default options) and steps sub-environment 1.
    v.step(&[0.5, 0.0, 0.5, 0.0], &mut b.view()).unwrap();
    assert_eq!(b.reset, [true, false]);
    assert_eq!(b.end, [EndReason::Running as u8; 2]);
    assert_eq!(v.env(0).status().unwrap().steps, 0);
    assert_eq!(v.env(1).status().unwrap().steps, 2);
    // Other errors still fail the call.
    let bad = ResetOptions::from_json(r#"{"params": {"tire.stiffness": -1}}"#).unwrap();
    let err = v
        .reset(&[None, None], &bad, None, &mut b.view())
        .unwrap_err();
    assert!(err.to_string().contains("tire.stiffness"), "{err}");
    // A single environment still raises, and reports the divergence.
    let mut env = Env::new(EnvConfig::for_task(TaskKind::Braking)).unwrap();
    let mut obs = vec![0f32; dim];
    let err = env.reset(Some(7), &stiff, &mut obs).unwrap_err();
    assert!(matches!(err, crate::SimError::Diverged { .. }));
    assert_eq!(env.status().unwrap().end, EndReason::Diverged);
    assert!(obs.iter().all(|o| *o == 0.0), "no valid observation yet");
    let err = env.step([0.0, 0.0], &mut obs).unwrap_err().to_string();
    assert!(err.contains("diverged"), "{err}");
}

#[test]
fn an_obstacle_at_or_behind_the_front_is_rejected() {
    // Was accepted, and the traverse counted as an immediate success.
    let mut env = Env::new(EnvConfig::for_task(TaskKind::Bump)).unwrap();
    let mut obs = vec![0f32; env.obs_dim()];
    for range in [-1.0, 0.0] {
        let opts = ResetOptions {
            obstacle_range: Some(range),
            ..Default::default()
        };
        let err = env.reset(Some(0), &opts, &mut obs).unwrap_err().to_string();
        assert!(err.contains("options.obstacle_range"), "{err}");
        let json = format!(r#"{{"obstacle_range": {range}}}"#);
        let err = ResetOptions::from_json(&json).unwrap_err().to_string();
        assert!(err.contains("options.obstacle_range"), "{err}");
    }
    assert!(env.status().is_none(), "no episode started");
    let mut c = EnvConfig::for_task(TaskKind::Ramp);
    c.task_settings.obstacle_range = [-2.0, 3.0];
    let err = Env::new(c).unwrap_err().to_string();
    assert!(err.contains("task_settings.obstacle_range[0]"), "{err}");
    // The smallest positive range is a running episode, not a success.
    let opts = ResetOptions {
        obstacle_range: Some(0.1),
        ..Default::default()
    };
    env.reset(Some(0), &opts, &mut obs).unwrap();
    env.step([0.0, 0.0], &mut obs).unwrap();
    assert_eq!(env.status().unwrap().end, EndReason::Running);
}

/// Runs `env` for `steps` control steps of seeded random actions, resetting (unseeded) when an
/// episode ends; returns every observation, reward and end reason, bit for bit.
fn run_bits(env: &mut Env, steps: usize, actions: &mut ChaCha8Rng) -> Vec<u64> {
    let mut obs = vec![0f32; env.obs_dim()];
    let mut bits = Vec::new();
    for _ in 0..steps {
        let running = env.status().is_some_and(|s| s.end == EndReason::Running);
        if !running {
            match env.reset(None, &ResetOptions::default(), &mut obs) {
                Ok(()) | Err(crate::SimError::Diverged { .. }) => {}
                Err(e) => panic!("{e}"),
            }
        } else {
            let mut draw = || (2.0 * crate::numerics::unit_uniform(actions) - 1.0) as f32;
            let a = [draw(), draw()];
            let r = env.step(a, &mut obs).unwrap();
            bits.push(r.reward.to_bits());
            bits.push(r.end as u64);
        }
        bits.extend(obs.iter().map(|o| o.to_bits() as u64));
    }
    bits
}

#[test]
fn a_restored_env_continues_with_the_same_bits() {
    for task in [TaskKind::Braking, TaskKind::Turning, TaskKind::Bump] {
        let mut c = EnvConfig::for_task(task);
        c.sensor.noise = true;
        c.time_limit = 0.6;
        let mut original = Env::new(c).unwrap();
        // Before the first reset, right after it, mid-episode, and across later unseeded
        // resets: save, restore, and run both on.
        let mut obs = vec![0f32; original.obs_dim()];
        let mut actions = ChaCha8Rng::seed_from_u64(9);
        for (k, steps) in [0usize, 0, 7, 40].into_iter().enumerate() {
            if k == 1 {
                original
                    .reset(Some(5), &ResetOptions::default(), &mut obs)
                    .unwrap();
            }
            run_bits(&mut original, steps, &mut actions);
            let text = original.state().to_json();
            let state = EnvState::from_json(&text).unwrap();
            assert_eq!(state, original.state());
            let mut restored = Env::from_state(&state).unwrap();
            assert_eq!(restored.state(), original.state(), "{task:?} at {k}");
            let mut a3 = actions.clone();
            let continued = run_bits(&mut restored, 60, &mut a3);
            // The uninterrupted original against a restored copy.
            let mut a5 = actions.clone();
            let uninterrupted = run_bits(&mut original, 60, &mut a5);
            assert_eq!(uninterrupted, continued, "{task:?} at {k}");
            actions = a5;
        }
    }
}
