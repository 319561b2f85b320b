//! Minimisers over the unit cube `[0, 1]^dim`: the paper's genetic algorithm
//! and, for comparison, differential evolution. Both hand the objective a
//! whole generation at a time (`f(genes of k individuals, k errors out)`, so
//! that it can evaluate them together), allocate only once per run, and draw
//! every random number from the generator they are given.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Optimizer {
    /// Genetic algorithm (the paper's).
    Ga,
    /// Differential evolution, DE/rand/1/bin.
    De,
}

impl Optimizer {
    pub fn name(self) -> &'static str {
        match self {
            Optimizer::Ga => "ga",
            Optimizer::De => "de",
        }
    }
}

/// Settings shared by both optimisers; GA-only ones are ignored by DE.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GaSettings {
    /// Individuals per generation (paper: 50).
    pub population: usize,
    /// Stop after this many generations (paper: 1000)...
    pub max_generations: usize,
    /// ...or after this many without a better best (paper: 100).
    pub stall_generations: usize,
    /// Best individuals copied unchanged into the next generation.
    pub elite: usize,
    /// Individuals drawn per tournament (selection pressure).
    pub tournament: usize,
    /// Probability that a child is a blend of its two parents rather than a
    /// copy of the first.
    pub crossover_rate: f64,
    /// BLX-alpha: children are drawn up to this fraction beyond the parents.
    pub blend_alpha: f64,
    /// Probability that each gene mutates; 0 means `1 / dim`.
    pub mutation_rate: f64,
    /// DE: differential weight and crossover rate.
    pub de_f: f64,
    pub de_cr: f64,
}

impl Default for GaSettings {
    fn default() -> Self {
        GaSettings {
            population: 50,
            max_generations: 1000,
            stall_generations: 100,
            elite: 2,
            tournament: 2,
            crossover_rate: 0.9,
            blend_alpha: 0.3,
            mutation_rate: 0.0,
            de_f: 0.6,
            de_cr: 0.9,
        }
    }
}

/// Outcome of one minimisation.
#[derive(Debug, Clone, PartialEq)]
pub struct OptResult {
    pub best: Vec<f64>,
    pub best_f: f64,
    /// Generations evolved after the initial population.
    pub generations: usize,
    pub evaluations: usize,
    /// Per generation (the initial population first): best error, and mean
    /// error over the individuals that did not collide (NaN if all did).
    pub history: Vec<(f64, f64)>,
}

/// Errors at or above this are collision penalties (see `objective`).
const PENALISED: f64 = super::objective::COLLISION_PENALTY;

fn record(fit: &[f64], best: f64, history: &mut Vec<(f64, f64)>) {
    let (mut s, mut n) = (0.0, 0usize);
    for &f in fit.iter().filter(|&&f| f < PENALISED) {
        s += f;
        n += 1;
    }
    history.push((best, if n > 0 { s / n as f64 } else { f64::NAN }));
}

/// Reflect a gene back into [0, 1].
#[inline]
fn reflect(x: f64) -> f64 {
    let x = if x < 0.0 { -x } else { x };
    let x = if x > 1.0 { 2.0 - x } else { x };
    x.clamp(0.0, 1.0)
}

fn argmin(fit: &[f64]) -> usize {
    let mut b = 0;
    for (i, &f) in fit.iter().enumerate() {
        if f < fit[b] {
            b = i;
        }
    }
    b
}

fn init(
    pop: &mut [f64],
    fit: &mut [f64],
    f: &mut impl FnMut(&[f64], &mut [f64]),
    rng: &mut ChaCha8Rng,
) {
    for g in pop.iter_mut() {
        *g = rng.random::<f64>();
    }
    f(pop, fit);
}

/// The genetic algorithm: tournament selection on the error, BLX-alpha
/// crossover, Gaussian mutation with a log-uniform step (from 0.1 % to 30 %
/// of the range, so that one operator both explores and refines), elitism.
pub fn ga(
    dim: usize,
    mut f: impl FnMut(&[f64], &mut [f64]),
    s: &GaSettings,
    rng: &mut ChaCha8Rng,
) -> OptResult {
    let np = s.population.max(2);
    let elite = s.elite.min(np - 1);
    let pm = if s.mutation_rate > 0.0 {
        s.mutation_rate
    } else {
        1.0 / dim.max(1) as f64
    };
    let mut pop = vec![0.0; np * dim];
    let mut fit = vec![0.0; np];
    let mut next = vec![0.0; np * dim];
    let mut next_fit = vec![0.0; np];
    let mut order: Vec<usize> = (0..np).collect();
    let mut history = Vec::with_capacity(s.max_generations + 1);
    init(&mut pop, &mut fit, &mut f, rng);
    let mut evaluations = np;
    let b = argmin(&fit);
    let mut best_f = fit[b];
    let mut best = pop[b * dim..(b + 1) * dim].to_vec();
    record(&fit, best_f, &mut history);
    let mut stall = 0;
    let mut generations = 0;
    let pick = |fit: &[f64], rng: &mut ChaCha8Rng| -> usize {
        let mut w = rng.random_range(0..np);
        for _ in 1..s.tournament.max(1) {
            let c = rng.random_range(0..np);
            if fit[c] < fit[w] {
                w = c;
            }
        }
        w
    };
    while generations < s.max_generations && stall < s.stall_generations {
        order.sort_by(|&a, &b| fit[a].total_cmp(&fit[b]));
        for (j, &i) in order.iter().take(elite).enumerate() {
            next[j * dim..(j + 1) * dim].copy_from_slice(&pop[i * dim..(i + 1) * dim]);
            next_fit[j] = fit[i];
        }
        for j in elite..np {
            let a = pick(&fit, rng);
            let b = pick(&fit, rng);
            let cross = rng.random::<f64>() < s.crossover_rate;
            for g in 0..dim {
                let (pa, pb) = (pop[a * dim + g], pop[b * dim + g]);
                let mut x = if cross {
                    let r = -s.blend_alpha + (1.0 + 2.0 * s.blend_alpha) * rng.random::<f64>();
                    pa + r * (pb - pa)
                } else {
                    pa
                };
                if rng.random::<f64>() < pm {
                    let sigma = 10f64.powf(-3.0 + 2.5 * rng.random::<f64>());
                    let z: f64 = rng.sample(rand_distr::StandardNormal);
                    x += sigma * z;
                }
                next[j * dim + g] = reflect(x);
            }
        }
        f(&next[elite * dim..], &mut next_fit[elite..]);
        evaluations += np - elite;
        std::mem::swap(&mut pop, &mut next);
        std::mem::swap(&mut fit, &mut next_fit);
        generations += 1;
        let i = argmin(&fit);
        if fit[i] < best_f {
            best_f = fit[i];
            best.copy_from_slice(&pop[i * dim..(i + 1) * dim]);
            stall = 0;
        } else {
            stall += 1;
        }
        record(&fit, best_f, &mut history);
    }
    OptResult {
        best,
        best_f,
        generations,
        evaluations,
        history,
    }
}

/// Differential evolution (Storn and Price 1997), DE/rand/1/bin with the
/// same population, generation limit and stall rule as the GA.
pub fn de(
    dim: usize,
    mut f: impl FnMut(&[f64], &mut [f64]),
    s: &GaSettings,
    rng: &mut ChaCha8Rng,
) -> OptResult {
    let np = s.population.max(4);
    let mut pop = vec![0.0; np * dim];
    let mut fit = vec![0.0; np];
    let mut trial = vec![0.0; np * dim];
    let mut trial_fit = vec![0.0; np];
    let mut history = Vec::with_capacity(s.max_generations + 1);
    init(&mut pop, &mut fit, &mut f, rng);
    let mut evaluations = np;
    let mut best_f = fit[argmin(&fit)];
    record(&fit, best_f, &mut history);
    let (mut stall, mut generations) = (0, 0);
    while generations < s.max_generations && stall < s.stall_generations {
        for i in 0..np {
            let mut r = [0usize; 3];
            for k in 0..3 {
                loop {
                    let c = rng.random_range(0..np);
                    if c != i && !r[..k].contains(&c) {
                        r[k] = c;
                        break;
                    }
                }
            }
            let jr = rng.random_range(0..dim);
            for g in 0..dim {
                trial[i * dim + g] = if g == jr || rng.random::<f64>() < s.de_cr {
                    let v =
                        pop[r[0] * dim + g] + s.de_f * (pop[r[1] * dim + g] - pop[r[2] * dim + g]);
                    reflect(v)
                } else {
                    pop[i * dim + g]
                };
            }
        }
        // synchronous replacement: the whole generation's trials are scored together
        f(&trial, &mut trial_fit);
        evaluations += np;
        for i in 0..np {
            if trial_fit[i] <= fit[i] {
                pop[i * dim..(i + 1) * dim].copy_from_slice(&trial[i * dim..(i + 1) * dim]);
                fit[i] = trial_fit[i];
            }
        }
        generations += 1;
        let b = fit[argmin(&fit)];
        if b < best_f {
            best_f = b;
            stall = 0;
        } else {
            stall += 1;
        }
        record(&fit, best_f, &mut history);
    }
    let b = argmin(&fit);
    OptResult {
        best: pop[b * dim..(b + 1) * dim].to_vec(),
        best_f: fit[b],
        generations,
        evaluations,
        history,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Shifted sphere and Rosenbrock in the unit cube: both optimisers must
    /// find the known minimum.
    #[test]
    fn optimisers_find_known_minima() {
        let target = [0.3, 0.71, 0.05, 0.9, 0.5];
        let sphere = |u: &[f64]| {
            u.iter()
                .zip(&target)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
        };
        // Rosenbrock on [-2, 2]^2 mapped from the cube; minimum at (1, 1)
        let rosen = |u: &[f64]| {
            let (x, y) = (4.0 * u[0] - 2.0, 4.0 * u[1] - 2.0);
            (1.0 - x).powi(2) + 100.0 * (y - x * x).powi(2)
        };
        let s = GaSettings::default();
        for opt in [Optimizer::Ga, Optimizer::De] {
            let run = |dim: usize, f: &dyn Fn(&[f64]) -> f64| {
                let mut rng = ChaCha8Rng::seed_from_u64(7);
                let f = |u: &[f64], out: &mut [f64]| {
                    for (o, ind) in out.iter_mut().zip(u.chunks_exact(dim)) {
                        *o = f(ind);
                    }
                };
                match opt {
                    Optimizer::Ga => ga(dim, f, &s, &mut rng),
                    Optimizer::De => de(dim, f, &s, &mut rng),
                }
            };
            let r = run(5, &sphere);
            assert!(r.best_f < 1e-6, "{opt:?} sphere {}", r.best_f);
            for (a, b) in r.best.iter().zip(&target) {
                assert!((a - b).abs() < 2e-3, "{opt:?} {a} vs {b}");
            }
            assert!((sphere(&r.best) - r.best_f).abs() < 1e-15);
            let r = run(2, &rosen);
            assert!(r.best_f < 1e-3, "{opt:?} rosenbrock {}", r.best_f);
            assert!(r.evaluations <= s.population * (s.max_generations + 1));
            assert_eq!(r.history.len(), r.generations + 1);
            // the best never gets worse
            assert!(r.history.windows(2).all(|w| w[1].0 <= w[0].0));
        }
    }
}
