//! The multiply-adds of the engine's matrix products, counted on the thread that does them,
//! so a benchmark can put its time next to the exact amount of work it did (two floating-point
//! operations per multiply-add). One addition per product call: a layer's forward or backward,
//! never an element.
//!
//! Only real products count. The bias gradient's column sums go through the product kernel
//! with a row of ones (the matrix products' `col_sum`); those multiplications by 1 are
//! additions and are left out.

use std::cell::Cell;

thread_local! {
    static MULTIPLY_ADDS: Cell<u64> = const { Cell::new(0) };
}

/// The multiply-adds that this thread's matrix products have done since it started.
pub fn multiply_adds() -> u64 {
    MULTIPLY_ADDS.with(Cell::get)
}

/// Adds `n` multiply-adds to this thread's count.
#[inline]
pub(crate) fn add(n: usize) {
    MULTIPLY_ADDS.with(|c| c.set(c.get().wrapping_add(n as u64)));
}
