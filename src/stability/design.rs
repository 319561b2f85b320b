//! The CAV gain search (docs/model.md "Controller design", Eq. 41-44):
//! maximise `n*_stable` and `n*_s/e` over `k1, k2, k3 >= 0` subject to
//! Eq. 33, on a grid and then by a local compass search.
//!
//! The two objectives are combined into one score, `min(n*_stable, n*_s/e)`
//! in their fractional form: the number of humans that are both stabilised
//! and kept within the headway bounds. Over several drawn sequences the
//! score of a gain triple is a percentile of the per-draw scores (the
//! robust objective; the paper uses one sequence).

use super::humans::{draw_many, Human};
use super::platoon::{hearing_row, Band, CavRow, FreqGrid, Measures, PlatoonTable, PoolTable};
use super::tf::{CavGains, Hearing};
use super::variance::{VarianceSettings, VarianceTable};
use num_complex::Complex64;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// Upper ends of the grid axes.
    pub k_max: [f64; 3],
    /// Lower ends of the grid axes (0 unless a gain must stay on: a ring
    /// needs `k1 > 0` to keep its flow, results/design.md).
    #[serde(default)]
    pub k_min: [f64; 3],
    /// Points per axis.
    pub grid: usize,
    /// Frequencies of the grid over the band.
    pub freqs: usize,
    pub band: Band,
    /// Humans behind the CAV in each drawn sequence.
    pub humans: usize,
    /// Sequences the objective is evaluated on.
    pub draws: usize,
    /// Percentile (0-100) of the per-draw scores that is maximised; with
    /// one draw every percentile is that draw's score.
    pub percentile: f64,
    pub seed: u64,
    pub eta: f64,
    /// CAV time headway `lambda2` (s), fixed during the search.
    pub lambda2: f64,
    /// Run the compass search after the grid.
    pub refine: bool,
    /// How the CAV's `v*` moves: constant (the paper's objective) or heard
    /// from its leader (docs/stability.md, "v* heard from ahead").
    #[serde(default)]
    pub hearing: Hearing,
    /// The variance objective (docs/stability.md, "Variance objective"):
    /// maximise the humans kept below the head's band variance instead of
    /// `min(n*_stable, n*_s/e)`; `None`: the paper's counts.
    #[serde(default)]
    pub variance: Option<VarianceSettings>,
}

impl Default for Settings {
    fn default() -> Settings {
        Settings {
            k_max: [2.0, 4.0, 4.0],
            k_min: [0.0; 3],
            grid: 50,
            freqs: 400,
            band: Band::Union,
            humans: 100,
            draws: 1,
            percentile: 10.0,
            seed: 1,
            eta: 2.0,
            lambda2: 0.0,
            refine: true,
            hearing: Hearing::Constant,
            variance: None,
        }
    }
}

/// A triple's aggregate over the draws.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Score {
    /// The maximised value (percentile of `min(frac stable, frac s/e)`).
    pub score: f64,
    /// The same percentile of `n*_stable` and of `n*_s/e` separately.
    pub n_stable: f64,
    pub n_se: f64,
    /// The same percentile of the variance count (variance objective only).
    pub n_var: Option<f64>,
    pub feasible: bool,
}

impl Score {
    const INFEASIBLE: Score = Score {
        score: f64::NEG_INFINITY,
        n_stable: -1.0,
        n_se: -1.0,
        n_var: None,
        feasible: false,
    };
}

/// Everything the search needs, prepared once: the frequency grid, the
/// pool's log-magnitudes and each drawn sequence's running maxima.
pub struct Problem {
    pub settings: Settings,
    pub grid: FreqGrid,
    pub sequences: Vec<Vec<usize>>,
    pub tables: Vec<PlatoonTable>,
    /// `F(jw)` of the hearing on the grid, and on [`check_freqs`] for the
    /// CAV's own `|T_A| <= 1` (both empty for a constant `v*`).
    f_grid: Vec<Complex64>,
    f_check: Vec<(f64, Complex64)>,
    /// Per sequence, for the variance objective.
    var_tables: Vec<VarianceTable>,
    /// The same humans at other operating points (`--speeds`): a triple
    /// scores its worst over these and this one.
    pub others: Vec<Problem>,
}

/// Where a CAV with a heard `v*` is checked for `|T_A(jw)| <= 1` (Eq. 33
/// has no closed form then): 600 frequencies log-spaced over 1e-3-100 rad/s.
pub fn check_freqs() -> Vec<f64> {
    (0..600)
        .map(|i| 1e-3 * 10f64.powf(5.0 * i as f64 / 599.0))
        .collect()
}

impl Problem {
    pub fn new(pool: &[Human], settings: Settings) -> Problem {
        let sequences = draw_many(pool, settings.humans, settings.draws, settings.seed);
        Problem::with_sequences(pool, settings, sequences)
    }

    pub fn with_sequences(
        pool: &[Human],
        settings: Settings,
        sequences: Vec<Vec<usize>>,
    ) -> Problem {
        let grid = FreqGrid::for_pool(pool, settings.band, settings.freqs);
        let pool_table = PoolTable::new(pool, grid.clone());
        let tables = sequences
            .iter()
            .map(|s| PlatoonTable::new(&pool_table, s))
            .collect();
        let f_grid = hearing_row(&settings.hearing, &grid.points);
        let f_check = check_freqs()
            .into_iter()
            .filter_map(|w| settings.hearing.f(w).map(|f| (w, f)))
            .collect();
        let var_tables = match &settings.variance {
            Some(v) => sequences
                .iter()
                .map(|seq| {
                    let humans: Vec<&Human> = seq.iter().map(|&e| &pool[e]).collect();
                    VarianceTable::new(&humans, v)
                })
                .collect(),
            None => Vec::new(),
        };
        Problem {
            settings,
            grid,
            sequences,
            tables,
            f_grid,
            f_check,
            var_tables,
            others: Vec::new(),
        }
    }

    pub fn cav(&self, k: [f64; 3]) -> CavGains {
        CavGains::new(k[0], k[1], k[2], self.settings.lambda2)
    }

    /// Per-draw measures of one triple.
    pub fn measures(&self, k: [f64; 3]) -> Vec<Measures> {
        thread_local! {
            static ROW: std::cell::RefCell<Option<CavRow>> = const { std::cell::RefCell::new(None) };
        }
        // one buffer per worker thread: no allocation per triple
        ROW.with(|cell| {
            let mut slot = cell.borrow_mut();
            let (cav, w, eta) = (self.cav(k), &self.grid.points, self.settings.eta);
            let row = match slot.as_mut() {
                Some(r) => {
                    r.fill_heard(&cav, w, eta, &self.f_grid);
                    r
                }
                None => slot.insert(CavRow::heard(&cav, w, eta, &self.f_grid)),
            };
            self.tables.iter().map(|t| t.measures_with(row)).collect()
        })
    }

    /// The objective of one triple: its worst over the operating points;
    /// infeasible (Eq. 33 or a negative gain) scores minus infinity.
    pub fn score(&self, k: [f64; 3]) -> Score {
        self.others
            .iter()
            .map(|o| o.score_here(k))
            .fold(
                self.score_here(k),
                |a, b| if b.score < a.score { b } else { a },
            )
    }

    /// The score of one triple at this operating point alone.
    pub fn score_here(&self, k: [f64; 3]) -> Score {
        if k.iter().any(|&x| x.is_nan() || x < 0.0) || !self.cav_stable(k) {
            return Score::INFEASIBLE;
        }
        let m = self.measures(k);
        let p = self.settings.percentile;
        let pick = |f: &dyn Fn(&Measures) -> f64| percentile(m.iter().map(f).collect(), p);
        let counts = self.variance_counts(k);
        let n_var = counts.as_ref().map(|c| percentile(c.clone(), p));
        // the variance count in place of n*_stable; the headway bound
        // (n*_s/e) still holds the CAV to its gap
        let score = match counts {
            Some(c) => percentile(
                c.iter().zip(&m).map(|(v, x)| v.min(x.n_se_frac)).collect(),
                p,
            ),
            None => pick(&|x| x.n_stable_frac.min(x.n_se_frac)),
        };
        Score {
            score,
            n_stable: pick(&|x| x.n_stable as f64),
            n_se: pick(&|x| x.n_se as f64),
            n_var,
            feasible: true,
        }
    }

    /// Per-draw variance counts of one triple (variance objective only).
    pub fn variance_counts(&self, k: [f64; 3]) -> Option<Vec<f64>> {
        let first = self.var_tables.first()?;
        let cav = self.cav(k);
        let t2: Vec<f64> = first
            .w
            .iter()
            .map(|&w| cav.t_with(w, &self.settings.hearing).norm_sqr())
            .collect();
        Some(self.var_tables.iter().map(|t| t.count(&t2)).collect())
    }

    /// `|T_A(jw)| <= 1` for every `w`: Eq. 33 for a constant `v*`, the
    /// check frequencies and the grid for a heard one. A CAV that hears its
    /// `v*` must also follow its leader (`T_A(0) = 1`, which needs a gain
    /// other than zero): the all-zero triple never accelerates, and its
    /// `T_A = 0` would pass every count while its gap drifts without bound.
    pub fn cav_stable(&self, k: [f64; 3]) -> bool {
        let cav = self.cav(k);
        if self.f_check.is_empty() {
            return cav.condition() >= 0.0;
        }
        if k.iter().all(|&x| x == 0.0) {
            return false;
        }
        let grid = self
            .grid
            .points
            .iter()
            .copied()
            .zip(self.f_grid.iter().copied());
        self.f_check.iter().copied().chain(grid).all(|(w, f)| {
            let (a, _, d) = cav.mag2_parts_heard(w, f);
            a <= d * (1.0 + 1e-12)
        })
    }

    pub fn axis(&self, d: usize) -> Vec<f64> {
        let g = self.settings.grid;
        let (lo, hi) = (self.settings.k_min[d], self.settings.k_max[d]);
        (0..g)
            .map(|i| lo + (hi - lo) * i as f64 / (g.max(2) - 1) as f64)
            .collect()
    }

    /// Scores of every grid triple, `[(i1 * G + i2) * G + i3]`, in parallel.
    pub fn grid_scores(&self) -> Vec<Score> {
        let g = self.settings.grid;
        let axes = [self.axis(0), self.axis(1), self.axis(2)];
        (0..g * g * g)
            .into_par_iter()
            .with_min_len(64)
            .map(|idx| {
                let (i1, i2, i3) = (idx / (g * g), (idx / g) % g, idx % g);
                self.score([axes[0][i1], axes[1][i2], axes[2][i3]])
            })
            .collect()
    }

    /// Compass search from `k0` with initial steps of one grid cell,
    /// halving until a thousandth of a cell; moves only on a strictly
    /// better score, within `[k_min, k_max]`.
    /// Only the axes marked in `free` move.
    pub fn refine(&self, k0: [f64; 3], free: [bool; 3]) -> ([f64; 3], Score, usize) {
        let g = (self.settings.grid.max(2) - 1) as f64;
        let mut step: [f64; 3] = std::array::from_fn(|d| {
            if free[d] {
                (self.settings.k_max[d] - self.settings.k_min[d]) / g
            } else {
                0.0
            }
        });
        let min_step: [f64; 3] = std::array::from_fn(|d| step[d] * 1e-3);
        let mut k = k0;
        let mut best = self.score(k);
        let mut evals = 1;
        while (0..3).any(|d| step[d] > min_step[d]) && evals < 5000 {
            let cands: Vec<[f64; 3]> = (0..3)
                .filter(|&d| free[d])
                .flat_map(|d| {
                    [-1.0, 1.0].map(|sgn| {
                        let mut c = k;
                        let (lo, hi) = (self.settings.k_min[d], self.settings.k_max[d]);
                        c[d] = (c[d] + sgn * step[d]).clamp(lo, hi);
                        c
                    })
                })
                .filter(|c| *c != k)
                .collect();
            evals += cands.len();
            let top = cands
                .par_iter()
                .map(|c| (*c, self.score(*c)))
                .max_by(|a, b| better(&a.1, &a.0, &b.1, &b.0));
            match top {
                Some((c, s)) if better(&s, &c, &best, &k).is_gt() => {
                    k = c;
                    best = s;
                }
                _ => step.iter_mut().for_each(|s| *s *= 0.5),
            }
        }
        (k, best, evals)
    }
}

/// Ordering of candidates: higher score, then the smaller gains (less
/// control effort for the same count).
pub fn better(a: &Score, ka: &[f64; 3], b: &Score, kb: &[f64; 3]) -> std::cmp::Ordering {
    let na: f64 = ka.iter().map(|x| x * x).sum();
    let nb: f64 = kb.iter().map(|x| x * x).sum();
    a.score.total_cmp(&b.score).then(nb.total_cmp(&na))
}

/// The `p`-th percentile (0-100) by linear interpolation between order
/// statistics.
pub fn percentile(mut xs: Vec<f64>, p: f64) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    xs.sort_by(f64::total_cmp);
    let r = (p / 100.0).clamp(0.0, 1.0) * (xs.len() - 1) as f64;
    let (lo, hi) = (r.floor() as usize, r.ceil() as usize);
    xs[lo] + (xs[hi] - xs[lo]) * (r - lo as f64)
}

/// Result of [`search`].
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    pub grid_best: [f64; 3],
    pub grid_score: Score,
    pub best: [f64; 3],
    pub score: Score,
    pub refine_evaluations: usize,
    /// Best triple with `k1` at its lower end (0 by default: the paper's
    /// reported optimum lies on that plane) on the grid, refined within it.
    pub best_k1_zero: [f64; 3],
    pub score_k1_zero: Score,
    pub feasible_triples: usize,
}

/// Grid search, then (optionally) refinement.
pub fn search(p: &Problem) -> (Outcome, Vec<Score>) {
    let scores = p.grid_scores();
    let g = p.settings.grid;
    let axes = [p.axis(0), p.axis(1), p.axis(2)];
    let at = |idx: usize| {
        [
            axes[0][idx / (g * g)],
            axes[1][(idx / g) % g],
            axes[2][idx % g],
        ]
    };
    let argbest = |range: std::ops::Range<usize>| {
        range
            .max_by(|&a, &b| better(&scores[a], &at(a), &scores[b], &at(b)))
            .unwrap()
    };
    let gi = argbest(0..g * g * g);
    let zi = argbest(0..g * g); // i1 = 0 is the first G*G block
    let (best, score, evals) = if p.settings.refine {
        p.refine(at(gi), [true; 3])
    } else {
        (at(gi), scores[gi], 0)
    };
    let (best_k1_zero, score_k1_zero) = if p.settings.refine {
        let (k, s, _) = p.refine(at(zi), [false, true, true]);
        (k, s)
    } else {
        (at(zi), scores[zi])
    };
    let out = Outcome {
        grid_best: at(gi),
        grid_score: scores[gi],
        best,
        score,
        refine_evaluations: evals,
        best_k1_zero,
        score_k1_zero,
        feasible_triples: scores.iter().filter(|s| s.feasible).count(),
    };
    (out, scores)
}
