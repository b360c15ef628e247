//! A hint that a loop will soon read or write a record: the cache line is fetched while the
//! loop works on earlier ones. Used where the loop's next addresses are known ahead but
//! scattered (partners in the neighbour list, slots in entity order, a batch of random draws).
#![allow(unsafe_code)] // `_mm_prefetch`, which reads nothing and cannot fault.

/// Asks for the cache line holding the start of `r` (a no-op off x86-64).
#[inline(always)]
pub(crate) fn prefetch<T>(r: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is only a hint, and `r` is a valid reference.
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>((r as *const T).cast::<i8>());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = r;
}
