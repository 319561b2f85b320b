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

pub fn sample(spec: &ParamSpec, rng: &mut impl Rng) -> f64 {
    match spec {
        ParamSpec::Fixed(x) => *x,
        ParamSpec::Dist(Dist::Normal {
            mean,
            std,
            min,
            max,
        }) => {
            if *std == 0.0 {
                return mean.clamp(*min, *max);
            }
            let d = Normal::new(*mean, *std).expect("checked std >= 0");
            for _ in 0..1000 {
                let x = d.sample(rng);
                if x >= *min && x <= *max {
                    return x;
                }
            }
            mean.clamp(*min, *max)
        }
        ParamSpec::Dist(Dist::Uniform { low, high }) => {
            if low == high {
                *low
            } else {
                rng.random_range(*low..*high)
            }
        }
        ParamSpec::Dist(Dist::Lognormal { median, sigma }) => LogNormal::new(median.ln(), *sigma)
            .expect("checked sigma >= 0")
            .sample(rng),
    }
}

/// Draw a complete law of model `name` (checked by `check_params`).
pub fn model(name: &str, params: &BTreeMap<String, ParamSpec>, rng: &mut impl Rng) -> Model {
    let mut get = |k: &str, default: f64| params.get(k).map(|s| sample(s, rng)).unwrap_or(default);
    match name {
        "fvdm" | "ovm" => {
            let alpha = get("alpha", 0.0);
            let beta = if name == "fvdm" {
                get("beta", 0.0)
            } else {
                0.0
            };
            Model::Fvdm(Fvdm {
                alpha,
                beta,
                v0: get("v0", 0.0),
                m: get("m", 0.0),
                bf: get("bf", 0.0),
                bc: get("bc", 0.0),
            })
        }
        "krauss" => Model::Krauss(Krauss::new(
            get("accel", 0.0),
            get("decel", 0.0),
            get("tau", 0.0),
            get("minGap", 0.0),
            get("maxSpeed", 0.0),
        )),
        _ => Model::Idm(Idm {
            v0: get("v0", 0.0),
            t: get("T", 0.0),
            a: get("a", 0.0),
            b: get("b", 0.0),
            s0: get("s0", 0.0),
            delta: get("delta", 4.0),
        }),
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

pub fn pick<'a, T>(items: &'a [T], rng: &mut impl Rng) -> &'a T {
    &items[rng.random_range(0..items.len())]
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
