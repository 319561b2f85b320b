//! Four IDM laws at once on x86-64 with AVX2 (docs/architecture.md, "Four
//! laws at once"): every lane performs [`Idm::accel`]'s operations in its
//! order, so each lane's value is the scalar law's to the last bit (tested;
//! the vector square root and division are correctly rounded like the
//! scalar ones, and `maxpd` with the constant second gives `f64::max`'s
//! value, a NaN included). `None` where a lane's exponent is not 4 (the
//! scalar law's `powf`); the caller then runs the scalar laws.

use super::four::{Laws4, AVAILABLE};
use super::Idm;

/// Four vehicles' gaps (bumper to bumper), speeds and speed differences,
/// lane `k` vehicle `k`.
#[derive(Debug, Clone, Copy)]
pub struct Gaps4 {
    pub s: [f64; 4],
    pub v: [f64; 4],
    pub dv: [f64; 4],
}

/// [`Idm::accel`] of four vehicles, lane `k` with law `laws.lane(k)`.
#[inline(always)]
pub fn accel4<'a>(laws: impl Laws4<'a, Idm>, x: &Gaps4) -> Option<[f64; 4]> {
    if !AVAILABLE {
        return None;
    }
    // SAFETY: `avx` is compiled only with the features its instructions need
    unsafe { avx::accel4(laws, x) }
}

/// Without AVX2: never called ([`AVAILABLE`] is false).
#[cfg(not(lanes4))]
mod avx {
    use super::{Gaps4, Idm, Laws4};

    pub(super) unsafe fn accel4<'a>(_: impl Laws4<'a, Idm>, _: &Gaps4) -> Option<[f64; 4]> {
        None
    }
}

#[cfg(lanes4)]
mod avx {
    use super::super::four::avx::param;
    use super::{Gaps4, Idm, Laws4};
    use std::arch::x86_64::*;

    #[inline(always)]
    pub(super) unsafe fn accel4<'a>(laws: impl Laws4<'a, Idm>, x: &Gaps4) -> Option<[f64; 4]> {
        let four = _mm256_set1_pd(4.0);
        let delta = param(laws, |m| m.delta);
        if _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_EQ_OQ>(delta, four)) != 0b1111 {
            return None;
        }
        let (v, dv) = (
            _mm256_loadu_pd(x.v.as_ptr()),
            _mm256_loadu_pd(x.dv.as_ptr()),
        );
        let a = param(laws, |m| m.a);
        // s* = s0 + max(0, v T - v dv / (2 sqrt(a b)))
        let root = _mm256_sqrt_pd(_mm256_mul_pd(a, param(laws, |m| m.b)));
        let brake = _mm256_div_pd(
            _mm256_mul_pd(v, dv),
            _mm256_mul_pd(_mm256_set1_pd(2.0), root),
        );
        let dynamic = _mm256_sub_pd(_mm256_mul_pd(v, param(laws, |m| m.t)), brake);
        let zero = _mm256_setzero_pd();
        let s_star = _mm256_add_pd(param(laws, |m| m.s0), _mm256_max_pd(dynamic, zero));
        // (v / v0)^4 as two squares
        let r = _mm256_div_pd(v, param(laws, |m| m.v0));
        let r2 = _mm256_mul_pd(r, r);
        let free = _mm256_mul_pd(r2, r2);
        let s = _mm256_max_pd(_mm256_loadu_pd(x.s.as_ptr()), _mm256_set1_pd(1e-3));
        let q = _mm256_div_pd(s_star, s);
        let inner = _mm256_sub_pd(
            _mm256_sub_pd(_mm256_set1_pd(1.0), free),
            _mm256_mul_pd(q, q),
        );
        let mut out = [0.0; 4];
        _mm256_storeu_pd(out.as_mut_ptr(), _mm256_mul_pd(a, inner));
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn law(rng: &mut impl Rng) -> Idm {
        Idm {
            v0: rng.random_range(1.0..40.0),
            t: rng.random_range(0.3..3.0),
            a: rng.random_range(0.2..4.0),
            b: rng.random_range(0.5..6.0),
            s0: rng.random_range(0.0..5.0),
            // now and then another exponent: the group is the scalar laws'
            delta: if rng.random_ratio(1, 50) { 3.0 } else { 4.0 },
        }
    }

    #[test]
    fn each_lane_is_the_scalar_law() {
        if !AVAILABLE {
            return;
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let (mut checked, mut braking, mut declined) = (0, 0, 0);
        for _ in 0..200_000 {
            let laws: [Idm; 4] = std::array::from_fn(|_| law(&mut rng));
            let mut x = Gaps4 {
                s: [0.0; 4],
                v: [0.0; 4],
                dv: [0.0; 4],
            };
            for k in 0..4 {
                // gaps down to overlaps (the law's floor) and NaN now and then
                x.s[k] = rng.random_range(-3.0..150.0);
                x.v[k] = rng.random_range(0.0..45.0);
                x.dv[k] = rng.random_range(-15.0..15.0);
                if rng.random_ratio(1, 1000) {
                    x.s[k] = f64::NAN;
                }
            }
            let one = rng.random_ratio(1, 4);
            let got = if one {
                accel4(&laws[0], &x)
            } else {
                accel4([&laws[0], &laws[1], &laws[2], &laws[3]], &x)
            };
            let Some(got) = got else {
                assert!((0..4).any(|k| laws[if one { 0 } else { k }].delta != 4.0));
                declined += 1;
                continue;
            };
            for k in 0..4 {
                let m = laws[if one { 0 } else { k }];
                let want = m.accel(x.s[k], x.v[k], x.dv[k]);
                assert_eq!(got[k].to_bits(), want.to_bits(), "{m:?} {x:?} lane {k}");
                braking += usize::from(x.v[k] * x.dv[k] > x.v[k] * m.t * 2.0 * (m.a * m.b).sqrt());
                checked += 1;
            }
        }
        // both sides of s*'s max(0, ..) and groups the scalar laws take
        assert!(checked > 700_000 && braking > 1000 && declined > 1000);
    }
}
