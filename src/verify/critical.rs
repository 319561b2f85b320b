//! The critical penetration of a ring sweep (docs/verify.md, "Critical
//! penetration"): the smallest CAV share at which the mean speed std falls
//! below a threshold, simulated with a bootstrap interval over seeds, and
//! predicted by the linear theory as `1 / (1 + n*)`.

use crate::spectra::pool::stream;
use crate::sweep::{Row, METRICS};
use anyhow::{bail, Context};
use rand::Rng;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

fn metric(name: &str) -> usize {
    METRICS.iter().position(|m| *m == name).unwrap()
}

/// Per rate, ascending: the seeds' values of `name`.
fn by_rate(rows: &[Row], name: &str) -> Vec<(f64, Vec<f64>)> {
    let m = metric(name);
    let mut map: BTreeMap<u64, (f64, Vec<f64>)> = BTreeMap::new();
    for r in rows {
        if let Some(x) = r.values[m] {
            // rates are >= 0, so their bits sort as the numbers do
            map.entry(r.rate.to_bits())
                .or_insert((r.rate, Vec::new()))
                .1
                .push(x);
        }
    }
    map.into_values().collect()
}

fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// The share at which the mean std first falls below `threshold`, by linear
/// interpolation between the last rate above it and the first below it;
/// `None` when no rate is below. `means` is ascending in rate.
pub fn crossing(means: &[(f64, f64)], threshold: f64) -> Option<f64> {
    let k = means.iter().position(|&(_, s)| s < threshold)?;
    if k == 0 {
        return Some(means[0].0);
    }
    let ((r0, s0), (r1, s1)) = (means[k - 1], means[k]);
    Some(r0 + (r1 - r0) * (s0 - threshold) / (s0 - s1))
}

/// The simulated critical penetration with its 95 % bootstrap interval
/// (seeds resampled within each rate); `None` fields when the std stays
/// above the threshold (in the estimate, or in more than 2.5 % of the
/// resamples for the upper end).
#[derive(Debug, Clone, Serialize)]
pub struct Simulated {
    pub threshold: f64,
    pub estimate: Option<f64>,
    pub lo: Option<f64>,
    pub hi: Option<f64>,
    /// Share of the resamples in which no rate is below the threshold.
    pub never_below: f64,
    pub seeds: usize,
    /// Mean flow (veh/h) of the human-only ring and at the first rate below
    /// the threshold: a std that falls because the ring crawls is no cure.
    pub flow_human_only: Option<f64>,
    pub flow_at_critical: Option<f64>,
}

pub fn simulated(rows: &[Row], threshold: f64, resamples: usize, seed: u64) -> Simulated {
    let stds = by_rate(rows, "speed_std");
    let means: Vec<(f64, f64)> = stds.iter().map(|(r, xs)| (*r, mean(xs))).collect();
    let mut rng = stream(seed, 1);
    let mut found: Vec<f64> = Vec::with_capacity(resamples);
    for _ in 0..resamples {
        let m: Vec<(f64, f64)> = stds
            .iter()
            .map(|(r, xs)| {
                let s: f64 = (0..xs.len())
                    .map(|_| xs[rng.random_range(0..xs.len())])
                    .sum();
                (*r, s / xs.len() as f64)
            })
            .collect();
        found.extend(crossing(&m, threshold));
    }
    let never = 1.0 - found.len() as f64 / resamples.max(1) as f64;
    // the resamples with no rate below count as above every rate
    found.resize(resamples, f64::INFINITY);
    found.sort_by(f64::total_cmp);
    let q = |p: f64| -> Option<f64> {
        let k = ((p * resamples as f64).floor() as usize).min(resamples.saturating_sub(1));
        found.get(k).copied().filter(|x| x.is_finite())
    };
    let flows = by_rate(rows, "flow_veh_h");
    let flow_at = |rate: f64| flows.iter().find(|(r, _)| *r >= rate).map(|(_, f)| mean(f));
    let estimate = crossing(&means, threshold);
    Simulated {
        threshold,
        estimate,
        lo: q(0.025),
        hi: q(0.975),
        never_below: never,
        seeds: stds.iter().map(|(_, xs)| xs.len()).min().unwrap_or(0),
        flow_human_only: flows
            .first()
            .filter(|(r, _)| *r == 0.0)
            .map(|(_, f)| mean(f)),
        flow_at_critical: estimate.and_then(flow_at),
    }
}

/// The linear theory's critical penetration, `1 / (1 + n*)` (one CAV
/// keeps `n*` humans behind it stable), from a `design.json`: its score,
/// and the range of its `n*_stable` and `n*_s/e` over the ensemble draws
/// (10th to 90th percentile), where it has them.
#[derive(Debug, Clone, Serialize)]
pub struct Predicted {
    pub design: String,
    pub gains: [f64; 3],
    pub score: f64,
    pub rate: f64,
    /// `1 / (1 + n)` at the 90th and 10th percentiles of the draws' n*.
    pub rate_range_stable: Option<[f64; 2]>,
    pub rate_range_se: Option<[f64; 2]>,
}

pub fn predicted(path: &Path) -> anyhow::Result<Predicted> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    let num = |p: &str| v.pointer(p).and_then(|x| x.as_f64());
    let Some(score) = num("/score") else {
        bail!(
            "{}: no `score`: not a design.json of `cavsim design`",
            path.display()
        );
    };
    let gain = |k: &str| {
        num(&format!("/gains/{k}")).with_context(|| format!("{}: no `gains.{k}`", path.display()))
    };
    let range = |m: &str| -> Option<[f64; 2]> {
        let (p10, p90) = (
            num(&format!("/distribution/{m}/p10"))?,
            num(&format!("/distribution/{m}/p90"))?,
        );
        Some([1.0 / (1.0 + p90), 1.0 / (1.0 + p10)])
    };
    Ok(Predicted {
        design: path.display().to_string(),
        gains: [gain("k1")?, gain("k2")?, gain("k3")?],
        score,
        rate: 1.0 / (1.0 + score),
        rate_range_stable: range("n_stable"),
        rate_range_se: range("n_se"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_crossing_interpolates_between_the_rates_around_the_threshold() {
        let m = [(0.0, 2.0), (0.1, 1.5), (0.2, 0.5), (0.3, 0.1)];
        // 1.5 -> 0.5 over 0.1..0.2: 1.0 is crossed halfway
        assert!((crossing(&m, 1.0).unwrap() - 0.15).abs() < 1e-12);
        assert_eq!(crossing(&m, 3.0), Some(0.0));
        assert_eq!(crossing(&m, 0.05), None);
    }
}
