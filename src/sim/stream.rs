//! Delay-line entries stored past the caches (docs/architecture.md,
//! "Delay lines past the caches"). On a road whose delay lines are much
//! larger than the caches, an entry written now is evicted before the delay
//! reads it back, so a plain store only adds the read of the line it
//! writes into; a non-temporal store writes the line without reading it.

/// Delay lines of at least this many bytes are written past the caches,
/// in steps whose measures are not taken in the update pass: on this
/// project's VM (32 MiB of third-level cache) the bench ring of a million
/// vehicles (96 MB of delay lines) ran 2 % faster on one thread and 6 % on
/// two, 300,000 (29 MB) as fast, and 100,000 (10 MB), whose lines the
/// caches still hold when they are read, a quarter slower. A watched step
/// (`extremes::Watch`) keeps plain stores: with these, `cavsim run` of a
/// million vehicles was 7 % slower, for a reason not found
/// (docs/architecture.md, "Delay lines past the caches").
pub(super) const STREAM_FROM: usize = 64 << 20;

/// After a pass that stored past the caches: its stores ordered before
/// any later store, so that whichever thread runs the next pass reads them
/// (non-temporal stores are not ordered by the processor's usual rules).
#[inline(always)]
pub(super) fn fence() {
    #[cfg(lanes4)]
    // SAFETY: `sfence` only orders stores; `lanes4` is set on x86-64 only
    unsafe {
        std::arch::x86_64::_mm_sfence()
    }
}

#[cfg(lanes4)]
pub(super) mod avx {
    use std::arch::x86_64::*;

    /// The twelve values of `w` (lane by lane) stored at `p`, which is
    /// 8-byte aligned, past the caches: the aligned 32-byte blocks whole,
    /// the ends before and after them in 8- and 16-byte pieces.
    ///
    /// # Safety
    /// `p..p + 12` must be valid for writes; AVX2 must be available.
    #[inline(always)]
    pub unsafe fn store12(p: *mut f64, w: [__m256d; 3]) {
        let bits = |x: __m128d| _mm_cvtsi128_si64(_mm_castpd_si128(x));
        let lo = _mm256_castpd256_pd128;
        let hi = |x: __m256d| _mm256_extractf128_pd::<1>(x);
        // each vector's lanes moved up by one ([x3 x0 x1 x2]) or down by
        // one ([x1 x2 x3 x0])
        const UP: i32 = 0b10_01_00_11;
        const DOWN: i32 = 0b00_11_10_01;
        match p as usize / 8 % 4 {
            0 => {
                _mm256_stream_pd(p, w[0]);
                _mm256_stream_pd(p.add(4), w[1]);
                _mm256_stream_pd(p.add(8), w[2]);
            }
            1 => {
                // w0 | w1 w2 | w3 .. w6 | w7 .. w10 | w11
                let q = w.map(|x| _mm256_permute4x64_pd::<UP>(x));
                _mm_stream_si64(p as *mut i64, bits(lo(w[0])));
                _mm_stream_pd(p.add(1), lo(_mm256_permute4x64_pd::<DOWN>(w[0])));
                _mm256_stream_pd(p.add(3), _mm256_blend_pd::<0b0001>(q[1], q[0]));
                _mm256_stream_pd(p.add(7), _mm256_blend_pd::<0b0001>(q[2], q[1]));
                _mm_stream_si64(p.add(11) as *mut i64, bits(lo(q[2])));
            }
            2 => {
                // w0 w1 | w2 .. w5 | w6 .. w9 | w10 w11
                _mm_stream_pd(p, lo(w[0]));
                _mm256_stream_pd(p.add(2), _mm256_permute2f128_pd::<0x21>(w[0], w[1]));
                _mm256_stream_pd(p.add(6), _mm256_permute2f128_pd::<0x21>(w[1], w[2]));
                _mm_stream_pd(p.add(10), hi(w[2]));
            }
            _ => {
                // w0 | w1 .. w4 | w5 .. w8 | w9 w10 | w11
                let q = w.map(|x| _mm256_permute4x64_pd::<DOWN>(x));
                _mm_stream_si64(p as *mut i64, bits(lo(w[0])));
                _mm256_stream_pd(p.add(1), _mm256_blend_pd::<0b1000>(q[0], q[1]));
                _mm256_stream_pd(p.add(5), _mm256_blend_pd::<0b1000>(q[1], q[2]));
                _mm_stream_pd(p.add(9), lo(q[2]));
                _mm_stream_si64(p.add(11) as *mut i64, bits(hi(q[2])));
            }
        }
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        /// At each of the four 8-byte offsets from a 32-byte boundary, the
        /// twelve values land where plain stores put them, and nothing
        /// around them changes.
        #[test]
        fn stored_past_the_caches_as_plain_stores() {
            #[repr(align(32))]
            struct Block([f64; 24]);
            let vals: [f64; 12] = std::array::from_fn(|k| 1.5 + k as f64);
            for offset in 0..4 {
                let mut got = Block([-7.0; 24]);
                let mut want = [-7.0; 24];
                want[offset..offset + 12].copy_from_slice(&vals);
                // SAFETY: AVX2 is available wherever `lanes4` is set, and
                // `offset + 12 <= 24`
                unsafe {
                    let w = [0, 4, 8].map(|k| _mm256_loadu_pd(vals[k..].as_ptr()));
                    store12(got.0.as_mut_ptr().add(offset), w);
                    _mm_sfence();
                }
                assert_eq!(got.0, want, "offset {offset}");
            }
        }
    }
}
