//! Band-limited dynamics of leader-follower pairs (docs/spectra.md): how
//! much of the leader's speed oscillation a follower passes on, per
//! frequency band, measured on the data without any car-following model.
//! It sits between `data` (which it reads) and `calibrate` (which uses it to
//! check a fitted driver against its own pair).

pub mod chain;
pub mod pool;
pub mod survey;
pub mod welch;

use anyhow::bail;
use serde::{Deserialize, Serialize};
pub use welch::{Detrend, Segments, Window};

/// A frequency band `[lo, hi)` in rad/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Band {
    pub lo: f64,
    pub hi: f64,
}

impl Band {
    /// The defaults: long waves, the stop-and-go range, short waves.
    pub fn defaults() -> Vec<Band> {
        [(0.05, 0.2), (0.2, 0.5), (0.5, 1.0)]
            .map(|(lo, hi)| Band { lo, hi })
            .to_vec()
    }

    pub fn label(&self) -> String {
        format!("{}-{}", self.lo, self.hi)
    }
}

/// How a record is analysed. Every field is recorded with the results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    pub bands: Vec<Band>,
    /// Welch segment length (s).
    pub segment: f64,
    /// Fraction by which consecutive segments overlap, in [0, 1).
    pub overlap: f64,
    pub window: Window,
    pub detrend: Detrend,
    /// Delay of the null reference's follower behind its leader (s).
    pub null_delay: f64,
    /// Largest follower lag (s) searched for before the spectra are taken
    /// (0: no alignment). The follower is shifted back by the lag at which
    /// it correlates best with its leader, which removes most of the phase
    /// slope that biases a segment-averaged gain low (docs/spectra.md).
    pub align: f64,
    /// Remove the few-segment bias of the coherent power (`band_stats`).
    pub debias: bool,
    /// Bootstrap resamples for the pooled intervals.
    pub bootstrap: usize,
    /// Seed of the bootstrap.
    pub seed: u64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            bands: Band::defaults(),
            // 60 s: the calibration's shortest pair holds one segment, and the
            // bin spacing (0.105 rad/s at 0.1 s frames) puts a bin in the lowest band
            segment: 60.0,
            overlap: 0.5,
            window: Window::Hann,
            detrend: Detrend::Mean,
            null_delay: 1.5,
            align: 5.0,
            debias: true,
            bootstrap: 2000,
            seed: 1,
        }
    }
}

impl Settings {
    /// The segmenting at frame interval `dt`, after checking every setting:
    /// each band must hold at least one frequency bin.
    pub fn segments(&self, dt: f64) -> anyhow::Result<Segments> {
        if !(self.segment.is_finite() && self.segment > 0.0) {
            bail!(
                "--segment: must be a positive duration (s), found {}",
                self.segment
            );
        }
        if !(0.0..1.0).contains(&self.overlap) {
            bail!("--overlap: must be in [0, 1), found {}", self.overlap);
        }
        if !(self.null_delay.is_finite() && self.null_delay >= 0.0) {
            bail!(
                "--null-delay: must be a delay >= 0 s, found {}",
                self.null_delay
            );
        }
        if !(self.align.is_finite() && self.align >= 0.0) {
            bail!("--align: must be a lag >= 0 s, found {}", self.align);
        }
        if self.bands.is_empty() {
            bail!("--bands: at least one band is needed");
        }
        let len = (self.segment / dt).round() as usize;
        if len < 4 {
            bail!(
                "--segment: {} s is shorter than four frames of {dt} s",
                self.segment
            );
        }
        let step = ((len as f64 * (1.0 - self.overlap)).round() as usize).max(1);
        let seg = Segments {
            len,
            step,
            window: self.window,
            detrend: self.detrend,
        };
        let nyquist = std::f64::consts::PI / dt;
        for b in &self.bands {
            if !(b.lo.is_finite() && b.hi.is_finite() && 0.0 < b.lo && b.lo < b.hi) {
                bail!("--bands: band {}: need 0 < lo < hi (rad/s)", b.label());
            }
            if b.hi > nyquist {
                bail!(
                    "--bands: band {} is above the Nyquist frequency {nyquist:.3} rad/s",
                    b.label()
                );
            }
            if bins_of(b, &seg, dt).is_empty() {
                bail!(
                    "--bands: band {} holds no frequency bin of {} s segments (bins every {:.4} rad/s); use longer segments or a wider band",
                    b.label(),
                    self.segment,
                    seg.omega(1, dt)
                );
            }
        }
        Ok(seg)
    }
}

/// Bin indices (1-based, as `Segments::omega`) of band `b`.
pub fn bins_of(b: &Band, seg: &Segments, dt: f64) -> std::ops::Range<usize> {
    let first = (1..).find(|&k| seg.omega(k, dt) >= b.lo).unwrap_or(1);
    let mut end = first;
    while seg.omega(end, dt) < b.hi {
        end += 1;
    }
    first..end
}

/// One band of one record: the follower's response to its leader.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BandStats {
    /// Band-limited speed standard deviations (m/s) of leader and follower.
    pub leader_std: f64,
    pub follower_std: f64,
    /// Coherent gain: the input-power-weighted RMS of |H1| = |Sxy / Sxx|
    /// over the band's bins, i.e. the band std of the part of the follower's
    /// speed that is linear in its leader's, over the leader's band std.
    pub gain: f64,
    /// Band-limited speed-std ratio, follower over leader.
    pub ratio: f64,
    /// Share of the follower's band variance coherent with the leader
    /// (`(gain / ratio)^2`).
    pub coherence: f64,
}

/// One record's statistics in every band, with the segments averaged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordStats {
    /// Frames analysed (the record's, less the lag).
    pub frames: usize,
    /// The follower's lag removed before the spectra (s).
    pub lag: f64,
    pub segments: usize,
    pub bands: Vec<BandStats>,
}

/// The band statistics of `follower` against `leader` (speeds at frame
/// interval `dt`), after removing the follower's lag (up to `s.align`);
/// `None` when what is left is shorter than one segment. `seg` comes from
/// [`Settings::segments`].
pub fn analyse(
    leader: &[f64],
    follower: &[f64],
    dt: f64,
    s: &Settings,
    seg: &Segments,
) -> Option<RecordStats> {
    Analyser::new(s, *seg, dt).analyse(leader, follower)
}

/// [`analyse`] with its bins and DFT coefficients prepared once, for many
/// records at the same settings.
#[derive(Debug, Clone)]
pub struct Analyser {
    dft: welch::Dft,
    ranges: Vec<std::ops::Range<usize>>,
    align: usize,
    debias: bool,
    dt: f64,
}

impl Analyser {
    pub fn new(s: &Settings, seg: Segments, dt: f64) -> Analyser {
        let ranges: Vec<_> = s.bands.iter().map(|b| bins_of(b, &seg, dt)).collect();
        let bins = ranges.iter().map(|r| r.end - 1).max().unwrap_or(0);
        Analyser {
            dft: welch::Dft::new(seg, bins),
            ranges,
            align: (s.align / dt).round() as usize,
            debias: s.debias,
            dt,
        }
    }

    pub fn analyse(&self, leader: &[f64], follower: &[f64]) -> Option<RecordStats> {
        let max = self
            .align
            .min(leader.len().saturating_sub(self.dft.seg.len));
        let lag = best_lag(leader, follower, max);
        let (x, y) = (&leader[..leader.len() - lag], &follower[lag..]);
        let c = self.dft.cross_spectra(x, y)?;
        Some(RecordStats {
            frames: x.len(),
            lag: lag as f64 * self.dt,
            segments: c.segments,
            bands: self
                .ranges
                .iter()
                .map(|r| band_stats(&c, r.clone(), self.debias))
                .collect(),
        })
    }
}

/// One leader's record prepared for many followers at a fixed lag (the
/// calibration's gain term scores thousands of candidate followers behind
/// the same leader): its DFT is taken once.
#[derive(Debug, Clone)]
pub struct FixedLeader {
    analyser: Analyser,
    lag: usize,
    xt: Vec<(f64, f64)>,
    scratch: Vec<f64>,
}

impl FixedLeader {
    /// `leader` analysed with `a`'s settings, followers shifted back by
    /// `lag` seconds (a [`RecordStats::lag`]).
    pub fn new(a: &Analyser, leader: &[f64], lag: f64) -> FixedLeader {
        let lag = ((lag / a.dt).round() as usize).min(leader.len());
        FixedLeader {
            xt: a.dft.transform(&leader[..leader.len() - lag]),
            scratch: vec![0.0; a.dft.seg.len],
            analyser: a.clone(),
            lag,
        }
    }

    /// The band figures of `follower` (as long as the leader) against it.
    pub fn analyse(&mut self, follower: &[f64]) -> Option<RecordStats> {
        let a = &self.analyser;
        let y = follower.get(self.lag..)?;
        let c = a.dft.cross_with(&self.xt, y, &mut self.scratch)?;
        Some(RecordStats {
            frames: y.len(),
            lag: self.lag as f64 * a.dt,
            segments: c.segments,
            bands: a
                .ranges
                .iter()
                .map(|r| band_stats(&c, r.clone(), a.debias))
                .collect(),
        })
    }
}

/// Band figures from the bins' spectra. The coherent power of a bin,
/// `|Sxy|^2 / Sxx`, is biased up by `(1 - coherence) Syy / m` over `m`
/// segments; with `debias` and `m >= 2` that bias is removed,
/// `(m |Sxy|^2 / Sxx - Syy) / (m - 1)` clipped to `[0, Syy]`
/// (docs/spectra.md, "Bias").
fn band_stats(c: &welch::CrossSpectra, bins: std::ops::Range<usize>, debias: bool) -> BandStats {
    let m = c.segments as f64;
    let (mut sxx, mut syy, mut coh) = (0.0, 0.0, 0.0);
    for k in bins {
        let (xx, yy, (re, im)) = (c.sxx[k - 1], c.syy[k - 1], c.sxy[k - 1]);
        sxx += xx;
        syy += yy;
        if xx > 0.0 {
            let raw = (re * re + im * im) / xx;
            coh += if debias && c.segments >= 2 {
                ((m * raw - yy) / (m - 1.0)).clamp(0.0, yy)
            } else {
                raw
            };
        }
    }
    BandStats {
        leader_std: (c.scale * sxx).sqrt(),
        follower_std: (c.scale * syy).sqrt(),
        gain: (coh / sxx).sqrt(),
        ratio: (syy / sxx).sqrt(),
        coherence: coh / syy,
    }
}

/// The lag `0..=max` (frames) at which `y` shifted back correlates best
/// with `x` (Pearson correlation over the overlap).
pub fn best_lag(x: &[f64], y: &[f64], max: usize) -> usize {
    let corr = |l: usize| -> f64 {
        let (a, b) = (&x[..x.len() - l], &y[l..]);
        let m = a.len() as f64;
        let (ma, mb) = (a.iter().sum::<f64>() / m, b.iter().sum::<f64>() / m);
        let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
        for (p, q) in a.iter().zip(b) {
            let (p, q) = (p - ma, q - mb);
            sab += p * q;
            saa += p * p;
            sbb += q * q;
        }
        if saa > 0.0 && sbb > 0.0 {
            sab / (saa * sbb).sqrt()
        } else {
            f64::NEG_INFINITY
        }
    };
    (0..=max.min(x.len().saturating_sub(2)))
        .map(|l| (l, corr(l)))
        .fold((0, f64::NEG_INFINITY), |b, c| if c.1 > b.1 { c } else { b })
        .0
}

/// The null reference of a leader record: a follower that repeats the
/// leader exactly `delay` seconds later (true gain and ratio 1), on the
/// leader's frames; before the first frame the leader is taken to have
/// driven at its first speed, as the engine takes the road before `t = 0`.
pub fn null_follower(leader: &[f64], dt: f64, delay: f64) -> Vec<f64> {
    let d = (delay / dt).round() as usize;
    (0..leader.len())
        .map(|k| leader[k.saturating_sub(d)])
        .collect()
}

#[cfg(test)]
mod tests;
