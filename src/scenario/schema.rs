//! The scenario file format (TOML). Unknown keys are rejected everywhere.
//! Annotated example: README.md, "Scenario files".

use crate::model::VStarSource;
use crate::sim::{LeaderProfile, UpdateRule};
use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::Deserialize;
use std::collections::BTreeMap;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Output folder name; default: the file's stem.
    pub name: Option<String>,
    #[serde(default)]
    pub description: String,
    /// Seed of every random draw; `--seed` overrides it.
    #[serde(default)]
    pub seed: u64,
    pub road: Road,
    pub time: Time,
    pub vehicles: Vehicles,
    #[serde(default)]
    pub initial: Initial,
    pub humans: Humans,
    pub cav: Option<Cav>,
    pub leader: Option<LeaderProfile>,
    #[serde(default)]
    pub output: Output,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum Road {
    /// Single-lane closed ring of `length` metres.
    Ring { length: f64 },
    /// Open straight road; vehicle 0 drives the `[leader]` profile.
    Straight,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Time {
    pub dt: f64,
    pub duration: f64,
    #[serde(default)]
    pub warmup: f64,
    #[serde(default)]
    pub update: UpdateRule,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vehicles {
    /// Ring: all vehicles. Straight: the followers behind the head vehicle 0.
    pub count: usize,
    /// Length of a human-driven vehicle (m).
    #[serde(default = "default_length")]
    pub length: f64,
    /// Length of a CAV (m); default: `length`.
    pub cav_length: Option<f64>,
}

fn default_length() -> f64 {
    4.5
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// `"uniform"` (ring: L/N each), `"equilibrium"` (each vehicle at its
    /// equilibrium headway for one common speed), or a headway in metres
    /// (straight).
    pub spacing: Option<Spacing>,
    /// `"equilibrium"` (default) or a speed (m/s).
    pub speed: Option<SpeedInit>,
    pub perturbation: Option<Perturbation>,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Spacing {
    Headway(f64),
    Named(SpacingRule),
}

#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(rename_all = "lowercase")]
pub enum SpacingRule {
    Uniform,
    Equilibrium,
}

/// `initial.speed`: a number (m/s), or `"equilibrium"`.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum SpeedInit {
    Value(f64),
    Named(SpeedRule),
}

/// The named initial speed: the equilibrium speed of the initial spacing.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(rename_all = "lowercase")]
pub enum SpeedRule {
    Equilibrium,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Perturbation {
    /// Index of the perturbed vehicle.
    #[serde(default)]
    pub vehicle: usize,
    /// Forward shift of its position (m).
    #[serde(default)]
    pub dx: f64,
    /// Change of its initial speed (m/s).
    #[serde(default)]
    pub dv: f64,
}

/// A model parameter: a number, or a distribution drawn once per vehicle.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum ParamSpec {
    Fixed(f64),
    Dist(Dist),
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(tag = "dist", rename_all = "lowercase", deny_unknown_fields)]
pub enum Dist {
    /// Normal, truncated to `[min, max]` by redrawing.
    Normal {
        mean: f64,
        std: f64,
        #[serde(default = "neg_inf")]
        min: f64,
        #[serde(default = "pos_inf")]
        max: f64,
    },
    Uniform {
        low: f64,
        high: f64,
    },
    /// Log-normal with the given median and log-space standard deviation.
    Lognormal {
        median: f64,
        sigma: f64,
    },
}

fn neg_inf() -> f64 {
    f64::NEG_INFINITY
}
fn pos_inf() -> f64 {
    f64::INFINITY
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Humans {
    /// `fvdm`, `ovm`, `idm` or `krauss`; ignored when `inventory` is given.
    pub model: Option<String>,
    #[serde(default)]
    pub params: BTreeMap<String, ParamSpec>,
    /// Reaction delay (s), number or distribution.
    pub tau: Option<ParamSpec>,
    /// Draw each human's law and delay from this inventory file (relative
    /// to the scenario file) instead of `model`/`params`.
    pub inventory: Option<String>,
    /// Draw only the inventory's locally stable drivers: those whose delay is
    /// below the delay margin of their linearised law at their calibrated
    /// headway (a driver beyond it oscillates ever more behind a steady leader).
    #[serde(default)]
    pub stable_only: bool,
    /// `"best"` (default): each drawn driver drives its best fit;
    /// `"ensemble"`: a member of its calibration ensemble, drawn uniformly
    /// (an inventory calibrated with `--restarts K > 1`).
    pub sampling: Option<String>,
    #[serde(default = "neg_inf")]
    pub accel_min: f64,
    #[serde(default = "pos_inf")]
    pub accel_max: f64,
    /// Humans directly behind a CAV may drive differently.
    pub behind_cav: Option<BehindCav>,
    /// The safe-speed cap on every human law (docs/safety.md); default
    /// `"none"` (the decision: `scenario/realism.rs`).
    #[serde(default)]
    pub safety: SafetySpec,
    /// Ornstein-Uhlenbeck acceleration noise per driver; default none.
    pub noise: Option<NoiseSpec>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BehindCav {
    /// How many humans behind each CAV use the overrides.
    #[serde(default = "one")]
    pub count: usize,
    #[serde(default)]
    pub params: BTreeMap<String, ParamSpec>,
    pub tau: Option<ParamSpec>,
}

fn one() -> usize {
    1
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cav {
    pub count: Option<usize>,
    /// Share of eligible vehicles that are CAVs, rounded to the nearest count.
    pub penetration: Option<f64>,
    #[serde(default)]
    pub placement: Placement,
    pub gains: Option<GainsSpec>,
    /// A `design.json` from `cavsim design` (relative to the scenario file).
    pub design: Option<String>,
    #[serde(default)]
    pub lambda2: f64,
    /// Standstill target headway (m); default: the initial equilibrium headway.
    pub lambda3: Option<f64>,
    #[serde(default)]
    pub v_star: VStarSource,
    /// Communication/actuation delay (s).
    #[serde(default)]
    pub tau: f64,
    #[serde(default = "neg_inf")]
    pub accel_min: f64,
    #[serde(default = "pos_inf")]
    pub accel_max: f64,
    /// The same safe-speed cap as the humans' (docs/safety.md), a CAV's
    /// collision-avoidance layer over its linear law; default `"none"`.
    #[serde(default)]
    pub safety: SafetySpec,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GainsSpec {
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
}

#[derive(Debug, Clone, Copy, Deserialize, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Placement {
    /// Evenly spread.
    #[default]
    Uniform,
    /// Distinct positions drawn uniformly.
    Random,
    /// One consecutive block at a drawn position.
    Clustered,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Sampling interval of trajectories and speed statistics (s).
    #[serde(default = "half")]
    pub interval: f64,
    #[serde(default = "yes")]
    pub trajectories: bool,
    #[serde(default = "yes")]
    pub plots: bool,
}

impl Default for Output {
    fn default() -> Output {
        Output {
            interval: half(),
            trajectories: true,
            plots: true,
        }
    }
}

fn half() -> f64 {
    0.5
}
fn yes() -> bool {
    true
}

/// `humans.safety`: `"none"` or the parameters of the safe-speed rule.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum SafetySpec {
    #[default]
    None,
    Gipps(SafetyTable),
}

/// The safe-speed rule's parameters, each a number or a distribution
/// drawn per driver.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SafetyTable {
    /// The driver's braking deceleration (m/s^2).
    pub decel: ParamSpec,
    /// The deceleration it assumes its leader capable of; default `decel`.
    pub leader_decel: Option<ParamSpec>,
    /// Gap kept at standstill (m); default 1.
    pub min_gap: Option<ParamSpec>,
}

impl<'de> Deserialize<'de> for SafetySpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = SafetySpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("\"none\" or a table { decel, leader_decel, min_gap }")
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<SafetySpec, E> {
                match s {
                    "none" => Ok(SafetySpec::None),
                    _ => Err(E::custom(format!(
                        "unknown safety rule `{s}`: expected \"none\" or a table {{ decel, leader_decel, min_gap }}"
                    ))),
                }
            }
            fn visit_map<A: MapAccess<'de>>(self, m: A) -> Result<SafetySpec, A::Error> {
                SafetyTable::deserialize(de::value::MapAccessDeserializer::new(m))
                    .map(SafetySpec::Gipps)
            }
        }
        d.deserialize_any(V)
    }
}

/// `humans.noise`: an Ornstein-Uhlenbeck acceleration term per driver.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    /// Stationary standard deviation (m/s^2).
    pub sigma: ParamSpec,
    /// Correlation time (s).
    pub tau: ParamSpec,
}
