//! Critical frequencies of a delayed human (docs/model.md Eq. 28-30) and the
//! delay margin of its own (local) stability.

use super::tf::hdv_excess;
use crate::model::Gains;

/// Eq. 29 (no delay, `lambda2 = 0`): `w0 = sqrt(2 k1 - k2^2 - 2 k2 k3)`, or 0
/// when the radicand is not positive (string stable at every frequency).
pub fn w0_no_delay(g: Gains) -> f64 {
    let r = 2.0 * g.k1 - g.k2 * g.k2 - 2.0 * g.k2 * g.k3;
    if r > 0.0 {
        r.sqrt()
    } else {
        0.0
    }
}

/// Above this frequency `|T_i(jw)| < 1` for any delay: with `K = k2 + k3`,
/// `g(w) <= k3^2 + 2 k1 - (w - K)^2` (bounding `sin` and `cos` by 1).
pub fn excess_upper_bound(g: Gains) -> f64 {
    g.k2 + g.k3 + (g.k3 * g.k3 + 2.0 * g.k1.max(0.0)).sqrt()
}

/// The exact critical frequency with delay: the largest `w > 0` with
/// `|T_i(jw)| = 1`, or 0 when `|T_i| <= 1` at every `w > 0`.
///
/// `|T_i|^2 - 1` has the sign of [`hdv_excess`], which is negative above
/// [`excess_upper_bound`]. Scan down from that bound in steps small against
/// both the bound and the delay's period `2 pi / tau` until the sign turns,
/// then refine the bracket by bisection to machine precision.
pub fn w0_exact(g: Gains, tau: f64) -> f64 {
    let f = |w: f64| hdv_excess(g, tau, w);
    let top = excess_upper_bound(g);
    if !(top > 0.0 && top.is_finite()) {
        return 0.0;
    }
    let mut step = top / 4000.0;
    if tau > 0.0 {
        step = step.min(std::f64::consts::PI / (16.0 * tau));
    }
    let mut hi = top;
    let mut lo = top - step;
    while lo > 0.0 && f(lo) <= 0.0 {
        hi = lo;
        lo -= step;
    }
    if lo <= 0.0 {
        // the sign at 0+ decides: g(0) = 2 k1 - k2^2 - 2 k2 k3
        lo = 0.0;
        if f(0.0) <= 0.0 {
            return 0.0;
        }
    }
    // f(lo) > 0 >= f(hi)
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The delay margin of a human alone ([`Gains::delay_margin`]).
pub fn delay_margin(g: Gains) -> f64 {
    g.delay_margin()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stability::tf::{hdv_log_abs, hdv_t};

    fn g() -> Gains {
        Gains {
            k1: 1.19,
            k2: 1.0,
            k3: 0.2,
        }
    }

    #[test]
    fn exact_equals_eq29_without_delay() {
        for (k1, k2, k3) in [
            (1.19, 1.0, 0.2),
            (3.0, 1.5, 0.1),
            (0.5, 0.3, 0.3),
            (0.8, 1.0, 0.5),
        ] {
            let g = Gains { k1, k2, k3 };
            let a = w0_no_delay(g);
            let b = w0_exact(g, 0.0);
            assert!((a - b).abs() < 1e-9, "{k1} {k2} {k3}: {a} {b}");
        }
    }

    #[test]
    fn exact_is_the_last_unit_crossing() {
        for tau in [0.2, 0.5, 0.8] {
            let w0 = w0_exact(g(), tau);
            assert!(w0 > w0_no_delay(g()), "a delay widens the band");
            assert!(hdv_t(g(), tau, w0).norm().ln().abs() < 1e-9);
            // nothing above amplifies, checked on a fine independent grid
            let worst = (1..20_000)
                .map(|i| w0 + i as f64 * 5e-4)
                .map(|w| hdv_log_abs(g(), tau, w))
                .fold(f64::NEG_INFINITY, f64::max);
            assert!(worst < 0.0);
            assert!(hdv_log_abs(g(), tau, 0.999 * w0) > 0.0);
        }
    }

    #[test]
    fn delay_margin_is_where_the_response_blows_up() {
        let t = delay_margin(g());
        // at the margin the denominator of T_i has a root on the imaginary axis
        let kk = g().k2 + g().k3;
        let wc = ((kk * kk + (kk.powi(4) + 4.0 * g().k1 * g().k1).sqrt()) / 2.0).sqrt();
        assert!(hdv_t(g(), t, wc).norm() > 1e6);
        assert!(hdv_t(g(), 0.9 * t, wc).norm() < 1e3);
    }
}
