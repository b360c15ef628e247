//! A counting allocator for the test binaries that watch memory (`fuzz_loaders`,
//! `memory_cap`): it refuses (and counts) any single request above [`LIMIT`] and tracks the
//! bytes live and their peak. A binary installs it with
//! `#[global_allocator] static A: counting::Counting = counting::Counting;`.
#![allow(dead_code)]
// A global allocator cannot be written without `unsafe`; the test binaries that include this
// module are the only places in the workspace that need it.
#![allow(unsafe_code)]

use std::{
    alloc::{GlobalAlloc, Layout, System},
    sync::atomic::{AtomicUsize, Ordering},
};

/// Largest single allocation allowed, bytes.
pub const LIMIT: usize = 1 << 30;

/// Requests refused for being above [`LIMIT`].
pub static REFUSED: AtomicUsize = AtomicUsize::new(0);
static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

/// The system allocator, refusing requests above [`LIMIT`] and counting live bytes.
pub struct Counting;

fn grew(bytes: usize) {
    let now = LIVE.fetch_add(bytes, Ordering::SeqCst) + bytes;
    PEAK.fetch_max(now, Ordering::SeqCst);
}

/// `allocate(layout)` unless the request is above [`LIMIT`], counting what it gives.
fn counted(layout: Layout, allocate: impl FnOnce(Layout) -> *mut u8) -> *mut u8 {
    if layout.size() > LIMIT {
        REFUSED.fetch_add(1, Ordering::SeqCst);
        return std::ptr::null_mut();
    }
    let p = allocate(layout);
    if !p.is_null() {
        grew(layout.size());
    }
    p
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: forwarded unchanged to the system allocator.
        counted(layout, |l| unsafe { System.alloc(l) })
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as `alloc`.
        counted(layout, |l| unsafe { System.alloc_zeroed(l) })
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size(), Ordering::SeqCst);
        // SAFETY: `ptr` came from `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > LIMIT {
            REFUSED.fetch_add(1, Ordering::SeqCst);
            return std::ptr::null_mut();
        }
        // SAFETY: as `alloc`; `ptr` came from this allocator with `layout`.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            LIVE.fetch_sub(layout.size(), Ordering::SeqCst);
            grew(new_size);
        }
        p
    }
}

/// Bytes live now.
pub fn live() -> usize {
    LIVE.load(Ordering::SeqCst)
}

/// Restarts the peak from the bytes live now, and returns them.
pub fn reset_peak() -> usize {
    let now = live();
    PEAK.store(now, Ordering::SeqCst);
    now
}

/// The most bytes live since the last [`reset_peak`].
pub fn peak() -> usize {
    PEAK.load(Ordering::SeqCst)
}
