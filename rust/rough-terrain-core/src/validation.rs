//! Comparisons of the simulation with closed forms, shared by the tests and the command line
//! (`rough-terrain validate closed-form --json`).

use std::sync::Arc;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::closed_form::BrakingCase;
use crate::error::Result;
use crate::maneuvers::{braking, BrakingConfig};
use crate::params::RobotParams;
use crate::terrain::Terrain;
use crate::tire::MagicFormula;
use crate::vehicle::Effects;

/// Stiffness of the near-rigid suspension and tires of section 4.3.2's "stiff linear springs
/// and dampers", N/m: 50x the tire and 600x the suspension, so the static deflections are
/// 25 µm and the closed form's rigid-car assumption holds to well under 1 %.
pub const STIFF: f64 = 3.0e5;

/// Integrator step for the stiff configuration, s: the wheel-hop mode is then
/// √(2 STIFF / m_t) ≈ 1750 rad/s, and the midpoint rule at 0.25 ms resolves it (ω dt = 0.44;
/// the mode is critically damped).
pub const STIFF_DT: f64 = 2.5e-4;

/// The robot with near-rigid suspension and tires, each critically damped on the wheel mass,
/// and peak friction `peak_friction`, made left-right symmetric.
///
/// The closed form is planar. The measured inertia tensor (eq. A.6) has products I_xy and I_yz
/// that couple pitch into roll and yaw; braking on locked rear wheels is yaw-unstable (the rear
/// tires slide and hold no side force), so that coupling turns the straight stop into a spin
/// within about a second: from 4 m/s at peak μ = 0.6 the full tensor stops in 4.47 m after
/// yawing, the symmetric one in 5.42 m, straight. For the planar comparison those two products
/// are zeroed; I_xz, which keeps the left-right symmetry, stays.
pub fn stiff_robot(base: &RobotParams, peak_friction: f64) -> Result<RobotParams> {
    let c = 2.0 * (STIFF * base.wheel.mass).sqrt();
    base.with_overrides([
        (
            "body.inertia",
            json!([
                [base.body.inertia[0][0], 0.0, base.body.inertia[0][2]],
                [0.0, base.body.inertia[1][1], 0.0],
                [base.body.inertia[2][0], 0.0, base.body.inertia[2][2]],
            ]),
        ),
        ("tire.stiffness", json!(STIFF)),
        ("tire.damping", json!(c)),
        ("suspension.stiffness", json!(STIFF)),
        ("suspension.damping_linear", json!(c)),
        ("suspension.damping_quadratic", json!(0.0)),
        ("tire.friction", json!(peak_friction)),
    ])
}

/// Sliding friction ratio |Fx(κ = -1)| / Fz of the locked rear tires as the Magic Formula
/// realises it at the rear load during the stop. The load depends on the friction through the
/// load transfer, so the two are found together by fixed-point iteration (it contracts: the
/// ratio changes by under 1 % per 10 % of load).
pub fn realised_sliding_friction(p: &RobotParams, v0: f64) -> Result<f64> {
    let tire = MagicFormula::for_robot(p)?;
    let mut mu = p.tire.friction;
    for _ in 0..30 {
        let fz = 0.5 * BrakingCase::from_params(p, mu, v0).rear_normal_force()?;
        mu = tire.forces(fz, -1.0, 0.0, 0.0).fx.abs() / fz;
    }
    Ok(mu)
}

/// One row of the braking comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClosedFormRow {
    /// Body mass, kg.
    pub m_v: f64,
    /// Wheel mass, kg.
    pub m_t: f64,
    /// Wheel spin inertia, kg·m².
    #[serde(rename = "I_t")]
    pub i_t: f64,
    /// Wheel radius, m.
    pub r: f64,
    /// CG height above the wheel centres, m.
    pub h: f64,
    /// Wheelbase, m.
    #[serde(rename = "L")]
    pub l: f64,
    /// CG distance ahead of the rear axle, m.
    pub b: f64,
    /// Sliding friction ratio of the locked tires as the simulation realises it.
    pub mu: f64,
    /// Peak friction coefficient set in the parameters.
    pub peak_friction: f64,
    /// Initial speed, m/s.
    pub v0: f64,
    /// Simulated stopping distance, m.
    pub simulated: f64,
    /// Closed-form stopping distance, m.
    pub closed_form: f64,
    /// simulated / closed_form - 1.
    pub relative_error: f64,
    /// Simulated deceleration while sliding, m/s²: 0.6 V_0 over the time the forward speed
    /// takes from 0.8 V_0 to 0.2 V_0 (past the brake's application transient).
    pub simulated_deceleration: f64,
    /// Closed-form deceleration d, m/s².
    pub closed_form_deceleration: f64,
    /// simulated_deceleration / closed_form_deceleration - 1.
    pub deceleration_error: f64,
}

/// When the forward speed `vx` (column of a history with times `t`) first falls to `v`, by
/// linear interpolation between samples; `None` if it never does.
fn crossing(t: &[f64], vx: &[f64], v: f64) -> Option<f64> {
    let k = vx.iter().position(|&u| u <= v)?;
    if k == 0 {
        return Some(t[0]);
    }
    let f = (vx[k - 1] - v) / (vx[k - 1] - vx[k]);
    Some(t[k - 1] + f * (t[k] - t[k - 1]))
}

/// Stops the stiff robot from each speed at each peak friction on flat ground and compares
/// with the closed form (in parallel; rows in input order): the stopping distance, and the
/// deceleration while sliding.
///
/// The stopping distance comes out 1-2 % longer than the closed form's, growing with μ, because
/// the closed form locks the wheels at once. In the simulation (4 m/s, peak μ 1.2) the 2 N·m
/// brake takes 13 ms to stop a rear wheel, the reaction pitches the near-rigid robot up until
/// its rear tires barely touch (the specific force at the accelerometer falls to 0.12 g at
/// 19 ms), and after it lands the front wheels' spin rings against their tires' longitudinal
/// relaxation: from 50 to 100 ms the deceleration is 10 % short of the sliding value, from
/// 0.2 s on within 1 %. The deceleration from 0.8 V_0 to 0.2 V_0 is past that transient and
/// checks the closed form's load transfer and inertia terms on their own.
pub fn braking_closed_form(
    base: &RobotParams,
    peak_frictions: &[f64],
    speeds: &[f64],
) -> Result<Vec<ClosedFormRow>> {
    let grid: Vec<(f64, f64)> = peak_frictions
        .iter()
        .flat_map(|&m| speeds.iter().map(move |&v| (m, v)))
        .collect();
    grid.par_iter()
        .map(|&(peak, v0)| {
            let p = stiff_robot(base, peak)?;
            let cfg = BrakingConfig {
                speed: v0,
                dt: STIFF_DT,
                record_every: 1,
                ..BrakingConfig::default()
            };
            let sim = braking(&p, Effects::default(), Arc::new(Terrain::flat()), &cfg)?;
            let mu = realised_sliding_friction(&p, v0)?;
            let case = BrakingCase::from_params(&p, mu, v0);
            let closed = case.stopping_distance()?;
            let d_closed = case.deceleration()?;
            let (t, vx) = (
                sim.history.channel("t").unwrap_or_default(),
                sim.history.channel("vx").unwrap_or_default(),
            );
            let d_sim = match (crossing(t, vx, 0.8 * v0), crossing(t, vx, 0.2 * v0)) {
                (Some(t1), Some(t2)) if t2 > t1 => 0.6 * v0 / (t2 - t1),
                _ => f64::NAN,
            };
            Ok(ClosedFormRow {
                m_v: case.m_v,
                m_t: case.m_t,
                i_t: case.i_t,
                r: case.r,
                h: case.h,
                l: case.l,
                b: case.b,
                mu,
                peak_friction: peak,
                v0,
                simulated: sim.stopping_distance,
                closed_form: closed,
                relative_error: sim.stopping_distance / closed - 1.0,
                simulated_deceleration: d_sim,
                closed_form_deceleration: d_closed,
                deceleration_error: d_sim / d_closed - 1.0,
            })
        })
        .collect()
}
