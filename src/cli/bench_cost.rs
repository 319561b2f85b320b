//! `cavsim bench --cost`: what the safety rule and noise cost the bench
//! ring. Two rings, one with them and one without, step the same number of
//! steps in alternating repetitions, so that both pass through the same
//! simulated times and the machine's drift falls on both alike; the cost
//! is the median of the pairs' ratios, with the distribution-free interval
//! of a median (README, "Speed").

use super::bench::{configured_ring, print_json, steps_for, BenchArgs};
use crate::sim::Sim;
use statrs::distribution::{Binomial, DiscreteCDF};
use std::time::Instant;

/// One ring size's pairs.
#[derive(serde::Serialize, Debug)]
pub struct CostRow {
    pub vehicles: usize,
    /// Steps per repetition, the same for both rings.
    pub steps: u64,
    pub pairs: usize,
    /// Medians over the repetitions (vehicle-steps per second).
    pub plain_vehicle_steps_per_s: f64,
    pub with_vehicle_steps_per_s: f64,
    /// Median of the pairs' ratios (with / plain), and its interval.
    pub ratio: f64,
    pub ratio_low: f64,
    pub ratio_high: f64,
    /// The interval's coverage (at least 0.95 when there are 6 pairs or
    /// more; less with fewer).
    pub coverage: f64,
}

/// The interval `[x_(k), x_(n+1-k)]` of the order statistics of `sorted`
/// that holds the population's median with probability at least `level`,
/// and that probability: `k` the largest with `P(B <= k - 1) <= (1 -
/// level) / 2` for `B ~ Binomial(n, 1/2)`, whatever the distribution
/// (continuous). With too few values for `level`, the whole range and its
/// own coverage.
pub fn median_interval(sorted: &[f64], level: f64) -> (f64, f64, f64) {
    let n = sorted.len();
    assert!(n >= 1, "a value at least");
    let b = Binomial::new(0.5, n as u64).expect("p = 1/2");
    let tail = (1.0 - level) / 2.0;
    // k = 1 is the whole range
    let mut k = 1;
    while k < n.div_ceil(2) && b.cdf(k as u64) <= tail {
        k += 1;
    }
    let coverage = 1.0 - 2.0 * b.cdf(k as u64 - 1);
    (sorted[k - 1], sorted[n - k], coverage)
}

/// The median of `xs`.
fn median(xs: &[f64]) -> f64 {
    crate::calibrate::quantile(xs, 0.5)
}

/// Vehicle-steps per second of `steps` steps of `sim`.
fn timed(sim: &mut Sim, steps: u64) -> f64 {
    let t = Instant::now();
    for _ in 0..steps {
        sim.step();
    }
    (sim.n as u64 * steps) as f64 / t.elapsed().as_secs_f64()
}

/// `args.pairs` pairs of repetitions on rings of `n`, the first of each
/// pair alternating between the two.
pub fn measure(args: &BenchArgs, n: usize) -> CostRow {
    let mut plain = configured_ring(args, n, (false, false));
    let mut with = configured_ring(args, n, (args.safety, args.noise));
    let steps = match args.steps {
        Some(s) => s,
        None => {
            let mut probed = 0;
            let steps = steps_for(args.seconds, || {
                plain.step();
                probed += 1;
            });
            // the other ring to the same time, untimed
            for _ in 0..probed {
                with.step();
            }
            steps
        }
    };
    let pairs = args.pairs as usize;
    let (mut p, mut w, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..pairs {
        let (a, b) = if k % 2 == 0 {
            let a = timed(&mut plain, steps);
            (a, timed(&mut with, steps))
        } else {
            let b = timed(&mut with, steps);
            (timed(&mut plain, steps), b)
        };
        p.push(a);
        w.push(b);
        ratios.push(b / a);
    }
    assert!(plain.x.iter().chain(&with.x).all(|x| x.is_finite()));
    for s in [&mut p, &mut w, &mut ratios] {
        s.sort_by(f64::total_cmp);
    }
    let (ratio_low, ratio_high, coverage) = median_interval(&ratios, 0.95);
    CostRow {
        vehicles: n,
        steps,
        pairs,
        plain_vehicle_steps_per_s: median(&p),
        with_vehicle_steps_per_s: median(&w),
        ratio: median(&ratios),
        ratio_low,
        ratio_high,
        coverage,
    }
}

pub fn execute(args: &BenchArgs) -> anyhow::Result<()> {
    let pool = (args.threads > 1).then_some(args.threads);
    let rows: Vec<CostRow> = super::on_threads(pool, || {
        args.sizes.iter().map(|&n| measure(args, n)).collect()
    })?;
    let on = |b: bool| if b { "on" } else { "off" };
    if args.json {
        let what = "ring of FVDM humans with reaction delay: the cost of the safety rule and noise";
        return print_json(args, what, &rows);
    }
    println!(
        "ring of FVDM humans, tau = {} s, dt = 0.1 s: safety rule {}, noise {}, against neither; \
         interleaved pairs of repetitions, {} thread(s)",
        args.tau,
        on(args.safety),
        on(args.noise),
        args.threads
    );
    println!(
        "{:>10} {:>10} {:>6} {:>16} {:>16} {:>12} {:>24}",
        "vehicles",
        "steps",
        "pairs",
        "without (M/s)",
        "with (M/s)",
        "with/without",
        "interval (coverage)"
    );
    for r in &rows {
        println!(
            "{:>10} {:>10} {:>6} {:>16.1} {:>16.1} {:>12.3} {:>24}",
            r.vehicles,
            r.steps,
            r.pairs,
            r.plain_vehicle_steps_per_s / 1e6,
            r.with_vehicle_steps_per_s / 1e6,
            r.ratio,
            format!(
                "{:.3}-{:.3} ({:.1} %)",
                r.ratio_low,
                r.ratio_high,
                100.0 * r.coverage
            )
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_medians_interval_is_the_binomial_order_statistics() {
        let x: Vec<f64> = (1..=12).map(f64::from).collect();
        // n = 12: P(B <= 2) = 79/4096 <= 0.025 < P(B <= 3) = 299/4096, so
        // [x_(3), x_(10)], coverage 1 - 2 * 79/4096
        let (lo, hi, c) = median_interval(&x, 0.95);
        assert_eq!((lo, hi), (3.0, 10.0));
        assert!((c - (1.0 - 158.0 / 4096.0)).abs() < 1e-12, "{c}");
        // n = 6: P(B <= 0) = 1/64 <= 0.025 < P(B <= 1) = 7/64: [x_(1), x_(6)]
        let (lo, hi, c) = median_interval(&x[..6], 0.95);
        assert_eq!((lo, hi), (1.0, 6.0));
        assert!((c - 62.0 / 64.0).abs() < 1e-12);
        // n = 4: too few for 95 %; the range covers 1 - 2/16
        let (lo, hi, c) = median_interval(&x[..4], 0.95);
        assert_eq!((lo, hi), (1.0, 4.0));
        assert!((c - 0.875).abs() < 1e-12);
        assert_eq!(median(&x), 6.5);
        assert_eq!(median(&x[..5]), 3.0);
    }

    #[test]
    fn the_interval_covers_the_median_as_often_as_it_says() {
        use rand::{Rng, SeedableRng};
        // samples of 12 from a skewed distribution of median 1: the interval
        // holds 1 in about 96.1 % of them
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let trials = 20_000;
        let mut held = 0;
        for _ in 0..trials {
            let mut x: Vec<f64> = (0..12)
                .map(|_| (-(1.0 - rng.random::<f64>()).ln() / 2f64.ln()).powi(3))
                .collect();
            x.sort_by(f64::total_cmp);
            let (lo, hi, _) = median_interval(&x, 0.95);
            held += usize::from(lo <= 1.0 && 1.0 <= hi);
        }
        let rate = held as f64 / trials as f64;
        // sampling error of 20,000 trials: sd 0.0014
        assert!((rate - 0.9614).abs() < 0.006, "{rate}");
    }
}
