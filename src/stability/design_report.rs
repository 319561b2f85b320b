//! What `cavsim design` reports (`design.json`): the search's optimum, the
//! `k1 = 0` check, the score per operating point and the distribution of the
//! counts over fresh draws.

use super::design::{percentile, search, Problem, Score, Settings};
use super::humans::{draw_many, Human};
use super::platoon::{Band, FreqGrid};
use serde::Serialize;

/// Summary statistics of a sample of counts.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Distribution {
    pub min: f64,
    pub p10: f64,
    pub p25: f64,
    pub median: f64,
    pub mean: f64,
    pub p90: f64,
    pub max: f64,
}

impl Distribution {
    pub fn of(xs: &[f64]) -> Distribution {
        let p = |q| percentile(xs.to_vec(), q);
        Distribution {
            min: p(0.0),
            p10: p(10.0),
            p25: p(25.0),
            median: p(50.0),
            mean: xs.iter().sum::<f64>() / xs.len().max(1) as f64,
            p90: p(90.0),
            max: p(100.0),
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct GainsOut {
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
}

impl From<[f64; 3]> for GainsOut {
    fn from(k: [f64; 3]) -> GainsOut {
        GainsOut {
            k1: k[0],
            k2: k[1],
            k3: k[2],
        }
    }
}

/// The `design.json` written by `cavsim design`. A scenario's
/// `[cav] design = "..."` reads its top-level `gains`.
#[derive(Debug, Clone, Serialize)]
pub struct DesignReport {
    pub format: &'static str,
    pub gains: GainsOut,
    pub lambda2: f64,
    pub eta: f64,
    /// The objective's percentile of `n*_stable` and `n*_s/e` at `gains`.
    pub n_stable: f64,
    pub n_se: f64,
    pub score: f64,
    /// Eq. 33 at `gains` (>= 0).
    pub eq33: f64,
    pub seed: u64,
    pub settings: Settings,
    pub inventory: String,
    pub gain_source: super::GainSource,
    pub band: BandReport,
    pub grid_best: GainsOut,
    pub grid_score: Score,
    pub refine_evaluations: usize,
    pub feasible_triples: usize,
    pub k1_zero: K1Zero,
    pub distribution: DistributionReport,
    /// Inventory drivers left out as locally unstable (set by the caller).
    pub excluded_locally_unstable: Vec<String>,
    /// The score at `gains` at each operating point (the first is the
    /// inventory's or `--speed`'s, then `--speeds` in order; set by the caller).
    pub operating_points: Vec<Score>,
    /// Whether each gain of the optimum sits on the upper end of its axis:
    /// the box, not the objective, set it.
    pub on_box_edge: [bool; 3],
    pub seconds: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct BandReport {
    /// Eq. 30 over the inventory (exact critical frequencies).
    pub w0_h_eq30: f64,
    /// The largest exact critical frequency of the inventory.
    pub w0_union: f64,
    /// Top of the frequency grid used.
    pub grid_top: f64,
}

/// The paper's reported optimum, `k1 = 0` and `k2 ~ eta k3`, checked.
#[derive(Debug, Clone, Serialize)]
pub struct K1Zero {
    pub gains: GainsOut,
    pub score: Score,
    /// `k2 / k3` at the best `k1 = 0` triple, to compare with `eta`.
    pub k2_over_k3: f64,
    /// `k2 / k3` at the overall best.
    pub best_k2_over_k3: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct DistributionReport {
    /// Fresh sequences (seed `seed + 1`) evaluated at the designed gains.
    pub draws: usize,
    pub seed: u64,
    pub n_stable: Distribution,
    pub n_se: Distribution,
}

/// The whole design: search, the `k1 = 0` check and the distribution over
/// `report_draws` fresh sequences.
pub fn run(
    pool: &[Human],
    settings: Settings,
    report_draws: usize,
    inventory: &str,
    gain_source: super::GainSource,
    others: &[Vec<Human>],
) -> (DesignReport, Problem, Vec<Score>) {
    let t0 = std::time::Instant::now();
    let mut p = Problem::new(pool, settings.clone());
    p.others = others
        .iter()
        .map(|o| Problem::new(o, settings.clone()))
        .collect();
    let (o, scores) = search(&p);
    let at_points: Vec<Score> = std::iter::once(&p)
        .chain(&p.others)
        .map(|q| q.score_here(o.best))
        .collect();
    let on_box_edge: [bool; 3] =
        std::array::from_fn(|d| o.best[d] >= settings.k_max[d] * (1.0 - 1e-9));
    let report_seed = settings.seed.wrapping_add(1);
    let fresh = draw_many(pool, settings.humans, report_draws, report_seed);
    let q = Problem::with_sequences(pool, settings.clone(), fresh);
    let ms = q.measures(o.best);
    let ns: Vec<f64> = ms.iter().map(|m| m.n_stable as f64).collect();
    let ne: Vec<f64> = ms.iter().map(|m| m.n_se as f64).collect();
    let ratio = |k: [f64; 3]| {
        if k[2] > 0.0 {
            k[1] / k[2]
        } else {
            f64::INFINITY
        }
    };
    let rep = DesignReport {
        format: "cavsim-design/1",
        gains: o.best.into(),
        lambda2: settings.lambda2,
        eta: settings.eta,
        n_stable: o.score.n_stable,
        n_se: o.score.n_se,
        score: o.score.score,
        eq33: p.cav(o.best).condition(),
        seed: settings.seed,
        inventory: inventory.to_string(),
        gain_source,
        band: BandReport {
            w0_h_eq30: FreqGrid::band_top(pool, Band::Eq30),
            w0_union: FreqGrid::band_top(pool, Band::Union),
            grid_top: p.grid.top,
        },
        grid_best: o.grid_best.into(),
        grid_score: o.grid_score,
        refine_evaluations: o.refine_evaluations,
        feasible_triples: o.feasible_triples,
        k1_zero: K1Zero {
            gains: o.best_k1_zero.into(),
            score: o.score_k1_zero,
            k2_over_k3: ratio(o.best_k1_zero),
            best_k2_over_k3: ratio(o.best),
        },
        distribution: DistributionReport {
            draws: report_draws,
            seed: report_seed,
            n_stable: Distribution::of(&ns),
            n_se: Distribution::of(&ne),
        },
        excluded_locally_unstable: Vec::new(),
        operating_points: at_points,
        on_box_edge,
        seconds: t0.elapsed().as_secs_f64(),
        settings,
    };
    (rep, p, scores)
}
