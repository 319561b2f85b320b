//! The safety rule's cap of four vehicles at once, on x86-64 with AVX2 and
//! FMA (docs/architecture.md, "Four laws at once"): every lane performs
//! [`SafeSpeed::cap`]'s operations in the same order and rounding (the square
//! root and the divisions are correctly rounded in both), so each lane is the
//! scalar cap to the last bit (tested). Elsewhere, the scalar cap lane by lane.

use super::SafeSpeed;

/// Four vehicles' raw laws `a` and present gaps `s`, speeds `v` and leader
/// speeds `vl`, lane `k` vehicle `k`.
#[derive(Debug, Clone, Copy)]
pub struct Cap4 {
    pub a: [f64; 4],
    pub s: [f64; 4],
    pub v: [f64; 4],
    pub vl: [f64; 4],
}

/// The rules of four lanes: four drivers' own (`&[SafeSpeed; 4]`,
/// transposed) or one driver's in every lane (`&SafeSpeed`, broadcast: a
/// run of one kind of driver).
pub trait Rules4<'a>: Copy {
    /// The rule of every lane, if the lanes share one.
    fn one(self) -> Option<&'a SafeSpeed>;
    /// The four lanes' rules, if each has its own.
    fn four(self) -> Option<&'a [SafeSpeed; 4]>;

    /// Lane `k`'s rule.
    #[inline(always)]
    fn lane(self, k: usize) -> &'a SafeSpeed {
        match (self.one(), self.four()) {
            (Some(r), _) => r,
            (None, Some(four)) => &four[k],
            (None, None) => unreachable!("a rule in every lane"),
        }
    }
}

impl<'a> Rules4<'a> for &'a [SafeSpeed; 4] {
    #[inline(always)]
    fn one(self) -> Option<&'a SafeSpeed> {
        None
    }
    #[inline(always)]
    fn four(self) -> Option<&'a [SafeSpeed; 4]> {
        Some(self)
    }
}

impl<'a> Rules4<'a> for &'a SafeSpeed {
    #[inline(always)]
    fn one(self) -> Option<&'a SafeSpeed> {
        Some(self)
    }
    #[inline(always)]
    fn four(self) -> Option<&'a [SafeSpeed; 4]> {
        None
    }
}

/// [`SafeSpeed::cap`] of four vehicles, lane `k` with rule `rules.lane(k)`.
#[inline(always)]
pub fn cap4<'a>(rules: impl Rules4<'a>, x: &Cap4, dt: f64) -> [f64; 4] {
    cap4_unless(rules, x, (dt, None), |allowed| allowed == 0b1111).unwrap_or(x.a)
}

/// [`cap4`], or `None` where `stands(allowed)` says the four laws stand as
/// they are, given the lanes whose law the rule allows (bit `k` for lane
/// `k`): no root is taken then. A caller that also bounds the laws can
/// thus skip a group the rule allows inside its bounds in one test.
/// `inv_b`, for one rule in every lane, is `1.0 / b` of that rule: the
/// division by `b` is then a product with a correction (`div_by`), which
/// gives the quotient's bits and spares the divider, which the cap pass
/// waits on (docs/architecture.md, "The cap pass").
#[inline(always)]
pub fn cap4_unless<'a>(
    rules: impl Rules4<'a>,
    x: &Cap4,
    (dt, inv_b): (f64, Option<f64>),
    stands: impl FnOnce(u32) -> bool,
) -> Option<[f64; 4]> {
    if cfg!(lanes4) {
        // SAFETY: `avx` is compiled with the features its instructions need
        // wherever cfg `lanes4` is set
        return unsafe { avx::cap4_unless(rules, x, (dt, inv_b), stands) };
    }
    let allows = |k: usize| {
        rules
            .lane(k)
            .allows(x.v[k] + x.a[k] * dt, x.s[k], x.v[k], x.vl[k])
    };
    if stands((0..4).map(|k| u32::from(allows(k)) << k).sum()) {
        return None;
    }
    Some(std::array::from_fn(|k| {
        rules.lane(k).cap(x.a[k], x.s[k], x.v[k], x.vl[k], dt)
    }))
}

/// Without AVX2 and FMA: never called (cfg `lanes4` is not set).
#[cfg(not(lanes4))]
mod avx {
    use super::{Cap4, Rules4};

    pub(super) unsafe fn cap4_unless<'a>(
        _: impl Rules4<'a>,
        _: &Cap4,
        _: (f64, Option<f64>),
        _: impl FnOnce(u32) -> bool,
    ) -> Option<[f64; 4]> {
        unreachable!("the four-lane cap without AVX2")
    }
}

#[cfg(lanes4)]
mod avx {
    use super::{Cap4, Rules4, SafeSpeed};
    use std::arch::x86_64::*;

    /// The four rules' constants, lane `k` from `rules.lane(k)`: `[s0, k0,
    /// k1, k2, k3, b]` (the field order of `SafeSpeed`, `repr(C)`), one
    /// rule's broadcast, or four read as eight loads and a transposition
    /// rather than 24 scalar loads.
    #[inline(always)]
    unsafe fn columns<'a>(rules: impl Rules4<'a>) -> [__m256d; 6] {
        const _: () = assert!(std::mem::size_of::<SafeSpeed>() == 48);
        let rules = match (rules.one(), rules.four()) {
            (Some(r), _) => {
                // each constant broadcast from the rule itself: built as an
                // array, the six went through a copy on the stack whose
                // wide reloads spanned two stores and waited for both
                // (a sixth of the bench ring's time with the rule)
                let k = &r.k;
                return [&r.min_gap, &k[0], &k[1], &k[2], &k[3], &r.b]
                    .map(|c| _mm256_broadcast_sd(c));
            }
            (None, Some(four)) => four,
            (None, None) => unreachable!("a rule in every lane"),
        };
        let p = rules.as_ptr() as *const f64;
        // rows [s0 k0 k1 k2] of each rule, transposed
        let (r0, r1, r2, r3) = (
            _mm256_loadu_pd(p),
            _mm256_loadu_pd(p.add(6)),
            _mm256_loadu_pd(p.add(12)),
            _mm256_loadu_pd(p.add(18)),
        );
        let (t0, t1) = (_mm256_unpacklo_pd(r0, r1), _mm256_unpackhi_pd(r0, r1));
        let (t2, t3) = (_mm256_unpacklo_pd(r2, r3), _mm256_unpackhi_pd(r2, r3));
        let s0 = _mm256_permute2f128_pd::<0x20>(t0, t2);
        let k0 = _mm256_permute2f128_pd::<0x20>(t1, t3);
        let k1 = _mm256_permute2f128_pd::<0x31>(t0, t2);
        let k2 = _mm256_permute2f128_pd::<0x31>(t1, t3);
        // [k3 b] of rules 0 and 2, and of 1 and 3
        let a = _mm256_insertf128_pd::<1>(
            _mm256_castpd128_pd256(_mm_loadu_pd(p.add(4))),
            _mm_loadu_pd(p.add(16)),
        );
        let b = _mm256_insertf128_pd::<1>(
            _mm256_castpd128_pd256(_mm_loadu_pd(p.add(10))),
            _mm_loadu_pd(p.add(22)),
        );
        let k3 = _mm256_unpacklo_pd(a, b);
        let bd = _mm256_unpackhi_pd(a, b);
        [s0, k0, k1, k2, k3, bd]
    }

    /// `x / b` from `y = 1.0 / b`: the product `q = x y`, its remainder `x
    /// - q b` (exact, by a fused multiply-add) and `q` corrected by the
    /// remainder times `y` (Markstein's division; equal to the correctly
    /// rounded quotient in every case tested, `div_by_is_the_quotient`).
    /// An infinite or NaN `x` makes the remainder NaN: there `q` itself,
    /// which is the quotient (`b` is finite and positive).
    #[inline(always)]
    unsafe fn div_by(x: __m256d, b: __m256d, y: __m256d) -> __m256d {
        let q = _mm256_mul_pd(x, y);
        let rest = _mm256_fnmadd_pd(q, b, x);
        let fixed = _mm256_fmadd_pd(rest, y, q);
        _mm256_blendv_pd(fixed, q, _mm256_cmp_pd::<_CMP_UNORD_Q>(rest, rest))
    }

    #[cfg(test)]
    pub(super) fn div_by4(x: [f64; 4], b: f64, y: f64) -> [f64; 4] {
        let mut out = [0.0; 4];
        // SAFETY: built with AVX2 and FMA (cfg `lanes4`)
        unsafe {
            let q = div_by(
                _mm256_loadu_pd(x.as_ptr()),
                _mm256_set1_pd(b),
                _mm256_set1_pd(y),
            );
            _mm256_storeu_pd(out.as_mut_ptr(), q);
        }
        out
    }

    #[inline(always)]
    pub(super) unsafe fn cap4_unless<'a>(
        rules: impl Rules4<'a>,
        x: &Cap4,
        (dt, inv_b): (f64, Option<f64>),
        stands: impl FnOnce(u32) -> bool,
    ) -> Option<[f64; 4]> {
        let load = |a: &[f64; 4]| _mm256_loadu_pd(a.as_ptr());
        let (a, s, v, vl) = (load(&x.a), load(&x.s), load(&x.v), load(&x.vl));
        let dt = _mm256_set1_pd(dt);
        let [s0, k0, k1, k2, k3, b] = columns(rules);
        // room: s - s0 + vl vl k1 - v k3, left to right
        let r = _mm256_sub_pd(
            _mm256_add_pd(
                _mm256_sub_pd(s, s0),
                _mm256_mul_pd(_mm256_mul_pd(vl, vl), k1),
            ),
            _mm256_mul_pd(v, k3),
        );
        let u = _mm256_add_pd(v, _mm256_mul_pd(a, dt));
        // allows: u (k2 + u k0) <= r (false for NaN, as `<=` is)
        let allows = _mm256_cmp_pd::<_CMP_LE_OQ>(
            _mm256_mul_pd(u, _mm256_add_pd(k2, _mm256_mul_pd(u, k0))),
            r,
        );
        // in uniform flow the rule allows every lane: no root to take
        if stands(_mm256_movemask_pd(allows) as u32) {
            return None;
        }
        // speed: b (sqrt(k2 k2 + 2 r / b) - k2), 0 where r <= 0
        let twice = _mm256_mul_pd(_mm256_set1_pd(2.0), r);
        let per_b = match inv_b {
            Some(y) => div_by(twice, b, _mm256_set1_pd(y)),
            None => _mm256_div_pd(twice, b),
        };
        let root = _mm256_sqrt_pd(_mm256_add_pd(_mm256_mul_pd(k2, k2), per_b));
        let speed = _mm256_mul_pd(b, _mm256_sub_pd(root, k2));
        let stop = _mm256_cmp_pd::<_CMP_LE_OQ>(r, _mm256_setzero_pd());
        let speed = _mm256_blendv_pd(speed, _mm256_setzero_pd(), stop);
        let to = _mm256_div_pd(_mm256_sub_pd(speed, v), dt);
        // a.min(to) as x86-64 computes f64::min: `to < a ? to : a`, and
        // `to` where `a` is NaN
        let min = _mm256_blendv_pd(
            _mm256_min_pd(to, a),
            to,
            _mm256_cmp_pd::<_CMP_UNORD_Q>(a, a),
        );
        let capped = _mm256_blendv_pd(min, a, allows);
        let mut out = [0.0; 4];
        _mm256_storeu_pd(out.as_mut_ptr(), capped);
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn each_lane_is_the_scalar_cap() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut binding = 0;
        for n in 0..400_000 {
            let rules: Vec<SafeSpeed> = (0..4)
                .map(|_| {
                    SafeSpeed::new(
                        rng.random_range(1.0..9.0),
                        rng.random_range(1.0..9.0),
                        rng.random_range(0.0..3.0),
                        rng.random_range(0.0..2.0),
                        0.1,
                    )
                })
                .collect();
            let mut lane = || -> [f64; 4] {
                let v = rng.random_range(0.0..30.0);
                [
                    rng.random_range(-9.0..4.0),
                    rng.random_range(-2.0..60.0),
                    v,
                    (v + rng.random_range(-10.0..10.0)).max(0.0),
                ]
            };
            let l = [lane(), lane(), lane(), lane()];
            let mut x = Cap4 {
                a: l.map(|l| l[0]),
                s: l.map(|l| l[1]),
                v: l.map(|l| l[2]),
                vl: l.map(|l| l[3]),
            };
            if n % 97 == 0 {
                // a degenerate law's NaN, and a rule that is off
                x.a[2] = f64::NAN;
            }
            let mut refs = [rules[0], rules[1], rules[2], rules[3]];
            if n % 5 == 0 {
                refs[3] = SafeSpeed::none();
            }
            let got = cap4(&refs, &x, 0.1);
            // the first rule broadcast to every lane (a run of one driver),
            // its division by `b` as a corrected product
            let inv_b = Some(1.0 / refs[0].decel());
            let one = cap4_unless(&refs[0], &x, (0.1, inv_b), |m| m == 0b1111).unwrap_or(x.a);
            for k in 0..4 {
                let want = refs[k].cap(x.a[k], x.s[k], x.v[k], x.vl[k], 0.1);
                assert_eq!(got[k].to_bits(), want.to_bits(), "lane {k}: {x:?}");
                binding += usize::from(want != x.a[k]);
                let want = refs[0].cap(x.a[k], x.s[k], x.v[k], x.vl[k], 0.1);
                assert_eq!(
                    one[k].to_bits(),
                    want.to_bits(),
                    "one rule, lane {k}: {x:?}"
                );
            }
        }
        // both branches of the rule were tried
        assert!(binding > 100_000, "{binding} lanes capped");
    }

    /// `groups` groups of four random quotients by `avx::div_by` against
    /// the division: random significands and signs over a wide range of
    /// exponents, a fifth with a run of ones at the significand's end, by
    /// random divisors and the shipped rules' decelerations.
    #[cfg(lanes4)]
    fn quotients_match(groups: usize, seed: u64) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let shipped = [
            6.0,
            4.5,
            9.0,
            3.0,
            7.5,
            SafeSpeed::new(6.0, 6.0, 1.0, 0.25, 0.1).decel(),
        ];
        let mut any = |e: std::ops::Range<i64>, ones: bool| -> f64 {
            let m = rng.random::<u64>() & 0x000F_FFFF_FFFF_FFFF;
            let m = if ones { m | 0x000F_FFFF_FFFF_F000 } else { m };
            let e = (1023 + rng.random_range(e)) as u64;
            f64::from_bits(m | e << 52)
        };
        for n in 0..groups {
            let b = if n % 2 == 0 {
                shipped[n / 2 % shipped.len()]
            } else {
                any(-4..5, n % 3 == 0)
            };
            let x: [f64; 4] = std::array::from_fn(|k| {
                let x = any(-40..41, (n + k) % 5 == 0);
                if k % 2 == 0 {
                    x
                } else {
                    -x
                }
            });
            let got = avx::div_by4(x, b, 1.0 / b);
            for k in 0..4 {
                assert_eq!(got[k].to_bits(), (x[k] / b).to_bits(), "{} / {b}", x[k]);
            }
        }
    }

    /// 10^9 quotients: `cargo test --release --lib -- --ignored quotients`
    /// (about 15 s).
    #[cfg(lanes4)]
    #[test]
    #[ignore]
    fn a_billion_quotients_match() {
        quotients_match(250_000_000, 12);
    }

    #[cfg(lanes4)]
    #[test]
    fn div_by_is_the_quotient() {
        quotients_match(1_000_000, 11);
        // infinities and NaN: the product itself, the quotient's value
        let q = avx::div_by4(
            [f64::INFINITY, f64::NEG_INFINITY, f64::NAN, 0.0],
            6.0,
            1.0 / 6.0,
        );
        assert_eq!((q[0], q[1], q[3]), (f64::INFINITY, f64::NEG_INFINITY, 0.0));
        assert!(q[2].is_nan());
    }
}
