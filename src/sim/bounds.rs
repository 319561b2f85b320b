//! A vehicle's acceleration bounds, applied to its law's output: one vehicle
//! at a time, or four lanes at once as selects.

/// Clamp to the vehicle's bounds; a non-finite law output (only possible from
/// a degenerate parameter set) becomes the strongest braking, never NaN.
#[inline(always)]
pub fn bound(a: f64, lo: f64, hi: f64) -> f64 {
    if a >= lo && a <= hi {
        a
    } else if a < lo {
        lo
    } else if a > hi {
        hi
    } else {
        no_law(lo)
    }
}

/// [`bound`]'s last case: the lower bound, or -9 m/s^2 if it is not finite.
#[inline(always)]
fn no_law(lo: f64) -> f64 {
    if lo.is_finite() {
        lo
    } else {
        -9.0
    }
}

/// [`bound`] of four lanes, its cases taken in its order as selects rather
/// than branches: drivers who brake at their bound in a quarter of the steps
/// (drawn drivers under the safety rule in a jam) mispredict the branches.
#[inline(always)]
pub(crate) fn bound4(a: [f64; 4], lo: [f64; 4], hi: [f64; 4]) -> [f64; 4] {
    std::array::from_fn(|k| {
        let (a, lo, hi) = (a[k], lo[k], hi[k]);
        let out = if a > hi { hi } else { no_law(lo) };
        let out = if a < lo { lo } else { out };
        if a >= lo && a <= hi {
            a
        } else {
            out
        }
    })
}
