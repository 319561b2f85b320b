//! Speed variance along a platoon of noisy humans (docs/stability.md,
//! "Variance objective"): every human adds its own fluctuation, so a CAV is
//! judged by how many humans behind it stay below the head's band variance,
//! not only by whether each of them amplifies.
//!
//! With `T_n` a human's transfer function (Eq. 23), `G_n` the response of
//! its speed to its own acceleration noise and `S_xi` that noise's spectrum,
//!
//! ```text
//! S_n(w) = |T_n(jw)|^2 S_(n-1)(w) + |G_n(jw)|^2 S_xi(w)                  (V1)
//! G_n(s) = s / (s^2 + ((k2 + k3) s + k1) e^{-s tau})                      (V2)
//! S_xi(w) = (2 / pi) sigma^2 tau_n / (1 + w^2 tau_n^2)                    (V3)
//! ```
//!
//! (one-sided, so that the variance is `int_0^inf S dw`; V3 is the
//! Ornstein-Uhlenbeck term of docs/safety.md). The CAV adds no noise:
//! `S_CAV = |T_A|^2 S_0`.

use super::humans::Human;
use super::tf::hdv_t;
use crate::model::Gains;
use num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// The disturbance and the noise the variance objective assumes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VarianceSettings {
    /// The band (rad/s) whose variance is counted.
    pub band: [f64; 2],
    /// Speed std of the head in the band (m/s); its spectrum is flat there.
    pub head_std: f64,
    /// Each human's acceleration noise: std (m/s^2) and correlation time (s).
    pub sigma: f64,
    pub tau_n: f64,
    /// The count stops at the first human whose band variance exceeds this
    /// multiple of the head's.
    pub ratio: f64,
    /// Frequencies of the midpoint rule over the band.
    pub points: usize,
}

impl Default for VarianceSettings {
    fn default() -> Self {
        VarianceSettings {
            band: [0.05, 1.0],
            head_std: 1.7,
            sigma: 0.2,
            tau_n: 2.0,
            ratio: 1.0,
            points: 200,
        }
    }
}

/// `|G(jw)|^2` of Eq. V2.
pub fn noise_gain2(g: Gains, tau: f64, w: f64) -> f64 {
    let s = Complex64::new(0.0, w);
    let e = (-s * tau).exp();
    (s / (s * s + ((g.k2 + g.k3) * s + g.k1) * e)).norm_sqr()
}

/// Eq. V3.
pub fn ou_spectrum(sigma: f64, tau_n: f64, w: f64) -> f64 {
    2.0 / std::f64::consts::PI * sigma * sigma * tau_n / (1.0 + w * w * tau_n * tau_n)
}

/// One ordered sequence of humans, prepared for every CAV: with `P_n(w) =
/// prod_{i<=n} |T_i|^2` and `Q_n = int sum_j |G_j|^2 S_xi prod_{j<i<=n}
/// |T_i|^2 dw`, the band variance of human `n` behind a CAV is
/// `int |T_A|^2 S_0 P_n dw + Q_n`, so a CAV costs `O(N W)` multiply-adds.
pub struct VarianceTable {
    pub w: Vec<f64>,
    /// Midpoint weight times the head's (flat) spectrum.
    head: f64,
    /// `[n * W + k]`: `P_(n+1)(w_k)` for human `n = 0..N`.
    p: Vec<f64>,
    q: Vec<f64>,
    /// The head's band variance.
    pub head_var: f64,
    ratio: f64,
}

impl VarianceTable {
    pub fn new(humans: &[&Human], s: &VarianceSettings) -> VarianceTable {
        let m = s.points.max(1);
        let [lo, hi] = s.band;
        let dw = (hi - lo) / m as f64;
        let w: Vec<f64> = (0..m).map(|k| lo + (k as f64 + 0.5) * dw).collect();
        let s0 = s.head_std * s.head_std / (hi - lo);
        let mut p = Vec::with_capacity(humans.len() * m);
        let mut q = Vec::with_capacity(humans.len());
        let (mut pk, mut nk) = (vec![1.0; m], vec![0.0; m]);
        for h in humans {
            for k in 0..m {
                let t2 = hdv_t(h.gains, h.tau, w[k]).norm_sqr();
                pk[k] *= t2;
                nk[k] = nk[k] * t2
                    + noise_gain2(h.gains, h.tau, w[k]) * ou_spectrum(s.sigma, s.tau_n, w[k]);
            }
            p.extend_from_slice(&pk);
            q.push(nk.iter().sum::<f64>() * dw);
        }
        VarianceTable {
            head: s0 * dw,
            head_var: s.head_std * s.head_std,
            ratio: s.ratio,
            p,
            q,
            w,
        }
    }

    /// Band variance of every vehicle behind the head: the CAV (whose
    /// `|T_A(jw_k)|^2` is `t2[k]`), then each human.
    pub fn variances(&self, t2: &[f64]) -> Vec<f64> {
        let m = self.w.len();
        let cav = self.head * t2.iter().sum::<f64>();
        let mut out = vec![cav];
        for (n, q) in self.q.iter().enumerate() {
            let pn = &self.p[n * m..(n + 1) * m];
            out.push(self.head * (0..m).map(|k| t2[k] * pn[k]).sum::<f64>() + q);
        }
        out
    }

    /// Humans behind the CAV before the first whose band variance exceeds
    /// `ratio` times the head's, with a fraction interpolated in the
    /// variance (0 and below when the CAV itself exceeds it; the sequence
    /// length when nobody does).
    pub fn count(&self, t2: &[f64]) -> f64 {
        let bound = self.ratio * self.head_var;
        let var = self.variances(t2);
        if var[0] > bound {
            return -(var[0] / bound).ln();
        }
        match var.iter().position(|&v| v > bound) {
            None => self.q.len() as f64,
            Some(i) => (i - 1) as f64 + (bound - var[i - 1]) / (var[i] - var[i - 1]),
        }
    }
}
