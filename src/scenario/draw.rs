//! Seeded draws: CAV placement and per-vehicle parameters.

use super::schema::{Dist, ParamSpec, Placement};
use crate::model::{Fvdm, Idm, Krauss, Model, Param, MAX_REACTION_DELAY};
use rand::Rng;
use rand_distr::{Distribution, LogNormal, Normal};
use std::collections::BTreeMap;

/// Parameter names of each human model, in the order they are drawn.
pub fn param_names(model: &str) -> Option<Vec<&'static str>> {
    crate::model::params_of(model).map(|ps| ps.iter().map(|p| p.name).collect())
}

/// Parameters that may be left out (they have defaults).
fn optional(model: &str, name: &str) -> bool {
    matches!((model, name), ("idm", "delta") | ("krauss", "sigma"))
}

/// Smallest and largest value a parameter can be drawn with (a
/// lognormal: `(0, inf)`).
pub(super) fn range(spec: &ParamSpec) -> (f64, f64) {
    match spec {
        ParamSpec::Fixed(x) => (*x, *x),
        ParamSpec::Dist(Dist::Normal { min, max, .. }) => (*min, *max),
        ParamSpec::Dist(Dist::Uniform { low, high }) => (*low, *high),
        ParamSpec::Dist(Dist::Lognormal { .. }) => (f64::MIN_POSITIVE, f64::INFINITY),
    }
}

/// Every value `spec` can draw lies in the parameter's range (model/params.rs).
pub(super) fn check_support(p: &Param, spec: &ParamSpec) -> Result<(), String> {
    let (lo, hi) = range(spec);
    if !(lo > p.min || (!p.open && lo == p.min)) {
        let op = if p.open { ">" } else { ">=" };
        let hint = if lo.is_infinite() {
            " (give the distribution a min)"
        } else {
            ""
        };
        return Err(format!(
            "must be {op} {} for every draw, found a lowest value of {lo}{hint}",
            p.min
        ));
    }
    if !(hi <= p.max || p.max == f64::MAX) {
        return Err(format!(
            "must be <= {} for every draw, found a highest value of {hi}",
            p.max
        ));
    }
    Ok(())
}

/// Krauss's `sigma`: cavsim's Krauss is SUMO's without random dawdling.
fn check_krauss(params: &BTreeMap<String, ParamSpec>) -> Result<(), (String, String)> {
    match params.get("sigma") {
        Some(spec) if *spec != ParamSpec::Fixed(0.0) => Err((
            "sigma".into(),
            "only sigma = 0 is supported: cavsim's Krauss is SUMO's without random dawdling".into(),
        )),
        _ => Ok(()),
    }
}

pub fn largest(params: &BTreeMap<String, ParamSpec>, name: &str) -> Option<f64> {
    params.get(name).map(|p| range(p).1)
}

/// Check a parameter table against a model: every name known and, when
/// `complete`, every required name present. Errors are `(key, message)`.
pub fn check_params(
    model: &str,
    params: &BTreeMap<String, ParamSpec>,
    complete: bool,
) -> Result<(), (String, String)> {
    let names = param_names(model).ok_or_else(|| {
        (
            String::new(),
            format!("unknown model `{model}`: expected fvdm, ovm, idm or krauss"),
        )
    })?;
    if model == "krauss" {
        check_krauss(params)?;
    }
    let ranges = crate::model::params_of(model).expect("a known model");
    for (k, spec) in params {
        if !names.contains(&k.as_str()) {
            return Err((
                k.clone(),
                format!(
                    "`{k}` is not a parameter of {model} (expected one of {})",
                    names.join(", ")
                ),
            ));
        }
        check_spec(spec, f64::NEG_INFINITY).map_err(|m| (k.clone(), m))?;
        let p = ranges.iter().find(|p| p.name == k).expect("a known name");
        check_support(p, spec).map_err(|m| (k.clone(), m))?;
    }
    if complete {
        for n in names {
            if !(params.contains_key(n) || optional(model, n)) {
                return Err((n.to_string(), format!("missing parameter `{n}` of {model}")));
            }
        }
    }
    Ok(())
}

/// A reaction delay: a valid draw between 0 and `MAX_REACTION_DELAY`.
pub fn check_delay(spec: &ParamSpec) -> Result<(), String> {
    check_spec(spec, 0.0)?;
    let (lo, hi) = range(spec);
    if lo < 0.0 || hi > MAX_REACTION_DELAY {
        return Err(format!(
            "every draw must lie in [0, {MAX_REACTION_DELAY}] s (a longer delay is not a driver's), found draws in [{lo}, {hi}]"
        ));
    }
    Ok(())
}

pub fn check_spec(spec: &ParamSpec, min: f64) -> Result<(), String> {
    match spec {
        ParamSpec::Fixed(x) if !x.is_finite() || *x < min => Err(format!("invalid value {x}")),
        // every number finite (bounds may be infinite, not NaN): a NaN or
        // infinite parameter would reach the samplers, which reject it
        ParamSpec::Dist(Dist::Normal {
            mean,
            std,
            min: lo,
            max: hi,
        }) if !(mean.is_finite() && std.is_finite() && *std >= 0.0 && lo < hi) => Err(format!(
            "normal needs a finite mean, a finite std >= 0 and min < max, found mean {mean}, std {std}, min {lo}, max {hi}"
        )),
        ParamSpec::Dist(Dist::Uniform { low, high })
            if !(low.is_finite() && high.is_finite() && low <= high) =>
        {
            Err(format!("uniform needs finite low <= high, found low {low}, high {high}"))
        }
        ParamSpec::Dist(Dist::Lognormal { median, sigma })
            if !(median.is_finite() && sigma.is_finite() && *median > 0.0 && *sigma >= 0.0) =>
        {
            Err(format!(
                "lognormal needs a finite median > 0 and a finite sigma >= 0, found median {median}, sigma {sigma}"
            ))
        }
        _ => Ok(()),
    }
}

/// The value [`sample`] gives `spec` without a draw, if it needs none (a
/// fixed value, a normal of no spread, a uniform of one point).
pub fn fixed(spec: &ParamSpec) -> Option<f64> {
    match spec {
        ParamSpec::Fixed(x) => Some(*x),
        ParamSpec::Dist(Dist::Normal {
            mean,
            std,
            min,
            max,
        }) if *std == 0.0 => Some(mean.clamp(*min, *max)),
        ParamSpec::Dist(Dist::Uniform { low, high }) if low == high => Some(*low),
        _ => None,
    }
}

pub fn sample(spec: &ParamSpec, rng: &mut impl Rng) -> f64 {
    if let Some(x) = fixed(spec) {
        return x;
    }
    match spec {
        ParamSpec::Dist(Dist::Normal {
            mean,
            std,
            min,
            max,
        }) => {
            let d = Normal::new(*mean, *std).expect("checked std >= 0");
            for _ in 0..1000 {
                let x = d.sample(rng);
                if x >= *min && x <= *max {
                    return x;
                }
            }
            mean.clamp(*min, *max)
        }
        ParamSpec::Dist(Dist::Uniform { low, high }) => rng.random_range(*low..*high),
        ParamSpec::Dist(Dist::Lognormal { median, sigma }) => LogNormal::new(median.ln(), *sigma)
            .expect("checked sigma >= 0")
            .sample(rng),
        ParamSpec::Fixed(_) => unreachable!("a fixed value needs no draw"),
    }
}

/// Draw a complete law of model `name` (checked by `check_params`).
pub fn model(name: &str, params: &BTreeMap<String, ParamSpec>, rng: &mut impl Rng) -> Model {
    LawDraw::new(name, params).draw(rng)
}

/// A law of `humans.params` resolved once: its kind and the specs of its
/// parameters in the order [`model`] draws them, so that drawing many
/// vehicles looks no key up (the same draws in the same order; a million
/// lookups of six keys were a fifth of a million-vehicle ring's set-up).
pub struct LawDraw<'a> {
    kind: LawKind,
    /// Each parameter's spec, `None` for its default.
    specs: [Option<&'a ParamSpec>; 6],
    /// The law, when no parameter needs a draw (a ring of one driver).
    fixed: Option<Model>,
}

#[derive(Clone, Copy)]
enum LawKind {
    Fvdm,
    Krauss,
    Idm,
}

impl<'a> LawDraw<'a> {
    pub fn new(name: &str, params: &'a BTreeMap<String, ParamSpec>) -> LawDraw<'a> {
        let (kind, keys): (_, [&str; 6]) = match name {
            // the OVM is the FVDM without its beta, which it never draws
            "fvdm" => (LawKind::Fvdm, ["alpha", "beta", "v0", "m", "bf", "bc"]),
            "ovm" => (LawKind::Fvdm, ["alpha", "", "v0", "m", "bf", "bc"]),
            "krauss" => (
                LawKind::Krauss,
                ["accel", "decel", "tau", "minGap", "maxSpeed", ""],
            ),
            _ => (LawKind::Idm, ["v0", "T", "a", "b", "s0", "delta"]),
        };
        let mut law = LawDraw {
            kind,
            specs: keys.map(|k| if k.is_empty() { None } else { params.get(k) }),
            fixed: None,
        };
        if law.specs.iter().flatten().all(|s| fixed(s).is_some()) {
            law.fixed = Some(law.law(|s| fixed(s).expect("fixed")));
        }
        law
    }

    /// The law of every vehicle, if it is one, drawn without a random
    /// number.
    pub fn fixed_law(&self) -> Option<&Model> {
        self.fixed.as_ref()
    }

    /// One vehicle's law.
    pub fn draw(&self, rng: &mut impl Rng) -> Model {
        match self.fixed {
            Some(m) => m,
            None => self.law(|s| sample(s, rng)),
        }
    }

    /// The law of the parameters `value` gives, in order.
    fn law(&self, mut value: impl FnMut(&ParamSpec) -> f64) -> Model {
        // every default is 0 but the IDM's delta
        let default = |k: usize| match (self.kind, k) {
            (LawKind::Idm, 5) => 4.0,
            _ => 0.0,
        };
        let mut x = [0.0; 6];
        for (k, spec) in self.specs.iter().enumerate() {
            x[k] = spec.map_or(default(k), &mut value);
        }
        let [p0, p1, p2, p3, p4, p5] = x;
        match self.kind {
            LawKind::Fvdm => Model::Fvdm(Fvdm {
                alpha: p0,
                beta: p1,
                v0: p2,
                m: p3,
                bf: p4,
                bc: p5,
            }),
            LawKind::Krauss => Model::Krauss(Krauss::new(p0, p1, p2, p3, p4)),
            LawKind::Idm => Model::Idm(Idm {
                v0: p0,
                t: p1,
                a: p2,
                b: p3,
                s0: p4,
                delta: p5,
            }),
        }
    }
}

/// Replace the named parameters of an already drawn law.
pub fn apply_overrides(
    model: &mut Model,
    params: &BTreeMap<String, ParamSpec>,
    rng: &mut impl Rng,
) {
    for (k, spec) in params {
        let x = sample(spec, rng);
        match model {
            Model::Fvdm(p) => match k.as_str() {
                "alpha" => p.alpha = x,
                "beta" => p.beta = x,
                "v0" => p.v0 = x,
                "m" => p.m = x,
                "bf" => p.bf = x,
                "bc" => p.bc = x,
                _ => {}
            },
            Model::Idm(p) => match k.as_str() {
                "v0" => p.v0 = x,
                "T" => p.t = x,
                "a" => p.a = x,
                "b" => p.b = x,
                "s0" => p.s0 = x,
                "delta" => p.delta = x,
                _ => {}
            },
            Model::Krauss(p) => match k.as_str() {
                "accel" => p.accel = x,
                "decel" => p.decel = x,
                "tau" => p.tau = x,
                "minGap" => p.min_gap = x,
                "maxSpeed" => p.max_speed = x,
                _ => {}
            },
            Model::Cav(_) => {}
        }
    }
}

/// The index of one of `len` items, each as likely.
pub fn pick_index(len: usize, rng: &mut impl Rng) -> usize {
    rng.random_range(0..len)
}

/// Indices of `m` CAVs among `eligible`, sorted.
/// Uniform: `first + floor(k len / m)`; random: `m` distinct draws;
/// clustered: `m` consecutive indices from a drawn start (wrapping).
pub fn place(
    eligible: std::ops::Range<usize>,
    m: usize,
    placement: Placement,
    rng: &mut impl Rng,
) -> Vec<usize> {
    let len = eligible.len();
    if m == 0 || len == 0 {
        return Vec::new();
    }
    let first = eligible.start;
    let mut idx: Vec<usize> = match placement {
        Placement::Uniform => (0..m).map(|k| first + k * len / m).collect(),
        Placement::Random => rand::seq::index::sample(rng, len, m)
            .into_iter()
            .map(|k| first + k)
            .collect(),
        Placement::Clustered => {
            let start = rng.random_range(0..len);
            (0..m).map(|k| first + (start + k) % len).collect()
        }
    };
    idx.sort_unstable();
    idx
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// The law drawn key by key, as before [`LawDraw`]: the resolved
    /// draw must give the same laws and leave the stream in the same place.
    fn model_by_keys(
        name: &str,
        params: &BTreeMap<String, ParamSpec>,
        rng: &mut impl Rng,
    ) -> Model {
        let mut get = |k: &str, d: f64| params.get(k).map(|s| sample(s, rng)).unwrap_or(d);
        match name {
            "fvdm" | "ovm" => {
                let alpha = get("alpha", 0.0);
                let beta = if name == "fvdm" {
                    get("beta", 0.0)
                } else {
                    0.0
                };
                let (v0, m, bf, bc) = (
                    get("v0", 0.0),
                    get("m", 0.0),
                    get("bf", 0.0),
                    get("bc", 0.0),
                );
                Model::Fvdm(Fvdm {
                    alpha,
                    beta,
                    v0,
                    m,
                    bf,
                    bc,
                })
            }
            "krauss" => {
                let (a, d, t) = (get("accel", 0.0), get("decel", 0.0), get("tau", 0.0));
                let (g, v) = (get("minGap", 0.0), get("maxSpeed", 0.0));
                Model::Krauss(Krauss::new(a, d, t, g, v))
            }
            _ => {
                let (v0, t, a) = (get("v0", 0.0), get("T", 0.0), get("a", 0.0));
                let (b, s0, delta) = (get("b", 0.0), get("s0", 0.0), get("delta", 4.0));
                Model::Idm(Idm {
                    v0,
                    t,
                    a,
                    b,
                    s0,
                    delta,
                })
            }
        }
    }

    #[test]
    fn a_resolved_law_draws_as_key_by_key() {
        let keys = [
            "alpha", "beta", "v0", "m", "bf", "bc", "accel", "decel", "tau", "minGap", "maxSpeed",
            "T", "a", "b", "s0", "delta",
        ];
        let mut pick = ChaCha8Rng::seed_from_u64(9);
        for case in 0..400 {
            // a random half of the keys, each fixed or drawn
            let chosen: Vec<&str> = keys.into_iter().filter(|_| pick.random::<bool>()).collect();
            let params: BTreeMap<String, ParamSpec> = chosen
                .into_iter()
                .map(|k| {
                    let spec = match pick.random_range(0..3) {
                        0 => ParamSpec::Fixed(pick.random_range(0.1..5.0)),
                        1 => ParamSpec::Dist(Dist::Uniform {
                            low: 0.5,
                            high: 2.0,
                        }),
                        _ => ParamSpec::Dist(Dist::Normal {
                            mean: 1.0,
                            std: 0.3,
                            min: 0.2,
                            max: 3.0,
                        }),
                    };
                    (k.to_string(), spec)
                })
                .collect();
            for name in ["fvdm", "ovm", "krauss", "idm"] {
                let law = LawDraw::new(name, &params);
                let (mut a, mut b) = (
                    ChaCha8Rng::seed_from_u64(case),
                    ChaCha8Rng::seed_from_u64(case),
                );
                for _ in 0..5 {
                    // as text: a Krauss law's step is NaN until set, and the
                    // shortest round-trip decimals are the bits
                    let (got, want) = (law.draw(&mut a), model_by_keys(name, &params, &mut b));
                    assert_eq!(format!("{got:?}"), format!("{want:?}"), "{name} {params:?}");
                }
                assert_eq!(
                    a.random::<u64>(),
                    b.random::<u64>(),
                    "{name}: the streams parted"
                );
            }
        }
    }

    #[test]
    fn placements_have_the_right_count_and_shape() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        assert_eq!(
            place(0..22, 4, Placement::Uniform, &mut rng),
            vec![0, 5, 11, 16]
        );
        assert_eq!(place(1..11, 2, Placement::Uniform, &mut rng), vec![1, 6]);
        for _ in 0..50 {
            let r = place(0..22, 7, Placement::Random, &mut rng);
            assert_eq!(r.len(), 7);
            assert!(r.windows(2).all(|w| w[0] < w[1]));
            let c = place(0..22, 5, Placement::Clustered, &mut rng);
            // consecutive modulo 22: exactly one break in the cyclic sequence at most
            let breaks = (0..5)
                .filter(|&k| (c[(k + 1) % 5] + 22 - c[k]) % 22 != 1)
                .count();
            assert_eq!(breaks, 1, "{c:?}");
        }
    }
}
