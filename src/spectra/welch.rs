//! Welch cross-spectral estimates of two equally sampled signals at the
//! low-frequency bins a band analysis needs (docs/spectra.md, "Estimator").
//! Only bins up to the highest band edge are computed, by a direct DFT:
//! at 0.1 s frames and 1 rad/s that is about ten bins a segment, cheaper
//! than a full FFT of every segment.

use serde::{Deserialize, Serialize};

/// The taper applied to every segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Window {
    /// Hann (raised cosine): low leakage, the usual choice for Welch.
    Hann,
    /// No taper.
    Rect,
}

/// What is removed from every segment before the taper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Detrend {
    None,
    Mean,
    /// The least-squares line (removes slow speed drifts longer than a segment).
    Linear,
}

/// Segmenting of a record.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Segments {
    /// Frames per segment.
    pub len: usize,
    /// Frames between segment starts.
    pub step: usize,
    pub window: Window,
    pub detrend: Detrend,
}

impl Segments {
    /// How many segments a record of `n` frames holds (0 if shorter than one).
    pub fn count(&self, n: usize) -> usize {
        if n < self.len {
            0
        } else {
            (n - self.len) / self.step + 1
        }
    }

    /// Angular frequency of bin `k` (rad/s) at frame interval `dt`.
    pub fn omega(&self, k: usize, dt: f64) -> f64 {
        2.0 * std::f64::consts::PI * k as f64 / (self.len as f64 * dt)
    }

    fn taper(&self) -> Vec<f64> {
        let n = self.len as f64;
        (0..self.len)
            .map(|i| match self.window {
                // the periodic Hann window, the one whose bins stay orthogonal
                Window::Hann => 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n).cos(),
                Window::Rect => 1.0,
            })
            .collect()
    }
}

/// Segment-averaged auto and cross spectra of `x` (input) and `y` (output)
/// at bins `1..=bins`, in units where the band variance of `x` is
/// `scale * sum(sxx)` over the band's bins.
#[derive(Debug, Clone, PartialEq)]
pub struct CrossSpectra {
    pub sxx: Vec<f64>,
    pub syy: Vec<f64>,
    /// `conj(X) Y`, real and imaginary parts.
    pub sxy: Vec<(f64, f64)>,
    pub segments: usize,
    /// Factor from summed spectra to a one-sided band variance (m^2/s^2).
    pub scale: f64,
}

/// A segmenting with its taper and DFT coefficients, computed once and
/// reused for every record (the calibration scores thousands).
#[derive(Debug, Clone)]
pub struct Dft {
    pub seg: Segments,
    pub bins: usize,
    taper: Vec<f64>,
    cos: Vec<Vec<f64>>,
    sin: Vec<Vec<f64>>,
}

impl Dft {
    pub fn new(seg: Segments, bins: usize) -> Dft {
        let (cos, sin) = twiddles(seg.len, bins);
        Dft {
            taper: seg.taper(),
            seg,
            bins,
            cos,
            sin,
        }
    }

    /// Welch estimates of `x` against `y` (equal lengths) at bins
    /// `1..=bins`; `None` when the record is shorter than one segment.
    pub fn cross_spectra(&self, x: &[f64], y: &[f64]) -> Option<CrossSpectra> {
        assert_eq!(x.len(), y.len(), "input and output of unequal length");
        if self.seg.len < 2 {
            return None;
        }
        self.cross_with(&self.transform(x), y, &mut vec![0.0; self.seg.len])
    }

    /// The DFT of every segment of `x` at bins `1..=bins`, segment-major.
    pub fn transform(&self, x: &[f64]) -> Vec<(f64, f64)> {
        let m = self.seg.count(x.len());
        let mut xs = vec![0.0; self.seg.len];
        let mut out = Vec::with_capacity(m * self.bins);
        for j in 0..m {
            let r = j * self.seg.step..j * self.seg.step + self.seg.len;
            prepare(&x[r], &self.taper, self.seg.detrend, &mut xs);
            out.extend((0..self.bins).map(|k| dft_bin(&xs, &self.cos[k], &self.sin[k])));
        }
        out
    }

    /// [`Dft::cross_spectra`] from a [`Dft::transform`] of `x` and the
    /// samples of `y` (as long as `x` was): the input's DFT is done once for
    /// many outputs. `ys` is scratch of one segment's length.
    pub fn cross_with(&self, xt: &[(f64, f64)], y: &[f64], ys: &mut [f64]) -> Option<CrossSpectra> {
        let m = self.seg.count(y.len());
        if m == 0 || xt.len() != m * self.bins {
            return None;
        }
        let bins = self.bins;
        let mut out = CrossSpectra {
            sxx: vec![0.0; bins],
            syy: vec![0.0; bins],
            sxy: vec![(0.0, 0.0); bins],
            segments: m,
            // Parseval, one-sided: a bin and its mirror carry 2 |X|^2 / (N U) of
            // the variance of a segment tapered by w (U = sum w^2); averaged
            // over segments
            scale: 2.0
                / (self.seg.len as f64 * self.taper.iter().map(|w| w * w).sum::<f64>() * m as f64),
        };
        for j in 0..m {
            let r = j * self.seg.step..j * self.seg.step + self.seg.len;
            prepare(&y[r], &self.taper, self.seg.detrend, ys);
            for k in 0..bins {
                let (xr, xi) = xt[j * bins + k];
                let (yr, yi) = dft_bin(ys, &self.cos[k], &self.sin[k]);
                out.sxx[k] += xr * xr + xi * xi;
                out.syy[k] += yr * yr + yi * yi;
                out.sxy[k].0 += xr * yr + xi * yi;
                out.sxy[k].1 += xr * yi - xi * yr;
            }
        }
        Some(out)
    }
}

/// Welch estimates of `x` against `y` at bins `1..=bins` ([`Dft::cross_spectra`]).
pub fn cross_spectra(x: &[f64], y: &[f64], seg: &Segments, bins: usize) -> Option<CrossSpectra> {
    Dft::new(*seg, bins).cross_spectra(x, y)
}

/// cos and sin of bins `1..=bins` at every sample of a segment.
fn twiddles(len: usize, bins: usize) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let f = |k: usize, g: fn(f64) -> f64| -> Vec<f64> {
        (0..len)
            .map(|i| g(2.0 * std::f64::consts::PI * (k * i % len) as f64 / len as f64))
            .collect()
    };
    (
        (1..=bins).map(|k| f(k, f64::cos)).collect(),
        (1..=bins).map(|k| f(k, f64::sin)).collect(),
    )
}

/// `X_k = sum x_i exp(-j 2 pi k i / N)`.
fn dft_bin(x: &[f64], cos: &[f64], sin: &[f64]) -> (f64, f64) {
    let (mut re, mut im) = (0.0, 0.0);
    for ((x, c), s) in x.iter().zip(cos).zip(sin) {
        re += x * c;
        im -= x * s;
    }
    (re, im)
}

/// Detrend `seg` into `out` and apply the taper `w`.
fn prepare(seg: &[f64], w: &[f64], d: Detrend, out: &mut [f64]) {
    let n = seg.len() as f64;
    let (a, b) = match d {
        Detrend::None => (0.0, 0.0),
        Detrend::Mean => (seg.iter().sum::<f64>() / n, 0.0),
        Detrend::Linear => line_fit(seg),
    };
    let mid = (n - 1.0) / 2.0;
    for (i, (o, (s, w))) in out.iter_mut().zip(seg.iter().zip(w)).enumerate() {
        *o = (s - a - b * (i as f64 - mid)) * w;
    }
}

/// Least-squares line `a + b (i - mid)` through `y` (centred abscissa, so
/// the two coefficients decouple).
fn line_fit(y: &[f64]) -> (f64, f64) {
    let n = y.len() as f64;
    let mid = (n - 1.0) / 2.0;
    let a = y.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (i, y) in y.iter().enumerate() {
        let u = i as f64 - mid;
        sxy += u * (y - a);
        sxx += u * u;
    }
    (a, if sxx > 0.0 { sxy / sxx } else { 0.0 })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seg(len: usize, window: Window, detrend: Detrend) -> Segments {
        Segments {
            len,
            step: len / 2,
            window,
            detrend,
        }
    }

    #[test]
    fn a_sinusoid_on_a_bin_has_its_variance_in_that_bin() {
        // amplitude A at bin 3: variance A^2 / 2 (Parseval), all in bin 3
        let (n, a) = (400, 0.7);
        let x: Vec<f64> = (0..2000)
            .map(|i| 5.0 + a * (2.0 * std::f64::consts::PI * 3.0 * i as f64 / n as f64).sin())
            .collect();
        let s = seg(n, Window::Rect, Detrend::Mean);
        let c = cross_spectra(&x, &x, &s, 6).unwrap();
        assert_eq!(c.segments, 9);
        let var = c.scale * c.sxx[2];
        assert!((var - a * a / 2.0).abs() < 1e-9, "{var}");
        for k in [0, 1, 3, 4, 5] {
            assert!(c.sxx[k] * c.scale < 1e-12);
        }
        // with the Hann taper a tone leaks into the two neighbouring bins,
        // and the three together hold its variance
        let h = cross_spectra(&x, &x, &seg(n, Window::Hann, Detrend::Mean), 6).unwrap();
        let band: f64 = h.sxx[1..4].iter().sum::<f64>() * h.scale;
        assert!((band - a * a / 2.0).abs() < 1e-9, "{band}");
    }

    #[test]
    fn a_delayed_copy_has_the_delay_as_phase() {
        // y(t) = x(t - d) for a tone: conj(X) Y = |X|^2 exp(-j w d)
        let (n, d) = (500, 7);
        let f = |i: f64| (2.0 * std::f64::consts::PI * 4.0 * i / n as f64).cos();
        let x: Vec<f64> = (0..n).map(|i| f(i as f64)).collect();
        let y: Vec<f64> = (0..n).map(|i| f(i as f64 - d as f64)).collect();
        let c = cross_spectra(&x, &y, &seg(n, Window::Rect, Detrend::None), 5).unwrap();
        let phase = c.sxy[3].1.atan2(c.sxy[3].0);
        let want = -2.0 * std::f64::consts::PI * 4.0 * d as f64 / n as f64;
        assert!((phase - want).abs() < 1e-9, "{phase} vs {want}");
    }

    #[test]
    fn linear_detrend_removes_a_ramp() {
        let x: Vec<f64> = (0..300).map(|i| 3.0 + 0.01 * i as f64).collect();
        let c = cross_spectra(&x, &x, &seg(300, Window::Hann, Detrend::Linear), 4).unwrap();
        assert!(c.sxx.iter().all(|s| s.abs() < 1e-18));
        assert!(cross_spectra(
            &x[..299],
            &x[..299],
            &seg(300, Window::Hann, Detrend::Linear),
            4
        )
        .is_none());
    }
}
