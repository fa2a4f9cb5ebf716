//! Domain randomisation over the eleven factors of the thesis's Table 4.1, with the input
//! distributions of its sensitivity (section 4.3) and uncertainty (section 4.4) studies.
//!
//! This file is the one place that says which parameters each factor moves. The environments
//! and the studies both use it:
//! - [`thesis_factors`]: the table (name, symbol, Table 4.1 text, target parameters, unit,
//!   where the nominal comes from), in Table 4.1 order;
//! - [`apply`]: a robot parameter set and a terrain roughness with given factor values;
//! - [`Distribution`]: nominal, the normal of eq. 4.11 (σ = u·mean/3) truncated to physical
//!   values, or the uniform range of the Sobol study (20 % of the mean);
//! - `Randomizer`: draws all factors of one episode from a caller-owned RNG stream;
//! - [`EffectDraw`]: a parameter of an unmodelled effect (`crate::unmodelled`) drawn at each
//!   reset from a uniform range or a truncated normal, for a policy robust to what the nominal
//!   model lacks; `EffectRandomizer` draws a configuration's list of them.
//!
//! # What a factor value is
//! Section 4.3 lumps parameters: "the three body center of mass coordinates" are one factor,
//! as are the body's inertias, both wheel inertias and both suspension damping coefficients.
//! A lumped factor is a dimensionless **scale** with nominal 1 that multiplies every number
//! under its parameter paths ([`FactorTarget::Scale`]): scaling keeps the inertia tensor
//! positive definite, the CG's direction from the rear axle, and the ratio of the linear and
//! quadratic damping terms, so "linearised damping" scales by the same factor. A single-
//! parameter factor is the parameter's **value** in its SI unit ([`FactorTarget::Parameter`]).
//! With σ = u·mean/3 a scale of nominal 1 and the value it multiplies have the same relative
//! spread, so both readings give the thesis's distribution.
//!
//! # Terrain roughness
//! D is the fractal dimension of the midpoint-displacement terrain (section 2.3.2). Its nominal
//! is not a robot parameter: the caller passes it. **Decision**: the thesis states no nominal D
//! for chapter 4; the environments use 2.5, which section 2.3.2 calls "unbiased Brownian motion
//! of the midpoint displacements", the middle of the physical range (2, 3).
//!
//! # Truncation
//! The normal has unbounded support; a sample outside a factor's physical domain
//! ([`Factor::bounds`]: masses, stiffnesses, inertias and friction > 0, damping >= 0, the CG
//! inside the wheelbase, 2 < D < 3) is drawn again (rejection), which gives the normal
//! truncated to the domain, the reading of "truncated to physical values" that keeps the
//! density's shape inside it. At the thesis's largest level u = 0.5 only D is cut noticeably
//! (σ = 0.417 about 2.5: 77 % of draws fall in (2, 3)).

use rand::Rng;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::error::{Result, SimError};
use crate::numerics::{standard_normal, unit_uniform};
use crate::params::RobotParams;

/// Number of factors in Table 4.1.
pub const NUM_FACTORS: usize = 11;

/// The input uncertainty levels u = 3σ/mean of section 4.4.1 (eq. 4.11).
pub const UNCERTAINTY_LEVELS: [f64; 6] = [0.02, 0.05, 0.1, 0.2, 0.3, 0.5];

/// Full width of the Sobol study's uniform ranges as a fraction of the mean (section 4.3.2:
/// "the range for each factor was set to 20 % of the mean"), i.e. ±10 %.
pub const SOBOL_RANGE: f64 = 0.2;

/// Nominal fractal dimension used by the environments (see the module docs).
pub const NOMINAL_ROUGHNESS: f64 = 2.5;

/// What a factor acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FactorTarget {
    /// The factor's value is this scalar parameter's value (its SI unit).
    Parameter(&'static str),
    /// The factor is a dimensionless multiplier, nominal 1, applied to every number under each
    /// of these parameter paths (a path may name a group such as `body.inertia`).
    Scale(&'static [&'static str]),
    /// The fractal dimension D of the terrain (not a robot parameter).
    Roughness,
}

/// One row of Table 4.1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Factor {
    /// Identifier used in configurations and `info` dicts, e.g. `"body_mass"`.
    pub name: &'static str,
    /// The thesis's symbol, e.g. `"M_v"`.
    pub symbol: &'static str,
    /// Table 4.1's "Name" column.
    pub title: &'static str,
    /// Table 4.1's "Description" column.
    pub description: &'static str,
    /// The parameters the factor moves.
    pub target: FactorTarget,
    /// Unit of the factor's value (`"1"` for scales).
    pub unit: &'static str,
    /// Where the nominal value comes from.
    pub nominal_source: &'static str,
}

static FACTORS: [Factor; NUM_FACTORS] = [
    Factor {
        name: "body_mass",
        symbol: "M_v",
        title: "Body Mass",
        description: "Mass of the vehicle (without wheels)",
        target: FactorTarget::Parameter("body.mass"),
        unit: "kg",
        nominal_source: "body.mass (Table A.1: 2.31 kg)",
    },
    Factor {
        name: "body_inertia",
        symbol: "I_v",
        title: "Body Inertias",
        description: "Inertia of the vehicle (without wheels)",
        target: FactorTarget::Scale(&["body.inertia"]),
        unit: "1",
        nominal_source: "scale 1 of body.inertia (eq. A.6, Table 3.1)",
    },
    Factor {
        name: "body_cg",
        symbol: "CG_v",
        title: "Body Center of Mass",
        description: "Position of the center of mass of the vehicle (no wheels)",
        target: FactorTarget::Scale(&["body.cg_b", "body.cg_h", "body.cg_lateral"]),
        unit: "1",
        nominal_source: "scale 1 of body.cg_b, cg_h, cg_lateral (Table A.2: b 0.122 m, h 0.12 m)",
    },
    Factor {
        name: "wheel_mass",
        symbol: "M_t",
        title: "Wheel Mass",
        description: "Mass of a single wheel",
        target: FactorTarget::Parameter("wheel.mass"),
        unit: "kg",
        nominal_source: "wheel.mass (Table A.1: 0.196 kg)",
    },
    Factor {
        name: "wheel_inertia",
        symbol: "I_t",
        title: "Wheel Inertias",
        description: "Inertia of a wheel",
        target: FactorTarget::Scale(&["wheel.spin_inertia", "wheel.transverse_inertia"]),
        unit: "1",
        nominal_source: "scale 1 of wheel.spin_inertia, transverse_inertia (eq. A.7)",
    },
    Factor {
        name: "tire_stiffness",
        symbol: "K_t",
        title: "Tire Stiffness",
        description: "Linear stiffness of the compliant tire",
        target: FactorTarget::Parameter("tire.stiffness"),
        unit: "N/m",
        nominal_source: "tire.stiffness (Table 3.1: 6000 N/m)",
    },
    Factor {
        name: "tire_damping",
        symbol: "B_t",
        title: "Tire Damping",
        description: "Linear damping of the compliant tire",
        target: FactorTarget::Parameter("tire.damping"),
        unit: "N s/m",
        nominal_source: "tire.damping (Table 3.1: 18 N s/m)",
    },
    Factor {
        name: "suspension_stiffness",
        symbol: "K_v",
        title: "Suspension Stiffness",
        description: "Linearized stiffness of the compliant suspension element",
        target: FactorTarget::Parameter("suspension.stiffness"),
        unit: "N/m",
        nominal_source: "suspension.stiffness (Table 3.1: 500 N/m)",
    },
    Factor {
        name: "suspension_damping",
        symbol: "B_v",
        title: "Suspension Damping",
        description: "Linearized damping of the compliant suspension element",
        target: FactorTarget::Scale(&["suspension.damping_linear", "suspension.damping_quadratic"]),
        unit: "1",
        nominal_source: "scale 1 of suspension.damping_linear, damping_quadratic (Table 3.1)",
    },
    Factor {
        name: "ground_friction",
        symbol: "mu",
        title: "Ground Friction",
        description: "Coefficient of friction between the tires and ground",
        target: FactorTarget::Parameter("tire.friction"),
        unit: "1",
        nominal_source: "tire.friction (section 3.4: 1.0)",
    },
    Factor {
        name: "terrain_roughness",
        symbol: "D",
        title: "Terrain Roughness",
        description: "Fractal dimension of the rough terrain",
        target: FactorTarget::Roughness,
        unit: "1",
        nominal_source: "the caller's nominal D (environments: 2.5, see the module docs)",
    },
];

/// The eleven factors of Table 4.1, in the table's order.
pub fn thesis_factors() -> &'static [Factor] {
    &FACTORS
}

/// Position of the factor called `name` in [`thesis_factors`]; the error lists the valid names.
pub(crate) fn factor_index(name: &str) -> Result<usize> {
    FACTORS.iter().position(|f| f.name == name).ok_or_else(|| {
        let names: Vec<&str> = FACTORS.iter().map(|f| f.name).collect();
        SimError::invalid(
            "factor",
            name,
            format!("unknown factor; expected one of {}", names.join(", ")),
        )
    })
}

/// The physical domain of a factor's value: `lo < v < hi`, or `lo <= v` when `lo_closed`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Lower end.
    pub lo: f64,
    /// Upper end (may be +inf).
    pub hi: f64,
    /// Whether `lo` itself is allowed (damping may be 0).
    pub lo_closed: bool,
}

impl Bounds {
    /// Whether `v` lies in the domain.
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite() && (v > self.lo || (self.lo_closed && v == self.lo)) && v < self.hi
    }
}

fn number_at(tree: &Value, path: &str) -> Option<f64> {
    path.split('.')
        .try_fold(tree, |node, key| match node {
            Value::Object(map) => map.get(key),
            Value::Array(items) => key.parse::<usize>().ok().and_then(|i| items.get(i)),
            _ => None,
        })
        .and_then(Value::as_f64)
}

fn node_mut<'a>(tree: &'a mut Value, path: &str) -> Option<&'a mut Value> {
    path.split('.').try_fold(tree, |node, key| match node {
        Value::Object(map) => map.get_mut(key),
        Value::Array(items) => key
            .parse::<usize>()
            .ok()
            .and_then(move |i| items.get_mut(i)),
        _ => None,
    })
}

fn scale_numbers(node: &mut Value, s: f64) {
    match node {
        Value::Number(n) => {
            let v = n.as_f64().unwrap_or(0.0) * s;
            *node = Value::from(v);
        }
        Value::Array(items) => items.iter_mut().for_each(|v| scale_numbers(v, s)),
        Value::Object(map) => map.values_mut().for_each(|v| scale_numbers(v, s)),
        _ => {}
    }
}

impl Factor {
    /// Nominal value: the parameter's value in `params`, 1 for a scale, `roughness` for D.
    pub fn nominal(&self, params: &RobotParams, roughness: f64) -> f64 {
        match self.target {
            FactorTarget::Parameter(path) => number_at(&params.to_value(), path)
                .expect("factor paths name scalar parameters (tested)"),
            FactorTarget::Scale(_) => 1.0,
            FactorTarget::Roughness => roughness,
        }
    }

    /// Physical domain of the factor's value for the base set `params` (a scale's domain is the
    /// one that keeps the scaled parameters valid).
    pub fn bounds(&self, params: &RobotParams) -> Bounds {
        let open = |lo: f64, hi: f64| Bounds {
            lo,
            hi,
            lo_closed: false,
        };
        match self.name {
            "tire_damping" | "suspension_damping" => Bounds {
                lo: 0.0,
                hi: f64::INFINITY,
                lo_closed: true,
            },
            "terrain_roughness" => open(2.0, 3.0),
            "body_cg" => {
                // b s < L and |c| s < T/2 keep the CG inside the wheel footprint.
                let b = &params.body;
                let mut hi = params.geometry.wheelbase / b.cg_b;
                if b.cg_lateral != 0.0 {
                    hi = hi.min(0.5 * params.geometry.track / b.cg_lateral.abs());
                }
                open(0.0, hi)
            }
            _ => open(0.0, f64::INFINITY),
        }
    }
}

/// Nominal values of all eleven factors, in [`thesis_factors`] order.
pub(crate) fn nominal_values(params: &RobotParams, roughness: f64) -> [f64; NUM_FACTORS] {
    let tree = params.to_value();
    let mut out = [0.0; NUM_FACTORS];
    for (o, f) in out.iter_mut().zip(FACTORS.iter()) {
        *o = match f.target {
            FactorTarget::Parameter(path) => {
                number_at(&tree, path).expect("factor paths name scalar parameters (tested)")
            }
            FactorTarget::Scale(_) => 1.0,
            FactorTarget::Roughness => roughness,
        };
    }
    out
}

/// The parameter set and terrain roughness with the eleven factor `values` (in
/// [`thesis_factors`] order) applied to `params`: a parameter factor sets its parameter, a
/// scale multiplies its parameters' values in `params`, D replaces `roughness`.
///
/// Errors name the factor and the value when a value lies outside [`Factor::bounds`], when
/// `values` does not have eleven entries, or when the result fails
/// [`RobotParams::validate`]. `params` is not changed.
pub fn apply(params: &RobotParams, roughness: f64, values: &[f64]) -> Result<(RobotParams, f64)> {
    if values.len() != NUM_FACTORS {
        return Err(SimError::invalid(
            "factor_values",
            format!("{} values", values.len()),
            format!("need one value per factor of Table 4.1 ({NUM_FACTORS})"),
        ));
    }
    let mut tree = params.to_value();
    let mut d = roughness;
    for (f, &v) in FACTORS.iter().zip(values) {
        if !f.bounds(params).contains(v) {
            let b = f.bounds(params);
            return Err(SimError::invalid(
                format!("factor {}", f.name),
                v,
                format!(
                    "must lie in {}{}, {})",
                    if b.lo_closed { "[" } else { "(" },
                    b.lo,
                    b.hi
                ),
            ));
        }
        match f.target {
            FactorTarget::Parameter(path) => {
                *node_mut(&mut tree, path).expect("factor paths exist (tested)") = Value::from(v);
            }
            FactorTarget::Scale(paths) => {
                for path in paths {
                    scale_numbers(
                        node_mut(&mut tree, path).expect("factor paths exist (tested)"),
                        v,
                    );
                }
            }
            FactorTarget::Roughness => d = v,
        }
    }
    Ok((RobotParams::from_value(tree)?, d))
}

/// Like [`apply`] with only some factors given by name; the others stay nominal.
pub fn apply_named(
    params: &RobotParams,
    roughness: f64,
    values: &[(&str, f64)],
) -> Result<(RobotParams, f64)> {
    let mut all = nominal_values(params, roughness);
    for (name, v) in values {
        all[factor_index(name)?] = *v;
    }
    apply(params, roughness, &all)
}

/// Input distribution of a factor about its nominal value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Distribution {
    /// Always the nominal value (no randomisation).
    #[default]
    Nominal,
    /// Normal with mean = nominal and σ = u·mean/3 (eq. 4.11), truncated to the factor's
    /// physical domain by rejection (section 4.4.1).
    Normal {
        /// The uncertainty level u = 3σ/mean, in (0, 1] (the thesis: 0.02 ... 0.5).
        uncertainty: f64,
    },
    /// Uniform over nominal·[1 - range/2, 1 + range/2] (section 4.3: range 0.2), intersected
    /// with the factor's physical domain.
    Uniform {
        /// Full width as a fraction of the nominal, in (0, 2).
        range: f64,
    },
}

/// Most draws tried before a truncated sample is declared impossible.
const MAX_REJECTIONS: usize = 10_000;

impl Distribution {
    /// Checks the distribution's own number: u in (0, 1], range in (0, 2).
    pub fn validate(&self) -> Result<()> {
        match *self {
            Distribution::Nominal => Ok(()),
            Distribution::Normal { uncertainty } => {
                if uncertainty.is_finite() && uncertainty > 0.0 && uncertainty <= 1.0 {
                    Ok(())
                } else {
                    Err(SimError::invalid(
                        "randomization.distribution.uncertainty",
                        uncertainty,
                        "must lie in (0, 1] (u = 3 sigma / mean, eq. 4.11)",
                    ))
                }
            }
            Distribution::Uniform { range } => {
                if range.is_finite() && range > 0.0 && range < 2.0 {
                    Ok(())
                } else {
                    Err(SimError::invalid(
                        "randomization.distribution.range",
                        range,
                        "must lie in (0, 2) (full width as a fraction of the mean)",
                    ))
                }
            }
        }
    }

    /// Standard deviation of the (untruncated) distribution about `nominal`.
    pub fn sigma(&self, nominal: f64) -> f64 {
        match *self {
            Distribution::Nominal => 0.0,
            Distribution::Normal { uncertainty } => uncertainty * nominal.abs() / 3.0,
            Distribution::Uniform { range } => range * nominal.abs() / 12f64.sqrt(),
        }
    }

    /// The value at unit-cube coordinate `x` in [0, 1] (the Sobol method's Ω^k, eq. 4.4): for
    /// the uniform, nominal·(1 - range/2 + range·x); the normal's quantile is not offered (use
    /// [`Distribution::sample`]); the nominal ignores `x`.
    pub fn from_unit(&self, nominal: f64, x: f64) -> f64 {
        match *self {
            Distribution::Uniform { range } => nominal * (1.0 - 0.5 * range + range * x),
            _ => nominal,
        }
    }

    /// One draw about `nominal` within `bounds` (see the type's docs). A nominal value outside
    /// `bounds`, or a domain the distribution almost never reaches, is an error naming `field`.
    pub fn sample<R: Rng + ?Sized>(
        &self,
        field: &str,
        nominal: f64,
        bounds: &Bounds,
        rng: &mut R,
    ) -> Result<f64> {
        match *self {
            Distribution::Nominal => Ok(nominal),
            Distribution::Normal { .. } | Distribution::Uniform { .. } => {
                if !bounds.contains(nominal) {
                    return Err(SimError::invalid(
                        field,
                        nominal,
                        "nominal value lies outside the factor's physical domain",
                    ));
                }
                for _ in 0..MAX_REJECTIONS {
                    let v = match *self {
                        Distribution::Normal { .. } => {
                            nominal + self.sigma(nominal) * standard_normal(rng)
                        }
                        _ => self.from_unit(nominal, unit_uniform(rng)),
                    };
                    if bounds.contains(v) {
                        return Ok(v);
                    }
                }
                Err(SimError::invalid(
                    field,
                    nominal,
                    format!("no draw in the physical domain after {MAX_REJECTIONS} tries"),
                ))
            }
        }
    }
}

/// How the terrain is chosen at each reset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TerrainMode {
    /// A new fractal terrain each episode, its seed drawn from the episode's stream, with the
    /// episode's D (section 4.4.2: "a new terrain is generated for each model evaluation").
    #[default]
    PerEpisode,
    /// The same terrain seed every episode (common random numbers): the terrain changes only
    /// through D, with the same underlying random draws.
    Fixed {
        /// Seed of the terrain's ChaCha stream.
        seed: u64,
    },
}

/// Domain-randomisation settings of an environment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RandomizationConfig {
    /// Distribution of every randomised factor.
    pub distribution: Distribution,
    /// Names of the randomised factors (default: all eleven); the others stay nominal.
    pub factors: Option<Vec<String>>,
    /// New terrain each episode or a fixed one.
    pub terrain: TerrainMode,
    /// Unmodelled-effect parameters drawn at each reset, in this order (default none: the
    /// effects stay as the parameters set them).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub effects: Vec<EffectDraw>,
}

/// How an unmodelled-effect parameter is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum EffectDistribution {
    /// Uniform on [low, high] (one word per draw).
    Uniform {
        /// Lower end, within the parameter's bounds.
        low: f64,
        /// Upper end, within the parameter's bounds, >= low.
        high: f64,
    },
    /// Normal with `mean` and standard deviation `std`, truncated to the parameter's bounds by
    /// rejection (two words per try).
    Normal {
        /// Mean, within the parameter's bounds.
        mean: f64,
        /// Standard deviation, > 0.
        std: f64,
    },
}

/// One unmodelled-effect parameter drawn at each reset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EffectDraw {
    /// Dotted name, `unmodelled.<effect>.<param>` (the registry's, `crate::unmodelled`).
    pub param: String,
    /// Its distribution.
    pub distribution: EffectDistribution,
}

/// A configuration's [`EffectDraw`]s, resolved against the registry.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct EffectRandomizer {
    draws: Vec<(&'static str, &'static str, EffectDistribution, [f64; 2])>,
}

impl EffectRandomizer {
    /// Checks every draw: a registry parameter (each at most once), its distribution's
    /// numbers finite and inside the parameter's bounds. Errors name
    /// `randomization.effects[k]` and the value.
    pub fn new(draws: &[EffectDraw]) -> Result<Self> {
        let mut out = Vec::with_capacity(draws.len());
        for (k, d) in draws.iter().enumerate() {
            let field = format!("randomization.effects[{k}]");
            let found = crate::unmodelled::registry().iter().find_map(|e| {
                e.params
                    .iter()
                    .find(|p| d.param == format!("unmodelled.{}.{}", e.name, p.name))
                    .map(|p| (e.name, p))
            });
            let Some((effect, p)) = found else {
                return Err(SimError::invalid(
                    format!("{field}.param"),
                    &d.param,
                    "not an unmodelled-effect parameter (unmodelled.<effect>.<param>; see the \
                     registry)",
                ));
            };
            if out.iter().any(|(e, q, _, _)| *e == effect && *q == p.name) {
                return Err(SimError::invalid(
                    format!("{field}.param"),
                    &d.param,
                    "drawn twice",
                ));
            }
            let inside = |v: f64| v.is_finite() && v >= p.min && v <= p.max;
            let bounds = format!(
                "must be finite and lie in [{}, {}] {}",
                p.min, p.max, p.unit
            );
            match d.distribution {
                EffectDistribution::Uniform { low, high } => {
                    if !inside(low) {
                        return Err(SimError::invalid(format!("{field}.low"), low, bounds));
                    }
                    if !inside(high) || high < low {
                        return Err(SimError::invalid(
                            format!("{field}.high"),
                            high,
                            format!("{bounds}, >= low"),
                        ));
                    }
                }
                EffectDistribution::Normal { mean, std } => {
                    if !inside(mean) {
                        return Err(SimError::invalid(format!("{field}.mean"), mean, bounds));
                    }
                    if !(std.is_finite() && std > 0.0) {
                        return Err(SimError::invalid(
                            format!("{field}.std"),
                            std,
                            "must be finite and > 0",
                        ));
                    }
                }
            }
            out.push((effect, p.name, d.distribution, [p.min, p.max]));
        }
        Ok(Self { draws: out })
    }

    /// Whether there is nothing to draw.
    pub fn is_empty(&self) -> bool {
        self.draws.is_empty()
    }

    /// Draws every parameter, in the configuration's order, into `params`.
    pub fn sample<R: Rng + ?Sized>(&self, params: &mut RobotParams, rng: &mut R) -> Result<()> {
        for &(effect, name, dist, [lo, hi]) in &self.draws {
            let v = match dist {
                EffectDistribution::Uniform { low, high } => low + (high - low) * unit_uniform(rng),
                EffectDistribution::Normal { mean, std } => {
                    let mut drawn = None;
                    for _ in 0..MAX_REJECTIONS {
                        let v = mean + std * standard_normal(rng);
                        if v >= lo && v <= hi {
                            drawn = Some(v);
                            break;
                        }
                    }
                    drawn.ok_or_else(|| {
                        SimError::invalid(
                            format!("unmodelled.{effect}.{name}"),
                            mean,
                            format!("no draw in the bounds after {MAX_REJECTIONS} tries"),
                        )
                    })?
                }
            };
            *params
                .unmodelled
                .value_mut(effect, name)
                .expect("resolved against the registry") = v;
        }
        params.unmodelled.validate()
    }
}

/// Draws the factor values of one episode.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Randomizer {
    distribution: Distribution,
    active: [bool; NUM_FACTORS],
}

impl Randomizer {
    /// Checks the configuration (distribution numbers, factor names).
    pub fn new(config: &RandomizationConfig) -> Result<Self> {
        config.distribution.validate()?;
        let mut active = [config.factors.is_none(); NUM_FACTORS];
        for name in config.factors.iter().flatten() {
            active[factor_index(name)?] = true;
        }
        Ok(Self {
            distribution: config.distribution,
            active,
        })
    }

    /// All eleven values for one episode (inactive factors at their nominal). Draws only for
    /// active factors, in table order, so the same stream gives the same values.
    pub fn sample<R: Rng + ?Sized>(
        &self,
        params: &RobotParams,
        roughness: f64,
        rng: &mut R,
    ) -> Result<[f64; NUM_FACTORS]> {
        let mut values = nominal_values(params, roughness);
        for (i, f) in FACTORS.iter().enumerate() {
            if self.active[i] {
                values[i] = self
                    .distribution
                    .sample(f.name, values[i], &f.bounds(params), rng)?;
            }
        }
        Ok(values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn stats(xs: &[f64]) -> (f64, f64) {
        let n = xs.len() as f64;
        let m = xs.iter().sum::<f64>() / n;
        let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
        (m, v.sqrt())
    }

    #[test]
    fn table_matches_table_4_1() {
        let symbols: Vec<&str> = thesis_factors().iter().map(|f| f.symbol).collect();
        assert_eq!(
            symbols,
            ["M_v", "I_v", "CG_v", "M_t", "I_t", "K_t", "B_t", "K_v", "B_v", "mu", "D"]
        );
        let mut names: Vec<&str> = thesis_factors().iter().map(|f| f.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), NUM_FACTORS);
        // Every path names something that exists in the parameter set.
        let tree = RobotParams::default().to_value();
        for f in thesis_factors() {
            match f.target {
                FactorTarget::Parameter(p) => assert!(number_at(&tree, p).is_some(), "{p}"),
                FactorTarget::Scale(ps) => {
                    for p in ps {
                        assert!(node_mut(&mut tree.clone(), p).is_some(), "{p}")
                    }
                }
                FactorTarget::Roughness => {}
            }
        }
    }

    #[test]
    fn nominal_values_are_the_thesis_numbers() {
        let p = RobotParams::default();
        let v = nominal_values(&p, 2.5);
        // Table A.1, Table 3.1, section 3.4.
        assert_eq!(
            v,
            [2.31, 1.0, 1.0, 0.196, 1.0, 6000.0, 18.0, 500.0, 1.0, 1.0, 2.5]
        );
        for (f, x) in thesis_factors().iter().zip(v) {
            assert_eq!(f.nominal(&p, 2.5), x);
        }
    }

    #[test]
    fn applying_nominal_values_is_the_identity() {
        let p = RobotParams::default();
        let (q, d) = apply(&p, 2.4, &nominal_values(&p, 2.4)).unwrap();
        assert_eq!(q, p);
        assert_eq!(d, 2.4);
    }

    #[test]
    fn scales_multiply_every_lumped_parameter() {
        let p = RobotParams::default();
        let (q, d) = apply_named(
            &p,
            2.5,
            &[
                ("body_inertia", 1.5),
                ("body_cg", 0.8),
                ("wheel_inertia", 2.0),
                ("suspension_damping", 0.5),
                ("ground_friction", 0.7),
                ("terrain_roughness", 2.2),
            ],
        )
        .unwrap();
        for r in 0..3 {
            for c in 0..3 {
                assert_eq!(q.body.inertia[r][c], p.body.inertia[r][c] * 1.5);
            }
        }
        assert_eq!(q.body.cg_b, p.body.cg_b * 0.8);
        assert_eq!(q.body.cg_h, p.body.cg_h * 0.8);
        assert_eq!(q.wheel.spin_inertia, p.wheel.spin_inertia * 2.0);
        assert_eq!(q.wheel.transverse_inertia, p.wheel.transverse_inertia * 2.0);
        assert_eq!(
            q.suspension.damping_linear,
            p.suspension.damping_linear * 0.5
        );
        assert_eq!(
            q.suspension.damping_quadratic,
            p.suspension.damping_quadratic * 0.5
        );
        assert_eq!(q.tire.friction, 0.7);
        assert_eq!(d, 2.2);
        // Everything else untouched.
        assert_eq!(q.body.mass, p.body.mass);
        assert_eq!(q.suspension.stiffness, p.suspension.stiffness);
    }

    #[test]
    fn values_outside_the_domain_name_the_factor() {
        let p = RobotParams::default();
        let err = apply_named(&p, 2.5, &[("body_mass", -1.0)]).unwrap_err();
        assert!(err.to_string().contains("body_mass"), "{err}");
        let err = apply_named(&p, 2.5, &[("terrain_roughness", 3.0)]).unwrap_err();
        assert!(err.to_string().contains("terrain_roughness"), "{err}");
        // The CG may not leave the wheelbase: b s < L.
        let s = p.geometry.wheelbase / p.body.cg_b;
        assert!(apply_named(&p, 2.5, &[("body_cg", s * 0.999)]).is_ok());
        assert!(apply_named(&p, 2.5, &[("body_cg", s)]).is_err());
        let err = apply_named(&p, 2.5, &[("grip", 1.0)]).unwrap_err();
        assert!(err.to_string().contains("ground_friction"), "{err}");
        assert!(apply(&p, 2.5, &[1.0; 3]).is_err());
        // Damping may be zero, masses not.
        assert!(apply_named(&p, 2.5, &[("tire_damping", 0.0)]).is_ok());
        assert!(apply_named(&p, 2.5, &[("wheel_mass", 0.0)]).is_err());
    }

    #[test]
    fn normal_draws_have_the_eq_4_11_spread() {
        // sigma = u mean / 3; the sample mean and sd must match within their sampling error.
        let p = RobotParams::default();
        let n = 40_000;
        for &u in &UNCERTAINTY_LEVELS {
            let r = Randomizer::new(&RandomizationConfig {
                distribution: Distribution::Normal { uncertainty: u },
                factors: Some(vec!["body_mass".into(), "tire_stiffness".into()]),
                terrain: TerrainMode::PerEpisode,
                effects: Vec::new(),
            })
            .unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            let draws: Vec<[f64; NUM_FACTORS]> = (0..n)
                .map(|_| r.sample(&p, 2.5, &mut rng).unwrap())
                .collect();
            for (i, mean) in [(0usize, 2.31), (5, 6000.0)] {
                let xs: Vec<f64> = draws.iter().map(|d| d[i]).collect();
                let (m, s) = stats(&xs);
                let sigma = u * mean / 3.0;
                let se_mean = sigma / (n as f64).sqrt();
                assert!(
                    (m - mean).abs() < 4.0 * se_mean,
                    "u {u}: mean {m} vs {mean}"
                );
                // sd of the sample sd ~ sigma / sqrt(2n).
                let se_sd = sigma / (2.0 * n as f64).sqrt();
                assert!((s - sigma).abs() < 4.0 * se_sd, "u {u}: sd {s} vs {sigma}");
            }
            // Inactive factors stay nominal.
            assert!(draws.iter().all(|d| d[3] == 0.196 && d[10] == 2.5));
        }
    }

    #[test]
    fn truncated_roughness_matches_the_truncated_normal() {
        // D ~ N(2.5, sigma) truncated to (2, 3), sigma = 0.5 * 2.5 / 3. Symmetric truncation at
        // +-a sigma: mean 2.5, variance sigma^2 (1 - 2 a phi(a) / (2 Phi(a) - 1)).
        let p = RobotParams::default();
        let r = Randomizer::new(&RandomizationConfig {
            distribution: Distribution::Normal { uncertainty: 0.5 },
            factors: Some(vec!["terrain_roughness".into()]),
            terrain: TerrainMode::PerEpisode,
            effects: Vec::new(),
        })
        .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let n = 40_000;
        let xs: Vec<f64> = (0..n)
            .map(|_| r.sample(&p, 2.5, &mut rng).unwrap()[10])
            .collect();
        assert!(xs.iter().all(|&d| d > 2.0 && d < 3.0));
        let sigma = 0.5 * 2.5 / 3.0;
        let a: f64 = 0.5 / sigma;
        let phi = (-0.5 * a * a).exp() / (2.0 * std::f64::consts::PI).sqrt();
        // Phi(a) by the Abramowitz-Stegun 26.2.17 approximation (|error| < 7.5e-8).
        let t = 1.0 / (1.0 + 0.231_641_9 * a);
        let poly = t
            * (0.319_381_530
                + t * (-0.356_563_782
                    + t * (1.781_477_937 + t * (-1.821_255_978 + t * 1.330_274_429))));
        let cdf = 1.0 - phi * poly;
        let var = sigma * sigma * (1.0 - 2.0 * a * phi / (2.0 * cdf - 1.0));
        let (m, s) = stats(&xs);
        assert!(
            (m - 2.5).abs() < 4.0 * var.sqrt() / (n as f64).sqrt(),
            "{m}"
        );
        assert!(
            (s - var.sqrt()).abs() < 0.01 * var.sqrt(),
            "{s} vs {}",
            var.sqrt()
        );
    }

    #[test]
    fn uniform_draws_cover_the_sobol_range() {
        let p = RobotParams::default();
        let r = Randomizer::new(&RandomizationConfig {
            distribution: Distribution::Uniform { range: SOBOL_RANGE },
            factors: None,
            terrain: TerrainMode::PerEpisode,
            effects: Vec::new(),
        })
        .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let n = 40_000;
        let xs: Vec<f64> = (0..n)
            .map(|_| r.sample(&p, 2.5, &mut rng).unwrap()[9])
            .collect();
        assert!(xs.iter().all(|&m| (0.9..1.1).contains(&m)));
        let (m, s) = stats(&xs);
        // Uniform on [0.9, 1.1): mean 1, sd 0.2 / sqrt(12).
        assert!((m - 1.0).abs() < 4.0 * 0.0577 / (n as f64).sqrt());
        assert!((s - 0.2 / 12f64.sqrt()).abs() < 0.002);
        assert!(xs.iter().any(|&m| m < 0.901) && xs.iter().any(|&m| m > 1.099));
    }

    #[test]
    fn same_stream_same_values() {
        let p = RobotParams::default();
        let r = Randomizer::new(&RandomizationConfig {
            distribution: Distribution::Normal { uncertainty: 0.2 },
            ..Default::default()
        })
        .unwrap();
        let a = r
            .sample(&p, 2.5, &mut ChaCha8Rng::seed_from_u64(5))
            .unwrap();
        let b = r
            .sample(&p, 2.5, &mut ChaCha8Rng::seed_from_u64(5))
            .unwrap();
        let c = r
            .sample(&p, 2.5, &mut ChaCha8Rng::seed_from_u64(6))
            .unwrap();
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
        assert_ne!(a, c);
        // Every draw gives a valid parameter set.
        let (q, d) = apply(&p, 2.5, &a).unwrap();
        q.validate().unwrap();
        assert!(d > 2.0 && d < 3.0);
    }

    #[test]
    fn bad_configurations_are_rejected() {
        for dist in [
            Distribution::Normal { uncertainty: 0.0 },
            Distribution::Normal {
                uncertainty: f64::NAN,
            },
            Distribution::Uniform { range: 2.0 },
        ] {
            let err = Randomizer::new(&RandomizationConfig {
                distribution: dist,
                ..Default::default()
            })
            .unwrap_err();
            assert!(
                err.to_string().contains("randomization.distribution"),
                "{err}"
            );
        }
        let err = Randomizer::new(&RandomizationConfig {
            factors: Some(vec!["mass".into()]),
            ..Default::default()
        })
        .unwrap_err();
        assert!(err.to_string().contains("mass"), "{err}");
    }
}
