//! A global allocator that counts each thread's allocations, for the tests that check a hot
//! path allocates nothing (tests run on several threads at once, so counts are per thread).
//! A test binary gets it with `mod common;` and `use common::counting_alloc::allocations;`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

fn count(size: usize) {
    // `try_with`: the thread-locals may already be gone while a thread shuts down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
    let _ = LARGEST.try_with(|c| c.set(c.get().max(size)));
}

struct Counting;

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count(layout.size());
        System.alloc(layout)
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // The system's zeroed memory, not the default alloc-then-write: large zeroed buffers
        // must stay untouched pages, as they are outside the tests.
        count(layout.size());
        System.alloc_zeroed(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count(new_size);
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations (and reallocations) this thread has made so far.
#[allow(dead_code)] // not every test binary that sizes allocations counts them
pub fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

/// The largest single allocation this thread has asked for since the last call, in bytes.
#[allow(dead_code)] // not every test binary that counts allocations sizes them
pub fn take_largest() -> usize {
    LARGEST.with(|c| c.replace(0))
}
