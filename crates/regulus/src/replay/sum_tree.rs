//! A sum tree (with a min tree beside it) over `n` non-negative values: set a value and find
//! the slot that holds a given prefix sum in O(log n), read the total and the minimum in O(1).
//!
//! f64 throughout, and every update recomputes each ancestor as the sum of its two children
//! rather than adding a delta, so rounding never accumulates: after any sequence of updates
//! each node equals what building the tree from the current leaves would give, which is
//! also what makes a reloaded tree bit-identical to the saved one.

/// Sum and min over a power-of-two number of leaves; node 1 is the root and node `k` has
/// children `2k` and `2k + 1`, so leaf `i` is node `leaves + i`.
#[derive(Clone, Debug)]
pub struct SumTree {
    len: usize,
    leaves: usize,
    sum: Vec<f64>,
    min: Vec<f64>,
}

impl SumTree {
    /// A tree of `len` slots (`len` ≥ 1), all unset: they add 0 to the total and +∞ to the
    /// minimum, so that the minimum is over the slots a replay buffer has filled.
    pub fn new(len: usize) -> Self {
        assert!(len >= 1, "a sum tree needs at least one slot");
        let leaves = len.next_power_of_two();
        Self { len, leaves, sum: vec![0.0; 2 * leaves], min: vec![f64::INFINITY; 2 * leaves] }
    }

    /// The number of slots.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always false: a tree has at least one slot.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Sets slot `i` to `value` (finite, ≥ 0).
    pub fn set(&mut self, i: usize, value: f64) {
        assert!(i < self.len, "sum tree slot {i} out of range 0..{}", self.len);
        debug_assert!(value.is_finite() && value >= 0.0, "sum tree value {value}");
        let mut k = self.leaves + i;
        self.sum[k] = value;
        self.min[k] = value;
        while k > 1 {
            k /= 2;
            self.sum[k] = self.sum[2 * k] + self.sum[2 * k + 1];
            self.min[k] = self.min[2 * k].min(self.min[2 * k + 1]);
        }
    }

    /// The value of slot `i`.
    pub fn get(&self, i: usize) -> f64 {
        self.sum[self.leaves + i]
    }

    /// The sum of all slots.
    pub fn total(&self) -> f64 {
        self.sum[1]
    }

    /// The smallest value of the slots set so far (+∞ if none).
    pub fn min(&self) -> f64 {
        self.min[1]
    }

    /// The slot `i` with `prefix(i) ≤ u < prefix(i) + value(i)`, where `prefix(i)` is the sum
    /// of slots before `i`, for `u` in `[0, total)`.
    ///
    /// Never returns a zero-valued slot while the total is positive: rounding can make a node
    /// a hair larger than the true sum of its children, so a `u` near the end may overshoot
    /// the left child and find an empty right one; the descent then stays left.
    pub fn find(&self, mut u: f64) -> usize {
        let mut k = 1;
        while k < self.leaves {
            let left = 2 * k;
            if u < self.sum[left] || self.sum[left + 1] <= 0.0 {
                k = left;
            } else {
                u -= self.sum[left];
                k = left + 1;
            }
        }
        k - self.leaves
    }
}

#[cfg(test)]
mod tests {
    use super::SumTree;

    #[test]
    fn total_min_and_find_match_a_linear_scan() {
        let values = [0.5, 0.0, 2.0, 1.25, 3.0];
        let mut t = SumTree::new(values.len());
        for (i, &v) in values.iter().enumerate() {
            t.set(i, v);
        }
        assert_eq!(t.total(), 6.75);
        assert_eq!(t.min(), 0.0);
        let mut partial = SumTree::new(6);
        assert_eq!(partial.min(), f64::INFINITY);
        partial.set(2, 4.0);
        assert_eq!(partial.min(), 4.0);
        let mut prefix = 0.0;
        for (i, &v) in values.iter().enumerate() {
            if v > 0.0 {
                assert_eq!(t.find(prefix), i);
                assert_eq!(t.find(prefix + v * 0.999), i);
            }
            prefix += v;
        }
        // At or beyond the total, the last non-empty slot, never an unused leaf.
        assert_eq!(t.find(6.75), 4);
        assert_eq!(t.find(100.0), 4);
        t.set(1, 0.25);
        assert_eq!(t.min(), 0.25);
    }

    #[test]
    fn updates_leave_no_drift() {
        let n = 1000;
        let mut t = SumTree::new(n);
        let mut x = 0.1f64;
        for step in 0..100_000 {
            x = (x * 3.7 + 0.31).fract();
            t.set(step % n, x * 1e3);
        }
        let mut fresh = SumTree::new(n);
        for i in 0..n {
            fresh.set(i, t.get(i));
        }
        assert_eq!(t.total().to_bits(), fresh.total().to_bits());
    }
}
