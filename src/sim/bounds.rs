//! A vehicle's acceleration bounds, applied to its law's output: one vehicle
//! at a time, or four lanes at once as selects.

/// The braking a law without a finite output gets when its lower bound is
/// not finite either (m/s^2).
const NO_LAW: f64 = -9.0;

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
    } else if lo.is_finite() {
        lo
    } else {
        NO_LAW
    }
}

/// [`bound`] of four lanes, its cases taken in its order as selects rather
/// than branches (in vector lanes with AVX2): drivers who brake at their
/// bound in a quarter of the steps (drawn drivers under the safety rule in a
/// jam) mispredict the branches.
#[inline(always)]
pub(crate) fn bound4(a: [f64; 4], lo: [f64; 4], hi: [f64; 4]) -> [f64; 4] {
    if cfg!(lanes4) {
        // SAFETY: `avx` is compiled with the features its instructions need
        // wherever cfg `lanes4` is set
        return unsafe { avx::bound4(a, lo, hi) };
    }
    std::array::from_fn(|k| bound(a[k], lo[k], hi[k]))
}

/// [`bound4`] of four lanes that are mostly inside their bounds (one
/// driver's, whose law rarely leaves them): one mask for the four, and the
/// selects only when it fails.
#[inline(always)]
pub(crate) fn bound4_inside(a: [f64; 4], lo: [f64; 4], hi: [f64; 4]) -> [f64; 4] {
    if inside4(a, lo, hi) {
        a
    } else {
        bound4(a, lo, hi)
    }
}

/// Whether all four lanes are within their bounds, [`bound`]'s first case
/// (false for a NaN): one mask of the comparisons in vector lanes with AVX2,
/// where the lanes' flags packed into a byte took twelve instructions.
#[inline(always)]
pub(crate) fn inside4(a: [f64; 4], lo: [f64; 4], hi: [f64; 4]) -> bool {
    inside_lanes4(a, lo, hi) == 0b1111
}

/// The lanes within their bounds (bit `k` for lane `k`; [`inside4`]).
#[inline(always)]
pub(crate) fn inside_lanes4(a: [f64; 4], lo: [f64; 4], hi: [f64; 4]) -> u32 {
    if cfg!(lanes4) {
        // SAFETY: as in `bound4`
        return unsafe { avx::inside_lanes4(a, lo, hi) };
    }
    (0..4)
        .map(|k| u32::from(a[k] >= lo[k] && a[k] <= hi[k]) << k)
        .sum()
}

/// Without AVX2: never called (cfg `lanes4` is not set).
#[cfg(not(lanes4))]
mod avx {
    pub(super) unsafe fn inside_lanes4(_: [f64; 4], _: [f64; 4], _: [f64; 4]) -> u32 {
        unreachable!("the four-lane bound without AVX2")
    }

    pub(super) unsafe fn bound4(_: [f64; 4], _: [f64; 4], _: [f64; 4]) -> [f64; 4] {
        unreachable!("the four-lane bound without AVX2")
    }
}

#[cfg(lanes4)]
mod avx {
    use super::NO_LAW;
    use std::arch::x86_64::*;

    /// The mask of lanes with `lo <= a <= hi` (false for a NaN).
    #[inline(always)]
    unsafe fn inside(a: __m256d, lo: __m256d, hi: __m256d) -> __m256d {
        _mm256_and_pd(
            _mm256_cmp_pd::<_CMP_GE_OQ>(a, lo),
            _mm256_cmp_pd::<_CMP_LE_OQ>(a, hi),
        )
    }

    #[inline(always)]
    pub(super) unsafe fn inside_lanes4(a: [f64; 4], lo: [f64; 4], hi: [f64; 4]) -> u32 {
        let load = |x: &[f64; 4]| _mm256_loadu_pd(x.as_ptr());
        _mm256_movemask_pd(inside(load(&a), load(&lo), load(&hi))) as u32
    }

    #[inline(always)]
    pub(super) unsafe fn bound4(a: [f64; 4], lo: [f64; 4], hi: [f64; 4]) -> [f64; 4] {
        let load = |x: &[f64; 4]| _mm256_loadu_pd(x.as_ptr());
        let (a, lo, hi) = (load(&a), load(&lo), load(&hi));
        // each comparison false for a NaN, as `bound`'s
        let inside = inside(a, lo, hi);
        let below = _mm256_cmp_pd::<_CMP_LT_OQ>(a, lo);
        let above = _mm256_cmp_pd::<_CMP_GT_OQ>(a, hi);
        let abs = _mm256_andnot_pd(_mm256_set1_pd(-0.0), lo);
        let finite = _mm256_cmp_pd::<_CMP_LT_OQ>(abs, _mm256_set1_pd(f64::INFINITY));
        // the cases from the last to the first, each overriding the later
        let out = _mm256_blendv_pd(_mm256_set1_pd(NO_LAW), lo, finite);
        let out = _mm256_blendv_pd(out, hi, above);
        let out = _mm256_blendv_pd(out, lo, below);
        let out = _mm256_blendv_pd(out, a, inside);
        let mut r = [0.0; 4];
        _mm256_storeu_pd(r.as_mut_ptr(), out);
        r
    }
}
