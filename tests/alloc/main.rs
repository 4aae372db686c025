//! Allocation counts of the per-frame paths (DESIGN: "no per-frame allocation, checked").
//!
//! A counting global allocator counts the allocations made by the current thread while a
//! closure runs, so tests running in parallel on other threads do not disturb the count.
//! Each module warms its path up, then asserts the count over 100 further frames.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

mod hri;
mod jitter;
mod robot;

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

fn note() {
    // `try_with`: the allocator also runs while thread-locals are being torn down.
    let _ = COUNTING.try_with(|on| {
        if on.get() {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
    });
}

// SAFETY: every call is forwarded unchanged to the system allocator; the only addition is
// a thread-local counter, which allocates nothing itself (const-initialised `Cell`s).
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Runs `work` and returns how many allocations (and reallocations) this thread made in it.
pub fn allocations_in(work: impl FnOnce()) -> u64 {
    COUNT.with(|c| c.set(0));
    COUNTING.with(|on| on.set(true));
    work();
    COUNTING.with(|on| on.set(false));
    COUNT.with(|c| c.get())
}

#[test]
fn the_counter_sees_an_allocation_and_nothing_else() {
    assert_eq!(allocations_in(|| {}), 0);
    let counted = allocations_in(|| {
        std::hint::black_box(vec![1u8; 64]);
    });
    assert_eq!(counted, 1);
}
