//! The ring's spatial Fourier modes of the speed field, which each sample
//! adds to the jam wave's fit (`metrics`): four vehicles at a time, each
//! lane's angle's sine and cosine from one reduction and two polynomials
//! rather than libm's `sin_cos` (docs/architecture.md, "Measures four at
//! a time"). With AVX2 and FMA the lanes are vector lanes, elsewhere a
//! loop that performs the same operations, so every build gives the same
//! bits (tested).

/// Spatial Fourier modes of the ring's speed field fitted per sample.
pub(super) const MODES: usize = 4;

/// The first `MODES` spatial Fourier modes of the speed deviations from
/// `mean` on a ring of `length`: `sum_i (v_i - mean) (cos, sin)(k theta_i)`
/// with `theta_i` vehicle i's angle. One sine and cosine per vehicle and the
/// angle-addition recurrence for the higher modes; equal to each mode
/// evaluated alone with libm to 1e-12 (test in `metrics`). Vehicle `i`
/// below `n / 4 * 4` adds to lane `i % 4`, the lanes are summed `(0 + 1) +
/// (2 + 3)`, then the last `n % 4` vehicles are added in order.
pub(super) fn ring_modes(x: &[f64], v: &[f64], mean: f64, length: f64) -> [(f64, f64); MODES] {
    let n = x.len().min(v.len());
    let to = n / 4 * 4;
    let lanes = if cfg!(lanes4) {
        // SAFETY: `avx` is compiled with the features its instructions
        // need wherever cfg `lanes4` is set
        unsafe { avx::lanes(&x[..to], &v[..to], mean, length) }
    } else {
        scalar_lanes(&x[..to], &v[..to], mean, length)
    };
    let mut m: [(f64, f64); MODES] = std::array::from_fn(|k| {
        let (c, s) = (lanes[k].0, lanes[k].1);
        ((c[0] + c[1]) + (c[2] + c[3]), (s[0] + s[1]) + (s[2] + s[3]))
    });
    for i in to..n {
        let (s1, c1) = sin_cos(angle(x[i], length));
        add(&mut m, v[i] - mean, c1, s1);
    }
    m
}

/// Each mode's lane sums of cosine and sine terms.
type Lanes = [([f64; 4], [f64; 4]); MODES];

/// Vehicle `x`'s angle on `[0, 2 pi)`: laps add nothing but rounding.
#[inline(always)]
fn angle(x: f64, length: f64) -> f64 {
    2.0 * std::f64::consts::PI / length * (x - length * (x / length).floor())
}

/// The speed deviation `dv` times each mode's cosine and sine, from the
/// first mode's `(c1, s1)` by the angle-addition recurrence.
#[inline(always)]
fn add(m: &mut [(f64, f64); MODES], dv: f64, c1: f64, s1: f64) {
    let (mut c, mut s) = (c1, s1);
    for mk in m.iter_mut() {
        mk.0 += dv * c;
        mk.1 += dv * s;
        (c, s) = (c * c1 - s * s1, s * c1 + c * s1);
    }
}

/// `pi / 2` in two parts, the first with 33 significant bits so that `q`
/// times it is exact for the quadrants `q <= 4` of `[0, 2 pi]` (fdlibm's
/// `pio2_1`, `pio2_1t`).
const PIO2_HI: f64 = 1.570_796_326_734_125_6;
const PIO2_LO: f64 = 6.077_100_506_506_192e-11;
/// fdlibm's `__kernel_sin` and `__kernel_cos` coefficients on `[-pi/4,
/// pi/4]`: `sin r = r + r^3 S(r^2)`, `cos r = 1 - r^2 / 2 + r^4 C(r^2)`.
const S: [f64; 6] = [
    -1.666_666_666_666_663_2e-1,
    8.333_333_333_322_49e-3,
    -1.984_126_982_985_795e-4,
    2.755_731_370_707_006_8e-6,
    -2.505_076_025_340_686_3e-8,
    1.589_690_995_211_55e-10,
];
const C: [f64; 6] = [
    4.166_666_666_666_66e-2,
    -1.388_888_888_887_411e-3,
    2.480_158_728_947_673e-5,
    -2.755_731_435_139_066_3e-7,
    2.087_572_321_298_175e-9,
    -1.135_964_755_778_819_5e-11,
];

/// `(sin t, cos t)` for `t` on `[0, 2 pi]`, within 2 units in the last
/// place or, near a zero, 1e-25 (tested against libm): `t = q pi / 2 + r` with `|r| <= pi / 4`,
/// the two kernels of `r`, and the quadrant's swap and signs.
#[inline(always)]
fn sin_cos(t: f64) -> (f64, f64) {
    let q = (t * std::f64::consts::FRAC_2_PI).round_ties_even();
    let r = (-q).mul_add(PIO2_HI, t);
    let r = (-q).mul_add(PIO2_LO, r);
    let z = r * r;
    let horner = |p: &[f64; 6]| p[..5].iter().rev().fold(p[5], |acc, &k| acc.mul_add(z, k));
    let s = (z * r).mul_add(horner(&S), r);
    let c = (z * z).mul_add(horner(&C), (-0.5f64).mul_add(z, 1.0));
    let q = q as i64;
    let (s, c) = if q & 1 == 1 { (c, s) } else { (s, c) };
    let flip = |x: f64, bit: i64| if bit & 2 == 2 { -x } else { x };
    (flip(s, q), flip(c, q + 1))
}

/// The lanes as [`avx::lanes`] forms them, one vehicle at a time.
fn scalar_lanes(x: &[f64], v: &[f64], mean: f64, length: f64) -> Lanes {
    let mut lane = [[(0.0, 0.0); MODES]; 4];
    for (i, (&x, &v)) in x.iter().zip(v).enumerate() {
        let (s1, c1) = sin_cos(angle(x, length));
        add(&mut lane[i % 4], v - mean, c1, s1);
    }
    std::array::from_fn(|k| {
        (
            std::array::from_fn(|l| lane[l][k].0),
            std::array::from_fn(|l| lane[l][k].1),
        )
    })
}

/// Without AVX2 and FMA: never called (cfg `lanes4` is not set).
#[cfg(not(lanes4))]
mod avx {
    pub(super) unsafe fn lanes(_: &[f64], _: &[f64], _: f64, _: f64) -> super::Lanes {
        unreachable!("the four-lane modes without AVX2")
    }
}

/// [`super::scalar_lanes`] in vector lanes: the same operations in the
/// same order, so the same bits.
#[cfg(lanes4)]
mod avx {
    use super::{Lanes, C, MODES, PIO2_HI, PIO2_LO, S};
    use std::arch::x86_64::*;

    /// `(sin t, cos t)` of four angles, [`super::sin_cos`] lane by lane.
    #[inline(always)]
    unsafe fn sin_cos(t: __m256d) -> (__m256d, __m256d) {
        let set = _mm256_set1_pd;
        const NEAREST: i32 = _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC;
        let q = _mm256_round_pd::<NEAREST>(_mm256_mul_pd(t, set(std::f64::consts::FRAC_2_PI)));
        let neg = |x| _mm256_xor_pd(x, set(-0.0));
        let r = _mm256_fmadd_pd(neg(q), set(PIO2_HI), t);
        let r = _mm256_fmadd_pd(neg(q), set(PIO2_LO), r);
        let z = _mm256_mul_pd(r, r);
        let horner = |p: &[f64; 6]| {
            let mut acc = set(p[5]);
            for &k in p[..5].iter().rev() {
                acc = _mm256_fmadd_pd(acc, z, set(k));
            }
            acc
        };
        let s = _mm256_fmadd_pd(_mm256_mul_pd(z, r), horner(&S), r);
        let one_less = _mm256_fmadd_pd(set(-0.5), z, set(1.0));
        let c = _mm256_fmadd_pd(_mm256_mul_pd(z, z), horner(&C), one_less);
        // the quadrant's bits: bit 0 swaps, bit 1 of q (sine) and of q + 1
        // (cosine) flips the sign; blendv reads the sign bit
        let q = _mm256_cvtepi32_epi64(_mm256_cvtpd_epi32(q));
        let swap = _mm256_castsi256_pd(_mm256_slli_epi64::<63>(q));
        let (s, c) = (_mm256_blendv_pd(s, c, swap), _mm256_blendv_pd(c, s, swap));
        let sign = |q| _mm256_and_pd(_mm256_castsi256_pd(_mm256_slli_epi64::<62>(q)), set(-0.0));
        let q1 = _mm256_add_epi64(q, _mm256_set1_epi64x(1));
        (_mm256_xor_pd(s, sign(q)), _mm256_xor_pd(c, sign(q1)))
    }

    #[inline(always)]
    pub(super) unsafe fn lanes(x: &[f64], v: &[f64], mean: f64, length: f64) -> Lanes {
        assert!(x.len().is_multiple_of(4) && v.len() == x.len());
        let set = _mm256_set1_pd;
        let zero = _mm256_setzero_pd();
        let (mut mc, mut ms) = ([zero; MODES], [zero; MODES]);
        let per_metre = set(2.0 * std::f64::consts::PI / length);
        let (len, mean) = (set(length), set(mean));
        for i in (0..x.len()).step_by(4) {
            let xi = _mm256_loadu_pd(x.as_ptr().add(i));
            let laps = _mm256_floor_pd(_mm256_div_pd(xi, len));
            let t = _mm256_mul_pd(per_metre, _mm256_sub_pd(xi, _mm256_mul_pd(len, laps)));
            let (s1, c1) = sin_cos(t);
            let dv = _mm256_sub_pd(_mm256_loadu_pd(v.as_ptr().add(i)), mean);
            let (mut c, mut s) = (c1, s1);
            for k in 0..MODES {
                mc[k] = _mm256_add_pd(mc[k], _mm256_mul_pd(dv, c));
                ms[k] = _mm256_add_pd(ms[k], _mm256_mul_pd(dv, s));
                (c, s) = (
                    _mm256_sub_pd(_mm256_mul_pd(c, c1), _mm256_mul_pd(s, s1)),
                    _mm256_add_pd(_mm256_mul_pd(s, c1), _mm256_mul_pd(c, s1)),
                );
            }
        }
        let out = |x: __m256d| {
            let mut l = [0.0; 4];
            _mm256_storeu_pd(l.as_mut_ptr(), x);
            l
        };
        std::array::from_fn(|k| (out(mc[k]), out(ms[k])))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn sin_cos_is_libms_within_two_units_in_the_last_place() {
        use std::f64::consts::{FRAC_PI_4, PI};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for i in 0..2_000_000 {
            // the octants' edges and either side of them, then everywhere
            let t = match i {
                0 => 0.0,
                1 => 2.0 * PI,
                2..=1000 => {
                    ((i % 9) as f64 * FRAC_PI_4 * (1.0 + (i as f64 - 500.0) * 1e-16)).min(2.0 * PI)
                }
                _ => rng.random_range(0.0..2.0 * PI),
            };
            let (s, c) = sin_cos(t);
            let (ws, wc) = t.sin_cos();
            for (got, want) in [(s, ws), (c, wc)] {
                // near a zero, the reduction's absolute error (about 3e-26)
                let tol = 2.0 * want.abs() * f64::EPSILON + 1e-25;
                assert!((got - want).abs() <= tol, "t {t}: {got} against {want}");
            }
        }
    }

    #[test]
    fn the_vector_lanes_are_the_scalar_ones() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        for n in [0usize, 4, 8, 20, 400] {
            let length = rng.random_range(100.0..5000.0);
            let x: Vec<f64> = (0..n)
                .map(|_| rng.random_range(-3.0 * length..9.0 * length))
                .collect();
            let v: Vec<f64> = (0..n).map(|_| rng.random_range(0.0..30.0)).collect();
            let want = scalar_lanes(&x, &v, 7.5, length);
            if cfg!(lanes4) {
                // SAFETY: the build has AVX2 and FMA
                let got = unsafe { avx::lanes(&x, &v, 7.5, length) };
                let bits = |l: &Lanes| l.map(|(c, s)| (c.map(f64::to_bits), s.map(f64::to_bits)));
                assert_eq!(bits(&got), bits(&want), "{n} vehicles");
            }
        }
    }
}
