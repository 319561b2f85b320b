//! What the four-lane laws share (model/fvdm4.rs, model/idm4.rs): whether
//! the build has them, and their laws' parameters, one driver's broadcast to
//! the lanes or four drivers' gathered.

/// Whether this build has the four-lane laws (x86-64 with AVX2 and FMA).
pub const AVAILABLE: bool = cfg!(lanes4);

/// The laws `L` of four lanes: four drivers' own (`[&L; 4]`, each parameter
/// gathered from four places) or one driver's in every lane (`&L`,
/// broadcast: a run of one kind of driver).
pub trait Laws4<'a, L: 'a>: Copy {
    /// Lane `k`'s law.
    fn lane(self, k: usize) -> &'a L;
    /// The law of every lane, if the lanes share one.
    fn one(self) -> Option<&'a L>;
}

impl<'a, L> Laws4<'a, L> for [&'a L; 4] {
    #[inline(always)]
    fn lane(self, k: usize) -> &'a L {
        self[k]
    }
    #[inline(always)]
    fn one(self) -> Option<&'a L> {
        None
    }
}

impl<'a, L> Laws4<'a, L> for &'a L {
    #[inline(always)]
    fn lane(self, _: usize) -> &'a L {
        self
    }
    #[inline(always)]
    fn one(self) -> Option<&'a L> {
        Some(self)
    }
}

#[cfg(lanes4)]
pub(crate) mod avx {
    use super::Laws4;
    use std::arch::x86_64::*;

    /// One parameter of the four laws, lane `k` from `laws.lane(k)`.
    #[inline(always)]
    pub(in crate::model) unsafe fn param<'a, L: 'a>(
        laws: impl Laws4<'a, L>,
        get: impl Fn(&L) -> f64,
    ) -> __m256d {
        match laws.one() {
            Some(law) => _mm256_set1_pd(get(law)),
            None => {
                let lane = |k| get(laws.lane(k));
                _mm256_set_pd(lane(3), lane(2), lane(1), lane(0))
            }
        }
    }

    /// Four pairs `[a, b]` of table entries side by side, lane `k`'s at
    /// `at[k]`, as the lanes of the `a`s and of the `b`s: one 16-byte load a
    /// lane, two inserts and two unpacks (two gathers were slower on this
    /// project's AMD Zen 3). The caller keeps each `at[k]` and the entry
    /// after it within its table.
    #[inline(always)]
    pub(crate) unsafe fn pairs(at: [*const f64; 4]) -> (__m256d, __m256d) {
        let pair = |k: usize| _mm_loadu_pd(at[k]);
        let (p02, p13) = (
            _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(pair(0)), pair(2)),
            _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(pair(1)), pair(3)),
        );
        (_mm256_unpacklo_pd(p02, p13), _mm256_unpackhi_pd(p02, p13))
    }
}
