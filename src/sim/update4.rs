//! The update pass four vehicles at a time, on x86-64 with AVX2
//! (docs/architecture.md, "Updates four at a time"): each lane performs
//! the scalar pass's operations in its order, `integrate::ballistic_to`
//! (or `integrate::euler_to`), `road::sense`, `road::check_collision`'s
//! test and the delay line's entry, so every value is the scalar pass's to
//! the last bit (tested). Elsewhere the scalar pass does it all.

use super::extremes::Totals;
use super::road::check_collision;
use super::stream::fence;
use super::{flags, Collision};

/// Where new headways go: vehicles `base..` of a road of `n`, indexed from
/// `base` (the whole road: `base` 0), as `road::sense` and
/// `road::check_collision` write them, their delay-line entries
/// (`History::row_mut`), if any, stored past the caches if `stream`
/// (`History::streams`), and the observer's stopped flags, if the step is
/// watched (`extremes::Watch`). Unread by a build without AVX2.
#[cfg_attr(not(lanes4), allow(dead_code))]
pub(super) struct Sensed<'s> {
    pub h: &'s mut [f64],
    pub dv: &'s mut [f64],
    pub leader_len: &'s [f64],
    pub in_collision: &'s mut [bool],
    pub collisions: &'s mut Vec<Collision>,
    pub rows: Option<&'s mut [[f64; 3]]>,
    pub stream: bool,
    pub stopped: Option<&'s mut [bool]>,
    pub base: usize,
    pub n: usize,
    pub t_new: f64,
}

impl Sensed<'_> {
    /// The same slices, borrowed for a shorter while.
    pub fn reborrow(&mut self) -> Sensed<'_> {
        Sensed {
            h: &mut *self.h,
            dv: &mut *self.dv,
            leader_len: self.leader_len,
            in_collision: &mut *self.in_collision,
            collisions: &mut *self.collisions,
            rows: self.rows.as_deref_mut(),
            stream: self.stream,
            stopped: self.stopped.as_deref_mut(),
            base: self.base,
            n: self.n,
            t_new: self.t_new,
        }
    }

    /// Whether every slice holds `n` vehicles.
    #[cfg_attr(not(lanes4), allow(dead_code))]
    #[inline(always)]
    fn fits(&self, n: usize) -> bool {
        let rows = self.rows.as_ref().is_none_or(|r| r.len() >= n);
        let flags = self.in_collision.len() >= n && self.leader_len.len() >= n;
        self.h.len() >= n && self.dv.len() >= n && flags && rows
    }
}

/// What the fused update pass reads and writes, every vehicle's.
#[cfg_attr(not(lanes4), allow(dead_code))]
pub(super) struct Updates<'u> {
    pub x: &'u mut [f64],
    pub v: &'u mut [f64],
    pub a: &'u [f64],
    pub out: Sensed<'u>,
    pub dt: f64,
}

/// The updates of vehicles `from..` (ballistic, or with `BALLISTIC` false
/// Euler's), four at a time while four are left, each with its new
/// headway, speed difference, collision check and delay-line entry, for
/// `from` at least 1 (vehicle `from - 1` already updated), and their
/// measures if the step is watched. Returns the first vehicle not done, for
/// the scalar pass, and what the vehicles done add to the measures.
#[inline(always)]
pub(super) fn updates<const BALLISTIC: bool, const WATCH: bool>(
    u: Updates<'_>,
    from: usize,
) -> (usize, Totals) {
    if cfg!(lanes4) {
        let stream = u.out.stream;
        // SAFETY: `avx` is compiled with the features its instructions need
        // wherever cfg `lanes4` is set
        let done = unsafe { avx::updates::<BALLISTIC, WATCH>(u, from) };
        if stream {
            fence();
        }
        return done;
    }
    (from, Totals::NONE)
}

/// Whether any of vehicles `j..j + 4`'s overlap differs from its last
/// check's, `hit` having lane `k`'s in bit `k`, against the four flags
/// read as one word.
#[cfg_attr(not(lanes4), allow(dead_code))]
#[inline(always)]
fn changed4(in_collision: &[bool], j: usize, hit: i32) -> bool {
    let w = &in_collision[j..j + 4];
    let was = u32::from_le_bytes([w[0] as u8, w[1] as u8, w[2] as u8, w[3] as u8]);
    flags::to_bytes(hit as u32) != was
}

/// The collision checks of vehicles `j..j + 4` with new headways `h`, in
/// lane order, so that collisions are recorded in vehicle order. Called
/// with a `Sensed`'s fields, not the `Sensed`: one whose address a call
/// takes stays in memory, and the update loop then reloaded its slices in
/// every group (three times the loop's instructions in some builds).
#[cfg_attr(not(lanes4), allow(dead_code))]
#[inline(never)]
fn check4(
    (leader_len, in_collision, collisions): (&[f64], &mut [bool], &mut Vec<Collision>),
    (base, n, t_new): (usize, usize, f64),
    j: usize,
    h: [f64; 4],
) {
    for (k, &h) in h.iter().enumerate() {
        let (ll, was) = (leader_len[j + k], &mut in_collision[j + k]);
        check_collision(ll, was, collisions, n, base + j + k, h, t_new);
    }
}

/// Without AVX2: never called (cfg `lanes4` is not set).
#[cfg(not(lanes4))]
mod avx {
    use super::{Totals, Updates};

    pub(super) unsafe fn updates<const B: bool, const W: bool>(
        _: Updates<'_>,
        _: usize,
    ) -> (usize, Totals) {
        unreachable!("the four-lane updates without AVX2")
    }
}

#[cfg(lanes4)]
mod avx {
    use super::super::extremes::avx::Acc;
    use super::super::stream::avx::store12;
    use super::{changed4, check4, Sensed, Totals, Updates};
    use std::arch::x86_64::*;

    #[inline(always)]
    unsafe fn load(s: &[f64], i: usize) -> __m256d {
        _mm256_loadu_pd(s[i..i + 4].as_ptr())
    }

    #[inline(always)]
    unsafe fn store(s: &mut [f64], i: usize, y: __m256d) {
        _mm256_storeu_pd(s[i..i + 4].as_mut_ptr(), y)
    }

    /// Four vehicles' `[h, v, dv]` entries, as the delay line keeps them:
    /// `[h0 v0 dv0 h1] [v1 dv1 h2 v2] [dv2 h3 v3 dv3]`; past the caches
    /// if `stream`.
    #[inline(always)]
    unsafe fn store_rows(rows: &mut [[f64; 3]; 4], [h, v, dv]: [__m256d; 3], stream: bool) {
        let p = rows.as_mut_ptr() as *mut f64;
        // [h0 v0 h2 v2], [dv0 h1 dv2 h3], [v1 dv1 v3 dv3]
        let hv = _mm256_unpacklo_pd(h, v);
        let dh = _mm256_blend_pd::<0b1010>(dv, h);
        let vd = _mm256_unpackhi_pd(v, dv);
        let w = [
            _mm256_permute2f128_pd::<0x20>(hv, dh),
            _mm256_blend_pd::<0b1100>(vd, hv),
            _mm256_permute2f128_pd::<0x31>(dh, vd),
        ];
        if stream {
            return store12(p, w);
        }
        _mm256_storeu_pd(p, w[0]);
        _mm256_storeu_pd(p.add(4), w[1]);
        _mm256_storeu_pd(p.add(8), w[2]);
    }

    /// `integrate::ballistic_to` (with `BALLISTIC` false,
    /// `integrate::euler_to`) of four vehicles, its operations in order: the
    /// new positions and speeds.
    #[inline(always)]
    unsafe fn advance<const BALLISTIC: bool>(
        x: __m256d,
        v: __m256d,
        a: __m256d,
        dt: __m256d,
    ) -> (__m256d, __m256d) {
        let zero = _mm256_setzero_pd();
        let v1 = _mm256_add_pd(v, _mm256_mul_pd(a, dt));
        if !BALLISTIC {
            // `f64::max(v1, 0.0)`: 0 for a NaN, as `maxpd` gives its second
            // operand
            let v1 = _mm256_max_pd(v1, zero);
            return (_mm256_add_pd(x, _mm256_mul_pd(v1, dt)), v1);
        }
        let moved = _mm256_add_pd(
            _mm256_add_pd(x, _mm256_mul_pd(v, dt)),
            _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(0.5), a), dt), dt),
        );
        let stop = _mm256_cmp_pd::<_CMP_LT_OQ>(v1, zero);
        if _mm256_movemask_pd(stop) == 0 {
            return (moved, v1);
        }
        // stops within the step: x - v v / (2 a)
        let two_a = _mm256_mul_pd(_mm256_set1_pd(2.0), a);
        let stopped = _mm256_sub_pd(x, _mm256_div_pd(_mm256_mul_pd(v, v), two_a));
        (
            _mm256_blendv_pd(moved, stopped, stop),
            _mm256_blendv_pd(v1, zero, stop),
        )
    }

    /// `out`'s vehicles `j..j + 4` at new positions `x1` and speeds `v1`,
    /// their leaders at `lx` and `lv`: `road::sense`, the collision test,
    /// the delay-line entries and, with `WATCH`, the measures (into `acc`,
    /// the flags `stopped` indexed as `out`'s vehicles).
    #[inline(always)]
    unsafe fn sense<const WATCH: bool>(
        out: &mut Sensed<'_>,
        j: usize,
        [x1, v1]: [__m256d; 2],
        [lx, lv]: [__m256d; 2],
        (acc, stopped): (&mut Acc, &mut [bool]),
    ) {
        let h = _mm256_sub_pd(lx, x1);
        let dv = _mm256_sub_pd(lv, v1);
        store(out.h, j, h);
        store(out.dv, j, dv);
        let ll = load(out.leader_len, j);
        if WATCH {
            acc.add4(stopped, j, [v1, h, dv, ll]);
        }
        let hit = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(h, ll));
        if changed4(out.in_collision, j, hit) {
            let mut hs = [0.0; 4];
            _mm256_storeu_pd(hs.as_mut_ptr(), h);
            let at = (out.base, out.n, out.t_new);
            check4(
                (out.leader_len, out.in_collision, out.collisions),
                at,
                j,
                hs,
            );
        }
        let stream = out.stream;
        if let Some(rows) = out.rows.as_deref_mut() {
            let rows: &mut [[f64; 3]; 4] = (&mut rows[j..j + 4]).try_into().expect("four");
            store_rows(rows, [h, v1, dv], stream);
        }
    }

    /// Each lane's leader's value: lane `k - 1`'s of `y`, lane 0 the last
    /// lane of the group before, `last`.
    #[inline(always)]
    unsafe fn leaders(y: __m256d, last: __m256d) -> __m256d {
        const BACK: i32 = 0b10_01_00_11;
        _mm256_blend_pd::<0b0001>(
            _mm256_permute4x64_pd::<BACK>(y),
            _mm256_permute4x64_pd::<BACK>(last),
        )
    }

    #[inline(always)]
    pub(super) unsafe fn updates<const BALLISTIC: bool, const WATCH: bool>(
        mut u: Updates<'_>,
        from: usize,
    ) -> (usize, Totals) {
        // a loop with the measures and one without, rather than a branch
        // in every group
        match u.out.stopped.take() {
            Some(stopped) if WATCH => updates_in::<BALLISTIC, true>(u, from, stopped),
            _ => updates_in::<BALLISTIC, false>(u, from, &mut []),
        }
    }

    #[inline(always)]
    unsafe fn updates_in<const BALLISTIC: bool, const WATCH: bool>(
        mut u: Updates<'_>,
        from: usize,
        stopped: &mut [bool],
    ) -> (usize, Totals) {
        let (n, dt) = (u.x.len(), _mm256_set1_pd(u.dt));
        // every length checked once, so that the groups' slices need none
        assert!(!WATCH || (u.v.len() >= n && u.a.len() >= n && u.out.fits(n)));
        assert!(!WATCH || stopped.len() >= n);
        // lane 3 of the group before the first: its leader, already updated
        let mut last = [_mm256_set1_pd(u.x[from - 1]), _mm256_set1_pd(u.v[from - 1])];
        let mut acc = Acc::new();
        let mut i = from;
        while i + 4 <= n {
            let (x1, v1) = advance::<BALLISTIC>(load(u.x, i), load(u.v, i), load(u.a, i), dt);
            store(u.x, i, x1);
            store(u.v, i, v1);
            let lead = [leaders(x1, last[0]), leaders(v1, last[1])];
            sense::<WATCH>(&mut u.out, i, [x1, v1], lead, (&mut acc, stopped));
            last = [x1, v1];
            i += 4;
        }
        (i, acc.totals())
    }
}

#[cfg(test)]
mod tests;
