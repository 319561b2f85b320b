//! Large allocations on transparent huge pages where the kernel offers
//! them: a million vehicles' arrays, their specifications and their
//! measures are hundreds of megabytes, which the kernel otherwise maps in 4
//! KiB faults on first touch (README, "Speed", set-up).

use std::alloc::{GlobalAlloc, Layout, System};

/// Allocations smaller than this keep ordinary pages.
const HUGE_FROM: usize = 1 << 22;

/// The system allocator, with every allocation of at least 4 MiB advised
/// onto transparent huge pages before its first touch (`madvise`, Linux
/// only); the memory and its contents are the system allocator's either
/// way. A program installs it with `#[global_allocator] static ALLOC:
/// cavsim::sim::HugePages = cavsim::sim::HugePages;` (the `cavsim` binary,
/// the Python module and the set-up benchmark do).
pub struct HugePages;

// SAFETY: every call is `System`'s; the advice changes how pages are backed,
// never their contents, and a grown block is `System`'s new block with the
// old contents copied, as `GlobalAlloc::realloc` requires
unsafe impl GlobalAlloc for HugePages {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        advised(System.alloc(layout), layout.size())
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // a large block is fresh zero pages, untouched until first used
        advised(System.alloc_zeroed(layout), layout.size())
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size < HUGE_FROM || layout.size() >= HUGE_FROM {
            // small, or a large block the system moves with its advice kept
            return advised(System.realloc(ptr, layout, new_size), new_size);
        }
        // growing into a large block: advised before the copy touches it
        let new = Layout::from_size_align_unchecked(new_size, layout.align());
        let to = self.alloc(new);
        if !to.is_null() {
            std::ptr::copy_nonoverlapping(ptr, to, layout.size());
            System.dealloc(ptr, layout);
        }
        to
    }
}

/// `ptr`, `bytes` long, advised onto huge pages if it is large.
fn advised(ptr: *mut u8, bytes: usize) -> *mut u8 {
    if !ptr.is_null() {
        advise_huge(ptr as usize, bytes);
    }
    ptr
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

    /// The flags of the mapping holding `addr`, from /proc/self/smaps.
    fn vm_flags(addr: usize) -> Option<String> {
        let smaps = std::fs::read_to_string("/proc/self/smaps").ok()?;
        let mut inside = false;
        for line in smaps.lines() {
            let range = line.split(' ').next().unwrap_or("");
            if let Some((lo, hi)) = range.split_once('-') {
                if let (Ok(lo), Ok(hi)) =
                    (usize::from_str_radix(lo, 16), usize::from_str_radix(hi, 16))
                {
                    inside = (lo..hi).contains(&addr);
                    continue;
                }
            }
            if inside {
                if let Some(flags) = line.strip_prefix("VmFlags:") {
                    return Some(flags.trim().to_string());
                }
            }
        }
        None
    }

    #[test]
    fn large_blocks_are_advised_and_keep_their_contents() {
        let thp = std::path::Path::new("/sys/kernel/mm/transparent_hugepage").exists();
        let n = 3 << 20;
        let layout = Layout::array::<u64>(n).unwrap();
        // SAFETY: a layout of non-zero size; the block is written and read
        // within it, grown by `realloc` and freed with its last layout
        unsafe {
            let p = HugePages.alloc_zeroed(layout) as *mut u64;
            assert!(!p.is_null());
            let zeros = std::slice::from_raw_parts_mut(p, n);
            assert!(zeros.iter().all(|&x| x == 0));
            for (i, x) in zeros.iter_mut().enumerate() {
                *x = i as u64 * 3;
            }
            let middle = p as usize + 8 * n / 2;
            if cfg!(target_os = "linux") && thp {
                let flags = vm_flags(middle).expect("the block's mapping");
                assert!(flags.split(' ').any(|f| f == "hg"), "VmFlags: {flags}");
            }
            let q = HugePages.realloc(p as *mut u8, layout, 16 * n) as *mut u64;
            let grown = std::slice::from_raw_parts(q, n);
            assert!(grown.iter().enumerate().all(|(i, &x)| x == i as u64 * 3));
            HugePages.dealloc(q as *mut u8, Layout::array::<u64>(2 * n).unwrap());
            // a small block grown into a large one, advised before the copy
            let small = Layout::array::<u64>(1000).unwrap();
            let s = HugePages.alloc(small) as *mut u64;
            for i in 0..1000 {
                *s.add(i) = i as u64;
            }
            let big = HugePages.realloc(s as *mut u8, small, 8 * n) as *mut u64;
            assert!((0..1000).all(|i| *big.add(i) == i as u64));
            if cfg!(target_os = "linux") && thp {
                let flags = vm_flags(big as usize + 4 * n).expect("the block's mapping");
                assert!(flags.split(' ').any(|f| f == "hg"), "VmFlags: {flags}");
            }
            HugePages.dealloc(big as *mut u8, Layout::array::<u64>(n).unwrap());
        }
    }
}
