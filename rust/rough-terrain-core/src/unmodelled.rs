//! The library of unmodelled effects: what a real 1/10-scale robot has and the nominal model
//! lacks, as switchable model extensions, so that a sim-to-real diagnosis can name which one
//! explains a log.
//!
//! The parameters are the group [`UnmodelledParams`] of [`crate::RobotParams`]
//! (`unmodelled.<effect>.<param>`), so they travel wherever parameters travel: dotted
//! overrides, batch cases, maneuvers, environment configurations. Every parameter is 0 by
//! default, and every hook in the physics is skipped at 0: the nominal model, bit for bit.
//! The registry [`UNMODELLED_EFFECTS`] (in `params.rs`, beside the fields whose doc comments
//! argue each default magnitude) is the one source for names, kinds, units, magnitudes and
//! bounds; [`registry_json`] exports it.
//!
//! Where each effect acts:
//! - drive (`actuators::drivetrain`, `vehicle::sim`): the blended constant-throttle law and
//!   battery sag in the motor law ([`crate::actuators::drivetrain::DriveEffects`]), the
//!   command delay line of the simulator ([`crate::actuators::drivetrain::CommandDelay`]),
//!   drivetrain drag on each spin (the equations of motion);
//! - chassis (`vehicle`): aerodynamic drag on the body, damper friction, spring free play and
//!   progressive rate in the suspension force ([`spring_force`]), the steering offset in the
//!   steering geometry;
//! - tire and terrain (`vehicle::wheel`): rolling resistance, the stiffening tire and the
//!   compliances in the normal force ([`tire_normal_stiffness`]), the runout in the contact
//!   radius ([`runout`]);
//! - sensor (`sensors`, and the accelerometer's mount point): lever arm, misalignment, bias,
//!   mount resonance and bandwidth; none changes the dynamics.

use serde_json::{json, Value};

use crate::error::{Result, SimError};
pub use crate::params::{
    EffectKind, EffectParam, EffectSpec, UnmodelledParams, NUM_UNMODELLED_EFFECTS,
    NUM_UNMODELLED_PARAMS, RUNOUT_PHASES, TIRE_STIFFENING_REFERENCE, UNMODELLED_EFFECTS,
};

/// Air density of the aerodynamic drag, kg/m³ (ISA sea level at 15 °C, 1.225, rounded: a lab).
pub const AIR_DENSITY: f64 = 1.2;

/// Spin rate over which the smooth sign of the spin-rate drags (drivetrain Coulomb drag,
/// rolling resistance) goes from -0.76 to 0.76, rad/s: 6 cm/s at the wheel's rim, far below any
/// speed the maneuvers hold, and a slope the explicit step resolves (the drag over 1 rad/s on
/// a 0.0004 kg·m² wheel is a rate of at most 25 1/s at the registry's defaults).
pub const SPIN_SIGN_SCALE: f64 = 1.0;

/// Travel rate over which the damper friction's smooth sign rises, m/s. Its slope F_c / scale
/// (160 N·s/m at 0.8 N) adds to the damper's and goes through the same implicit treatment
/// (`vehicle::integrator::unresolved_slope`).
pub const TRAVEL_SIGN_SCALE: f64 = 5.0e-3;

/// The smooth sign tanh(x / scale) and its derivative with respect to x.
#[inline]
pub fn smooth_sign(x: f64, scale: f64) -> (f64, f64) {
    let t = (x / scale).tanh();
    (t, (1.0 - t * t) / scale)
}

/// The registry, in its order (drive, chassis, tire, terrain, sensor).
pub fn registry() -> &'static [EffectSpec] {
    &UNMODELLED_EFFECTS
}

/// The effect called `name`; the error lists the valid names.
pub fn effect(name: &str) -> Result<&'static EffectSpec> {
    UNMODELLED_EFFECTS
        .iter()
        .find(|e| e.name == name)
        .ok_or_else(|| {
            let names: Vec<&str> = UNMODELLED_EFFECTS.iter().map(|e| e.name).collect();
            SimError::invalid(
                "effect",
                name,
                format!(
                    "unknown unmodelled effect; expected one of {}",
                    names.join(", ")
                ),
            )
        })
}

/// The registry as JSON: `{"effects": [{"name", "kind", "description", "params": [{"name",
/// "unit", "default", "min", "max"}]}]}`; with `detail`, each effect also has its `physics`
/// and each parameter its dotted `path` and `source`.
pub fn registry_json(detail: bool) -> Value {
    let effects: Vec<Value> = UNMODELLED_EFFECTS
        .iter()
        .map(|e| {
            let params: Vec<Value> = e
                .params
                .iter()
                .map(|p| {
                    let mut v = json!({
                        "name": p.name,
                        "unit": p.unit,
                        "default": p.default,
                        "min": p.min,
                        "max": p.max,
                    });
                    if detail {
                        v["path"] = json!(format!("unmodelled.{}.{}", e.name, p.name));
                        v["source"] = json!(p.source);
                    }
                    v
                })
                .collect();
            let mut v = json!({
                "name": e.name,
                "kind": e.kind,
                "description": e.description,
                "params": params,
            });
            if detail {
                v["physics"] = json!(e.physics);
            }
            v
        })
        .collect();
    json!({ "effects": effects })
}

impl UnmodelledParams {
    /// This set with effect `name`'s parameters at the registry's default magnitudes.
    pub fn with_default(&self, name: &str) -> Result<Self> {
        let e = effect(name)?;
        let mut out = self.clone();
        for p in e.params {
            *out.value_mut(e.name, p.name)
                .expect("registry rows have fields (tested)") = p.default;
        }
        Ok(out)
    }

    /// Every effect at its default magnitude.
    pub fn all_at_defaults() -> Self {
        UNMODELLED_EFFECTS.iter().fold(Self::default(), |acc, e| {
            acc.with_default(e.name).expect("known")
        })
    }

    /// Whether any effect that acts on the dynamics (drive, chassis, tire, terrain) is on;
    /// sensor effects change no dynamics.
    pub fn acts_on_dynamics(&self) -> bool {
        UNMODELLED_EFFECTS
            .iter()
            .filter(|e| e.kind != EffectKind::Sensor)
            .any(|e| {
                e.params
                    .iter()
                    .any(|p| self.value(e.name, p.name) != Some(0.0))
            })
    }
}

/// Suspension spring force, N (positive pushing the wheel down), for compression `s` from
/// static equilibrium, with the nominal law k (s + preload) clipped at free length and the
/// effects: the free play's dead band (inside ±`gap` the force stays k·preload; outside, the
/// travel beyond the band compresses the spring) and the progressive rate (stiffness
/// k (1 + β s' / travel) for the effective compression s' > 0). At gap = β = 0 this is the
/// nominal expression, evaluated the same way.
#[inline]
pub fn spring_force(k: f64, preload: f64, s: f64, gap: f64, beta: f64, travel: f64) -> f64 {
    if gap == 0.0 && beta == 0.0 {
        return (k * (s + preload)).max(0.0);
    }
    let s_eff = if s > gap {
        s - gap
    } else if s < -gap {
        s + gap
    } else {
        0.0
    };
    let rising = if s_eff > 0.0 {
        0.5 * beta * s_eff * s_eff / travel
    } else {
        0.0
    };
    (k * (s_eff + preload + rising)).max(0.0)
}

/// Potential of [`spring_force`], J: its integral over the travel from free length (inside the
/// dead band the static force does work over the band), so that the energy account of the
/// undamped model holds with the effects on. At gap = β = 0 it is ½ k (s + preload)².
pub fn spring_energy(k: f64, preload: f64, s: f64, gap: f64, beta: f64, travel: f64) -> f64 {
    // The nominal potential as a function of the effective compression s'.
    let w = |s_eff: f64| {
        let x = s_eff + preload;
        if x <= 0.0 {
            return 0.0;
        }
        let cubic = if s_eff > 0.0 {
            beta * s_eff * s_eff * s_eff / (6.0 * travel)
        } else {
            0.0
        };
        0.5 * k * x * x + k * cubic
    };
    if s > gap {
        w(s - gap) + 2.0 * gap * k * preload.max(0.0)
    } else if s < -gap {
        w(s + gap)
    } else {
        w(0.0) + k * preload.max(0.0) * (s + gap)
    }
}

/// Effective linear tire stiffness against a compliance `c` (m/N) in series:
/// k / (1 + k c); `k` itself at c = 0.
#[inline]
pub fn tire_normal_stiffness(k: f64, c: f64) -> f64 {
    if c == 0.0 {
        k
    } else {
        k / (1.0 + k * c)
    }
}

/// The stiffening tire's spring force for a penetration `d` and linear stiffness `k`:
/// k d (1 + γ d / d_ref), d_ref = [`TIRE_STIFFENING_REFERENCE`].
#[inline]
pub fn stiffening_force(k: f64, d: f64, gamma: f64) -> f64 {
    k * d * (1.0 + gamma * d / TIRE_STIFFENING_REFERENCE)
}

/// The radial runout of wheel `wheel` at spin angle `theta`, m, and its rate for spin rate
/// `omega`, m/s: e cos(θ + φ_i) and -e sin(θ + φ_i) Ω.
#[inline]
pub fn runout(e: f64, wheel: usize, theta: f64, omega: f64) -> (f64, f64) {
    let (s, c) = (theta + RUNOUT_PHASES[wheel]).sin_cos();
    (e * c, -e * s * omega)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RobotParams;

    #[test]
    fn every_registry_row_is_a_field_and_every_field_a_row() {
        let tree = serde_json::to_value(UnmodelledParams::default()).unwrap();
        let groups = tree.as_object().unwrap();
        assert_eq!(groups.len(), NUM_UNMODELLED_EFFECTS);
        let mut names: Vec<&str> = registry().iter().map(|e| e.name).collect();
        for e in registry() {
            let fields = groups[e.name]
                .as_object()
                .unwrap_or_else(|| panic!("{}", e.name));
            assert_eq!(fields.len(), e.params.len(), "{}", e.name);
            for p in e.params {
                assert_eq!(fields[p.name], json!(0.0), "{}.{}", e.name, p.name);
                let mut u = UnmodelledParams::default();
                *u.value_mut(e.name, p.name).unwrap() = 0.5;
                let t = serde_json::to_value(&u).unwrap();
                assert_eq!(t[e.name][p.name], json!(0.5), "{}.{}", e.name, p.name);
                assert_eq!(u.value(e.name, p.name), Some(0.5));
            }
        }
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), NUM_UNMODELLED_EFFECTS);
        let n: usize = registry().iter().map(|e| e.params.len()).sum();
        assert_eq!(n, NUM_UNMODELLED_PARAMS);
        let all = UnmodelledParams::all_at_defaults().values();
        let defaults: Vec<f64> = registry()
            .iter()
            .flat_map(|e| e.params.iter().map(|p| p.default))
            .collect();
        assert_eq!(all.to_vec(), defaults);
        assert!(UnmodelledParams::default()
            .value("aero_drag", "cd")
            .is_none());
    }

    #[test]
    fn registry_spans_every_kind_with_defaults_inside_their_bounds() {
        assert!(registry().len() >= 14);
        for kind in [
            EffectKind::Drive,
            EffectKind::Chassis,
            EffectKind::Tire,
            EffectKind::Terrain,
            EffectKind::Sensor,
        ] {
            assert!(registry().iter().any(|e| e.kind == kind), "{kind:?}");
        }
        for e in registry() {
            assert!(
                !e.description.is_empty() && !e.physics.is_empty(),
                "{}",
                e.name
            );
            for p in e.params {
                assert!(
                    p.min <= 0.0 && 0.0 <= p.max,
                    "{}.{}: 0 (off) must be allowed",
                    e.name,
                    p.name
                );
                assert!(
                    p.min <= p.default && p.default <= p.max,
                    "{}.{}",
                    e.name,
                    p.name
                );
                assert!(
                    p.default != 0.0,
                    "{}.{}: a default magnitude",
                    e.name,
                    p.name
                );
                assert!(
                    p.source.starts_with("ASSUMPTION") || p.source.starts_with("thesis"),
                    "{}.{}",
                    e.name,
                    p.name
                );
            }
        }
        let all = UnmodelledParams::all_at_defaults();
        all.validate().unwrap();
        assert!(all.acts_on_dynamics());
        assert!(!UnmodelledParams::default().acts_on_dynamics());
        assert_eq!(all.drive_latency.delay, 0.02);
        assert_eq!(all.accel_lever_arm.dz, -0.01);
    }

    #[test]
    fn registry_json_has_the_documented_shape() {
        let v = registry_json(false);
        let effects = v["effects"].as_array().unwrap();
        assert_eq!(effects.len(), NUM_UNMODELLED_EFFECTS);
        assert_eq!(v.as_object().unwrap().len(), 1);
        for e in effects {
            let keys: Vec<&String> = e.as_object().unwrap().keys().collect();
            assert_eq!(keys, ["description", "kind", "name", "params"]);
            let kind = e["kind"].as_str().unwrap();
            assert!(["drive", "chassis", "tire", "terrain", "sensor"].contains(&kind));
            for p in e["params"].as_array().unwrap() {
                let keys: Vec<&String> = p.as_object().unwrap().keys().collect();
                assert_eq!(keys, ["default", "max", "min", "name", "unit"]);
            }
        }
        let d = registry_json(true);
        assert_eq!(
            d["effects"][1]["params"][0]["path"],
            json!("unmodelled.drive_latency.delay")
        );
        assert!(d["effects"][1]["physics"].is_string());
        assert!(d["effects"][1]["params"][0]["source"].is_string());
    }

    #[test]
    fn effect_parameters_are_validated_by_dotted_path() {
        let mut p = RobotParams::default();
        p.set("unmodelled.drive_latency.delay", json!(0.05))
            .unwrap();
        assert_eq!(p.unmodelled.drive_latency.delay, 0.05);
        let before = p.clone();
        for (path, v) in [
            ("unmodelled.drive_latency.delay", -0.01),
            ("unmodelled.constant_throttle.blend", 1.5),
            ("unmodelled.accel_lever_arm.dz", 0.2),
            ("unmodelled.mount_resonance.frequency", 2000.0),
        ] {
            let err = p.set(path, json!(v)).unwrap_err();
            let text = err.to_string();
            assert!(
                text.contains(path) && text.contains(&v.to_string()),
                "{text}"
            );
            assert_eq!(p, before);
        }
        let err = p.set_f64("unmodelled.aero_drag.cda", f64::NAN).unwrap_err();
        assert!(
            err.to_string().contains("unmodelled.aero_drag.cda"),
            "{err}"
        );
        let mut u = UnmodelledParams::default();
        u.battery_sag.fraction = f64::INFINITY;
        let err = u.validate().unwrap_err();
        assert!(
            err.to_string().contains("unmodelled.battery_sag.fraction"),
            "{err}"
        );
        assert!(err.to_string().contains("inf"), "{err}");
        assert!(effect("drag")
            .unwrap_err()
            .to_string()
            .contains("aero_drag"));
    }

    #[test]
    fn the_group_is_optional_in_json_and_partial_groups_fill_with_zeros() {
        let mut v = RobotParams::default().to_value();
        v.as_object_mut().unwrap().remove("unmodelled");
        assert_eq!(
            RobotParams::from_value(v.clone()).unwrap(),
            RobotParams::default()
        );
        v["unmodelled"] = json!({"aero_drag": {"cda": 0.03}});
        let p = RobotParams::from_value(v.clone()).unwrap();
        assert_eq!(p.unmodelled.aero_drag.cda, 0.03);
        assert_eq!(p.unmodelled.drive_latency.delay, 0.0);
        v["unmodelled"] = json!({"aero": {"cda": 0.03}});
        let err = RobotParams::from_value(v).unwrap_err();
        assert!(err.to_string().contains("aero"), "{err}");
        assert!(RobotParams::default()
            .names()
            .contains(&"unmodelled.tire_stiffening.gamma".into()));
    }

    #[test]
    fn spring_force_is_nominal_without_the_effects_and_keeps_the_static_point() {
        let (k, pre, tr) = (500.0, 0.01, 0.027);
        for s in [-0.02, -0.005, 0.0, 0.004, 0.02] {
            assert_eq!(
                spring_force(k, pre, s, 0.0, 0.0, tr).to_bits(),
                (k * (s + pre)).max(0.0).to_bits()
            );
            // Static point unchanged by either effect.
            assert_eq!(spring_force(k, pre, 0.0, 0.001, 0.5, tr), k * pre);
        }
        // Inside the dead band nothing changes; beyond it the slope is k again.
        assert_eq!(spring_force(k, pre, 0.0009, 0.001, 0.0, tr), k * pre);
        assert_eq!(spring_force(k, pre, -0.0009, 0.001, 0.0, tr), k * pre);
        let slope = (spring_force(k, pre, 0.003, 0.001, 0.0, tr)
            - spring_force(k, pre, 0.002, 0.001, 0.0, tr))
            / 0.001;
        assert!((slope - k).abs() < 1e-9, "{slope}");
        // Progressive: at full travel the local stiffness is k (1 + beta).
        let h = 1e-7;
        let local = (spring_force(k, pre, tr + h, 0.0, 0.5, tr)
            - spring_force(k, pre, tr - h, 0.0, 0.5, tr))
            / (2.0 * h);
        assert!((local / (1.5 * k) - 1.0).abs() < 1e-6, "{local}");
        // In extension the progressive rate does not act.
        assert_eq!(
            spring_force(k, pre, -0.005, 0.0, 0.5, tr),
            spring_force(k, pre, -0.005, 0.0, 0.0, tr)
        );
        // The energy is the force's integral.
        for (gap, beta) in [(0.001, 0.5), (0.0, 2.0), (0.002, 0.0)] {
            for s in [-0.015, -0.004, 0.0005, 0.006, 0.03] {
                let f = spring_force(k, pre, s, gap, beta, tr);
                let de = (spring_energy(k, pre, s + h, gap, beta, tr)
                    - spring_energy(k, pre, s - h, gap, beta, tr))
                    / (2.0 * h);
                assert!(
                    (de - f).abs() < 1e-5 * f.max(1.0),
                    "{gap} {beta} {s}: {de} vs {f}"
                );
            }
        }
    }

    #[test]
    fn tire_helpers() {
        assert_eq!(tire_normal_stiffness(6000.0, 0.0), 6000.0);
        assert!((tire_normal_stiffness(6000.0, 2e-5) - 6000.0 / 1.12).abs() < 1e-9);
        assert_eq!(stiffening_force(6000.0, 0.01, 0.3), 6000.0 * 0.01 * 1.3);
        let (r, rate) = runout(0.001, 1, 0.0, 10.0); // FR: phase pi/2
        assert!(r.abs() < 1e-18 && (rate + 0.01).abs() < 1e-15);
        let (t, slope) = smooth_sign(0.0, 2.0);
        assert_eq!((t, slope), (0.0, 0.5));
        assert!((smooth_sign(50.0, 1.0).0 - 1.0).abs() < 1e-15);
    }
}
