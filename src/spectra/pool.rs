//! Pooling per-record figures over records, with bootstrap intervals that
//! resample records (docs/spectra.md, "Pooling").

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// A pooled figure and its 95 % bootstrap percentile interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    pub estimate: f64,
    pub lo: f64,
    pub hi: f64,
    /// Records pooled.
    pub n: usize,
}

impl std::fmt::Display for Interval {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:.3} [{:.3}, {:.3}]", self.estimate, self.lo, self.hi)
    }
}

/// How records are averaged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mean {
    /// `exp(mean(ln x))`: for gains, which multiply along a platoon.
    Geometric,
    Arithmetic,
}

impl Mean {
    fn of(self, xs: impl Iterator<Item = f64>) -> f64 {
        let (mut s, mut n) = (0.0, 0usize);
        for x in xs {
            s += match self {
                Mean::Geometric => x.ln(),
                Mean::Arithmetic => x,
            };
            n += 1;
        }
        let m = s / n as f64;
        match self {
            Mean::Geometric => m.exp(),
            Mean::Arithmetic => m,
        }
    }
}

/// The random stream of one pooled figure: from the run's seed and the
/// figure's number, so that adding a figure never changes another's interval.
pub fn stream(seed: u64, figure: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(figure);
    rng
}

/// The mean of the finite (and, for a geometric mean, positive) `values`
/// with a percentile interval over `resamples` bootstrap resamples of them.
/// All NaN when no value qualifies.
pub fn pooled(values: &[f64], mean: Mean, resamples: usize, rng: &mut ChaCha8Rng) -> Interval {
    let xs: Vec<f64> = values
        .iter()
        .copied()
        .filter(|x| x.is_finite() && (mean == Mean::Arithmetic || *x > 0.0))
        .collect();
    let n = xs.len();
    if n == 0 {
        return Interval {
            estimate: f64::NAN,
            lo: f64::NAN,
            hi: f64::NAN,
            n,
        };
    }
    let estimate = mean.of(xs.iter().copied());
    let mut boot: Vec<f64> = (0..resamples)
        .map(|_| mean.of((0..n).map(|_| xs[rng.random_range(0..n)])))
        .collect();
    boot.sort_by(f64::total_cmp);
    let q = |p: f64| {
        if boot.is_empty() {
            estimate
        } else {
            boot[((p * (boot.len() - 1) as f64).round() as usize).min(boot.len() - 1)]
        }
    };
    Interval {
        estimate,
        lo: q(0.025),
        hi: q(0.975),
        n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn the_interval_of_a_normal_mean_covers_it_as_often_as_it_says() {
        // 400 samples of 40 draws of N(2, 1): the interval should hold 2 in
        // about 95 % of them (percentile bootstrap of the mean: ~93-95 % at n = 40)
        let mut rng = stream(7, 0);
        let d = Normal::new(2.0, 1.0).unwrap();
        let mut hit = 0;
        for _ in 0..400 {
            let xs: Vec<f64> = (0..40).map(|_| d.sample(&mut rng)).collect();
            let i = pooled(&xs, Mean::Arithmetic, 500, &mut rng);
            assert!(i.lo <= i.estimate && i.estimate <= i.hi);
            hit += usize::from(i.lo <= 2.0 && 2.0 <= i.hi);
        }
        assert!((360..=392).contains(&hit), "covered {hit} of 400");
    }

    #[test]
    fn geometric_mean_skips_what_has_no_logarithm() {
        let i = pooled(
            &[1.0, 4.0, 0.0, f64::NAN],
            Mean::Geometric,
            10,
            &mut stream(1, 0),
        );
        assert_eq!(i.n, 2);
        assert!((i.estimate - 2.0).abs() < 1e-12);
    }
}
