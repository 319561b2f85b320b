//! Large per-vehicle arrays on transparent huge pages where the kernel
//! offers them: a million vehicles' arrays are hundreds of megabytes, which
//! the kernel otherwise maps in 4 KiB faults on first touch (README,
//! "Speed").

/// Arrays smaller than this keep ordinary pages.
const HUGE_FROM: usize = 1 << 22;

/// `f(0), .., f(len - 1)`, on transparent huge pages when the array is
/// large: the advice comes before the first touch; without it, or off
/// Linux, the pages are ordinary ones. The contents are the same either way.
pub(super) fn huge_vec<T>(len: usize, f: impl FnMut(usize) -> T) -> Vec<T> {
    let mut data: Vec<T> = Vec::with_capacity(len);
    advise_huge(data.as_mut_ptr() as usize, len * std::mem::size_of::<T>());
    data.extend((0..len).map(f));
    data
}

/// `len` zeros (`0.0`, `[0.0; 3]`), on transparent huge pages when the
/// array is large. Allocated zeroed, so a large array is the kernel's
/// fresh pages, written only when first used (a delay line's slots are
/// filled once, by `History::fill`, not twice).
pub(super) fn huge_zeros<T: Clone + Default>(len: usize) -> Vec<T> {
    let mut data = vec![T::default(); len];
    advise_huge(data.as_mut_ptr() as usize, len * std::mem::size_of::<T>());
    data
}

/// Advise huge pages for `bytes` bytes from `start`, if that is large.
fn advise_huge(start: usize, bytes: usize) {
    #[cfg(target_os = "linux")]
    {
        // madvise wants a page-aligned start; the allocation's first
        // partial page keeps ordinary pages
        let first = start.next_multiple_of(4096);
        let end = start + bytes;
        if bytes >= HUGE_FROM && end > first {
            // SAFETY: the range lies inside an allocation of the caller;
            // the advice changes how pages are backed, never their contents
            unsafe {
                libc::madvise(first as *mut libc::c_void, end - first, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (start, bytes);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_huge_array_holds_what_it_was_given() {
        let n = 3 << 20;
        let v = huge_vec(n, |i| i as u64 * 3);
        assert_eq!(v.len(), n);
        assert!(v.iter().enumerate().all(|(i, &x)| x == i as u64 * 3));
        assert_eq!(huge_vec(5, |i| [i as f64; 3])[4], [4.0; 3]);
        let z: Vec<[f64; 3]> = huge_zeros(n);
        assert!(z.len() == n && z.iter().all(|x| *x == [0.0; 3]));
    }
}
