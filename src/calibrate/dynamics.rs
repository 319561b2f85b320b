//! A fitted driver checked against its own pair: the pair's measured leader
//! is replayed through the fitted law (the calibration's own simulation),
//! and the band statistics of `spectra` are taken of the simulated follower
//! beside the measured one (docs/calibrate.md, "Dynamics").

use super::objective::Objective;
use crate::data::PairTrace;
use crate::inventory::{Dynamics, OperatingPoint};
use crate::model::Model;
use crate::sim::UpdateRule;
use crate::spectra::pool::Interval;
use crate::spectra::survey::{pool_bands, Pooled};
use crate::spectra::{self, RecordStats};
use serde::{Deserialize, Serialize};

/// [`OperatingPoint`]s of `law` at the speed percentiles of `v`.
pub fn operating_points(
    law: &Model,
    tau: f64,
    v: &[f64],
    leader_length: f64,
) -> Vec<OperatingPoint> {
    [0.1, 0.5, 0.9]
        .iter()
        .map(|&q| {
            let speed = super::quantile(v, q);
            let headway = law.equilibrium_headway(speed, leader_length, speed);
            let g = headway.map(|h| law.gains_at(h, leader_length, speed, speed));
            OperatingPoint {
                speed,
                headway,
                long_wave_unstable: g.map(|g| g.long_wave_unstable()),
                within_delay_margin: g.map(|g| tau < g.delay_margin()),
            }
        })
        .collect()
}

/// The follower speeds of `law` with delay `tau` behind the whole of
/// `pair`'s measured leader.
pub fn replay(pair: &PairTrace, law: &Model, tau: f64, rule: UpdateRule) -> Vec<f64> {
    Objective::new(pair, 0, pair.len(), rule).replay_speeds(law, tau)
}

/// The dynamics of a fitted driver on its pair; `None` when the pair is
/// shorter than one segment.
pub fn dynamics(
    pair: &PairTrace,
    law: &Model,
    tau: f64,
    rule: UpdateRule,
    s: &spectra::Settings,
) -> anyhow::Result<Option<Dynamics>> {
    let an = spectra::Analyser::new(s, s.segments(pair.dt)?, pair.dt);
    let Some(data) = an.analyse(&pair.v_leader, &pair.v_follower) else {
        return Ok(None);
    };
    let v = replay(pair, law, tau, rule);
    let model = if v.iter().all(|v| v.is_finite()) {
        an.analyse(&pair.v_leader, &v)
    } else {
        None
    };
    let n = pair.len() as f64;
    let h = (0..pair.len()).map(|k| pair.headway(k)).sum::<f64>() / n;
    let g = law.gains_at_headway(h, pair.leader_length);
    Ok(Some(Dynamics {
        bands: s.bands.clone(),
        data,
        model,
        long_wave_unstable: g.long_wave_unstable(),
        delay_margin: g.delay_margin(),
        within_delay_margin: tau < g.delay_margin(),
        operating_points: operating_points(law, tau, &pair.v_follower, pair.leader_length),
    }))
}

/// Data and models pooled per band over drivers, and the share of
/// long-wave-unstable fits with its interval.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    pub data: Vec<Pooled>,
    pub model: Vec<Pooled>,
    /// Drivers whose replay collided (left out of `model`).
    pub collided: usize,
    pub long_wave_unstable: Interval,
    pub beyond_delay_margin: usize,
    /// Drivers long-wave unstable at one or more of their own record's
    /// speed percentiles, and drivers with no equilibrium at one of them.
    pub unstable_at_own_speeds: usize,
    pub unreachable_own_speeds: usize,
}

/// Pool the dynamics of `ds` (drivers with dynamics only).
pub fn compare(ds: &[&Dynamics], s: &spectra::Settings) -> Comparison {
    let data: Vec<&RecordStats> = ds.iter().map(|d| &d.data).collect();
    let model: Vec<&RecordStats> = ds.iter().filter_map(|d| d.model.as_ref()).collect();
    let unstable: Vec<f64> = ds
        .iter()
        .map(|d| f64::from(u8::from(d.long_wave_unstable)))
        .collect();
    let mut rng = spectra::pool::stream(s.seed, 3_000_000);
    Comparison {
        data: pool_bands(&data, s, 0),
        model: pool_bands(&model, s, 4),
        collided: ds.len() - model.len(),
        long_wave_unstable: spectra::pool::pooled(
            &unstable,
            spectra::pool::Mean::Arithmetic,
            s.bootstrap,
            &mut rng,
        ),
        beyond_delay_margin: ds.iter().filter(|d| !d.within_delay_margin).count(),
        unstable_at_own_speeds: ds
            .iter()
            .filter(|d| {
                d.operating_points
                    .iter()
                    .any(|o| o.long_wave_unstable == Some(true))
            })
            .count(),
        unreachable_own_speeds: ds
            .iter()
            .filter(|d| d.operating_points.iter().any(|o| o.headway.is_none()))
            .count(),
    }
}

impl std::fmt::Display for Comparison {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{:<12} {:>5}  {:<22} {:<22} {:<22} {:<22}",
            "band rad/s",
            "pairs",
            "data gain H1",
            "model gain H1",
            "data std ratio",
            "model std ratio"
        )?;
        for (d, m) in self.data.iter().zip(&self.model) {
            writeln!(
                f,
                "{:<12} {:>5}  {:<22} {:<22} {:<22} {:<22}",
                d.band.label(),
                d.gain.n,
                d.gain.to_string(),
                m.gain.to_string(),
                d.ratio.to_string(),
                m.ratio.to_string()
            )?;
        }
        write!(
            f,
            "long-wave unstable fits at their mean headway: {:.1} % [{:.1}, {:.1}] of {}; at one of their own record's speed percentiles (10/50/90): {} (no equilibrium at one: {}); beyond their delay margin: {}; replay collided: {}",
            100.0 * self.long_wave_unstable.estimate,
            100.0 * self.long_wave_unstable.lo,
            100.0 * self.long_wave_unstable.hi,
            self.long_wave_unstable.n,
            self.unstable_at_own_speeds,
            self.unreachable_own_speeds,
            self.beyond_delay_margin,
            self.collided
        )
    }
}

/// The dynamics term of the `mix+gain` objective (docs/calibrate.md,
/// "Objective"): `weight * sqrt(mean_b (ln G_model,b - ln G_data,b)^2)`, the
/// RMS mismatch of the band log-gains of the replayed follower against the
/// measured one's, on the calibration frames.
#[derive(Debug, Clone)]
pub struct GainMatch {
    leader: spectra::FixedLeader,
    target: Vec<f64>,
    weight: f64,
}

/// The term of a follower whose band gain has no logarithm (it does not
/// respond at all): as bad as a gain `e^10` times off.
const NO_GAIN: f64 = 10.0;

impl GainMatch {
    /// `None` when `obj`'s frames hold no segment (the fit then scores
    /// `F_mix` alone). Candidates are read at the measured follower's lag,
    /// so the leader's transform is taken once.
    pub fn new(
        obj: &Objective,
        measured: &[f64],
        s: &spectra::Settings,
        weight: f64,
    ) -> anyhow::Result<Option<GainMatch>> {
        let analyser = spectra::Analyser::new(s, s.segments(obj.dt)?, obj.dt);
        let Some(data) = analyser.analyse(obj.v_leader(), measured) else {
            return Ok(None);
        };
        Ok(Some(GainMatch {
            leader: spectra::FixedLeader::new(&analyser, obj.v_leader(), data.lag),
            target: data.bands.iter().map(|b| b.gain.ln()).collect(),
            weight,
        }))
    }

    /// The term for a replayed follower `v` behind the objective's leader.
    pub fn penalty(&mut self, v: &[f64]) -> f64 {
        let Some(r) = self.leader.analyse(v) else {
            return self.weight * NO_GAIN;
        };
        let mut sum = 0.0;
        for (b, t) in r.bands.iter().zip(&self.target) {
            let d = b.gain.ln() - t;
            sum += if d.is_finite() {
                d * d
            } else {
                NO_GAIN * NO_GAIN
            };
        }
        self.weight * (sum / self.target.len() as f64).sqrt()
    }
}
