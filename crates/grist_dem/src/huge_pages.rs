//! Large arrays backed by 2 MiB pages where the system allows: random lookups into them
//! (the packing's bitmap and cells: one draw each, anywhere in the bed) then miss the
//! address-translation caches far less. Most Linux systems give huge pages only to memory
//! that asks (`transparent_hugepage` set to `madvise`); elsewhere this is a plain `vec!`.
#![allow(unsafe_code)] // `madvise`, which only advises: it moves no data and changes no value.

/// A huge page, bytes.
#[cfg(target_os = "linux")]
const HUGE: usize = 2 << 20;

/// Arrays smaller than this keep the system's pages (bytes): they fit the translation caches.
#[cfg(target_os = "linux")]
const FROM: usize = 8 * HUGE;

/// `n` copies of `value`, in memory advised for huge pages before it is first written.
pub(crate) fn huge_vec<T: Clone>(n: usize, value: T) -> Vec<T> {
    let mut v = Vec::with_capacity(n);
    #[cfg(target_os = "linux")]
    {
        let spare = v.spare_capacity_mut();
        let (start, bytes) = (spare.as_mut_ptr() as usize, std::mem::size_of_val(spare));
        let first = start.next_multiple_of(HUGE);
        let end = (start + bytes) / HUGE * HUGE;
        if bytes >= FROM && end > first {
            // SAFETY: `[first, end)` lies inside the vector's own allocation, not yet
            // written; the advice changes no contents and its failure is harmless.
            unsafe {
                libc::madvise(first as *mut libc::c_void, end - first, libc::MADV_HUGEPAGE);
            }
        }
    }
    v.resize(n, value);
    v
}
