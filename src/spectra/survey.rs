//! The whole analysis of a set of pairs: per pair and band, pooled over
//! pairs with intervals, the null reference beside it, and the chains.
//! This is what `cavsim spectra` writes (docs/spectra.md, "Outputs").

use super::chain::{self, Chain};
use super::pool::{pooled, stream, Interval, Mean};
use super::{null_follower, Analyser, Band, BandStats, RecordStats, Settings};
use crate::data::PairTrace;
use serde::{Deserialize, Serialize};

/// One analysed pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairRow {
    pub pair_id: String,
    pub stats: RecordStats,
    /// The same pair's null reference (leader against its delayed self).
    pub null: RecordStats,
}

/// Pooled figures of one band.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pooled {
    pub band: Band,
    /// Geometric means over records.
    pub gain: Interval,
    pub ratio: Interval,
    /// Arithmetic mean over records.
    pub coherence: Interval,
}

/// One chain's figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChainRow {
    pub chain: Chain,
    pub pair_ids: Vec<String>,
    pub vehicles: Vec<i64>,
    /// Per band: each link's statistics (vehicle p against p - 1).
    pub links: Vec<Vec<BandStats>>,
    /// Per band: band speed std of vehicle p over the head's, p = 0..=n.
    pub along: Vec<Vec<f64>>,
}

/// Pooled amplitude along the chains, per band and position.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Growth {
    pub band: Band,
    /// Position 1, 2, ...: geometric mean over the chains that reach it of
    /// the band speed std there over the head's.
    pub along: Vec<Interval>,
    /// All links of all chains pooled: the per-vehicle std ratio.
    pub link_ratio: Interval,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Survey {
    pub settings: Settings,
    pub pairs_read: usize,
    /// Pairs shorter than one segment.
    pub skipped_short: usize,
    pub rows: Vec<PairRow>,
    pub pooled: Vec<Pooled>,
    pub null: Vec<Pooled>,
    pub chains: Vec<ChainRow>,
    /// Per band: amplitude along the chains.
    pub growth: Vec<Growth>,
}

/// Analyse `pairs` (all at the same frame interval) with `s`.
pub fn survey(pairs: &[PairTrace], s: &Settings) -> anyhow::Result<Survey> {
    let dt = pairs.first().map_or(0.1, |p| p.dt);
    if let Some(p) = pairs.iter().find(|p| (p.dt - dt).abs() > 1e-9) {
        anyhow::bail!(
            "pair {}: frame interval {} s differs from the others' {dt} s",
            p.pair_id,
            p.dt
        );
    }
    let seg = s.segments(dt)?;
    // one set of DFT coefficients for every record
    let an = Analyser::new(s, seg, dt);
    let rows: Vec<PairRow> = pairs
        .iter()
        .filter_map(|p| {
            let stats = an.analyse(&p.v_leader, &p.v_follower)?;
            let f = null_follower(&p.v_leader, dt, s.null_delay);
            let null = an.analyse(&p.v_leader, &f)?;
            Some(PairRow {
                pair_id: p.pair_id.clone(),
                stats,
                null,
            })
        })
        .collect();
    let data: Vec<&RecordStats> = rows.iter().map(|r| &r.stats).collect();
    let null: Vec<&RecordStats> = rows.iter().map(|r| &r.null).collect();
    let chains = chain_rows(pairs, s, &an, seg.len);
    Ok(Survey {
        pairs_read: pairs.len(),
        skipped_short: pairs.len() - rows.len(),
        pooled: pool_bands(&data, s, 0),
        null: pool_bands(&null, s, 1),
        growth: growth(&chains, s),
        chains,
        rows,
        settings: s.clone(),
    })
}

/// Pooled figures per band of `records`; `group` separates the random
/// streams of different record sets.
pub fn pool_bands(records: &[&RecordStats], s: &Settings, group: u64) -> Vec<Pooled> {
    s.bands
        .iter()
        .enumerate()
        .map(|(b, band)| {
            let col = |f: fn(&BandStats) -> f64| -> Vec<f64> {
                records.iter().map(|r| f(&r.bands[b])).collect()
            };
            let id = |k: u64| stream(s.seed, group * 1_000_000 + b as u64 * 10 + k);
            Pooled {
                band: *band,
                gain: pooled(&col(|x| x.gain), Mean::Geometric, s.bootstrap, &mut id(0)),
                ratio: pooled(&col(|x| x.ratio), Mean::Geometric, s.bootstrap, &mut id(1)),
                coherence: pooled(
                    &col(|x| x.coherence),
                    Mean::Arithmetic,
                    s.bootstrap,
                    &mut id(2),
                ),
            }
        })
        .collect()
}

fn chain_rows(
    pairs: &[PairTrace],
    s: &Settings,
    an: &Analyser,
    min_frames: usize,
) -> Vec<ChainRow> {
    chain::find_chains(pairs, min_frames)
        .into_iter()
        .filter_map(|c| {
            let v = chain::speeds(pairs, &c);
            let link: Vec<RecordStats> = (1..v.len())
                .map(|p| an.analyse(v[p - 1], v[p]))
                .collect::<Option<_>>()?;
            let head: Vec<RecordStats> = (1..v.len())
                .map(|p| an.analyse(v[0], v[p]))
                .collect::<Option<_>>()?;
            let nb = s.bands.len();
            Some(ChainRow {
                pair_ids: c.pairs.iter().map(|&i| pairs[i].pair_id.clone()).collect(),
                vehicles: chain::vehicles(pairs, &c),
                links: (0..nb)
                    .map(|b| link.iter().map(|r| r.bands[b]).collect())
                    .collect(),
                along: (0..nb)
                    .map(|b| {
                        std::iter::once(1.0)
                            .chain(head.iter().map(|r| r.bands[b].ratio))
                            .collect()
                    })
                    .collect(),
                chain: c,
            })
        })
        .collect()
}

fn growth(chains: &[ChainRow], s: &Settings) -> Vec<Growth> {
    let longest = chains.iter().map(|c| c.vehicles.len()).max().unwrap_or(0);
    s.bands
        .iter()
        .enumerate()
        .map(|(b, band)| {
            let id = |k: u64| stream(s.seed, 2_000_000 + b as u64 * 1000 + k);
            let along = (1..longest)
                .map(|p| {
                    let xs: Vec<f64> = chains
                        .iter()
                        .filter_map(|c| c.along[b].get(p).copied())
                        .collect();
                    pooled(&xs, Mean::Geometric, s.bootstrap, &mut id(p as u64))
                })
                .collect();
            let links: Vec<f64> = chains
                .iter()
                .flat_map(|c| c.links[b].iter().map(|l| l.ratio))
                .collect();
            Growth {
                band: *band,
                along,
                link_ratio: pooled(&links, Mean::Geometric, s.bootstrap, &mut id(0)),
            }
        })
        .collect()
}
