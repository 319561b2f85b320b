//! The estimator against synthetic pairs with a known linear follower.

use super::pool::{pooled, stream, Mean};
use super::*;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// A resonant second-order low-pass (bilinear transform of
/// `wn^2 / (s^2 + 2 zeta wn s + wn^2)`) behind a pure delay of `d` frames:
/// a follower that amplifies near `wn` and attenuates above it.
struct Filter {
    b: [f64; 3],
    a: [f64; 2],
    d: usize,
}

impl Filter {
    fn new(wn: f64, zeta: f64, dt: f64, d: usize) -> Filter {
        let k = 2.0 / dt;
        let d0 = k * k + 2.0 * zeta * wn * k + wn * wn;
        let w2 = wn * wn / d0;
        Filter {
            b: [w2, 2.0 * w2, w2],
            a: [
                (2.0 * wn * wn - 2.0 * k * k) / d0,
                (k * k - 2.0 * zeta * wn * k + wn * wn) / d0,
            ],
            d,
        }
    }

    fn apply(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; x.len()];
        let xin = |k: isize| if k >= 0 { x[k as usize] } else { x[0] };
        let mut y1 = x[0];
        let mut y2 = x[0];
        for (k, yk) in y.iter_mut().enumerate() {
            let j = k as isize - self.d as isize;
            let v = self.b[0] * xin(j) + self.b[1] * xin(j - 1) + self.b[2] * xin(j - 2)
                - self.a[0] * y1
                - self.a[1] * y2;
            *yk = v;
            y2 = y1;
            y1 = v;
        }
        y
    }

    /// |H(e^{j w dt})|.
    fn gain(&self, w: f64, dt: f64) -> f64 {
        let z = num_complex::Complex64::from_polar(1.0, -w * dt);
        let num = self.b[0] + self.b[1] * z + self.b[2] * z * z;
        let den = 1.0 + self.a[0] * z + self.a[1] * z * z;
        (num / den).norm()
    }

    /// The band's true coherent gain for a white input: the RMS of |H| over
    /// the band's bins.
    fn band_gain(&self, b: &Band, seg: &Segments, dt: f64) -> f64 {
        let r = bins_of(b, seg, dt);
        let n = r.len() as f64;
        (r.map(|k| self.gain(seg.omega(k, dt), dt).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    }
}

const DT: f64 = 0.1;

/// A leader with a white speed fluctuation and a follower driven by `f`
/// plus independent white noise of std `noise`, `n` frames (after 200
/// frames of the filter's start-up are dropped).
fn synthetic(f: &Filter, n: usize, noise: f64, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
    let d = Normal::new(0.0, 1.0).unwrap();
    let x: Vec<f64> = (0..n + 200).map(|_| 10.0 + d.sample(rng)).collect();
    let y = f.apply(&x);
    let y: Vec<f64> = y.iter().map(|y| y + noise * d.sample(rng)).collect();
    (x[200..].to_vec(), y[200..].to_vec())
}

/// A follower 1.2 s behind, amplifying by up to 15 % near 0.35 rad/s.
fn filter() -> Filter {
    Filter::new(0.5, 0.5, DT, 12)
}

#[test]
fn the_filter_amplifies_in_the_middle_band_and_attenuates_above() {
    // the test follower is worth testing with: gain above 1 and below 1
    let f = filter();
    let s = Settings::default();
    let seg = s.segments(DT).unwrap();
    let g: Vec<f64> = s.bands.iter().map(|b| f.band_gain(b, &seg, DT)).collect();
    assert!(g[0] > 1.0 && g[1] > 1.05 && g[2] < 0.9, "{g:?}");
}

#[test]
fn long_records_recover_the_gain_within_five_percent_in_every_band() {
    let f = filter();
    let s = Settings::default();
    let seg = s.segments(DT).unwrap();
    let mut rng = stream(3, 0);
    // one hour of 0.1 s frames: 119 segments of 60 s
    let (x, y) = synthetic(&f, 36_000, 0.5, &mut rng);
    let r = analyse(&x, &y, DT, &s, &seg).unwrap();
    // 119 segments less the follower's lag
    assert_eq!(r.segments, 118);
    for (b, st) in s.bands.iter().zip(&r.bands) {
        let truth = f.band_gain(b, &seg, DT);
        assert!(
            (st.gain / truth - 1.0).abs() < 0.05,
            "band {}: {} vs {truth}",
            b.label(),
            st.gain
        );
        // the noise adds band variance the leader does not explain
        assert!(st.ratio > st.gain && st.coherence < 1.0);
        assert!((st.coherence - (st.gain / st.ratio).powi(2)).abs() < 1e-12);
    }
}

#[test]
fn the_pooled_interval_covers_the_true_gain_at_least_nine_times_in_ten() {
    // 60 studies of 20 pairs of 10 min each: per band, how often the 95 %
    // interval holds the true band gain (docs/spectra.md gives the bias on
    // records as short and noisy as the data's, where coverage is lower)
    let f = filter();
    // long records allow segments of 120 s, which halve the bins' width
    // and so the leakage bias near the resonance (docs/spectra.md, "Bias")
    let s = Settings {
        bootstrap: 400,
        segment: 120.0,
        ..Settings::default()
    };
    let seg = s.segments(DT).unwrap();
    let truth: Vec<f64> = s.bands.iter().map(|b| f.band_gain(b, &seg, DT)).collect();
    let mut rng = stream(11, 0);
    let mut hits = vec![0; s.bands.len()];
    let studies = 60;
    for _ in 0..studies {
        let recs: Vec<RecordStats> = (0..20)
            .map(|_| {
                let (x, y) = synthetic(&f, 6000, 0.3, &mut rng);
                analyse(&x, &y, DT, &s, &seg).unwrap()
            })
            .collect();
        for (b, t) in truth.iter().enumerate() {
            let g: Vec<f64> = recs.iter().map(|r| r.bands[b].gain).collect();
            let i = pooled(&g, Mean::Geometric, s.bootstrap, &mut rng);
            hits[b] += usize::from(i.lo <= *t && *t <= i.hi);
        }
    }
    eprintln!("coverage per band: {hits:?} of {studies}");
    for (b, h) in hits.iter().enumerate() {
        assert!(*h * 10 >= studies * 9, "band {b}: covered {h} of {studies}");
    }
}

#[test]
fn the_null_reference_has_gain_and_ratio_one() {
    // a leader against itself 1.5 s later, on records as short as the
    // data's but with room to find the lag (at least 615 frames)
    let s = Settings::default();
    let seg = s.segments(DT).unwrap();
    let mut rng = stream(5, 0);
    let f = Filter::new(0.4, 0.7, DT, 0);
    let recs: Vec<RecordStats> = (0..40)
        .map(|_| {
            let n = rng.random_range(650..1500);
            let (x, _) = synthetic(&f, n, 0.0, &mut rng);
            // a smooth leader, as real speeds are
            let lead = f.apply(&x);
            let g = null_follower(&lead, DT, s.null_delay);
            analyse(&lead, &g, DT, &s, &seg).unwrap()
        })
        .collect();
    let refs: Vec<&RecordStats> = recs.iter().collect();
    for p in survey::pool_bands(&refs, &s, 0) {
        assert!(
            p.ratio.lo <= 1.0 && 1.0 <= p.ratio.hi,
            "{}: ratio {}",
            p.band.label(),
            p.ratio
        );
        assert!(
            p.gain.lo <= 1.0 && 1.0 <= p.gain.hi,
            "{}: gain {}",
            p.band.label(),
            p.gain
        );
    }
}

#[test]
fn settings_that_cannot_work_are_refused_with_the_option_named() {
    let bad = |s: Settings| s.segments(DT).unwrap_err().to_string();
    let e = bad(Settings {
        segment: 20.0,
        ..Settings::default()
    });
    assert!(
        e.starts_with("--bands: band 0.05-0.2 holds no frequency bin"),
        "{e}"
    );
    assert!(bad(Settings {
        overlap: 1.0,
        ..Settings::default()
    })
    .starts_with("--overlap"));
    let e = bad(Settings {
        bands: vec![Band { lo: 1.0, hi: 40.0 }],
        ..Settings::default()
    });
    assert!(e.contains("Nyquist"), "{e}");
}
