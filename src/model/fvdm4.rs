//! Four FVDM laws at once on x86-64 with AVX2 and FMA (docs/architecture.md,
//! "Four laws at once"): every lane performs [`Fvdm::accel_with`]'s
//! operations, its `tanh` and [`super::exp::exp`]'s, in the same order and
//! rounding, so each lane's value is the scalar law's to the last bit
//! (tested). `None` when a lane's exponential leaves glibc's fast path
//! (`2^-54 <= |x| < 512`); the caller then runs the scalar laws.

use super::four::{Laws4, AVAILABLE};
use super::Fvdm;

/// The delayed inputs and parameters of four vehicles, lane `k` vehicle `k`.
#[derive(Debug, Clone, Copy)]
pub struct Lanes4 {
    pub h: [f64; 4],
    pub v: [f64; 4],
    pub dv: [f64; 4],
    /// Each law's `tanh(m (bc - bf))` ([`Fvdm::offset`]).
    pub offset: [f64; 4],
}

/// Four vehicles' delayed inputs as the delay line stores them: each
/// vehicle's `[h, v, dv]` in the newer step `a` and, with the older step's
/// weight `w > 0`, `a + w (b - a)` (the delay line's interpolation).
#[derive(Debug, Clone, Copy)]
pub struct Rows4<'a> {
    pub a: &'a [[f64; 3]; 4],
    pub b: Option<(&'a [[f64; 3]; 4], f64)>,
    pub offset: &'a [f64; 4],
}

/// Four vehicles' delayed inputs, each from its own delay line (drivers of
/// different delays): lane `k` is `a[k] + w[k] (b[k] - a[k])`, or exactly
/// `a[k]` where `w[k] = 0`, as the delay line interpolates.
#[derive(Debug, Clone, Copy)]
pub struct Each4<'a> {
    pub a: [&'a [f64; 3]; 4],
    pub b: [&'a [f64; 3]; 4],
    pub w: [f64; 4],
    pub offset: &'a [f64; 4],
}

/// [`Fvdm::accel_with`] of four vehicles, lane `k` with law `laws.lane(k)`.
#[inline(always)]
pub fn accel4<'a>(laws: impl Laws4<'a, Fvdm>, x: &Lanes4) -> Option<[f64; 4]> {
    // SAFETY: `avx` is compiled only with the features its instructions need
    four_lanes(|| unsafe { avx::accel4(laws, x) })
}

/// [`accel4`] from the delay line's rows.
#[inline(always)]
pub fn accel4_rows<'a>(laws: impl Laws4<'a, Fvdm>, x: Rows4<'_>) -> Option<[f64; 4]> {
    // SAFETY: as in `accel4`
    four_lanes(|| unsafe { avx::accel4_rows(laws, x) })
}

/// [`accel4`] from four delay lines of their own.
#[inline(always)]
pub fn accel4_each<'a>(laws: impl Laws4<'a, Fvdm>, x: Each4<'_>) -> Option<[f64; 4]> {
    // SAFETY: as in `accel4`
    four_lanes(|| unsafe { avx::accel4_each(laws, x) })
}

/// `f()` where the build has the four-lane law, `None` elsewhere.
#[inline(always)]
fn four_lanes(f: impl FnOnce() -> Option<[f64; 4]>) -> Option<[f64; 4]> {
    if AVAILABLE {
        f()
    } else {
        None
    }
}

/// Without AVX2 and FMA: never called ([`AVAILABLE`] is false).
#[cfg(not(lanes4))]
mod avx {
    use super::{Fvdm, Lanes4, Laws4, Rows4};

    pub(super) unsafe fn accel4<'a>(_: impl Laws4<'a, Fvdm>, _: &Lanes4) -> Option<[f64; 4]> {
        None
    }

    pub(super) unsafe fn accel4_rows<'a>(
        _: impl Laws4<'a, Fvdm>,
        _: Rows4<'_>,
    ) -> Option<[f64; 4]> {
        None
    }

    pub(super) unsafe fn accel4_each<'a>(
        _: impl Laws4<'a, Fvdm>,
        _: super::Each4<'_>,
    ) -> Option<[f64; 4]> {
        None
    }
}

#[cfg(lanes4)]
mod avx {
    use super::super::exp::{
        C2, C3, C4, C5, FAST_FROM, FAST_TO, INV_LN2_N, NEG_LN2_HI_N, NEG_LN2_LO_N, SHIFT, TAB,
    };
    use super::super::four::avx::{pairs, param};
    use super::{Fvdm, Lanes4, Laws4};
    use std::arch::x86_64::*;

    #[inline(always)]
    unsafe fn load(a: &[f64; 4]) -> __m256d {
        _mm256_loadu_pd(a.as_ptr())
    }

    /// `exp` of four lanes, all on the fast path: the operations of
    /// `exp::reduced`, lane by lane.
    #[inline(always)]
    unsafe fn exp4(x: __m256d) -> __m256d {
        let z = _mm256_fmadd_pd(x, _mm256_set1_pd(INV_LN2_N), _mm256_set1_pd(SHIFT));
        let ki = _mm256_castpd_si256(z);
        let kd = _mm256_sub_pd(z, _mm256_set1_pd(SHIFT));
        let r = _mm256_fmadd_pd(kd, _mm256_set1_pd(NEG_LN2_HI_N), x);
        let r = _mm256_fmadd_pd(kd, _mm256_set1_pd(NEG_LN2_LO_N), r);
        // 2 (k mod 128): the tail's index; the scale's bits follow it
        let idx = _mm256_slli_epi64::<1>(_mm256_and_si256(ki, _mm256_set1_epi64x(127)));
        let mut at = [0u64; 4];
        _mm256_storeu_si256(at.as_mut_ptr() as *mut __m256i, idx);
        // idx <= 254: each pair within TAB's 256 entries
        let tab = TAB.as_ptr() as *const f64;
        let (tail, sbits) = pairs(at.map(|i| tab.add(i as usize)));
        let sbits = _mm256_castpd_si256(sbits);
        let scale = _mm256_castsi256_pd(_mm256_add_epi64(sbits, _mm256_slli_epi64::<45>(ki)));
        let r2 = _mm256_mul_pd(r, r);
        let p1 = _mm256_fmadd_pd(r, _mm256_set1_pd(C3), _mm256_set1_pd(C2));
        let p = _mm256_fmadd_pd(p1, r2, _mm256_add_pd(r, tail));
        let p2 = _mm256_fmadd_pd(r, _mm256_set1_pd(C5), _mm256_set1_pd(C4));
        let tmp = _mm256_fmadd_pd(_mm256_mul_pd(r2, r2), p2, p);
        _mm256_fmadd_pd(scale, tmp, scale)
    }

    /// Four `[h, v, dv]` rows as three lanes of `h`, `v` and `dv`.
    #[inline(always)]
    unsafe fn columns(rows: &[[f64; 3]; 4]) -> [__m256d; 3] {
        let p = rows.as_ptr() as *const f64;
        // [h0 v0 dv0 h1], [v1 dv1 h2 v2], [dv2 h3 v3 dv3]
        let (l0, l1, l2) = (
            _mm256_loadu_pd(p),
            _mm256_loadu_pd(p.add(4)),
            _mm256_loadu_pd(p.add(8)),
        );
        let h = _mm256_blend_pd::<0b0010>(_mm256_blend_pd::<0b0100>(l0, l1), l2);
        let v = _mm256_blend_pd::<0b0100>(_mm256_blend_pd::<0b1001>(l0, l1), l2);
        let dv = _mm256_blend_pd::<0b1001>(_mm256_blend_pd::<0b0010>(l0, l1), l2);
        // [h0 h3 h2 h1], [v1 v0 v3 v2], [dv2 dv1 dv0 dv3] in vehicle order
        [
            _mm256_permute4x64_pd::<0x6C>(h),
            _mm256_permute4x64_pd::<0xB1>(v),
            _mm256_permute4x64_pd::<0xC6>(dv),
        ]
    }

    #[inline(always)]
    pub(super) unsafe fn accel4_rows<'a>(
        laws: impl Laws4<'a, Fvdm>,
        x: super::Rows4<'_>,
    ) -> Option<[f64; 4]> {
        let [mut h, mut v, mut dv] = columns(x.a);
        if let Some((b, w)) = x.b {
            let [hb, vb, dvb] = columns(b);
            let w = _mm256_set1_pd(w);
            let lerp = |a, b| _mm256_add_pd(a, _mm256_mul_pd(w, _mm256_sub_pd(b, a)));
            (h, v, dv) = (lerp(h, hb), lerp(v, vb), lerp(dv, dvb));
        }
        law(laws, h, v, dv, load(x.offset))
    }

    /// Four rows of four vehicles, one each, as lanes of `h`, `v`, `dv`.
    #[inline(always)]
    unsafe fn gather(r: [&[f64; 3]; 4]) -> [__m256d; 3] {
        let hv = |k: usize| _mm_loadu_pd(r[k].as_ptr());
        let dv = |k: usize| _mm_load_sd(r[k].as_ptr().add(2));
        let pair = |a, b| _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(a), b);
        // [h0 v0 h2 v2] and [h1 v1 h3 v3]; [dv0 _ dv2 _] and [dv1 _ dv3 _]
        let (hv02, hv13) = (pair(hv(0), hv(2)), pair(hv(1), hv(3)));
        let (d02, d13) = (pair(dv(0), dv(2)), pair(dv(1), dv(3)));
        [
            _mm256_unpacklo_pd(hv02, hv13),
            _mm256_unpackhi_pd(hv02, hv13),
            _mm256_unpacklo_pd(d02, d13),
        ]
    }

    #[inline(always)]
    pub(super) unsafe fn accel4_each<'a>(
        laws: impl Laws4<'a, Fvdm>,
        x: super::Each4<'_>,
    ) -> Option<[f64; 4]> {
        let [ha, va, dva] = gather(x.a);
        let [hb, vb, dvb] = gather(x.b);
        let w = load(&x.w);
        // a lane of weight 0 is its newer row itself (an infinite input
        // stays infinite)
        let exact = _mm256_cmp_pd::<_CMP_EQ_OQ>(w, _mm256_setzero_pd());
        let lerp = |a, b| {
            let l = _mm256_add_pd(a, _mm256_mul_pd(w, _mm256_sub_pd(b, a)));
            _mm256_blendv_pd(l, a, exact)
        };
        law(
            laws,
            lerp(ha, hb),
            lerp(va, vb),
            lerp(dva, dvb),
            load(x.offset),
        )
    }

    #[inline(always)]
    pub(super) unsafe fn accel4<'a>(laws: impl Laws4<'a, Fvdm>, x: &Lanes4) -> Option<[f64; 4]> {
        law(laws, load(&x.h), load(&x.v), load(&x.dv), load(&x.offset))
    }

    /// `alpha`, `beta`, `v0` and `m` of four drivers' laws, lane `k` from
    /// `laws.lane(k)`: one 32-byte load each (`Fvdm` is `repr(C)`, those
    /// four fields first), transposed, rather than sixteen loads and twelve
    /// inserts.
    #[inline(always)]
    unsafe fn head<'a>(laws: impl Laws4<'a, Fvdm>) -> [__m256d; 4] {
        let row = |k: usize| _mm256_loadu_pd(laws.lane(k) as *const Fvdm as *const f64);
        // row k: [alpha, beta, v0, m] of lane k
        let (r0, r1, r2, r3) = (row(0), row(1), row(2), row(3));
        let (lo01, hi01) = (_mm256_unpacklo_pd(r0, r1), _mm256_unpackhi_pd(r0, r1));
        let (lo23, hi23) = (_mm256_unpacklo_pd(r2, r3), _mm256_unpackhi_pd(r2, r3));
        [
            _mm256_permute2f128_pd::<0x20>(lo01, lo23),
            _mm256_permute2f128_pd::<0x20>(hi01, hi23),
            _mm256_permute2f128_pd::<0x31>(lo01, lo23),
            _mm256_permute2f128_pd::<0x31>(hi01, hi23),
        ]
    }

    #[inline(always)]
    unsafe fn law<'a>(
        laws: impl Laws4<'a, Fvdm>,
        h: __m256d,
        v: __m256d,
        dv: __m256d,
        offset: __m256d,
    ) -> Option<[f64; 4]> {
        // four drivers' first four parameters transposed at once; one
        // driver's broadcast where they are used (hoisted, the broadcasts
        // made the bench ring's law 5 % slower)
        let four = laws.one().is_none().then(|| head(laws));
        let p = |k: usize, get: fn(&Fvdm) -> f64| match four {
            Some(rows) => rows[k],
            None => param(laws, get),
        };
        let arg = _mm256_mul_pd(p(3, |f| f.m), _mm256_sub_pd(h, param(laws, |f| f.bf)));
        // fast_tanh: e = exp(-2 |x|), ((1 - e) / (1 + e)) with x's sign
        let sign = _mm256_set1_pd(-0.0);
        let ax = _mm256_andnot_pd(sign, arg);
        let y = _mm256_mul_pd(_mm256_set1_pd(-2.0), ax);
        // glibc's fast path (false for NaN)
        let ay = _mm256_andnot_pd(sign, y);
        let fast = _mm256_and_pd(
            _mm256_cmp_pd::<_CMP_GE_OQ>(ay, _mm256_set1_pd(FAST_FROM)),
            _mm256_cmp_pd::<_CMP_LT_OQ>(ay, _mm256_set1_pd(FAST_TO)),
        );
        if _mm256_movemask_pd(fast) != 0b1111 {
            return None;
        }
        let e = exp4(y);
        let one = _mm256_set1_pd(1.0);
        let t = _mm256_div_pd(_mm256_sub_pd(one, e), _mm256_add_pd(one, e));
        let t = _mm256_or_pd(_mm256_andnot_pd(sign, t), _mm256_and_pd(sign, arg));
        // ov = v0 (tanh - offset); alpha (ov - v) + beta dv
        let ov = _mm256_mul_pd(p(2, |f| f.v0), _mm256_sub_pd(t, offset));
        let acc = _mm256_add_pd(
            _mm256_mul_pd(p(0, |f| f.alpha), _mm256_sub_pd(ov, v)),
            _mm256_mul_pd(p(1, |f| f.beta), dv),
        );
        let mut out = [0.0; 4];
        _mm256_storeu_pd(out.as_mut_ptr(), acc);
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::super::exp;
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn each_lane_is_the_scalar_law() {
        if !AVAILABLE {
            return;
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut lanes_run = 0;
        for _ in 0..200_000 {
            let laws: Vec<Fvdm> = (0..4)
                .map(|_| Fvdm {
                    alpha: rng.random_range(0.05..10.0),
                    beta: rng.random_range(0.0..10.0),
                    v0: rng.random_range(1.0..30.0),
                    m: rng.random_range(0.01..1.0),
                    bf: rng.random_range(0.0..40.0),
                    bc: rng.random_range(0.0..20.0),
                })
                .collect();
            let mut x = Lanes4 {
                h: [0.0; 4],
                v: [0.0; 4],
                dv: [0.0; 4],
                offset: [0.0; 4],
            };
            for (k, law) in laws.iter().enumerate() {
                x.h[k] = rng.random_range(-5.0..200.0);
                x.v[k] = rng.random_range(0.0..35.0);
                x.dv[k] = rng.random_range(-15.0..15.0);
                x.offset[k] = law.offset();
            }
            if rng.random_range(0..50) == 0 {
                // a lane exactly at the inflection: tanh(0), off the fast path
                x.h[1] = laws[1].bf;
            }
            let refs = [&laws[0], &laws[1], &laws[2], &laws[3]];
            let want: Vec<f64> = (0..4)
                .map(|k| laws[k].accel_with(x.h[k], x.v[k], x.dv[k], x.offset[k]))
                .collect();
            match accel4(refs, &x) {
                Some(got) => {
                    lanes_run += 1;
                    for k in 0..4 {
                        assert_eq!(got[k].to_bits(), want[k].to_bits(), "lane {k}: {x:?}");
                    }
                }
                None => assert!((0..4).any(|k| {
                    let y = -2.0 * (laws[k].m * (x.h[k] - laws[k].bf)).abs();
                    !(exp::FAST_FROM..exp::FAST_TO).contains(&y.abs())
                })),
            }
            // one driver's law broadcast to every lane (a run of one driver)
            let one = Lanes4 {
                offset: [laws[0].offset(); 4],
                ..x
            };
            if let Some(got) = accel4(&laws[0], &one) {
                for (k, got) in got.iter().enumerate() {
                    let want = laws[0].accel_with(one.h[k], one.v[k], one.dv[k], one.offset[k]);
                    assert_eq!(got.to_bits(), want.to_bits(), "one law, lane {k}");
                }
            }
        }
        assert!(lanes_run > 190_000, "{lanes_run} groups on the fast path");
    }

    /// A delay line's stored `[h, v, dv]` of the bench ring's kind.
    fn stored_row(rng: &mut impl Rng) -> [f64; 3] {
        [
            rng.random_range(3.0..60.0),
            rng.random_range(0.0..20.0),
            rng.random_range(-8.0..8.0),
        ]
    }

    #[test]
    fn rows_are_read_and_interpolated_as_the_delay_line_does() {
        if !AVAILABLE {
            return;
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let law = super::super::fvdm::TEST_LAW;
        let offset = [law.offset(); 4];
        for _ in 0..100_000 {
            let mut row = || stored_row(&mut rng);
            let a = [row(), row(), row(), row()];
            let b = [row(), row(), row(), row()];
            let w = if rng.random::<bool>() {
                0.5
            } else {
                rng.random_range(0.0..1.0)
            };
            for (b, one) in [(None, false), (Some((&b, w)), false), (Some((&b, w)), true)] {
                let rows = Rows4 {
                    a: &a,
                    b,
                    offset: &offset,
                };
                // the law gathered from four references, or broadcast
                let got = if one {
                    accel4_rows(&law, rows)
                } else {
                    accel4_rows([&law; 4], rows)
                };
                let Some(got) = got else {
                    continue;
                };
                for k in 0..4 {
                    // Lines::delayed's interpolation, then the scalar law
                    let x: Vec<f64> = (0..3)
                        .map(|c| match b {
                            Some((b, w)) => a[k][c] + w * (b[k][c] - a[k][c]),
                            None => a[k][c],
                        })
                        .collect();
                    let want = law.accel_with(x[0], x[1], x[2], offset[k]);
                    assert_eq!(got[k].to_bits(), want.to_bits(), "lane {k}");
                }
            }
        }
    }

    #[test]
    fn rows_of_four_delays_are_interpolated_as_each_line_does() {
        if !AVAILABLE {
            return;
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let law = super::super::fvdm::TEST_LAW;
        let offset = [law.offset(); 4];
        let mut run = 0;
        for n in 0..100_000 {
            let mut row = || stored_row(&mut rng);
            let (mut a, b) = ([row(), row(), row(), row()], [row(), row(), row(), row()]);
            let w: [f64; 4] = std::array::from_fn(|_| match rng.random_range(0..3) {
                0 => 0.0,
                _ => rng.random_range(0.0..1.0),
            });
            if n % 7 == 0 && w[2] == 0.0 {
                // an infinite input read without weight stays infinite
                // (interpolated, it would be NaN)
                a[2][1] = f64::INFINITY;
            }
            let x = Each4 {
                a: std::array::from_fn(|k| &a[k]),
                b: std::array::from_fn(|k| &b[k]),
                w,
                offset: &offset,
            };
            let Some(got) = accel4_each([&law; 4], x) else {
                continue;
            };
            run += 1;
            for k in 0..4 {
                // Lines::delayed's interpolation, then the scalar law
                let c = |c: usize| match w[k] {
                    0.0 => a[k][c],
                    w => a[k][c] + w * (b[k][c] - a[k][c]),
                };
                let want = law.accel_with(c(0), c(1), c(2), offset[k]);
                assert_eq!(got[k].to_bits(), want.to_bits(), "lane {k}");
            }
        }
        assert!(run > 90_000, "{run} groups on the fast path");
    }
}
