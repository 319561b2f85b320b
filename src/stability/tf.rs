//! Transfer functions of the linearised platoon (docs/model.md Eq. 23, 26, 27, 31).

use crate::model::Gains;
use num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// The CAV's gains with the time headway `lambda2` of its target
/// `h*(v) = lambda2 v + lambda3` (`lambda3` does not enter the dynamics).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CavGains {
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
    #[serde(default)]
    pub lambda2: f64,
}

impl CavGains {
    pub fn new(k1: f64, k2: f64, k3: f64, lambda2: f64) -> CavGains {
        CavGains {
            k1,
            k2,
            k3,
            lambda2,
        }
    }

    pub fn gains(&self) -> Gains {
        Gains {
            k1: self.k1,
            k2: self.k2,
            k3: self.k3,
        }
    }

    /// `K = k2 + k3 + k1 lambda2`, the damping of the CAV's denominator.
    #[inline(always)]
    fn big_k(&self) -> f64 {
        self.k2 + self.k3 + self.k1 * self.lambda2
    }

    /// `T_A(jw) = (k1 + k3 s) / (s^2 + K s + k1)` (Eq. 26).
    pub fn t(&self, w: f64) -> Complex64 {
        let s = Complex64::new(0.0, w);
        (self.k1 + self.k3 * s) / (s * s + self.big_k() * s + self.k1)
    }

    /// The three squared moduli behind `|T_A|^2 = num_a / den` and
    /// `|1 - T_A|^2 = num_b / den`, without any logarithm (the design's inner loop).
    #[inline(always)]
    pub fn mag2_parts(&self, w: f64) -> (f64, f64, f64) {
        let w2 = w * w;
        let kk = self.big_k();
        let num_a = self.k1 * self.k1 + w2 * self.k3 * self.k3;
        let re = self.k1 - w2;
        let den = re * re + w2 * kk * kk;
        // 1 - T_A = (s^2 + (k2 + k1 lambda2) s) / den
        let b = self.k2 + self.k1 * self.lambda2;
        let num_b = w2 * w2 + w2 * b * b;
        (num_a, num_b, den)
    }

    /// `ln |T_A(jw)|` (Eq. 31).
    pub fn log_abs(&self, w: f64) -> f64 {
        let (a, _, d) = self.mag2_parts(w);
        0.5 * (a.ln() - d.ln())
    }

    /// `ln |1 - T_A(jw)|`, the CAV's own headway response to its leader.
    pub fn log_abs_one_minus(&self, w: f64) -> f64 {
        let (_, b, d) = self.mag2_parts(w);
        0.5 * (b.ln() - d.ln())
    }

    /// Left-hand side of Eq. 33; `|T_A(jw)| <= 1` for every `w` iff it is `>= 0`.
    pub fn condition(&self) -> f64 {
        cav_condition(self.k1, self.k2, self.k3, self.lambda2)
    }
}

/// How the CAV's `v*` moves in the linear theory (docs/stability.md,
/// "v* heard from ahead").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "v_star", rename_all = "snake_case", deny_unknown_fields)]
pub enum Hearing {
    /// Does not move: a given constant (the paper's objective), or the
    /// ring-wide mean of a long ring, which one vehicle moves by `1/n`.
    #[default]
    Constant,
    /// The leader's speed heard `delay` s late through a first-order filter
    /// of `filter` s: `v* = F(s) v_leader`, `F(s) = e^{-s delay} / (1 + s filter)`.
    Leader { delay: f64, filter: f64 },
}

impl Hearing {
    /// The hearing of a scenario's `v*` source: `ahead` is heard from the
    /// leader (exact for `count = 1`; the vehicles further ahead are taken
    /// to move as the leader does), the others are constant.
    pub fn of(src: &crate::model::VStarSource) -> Hearing {
        match *src {
            crate::model::VStarSource::Ahead { delay, filter, .. } => {
                Hearing::Leader { delay, filter }
            }
            _ => Hearing::Constant,
        }
    }

    /// `F(jw)`, the heard `v*` over the leader's speed; `None` if constant.
    pub fn f(&self, w: f64) -> Option<Complex64> {
        match *self {
            Hearing::Constant => None,
            Hearing::Leader { delay, filter } => {
                let s = Complex64::new(0.0, w);
                Some((-s * delay).exp() / (1.0 + s * filter))
            }
        }
    }
}

impl CavGains {
    /// `T_A(jw)` with `v* = F v_leader` (docs/stability.md, Eq. S-V1):
    /// `(k1 + k3 s + k2 s F) / (s^2 + K s + k1)`; `F = 0` is Eq. 26.
    pub fn t_heard(&self, w: f64, f: Complex64) -> Complex64 {
        let s = Complex64::new(0.0, w);
        (self.k1 + self.k3 * s + self.k2 * s * f) / (s * s + self.big_k() * s + self.k1)
    }

    /// [`CavGains::mag2_parts`] with `v*` heard through `f` (`F(jw)`):
    /// `1 - T_A = s (s + k2 (1 - F) + k1 lambda2) / den`.
    pub fn mag2_parts_heard(&self, w: f64, f: Complex64) -> (f64, f64, f64) {
        let s = Complex64::new(0.0, w);
        let den = s * s + self.big_k() * s + self.k1;
        let num_a = self.k1 + self.k3 * s + self.k2 * s * f;
        let num_b = s * (s + self.k2 * (1.0 - f) + self.k1 * self.lambda2);
        (num_a.norm_sqr(), num_b.norm_sqr(), den.norm_sqr())
    }

    /// `T_A(jw)` under `hearing`.
    pub fn t_with(&self, w: f64, hearing: &Hearing) -> Complex64 {
        match hearing.f(w) {
            Some(f) => self.t_heard(w, f),
            None => self.t(w),
        }
    }
}

/// Eq. 33: `k2^2 + k1^2 l2^2 + 2 k2 k3 + 2 k1 k2 l2 + 2 k1 k3 l2 - 2 k1`.
pub fn cav_condition(k1: f64, k2: f64, k3: f64, lambda2: f64) -> f64 {
    k2 * k2
        + k1 * k1 * lambda2 * lambda2
        + 2.0 * k2 * k3
        + 2.0 * k1 * k2 * lambda2
        + 2.0 * k1 * k3 * lambda2
        - 2.0 * k1
}

/// `T_i(jw) = (k1 + k3 s) e^{-s tau} / (s^2 + (K s + k1) e^{-s tau})` with
/// `K = k2 + k3` (Eq. 23, `lambda2 = 0` for laws whose desired headway is
/// implicit, which covers every law linearised to `(k1, k2, k3)`).
pub fn hdv_t(g: Gains, tau: f64, w: f64) -> Complex64 {
    let s = Complex64::new(0.0, w);
    let e = (-s * tau).exp();
    (g.k1 + g.k3 * s) * e / (s * s + ((g.k2 + g.k3) * s + g.k1) * e)
}

/// `g(w)` with `|T_i(jw)|^2 - 1 = w^2 g(w) / D(w)`: the sign of `g` says
/// whether the human amplifies at `w`. Written out so that no cancellation
/// of nearly equal terms happens at small `w`.
#[inline(always)]
pub fn hdv_excess(g: Gains, tau: f64, w: f64) -> f64 {
    let kk = g.k2 + g.k3;
    let (sn, cs) = (w * tau).sin_cos();
    g.k3 * g.k3 - kk * kk - w * w + 2.0 * w * kk * sn + 2.0 * g.k1 * cs
}

/// The denominator `D(w)` of Eq. 27.
#[inline(always)]
pub fn hdv_den(g: Gains, tau: f64, w: f64) -> f64 {
    let kk = g.k2 + g.k3;
    let w2 = w * w;
    let (sn, cs) = (w * tau).sin_cos();
    w2 * w2 + w2 * kk * kk + g.k1 * g.k1 - 2.0 * w2 * w * kk * sn - 2.0 * w2 * g.k1 * cs
}

/// `ln |T_i(jw)|` from Eq. 27, accurate also as `w -> 0` (through `ln_1p`).
pub fn hdv_log_abs(g: Gains, tau: f64, w: f64) -> f64 {
    let d = hdv_den(g, tau, w);
    0.5 * (w * w * hdv_excess(g, tau, w) / d).ln_1p()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq27_matches_the_complex_transfer_function() {
        let g = Gains {
            k1: 1.2,
            k2: 0.9,
            k3: 0.3,
        };
        for tau in [0.0, 0.3, 0.9] {
            for i in 1..200 {
                let w = i as f64 * 0.02;
                let direct = hdv_t(g, tau, w).norm().ln();
                let eq27 = hdv_log_abs(g, tau, w);
                assert!((direct - eq27).abs() < 1e-10, "{tau} {w}: {direct} {eq27}");
            }
        }
    }

    #[test]
    fn cav_magnitudes_match_complex_arithmetic() {
        let c = CavGains::new(0.4, 0.7, 0.5, 0.8);
        for i in 1..100 {
            let w = i as f64 * 0.05;
            let t = c.t(w);
            assert!((t.norm().ln() - c.log_abs(w)).abs() < 1e-12);
            assert!(((1.0 - t).norm().ln() - c.log_abs_one_minus(w)).abs() < 1e-12);
        }
    }

    #[test]
    fn heard_v_star_reduces_to_eq26_and_passes_the_leader_through_k2() {
        let c = CavGains::new(0.4, 0.7, 0.5, 0.8);
        let zero = Complex64::new(0.0, 0.0);
        for i in 1..100 {
            let w = i as f64 * 0.05;
            assert!((c.t_heard(w, zero) - c.t(w)).norm() < 1e-12);
            let (a, b, d) = c.mag2_parts(w);
            let (a2, b2, d2) = c.mag2_parts_heard(w, zero);
            assert!(
                (a - a2).abs() < 1e-9 * a && (b - b2).abs() < 1e-9 * b && (d - d2).abs() < 1e-9 * d
            );
            let f = Hearing::Leader {
                delay: 0.4,
                filter: 1.5,
            }
            .f(w)
            .unwrap();
            let t = c.t_heard(w, f);
            let (a3, b3, d3) = c.mag2_parts_heard(w, f);
            assert!((t.norm_sqr() - a3 / d3).abs() < 1e-12);
            assert!(((1.0 - t).norm_sqr() - b3 / d3).abs() < 1e-12);
        }
        // the gap-free CAV tracking a constant v* passes nothing; heard, it
        // passes its leader through a first-order lag, k2 / (s + k2)
        let free = CavGains::new(0.0, 0.5, 0.0, 0.0);
        let leader = Hearing::Leader {
            delay: 0.0,
            filter: 0.0,
        };
        for w in [0.05, 0.3, 1.0] {
            assert_eq!(free.t(w).norm(), 0.0);
            let want = 0.5 / (w * w + 0.25f64).sqrt();
            assert!((free.t_with(w, &leader).norm() - want).abs() < 1e-12);
        }
    }

    #[test]
    fn eq33_is_the_sup_norm_condition() {
        // second implementation: sample |T_A| on a fine grid
        let mut disagreements = 0;
        let mut n = 0;
        for a in 0..12 {
            for b in 0..12 {
                for c in 0..12 {
                    for l2 in [0.0, 0.5] {
                        let g = CavGains::new(a as f64 * 0.25, b as f64 * 0.2, c as f64 * 0.2, l2);
                        let lhs = g.condition();
                        if lhs.abs() < 1e-3 {
                            continue; // the boundary needs w -> 0 to decide
                        }
                        let peak = (1..4000)
                            .map(|i| g.t(i as f64 * 1e-3).norm())
                            .fold(0.0, f64::max);
                        n += 1;
                        if (lhs >= 0.0) != (peak <= 1.0 + 1e-12) {
                            disagreements += 1;
                        }
                    }
                }
            }
        }
        assert!(n > 2000);
        assert_eq!(disagreements, 0);
    }
}
