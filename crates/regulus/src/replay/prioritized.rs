//! Prioritized experience replay (Schaul et al. 2016; survey §3.2, eqs. 5–6), in its two
//! variants:
//!
//! * **proportional** — p_i = |δ_i| + ε, P(i) = p_i^α / Σ_k p_k^α, drawn with a [`SumTree`];
//! * **rank-based** — p_i = 1 / rank(i), rank 1 the largest |δ|, P(i) = rank(i)^−α / Σ_k k^−α
//!   (eq. 5), drawn by inverting the cumulative sum of k^−α.
//!
//! Both follow the same steps (Schaul et al., Algorithm 1):
//!
//! 1. a new transition gets p = max priority so far (1 before any update), so that it is
//!    likely replayed at least once;
//! 2. `sample` splits [0, Σ) into `batch_size` segments of equal mass and draws one
//!    transition from each (stratified sampling: every row of a batch has the marginal law
//!    P(i), with less variance than independent draws);
//! 3. each drawn transition gets w_i = (N·P(i))^−β / max_j w_j (eq. 6), the maximum over every
//!    stored transition, i.e. w_i = (P_min / P(i))^β;
//! 4. β rises linearly from `beta0` to 1 over `beta_steps` calls of `sample`, then stays at 1;
//! 5. the agent hands the batch's new TD errors to `update_priorities`.
//!
//! ## The rank-based approximation
//! Keeping an exact ranking costs O(N) per change; Schaul et al. used a binary heap as an
//! approximately sorted array. Here the ranking is an array sorted by priority, rebuilt
//! lazily:
//! * transitions pushed since the last rebuild hold ranks 1, 2, … in push order — where
//!   they belong, since each carries the maximum priority of its time;
//! * all others keep the rank they had at the last rebuild, even after `update_priorities`
//!   changed their priority; an overwritten slot's old place in the order now stands for
//!   the new transition there (which is therefore also among the top ranks), and as many
//!   ranks at the bottom go undrawn until the next rebuild;
//! * once `rank_stale_fraction` (default 5%) of the stored transitions have such a stale
//!   rank, the next `sample` rebuilds the order: the changed transitions are sorted and
//!   merged into the unchanged ones, O(N + C log C) for C changes.
//!
//! With `rank_stale_fraction = 0` the ranking is exact at every draw. Given the ranks, the
//! draw is exact: the cumulative sums of k^−α are computed once for every possible N, and a
//! stratified uniform number is located in them by binary search. The IS weight of a draw
//! uses the rank it was drawn at, w = (rank / N)^{αβ}.

use std::io::{Read, Write};

use rand::Rng;
use rand_pcg::Pcg64Mcg;

use super::storage::{
    check_dims, expect_header, read_exact, read_f64, read_f64s, read_u32s, read_u64, read_u64s, read_usize,
    store_methods, write_f64, write_f64s, write_header, write_u32s, write_u64, write_u64s, zero_extended,
    Kind, Storage,
};
use super::{Batch, PrioritizedConfig, ReplayBuffer, ReplayError, SumTree};

/// A priority raised to α, kept inside [MIN_POSITIVE, 1e290]: never zero, so every stored
/// transition stays drawable and P_min > 0; never so large that the sum over up to 2^32
/// slots overflows.
fn leaf(p: f64, alpha: f64) -> f64 {
    p.powf(alpha).clamp(f64::MIN_POSITIVE, 1e290)
}

/// p = |δ| + ε.
fn priority(index: usize, td_error: f32, epsilon: f64) -> f64 {
    assert!(
        td_error.is_finite(),
        "update_priorities: the TD error of slot {index} is {td_error}; the critic has diverged"
    );
    td_error.abs() as f64 + epsilon
}

fn check_update(len: usize, indices: &[usize], td_errors: &[f32]) {
    assert_eq!(
        indices.len(),
        td_errors.len(),
        "update_priorities: {} indices but {} TD errors",
        indices.len(),
        td_errors.len()
    );
    if let Some(&i) = indices.iter().find(|&&i| i >= len) {
        panic!("update_priorities: slot {i} is not stored (the buffer holds {len})");
    }
}

/// What both prioritized kinds keep besides their transitions and their priority structure:
/// the settings, the position in the β schedule (step 4) and the priority new transitions
/// get (step 1).
#[derive(Clone, Debug)]
pub struct PriorityState {
    config: PrioritizedConfig,
    /// `sample` calls so far: the position in the β schedule.
    calls: u64,
    /// The largest p = |δ| + ε ever given (1 before the first update), for new transitions.
    max_priority: f64,
}

impl PriorityState {
    fn new(config: PrioritizedConfig) -> Result<Self, ReplayError> {
        config.validate()?;
        Ok(Self { config, calls: 0, max_priority: 1.0 })
    }

    /// The settings.
    pub fn config(&self) -> &PrioritizedConfig {
        &self.config
    }

    /// The β the next `sample` uses: linear from β0 to 1 over `beta_steps` calls.
    pub fn beta(&self) -> f64 {
        let c = &self.config;
        if self.calls >= c.beta_steps {
            1.0
        } else {
            c.beta0 + (1.0 - c.beta0) * self.calls as f64 / c.beta_steps as f64
        }
    }

    /// How many times `sample` has been called.
    pub fn sample_calls(&self) -> u64 {
        self.calls
    }

    /// The priority new transitions get.
    pub fn max_priority(&self) -> f64 {
        self.max_priority
    }

    /// This `sample` call's β; the schedule moves on.
    fn next_beta(&mut self) -> f64 {
        let beta = self.beta();
        self.calls = self.calls.saturating_add(1);
        beta
    }

    /// The new priorities p = |δ| + ε of the slots `indices` (step 5), checked against the
    /// `len` stored slots; the maximum follows them.
    fn updates<'a>(
        &'a mut self,
        len: usize,
        indices: &'a [usize],
        td_errors: &'a [f32],
    ) -> impl Iterator<Item = (usize, f64)> + 'a {
        check_update(len, indices, td_errors);
        indices.iter().zip(td_errors).map(move |(&i, &td)| {
            let p = priority(i, td, self.config.epsilon);
            self.max_priority = self.max_priority.max(p);
            (i, p)
        })
    }

    /// The part of the file both kinds write after the transitions.
    fn write(&self, w: &mut dyn Write) -> std::io::Result<()> {
        let c = &self.config;
        write_f64(w, c.alpha)?;
        write_f64(w, c.beta0)?;
        write_u64(w, c.beta_steps)?;
        write_f64(w, c.epsilon)?;
        write_f64(w, c.rank_stale_fraction)?;
        write_u64(w, self.calls)?;
        write_f64(w, self.max_priority)
    }

    fn read(r: &mut dyn Read) -> Result<Self, ReplayError> {
        let config = PrioritizedConfig {
            alpha: read_f64(r, "alpha")?,
            beta0: read_f64(r, "beta0")?,
            beta_steps: read_u64(r, "beta_steps")?,
            epsilon: read_f64(r, "epsilon")?,
            rank_stale_fraction: read_f64(r, "rank_stale_fraction")?,
        };
        config.validate().map_err(|e| ReplayError::Corrupt(e.to_string()))?;
        let calls = read_u64(r, "the number of sample calls")?;
        let max_priority = read_f64(r, "the maximum priority")?;
        check_priority(max_priority, "the maximum priority")?;
        Ok(Self { config, calls, max_priority })
    }
}

fn check_priority(p: f64, what: &str) -> Result<(), ReplayError> {
    if p.is_finite() && p > 0.0 {
        Ok(())
    } else {
        Err(ReplayError::Corrupt(format!("{what} is {p}, not a finite positive number")))
    }
}

// ---------------------------------------------------------------------------------------
// Proportional
// ---------------------------------------------------------------------------------------

/// Proportional prioritized replay: P(i) ∝ (|δ_i| + ε)^α, stratified draws from a sum tree.
///
/// Its file section after the common state is the tree's leaves p_i^α of the stored slots
/// (`f64`), from which the tree is rebuilt bit-identically.
#[derive(Clone, Debug)]
pub struct ProportionalReplay {
    store: Storage,
    state: PriorityState,
    /// p_i^α per slot; the total and the minimum give the normalisers of P and w.
    tree: SumTree,
}

impl ProportionalReplay {
    /// An empty buffer, refusing a zero capacity or dimension and out-of-range settings.
    pub fn new(
        capacity: usize,
        obs_dim: usize,
        act_dim: usize,
        config: PrioritizedConfig,
    ) -> Result<Self, ReplayError> {
        let state = PriorityState::new(config)?;
        let store = Storage::new(capacity, obs_dim, act_dim)?;
        Ok(Self { store, state, tree: SumTree::new(capacity) })
    }

    /// The settings, the β schedule and the maximum priority.
    pub fn priority_state(&self) -> &PriorityState {
        &self.state
    }

    /// P(i) of stored slot `i` under the current priorities.
    pub fn probability(&self, i: usize) -> f64 {
        assert!(i < self.store.len, "slot {i} is not stored (the buffer holds {})", self.store.len);
        self.tree.get(i) / self.tree.total()
    }

    pub(crate) fn read_body(r: &mut dyn Read) -> Result<Self, ReplayError> {
        let store = Storage::read(r)?;
        let state = PriorityState::read(r)?;
        let leaves = read_f64s(r, store.len, store.len, "the priorities")?;
        let mut tree = SumTree::new(store.capacity);
        for (i, &v) in leaves.iter().enumerate() {
            check_priority(v, "a priority")?;
            tree.set(i, v);
        }
        Ok(Self { store, state, tree })
    }
}

impl ReplayBuffer for ProportionalReplay {
    store_methods!(Kind::Proportional);

    fn push(&mut self, obs: &[f32], action: &[f32], reward: f32, next_obs: &[f32], terminated: bool) {
        // Step 1: the new transition carries the maximum priority.
        let i = self.store.push(obs, action, reward, next_obs, terminated);
        self.tree.set(i, leaf(self.state.max_priority, self.state.config.alpha));
    }

    fn sample(&mut self, rng: &mut Pcg64Mcg, batch: &mut Batch) {
        self.store.check_sample(batch);
        // Step 4: this call's β, then advance the schedule.
        let beta = self.state.next_beta();
        // Step 2: one draw from each of `batch_size` segments of equal mass.
        let total = self.tree.total();
        let segment = total / batch.batch_size() as f64;
        // Step 3: w_i / max_j w_j = (P_min / P_i)^β, and P_min / P_i = min leaf / leaf i.
        let min = self.tree.min();
        for k in 0..batch.batch_size() {
            let u = (k as f64 + rng.random::<f64>()) * segment;
            let i = self.tree.find(u);
            self.store.copy_to(i, batch, k);
            batch.weights[k] = (min / self.tree.get(i)).powf(beta) as f32;
        }
    }

    fn update_priorities(&mut self, indices: &[usize], td_errors: &[f32]) {
        // Step 5.
        let alpha = self.state.config.alpha;
        for (i, p) in self.state.updates(self.store.len, indices, td_errors) {
            self.tree.set(i, leaf(p, alpha));
        }
    }

    fn save(&self, w: &mut dyn Write) -> std::io::Result<()> {
        write_header(w, Kind::Proportional)?;
        self.store.write(w)?;
        self.state.write(w)?;
        let leaves: Vec<f64> = (0..self.store.len).map(|i| self.tree.get(i)).collect();
        write_f64s(w, &leaves)
    }
}

// ---------------------------------------------------------------------------------------
// Rank-based
// ---------------------------------------------------------------------------------------

/// Per-slot flags of the rank order; a slot with none is where the last rebuild put it.
/// Listed in `fresh`: pushed since the last rebuild.
const IN_FRESH: u8 = 1;
/// Listed in `dirty`: in `sorted` and its priority changed since the last rebuild.
const IN_DIRTY: u8 = 2;
/// Counted in `stale`: its rank position no longer reflects its priority.
const STALE: u8 = 4;

/// Sort key of a slot: descending priority, then ascending slot, packed so that the order
/// is a plain `u64` comparison (for positive floats the bit pattern grows with the value)
/// and the slot can be read back from the low half. f32 precision is ample to rank TD
/// errors that came from f32 networks.
fn sort_key(p: f64, slot: usize) -> u64 {
    (((!(p as f32).to_bits()) as u64) << 32) | slot as u64
}

fn key_slot(key: u64) -> usize {
    (key & 0xffff_ffff) as usize
}

/// Rank-based prioritized replay: P(i) ∝ rank(i)^−α (survey eq. 5), with the lazily rebuilt
/// ranking described in the module docs.
///
/// Its file section after the common state is the priorities p_i of the stored slots
/// (`f64`), then the sorted order (count `u64`, keys `u64`: the high half the bit-inverted
/// f32 priority, the low half the slot), the slots pushed since the last rebuild (count,
/// `u32`s), the sorted slots whose priority changed since then (count, `u32`s), and a flag
/// byte per stored slot (1 new, 2 updated, 4 rank stale).
#[derive(Clone, Debug)]
pub struct RankReplay {
    store: Storage,
    state: PriorityState,
    /// p_i = |δ_i| + ε per slot; only the order matters.
    priorities: Vec<f64>,
    /// `cumulative[r] = Σ_{k=1}^{r+1} k^−α`, for every buffer size up to the capacity.
    cumulative: Vec<f64>,
    /// Every `BLOCK`-th entry of `cumulative` (the last of each block): small enough to stay
    /// in cache, it narrows each search to one block, which cuts the cache misses of a draw
    /// from a 1M-entry table by about four.
    coarse: Vec<f64>,
    /// Sort keys of the slots stored at the last rebuild, best first.
    sorted: Vec<u64>,
    /// Slots pushed since the last rebuild, in push order: ranks 1, 2, ….
    fresh: Vec<u32>,
    /// Slots in `sorted` whose priority changed since the last rebuild.
    dirty: Vec<u32>,
    /// `IN_FRESH | IN_DIRTY | STALE` flags per slot.
    flags: Vec<u8>,
    /// Slots flagged STALE: updated since the last rebuild, or overwritten while in `sorted`.
    stale: usize,
    /// Scratch for the changed keys of a rebuild (preallocated, so no rebuild allocates).
    scratch: Vec<u64>,
}

impl RankReplay {
    /// An empty buffer, refusing a zero capacity or dimension and out-of-range settings.
    pub fn new(
        capacity: usize,
        obs_dim: usize,
        act_dim: usize,
        config: PrioritizedConfig,
    ) -> Result<Self, ReplayError> {
        let state = PriorityState::new(config)?;
        let store = Storage::new(capacity, obs_dim, act_dim)?;
        let cumulative = cumulative(capacity, state.config.alpha);
        Ok(Self {
            coarse: coarse(&cumulative),
            cumulative,
            state,
            priorities: vec![0.0; capacity],
            sorted: Vec::with_capacity(capacity),
            fresh: Vec::with_capacity(capacity),
            dirty: Vec::with_capacity(capacity),
            flags: vec![0; capacity],
            stale: 0,
            scratch: Vec::with_capacity(capacity),
            store,
        })
    }

    /// The settings, the β schedule and the maximum priority.
    pub fn priority_state(&self) -> &PriorityState {
        &self.state
    }

    /// P of drawing the transition at rank `rank` (1-based) of the current `len()`.
    pub fn rank_probability(&self, rank: usize) -> f64 {
        let n = self.store.len;
        assert!((1..=n).contains(&rank), "rank {rank} outside 1..={n}");
        (rank as f64).powf(-self.state.config.alpha) / self.cumulative[n - 1]
    }

    /// Rebuilds the order now rather than when `rank_stale_fraction` is reached.
    pub fn rebuild_order(&mut self) {
        // The changed slots, sorted among themselves.
        self.scratch.clear();
        for &s in &self.fresh {
            self.scratch.push(sort_key(self.priorities[s as usize], s as usize));
        }
        for &s in &self.dirty {
            // A slot both updated and then overwritten is already among the fresh ones.
            if self.flags[s as usize] & IN_FRESH == 0 {
                self.scratch.push(sort_key(self.priorities[s as usize], s as usize));
            }
        }
        self.scratch.sort_unstable();
        // The unchanged ones keep their order: compact them to the front...
        let mut clean = 0;
        for j in 0..self.sorted.len() {
            let key = self.sorted[j];
            if self.flags[key_slot(key)] == 0 {
                self.sorted[clean] = key;
                clean += 1;
            }
        }
        // ...and merge the changed ones in from the back, where the room is.
        let changed = self.scratch.len();
        debug_assert_eq!(clean + changed, self.store.len);
        self.sorted.resize(clean + changed, 0);
        let (mut i, mut j) = (clean, changed);
        while j > 0 {
            if i > 0 && self.sorted[i - 1] > self.scratch[j - 1] {
                self.sorted[i + j - 1] = self.sorted[i - 1];
                i -= 1;
            } else {
                self.sorted[i + j - 1] = self.scratch[j - 1];
                j -= 1;
            }
        }
        for &s in self.fresh.iter().chain(&self.dirty) {
            self.flags[s as usize] = 0;
        }
        self.fresh.clear();
        self.dirty.clear();
        self.stale = 0;
    }

    fn rebuild_if_stale(&mut self) {
        if self.stale > 0
            && self.stale as f64 >= self.state.config.rank_stale_fraction * self.store.len as f64
        {
            self.rebuild_order();
        }
    }

    /// The slot at 0-based rank position `r`.
    #[inline]
    fn slot_at(&self, r: usize) -> usize {
        let m = self.fresh.len();
        if r < m {
            self.fresh[r] as usize
        } else {
            key_slot(self.sorted[r - m])
        }
    }

    pub(crate) fn read_body(r: &mut dyn Read) -> Result<Self, ReplayError> {
        let store = Storage::read(r)?;
        let state = PriorityState::read(r)?;
        let (n, capacity) = (store.len, store.capacity);
        let priorities = read_f64s(r, n, capacity, "the priorities")?;
        for &p in &priorities[..n] {
            check_priority(p, "a priority")?;
        }
        let corrupt = |what: &str| ReplayError::Corrupt(format!("the rank order is inconsistent: {what}"));

        let count = read_usize(r, "the size of the rank order")?;
        if count > n {
            return Err(corrupt("it has more entries than stored transitions"));
        }
        let mut sorted = read_u64s(r, count, count, "the rank order")?;
        // The order holds exactly the slots 0..count (slots fill in order), strictly ascending.
        let mut seen = vec![false; count];
        for (j, &key) in sorted.iter().enumerate() {
            let s = key_slot(key);
            if s >= count || seen[s] || (j > 0 && sorted[j - 1] >= key) {
                return Err(corrupt("the sorted order is not a sorted permutation"));
            }
            seen[s] = true;
        }
        sorted.reserve_exact(capacity - count);

        let n_fresh = read_usize(r, "the number of new transitions")?;
        if n_fresh > n {
            return Err(corrupt("more new transitions than stored ones"));
        }
        let mut fresh = read_u32s(r, n_fresh, n_fresh, "the new transitions")?;
        fresh.reserve_exact(capacity - n_fresh);
        let n_dirty = read_usize(r, "the number of updated transitions")?;
        if n_dirty > count {
            return Err(corrupt("more updated transitions than sorted ones"));
        }
        let mut dirty = read_u32s(r, n_dirty, n_dirty, "the updated transitions")?;
        dirty.reserve_exact(capacity - n_dirty);
        let mut flags = vec![0u8; n];
        read_exact(r, &mut flags, "the rank flags")?;
        let flags = zero_extended(flags, capacity);

        // The flags and the lists must agree exactly, or a rebuild would lose or repeat slots.
        let mut listed = vec![0u8; n];
        for &s in &fresh {
            let s = s as usize;
            if s >= n || flags[s] & IN_FRESH == 0 || listed[s] & IN_FRESH != 0 {
                return Err(corrupt("a new slot is out of range, unflagged or listed twice"));
            }
            listed[s] |= IN_FRESH;
        }
        for &s in &dirty {
            let s = s as usize;
            if s >= count || flags[s] & IN_DIRTY == 0 || listed[s] & IN_DIRTY != 0 {
                return Err(corrupt("an updated slot is out of range, unflagged or listed twice"));
            }
            listed[s] |= IN_DIRTY;
        }
        for (s, (&f, &l)) in flags[..n].iter().zip(&listed).enumerate() {
            let stale_unlisted = f & STALE != 0 && l == 0;
            // Slots fill in order, so those stored since the last rebuild are all new.
            if f > (IN_FRESH | IN_DIRTY | STALE)
                || f & !STALE != l
                || stale_unlisted
                || (s >= count && l != IN_FRESH)
            {
                return Err(corrupt("a slot's flags disagree with the lists"));
            }
        }
        let stale = flags[..n].iter().filter(|&&f| f & STALE != 0).count();
        let cumulative = cumulative(capacity, state.config.alpha);
        Ok(Self {
            coarse: coarse(&cumulative),
            cumulative,
            state,
            priorities,
            sorted,
            fresh,
            dirty,
            flags,
            stale,
            scratch: Vec::with_capacity(capacity),
            store,
        })
    }
}

/// Flags slot `s` STALE, counting it once.
fn mark_stale(flags: &mut [u8], stale: &mut usize, s: usize) {
    if flags[s] & STALE == 0 {
        flags[s] |= STALE;
        *stale += 1;
    }
}

/// Entries per block of the two-level search in the rank CDF (64 f64s: 8 cache lines).
const BLOCK: usize = 64;

fn coarse(cumulative: &[f64]) -> Vec<f64> {
    cumulative.iter().skip(BLOCK - 1).step_by(BLOCK).copied().collect()
}

/// The 0-based rank r < n with `cdf[r - 1] ≤ u < cdf[r]` (the last rank if u is beyond).
///
/// Equal to `cdf[..n].partition_point(|&c| c <= u)`: the first block whose last entry
/// exceeds u holds the answer, since all earlier entries are ≤ u.
#[inline]
fn find_rank(cdf: &[f64], coarse: &[f64], n: usize, u: f64) -> usize {
    let j = coarse[..n / BLOCK].partition_point(|&c| c <= u);
    let start = j * BLOCK;
    let end = (start + BLOCK).min(n);
    (start + cdf[start..end].partition_point(|&c| c <= u)).min(n - 1)
}

/// `c[r] = Σ_{k=1}^{r+1} k^−α` for r < `n`: the unnormalised CDF of eq. 5 for every size.
fn cumulative(n: usize, alpha: f64) -> Vec<f64> {
    let mut acc = 0.0;
    (1..=n)
        .map(|k| {
            acc += (k as f64).powf(-alpha);
            acc
        })
        .collect()
}

impl ReplayBuffer for RankReplay {
    store_methods!(Kind::Rank);

    fn push(&mut self, obs: &[f32], action: &[f32], reward: f32, next_obs: &[f32], terminated: bool) {
        // Step 1: maximum priority, hence the top ranks until the next rebuild.
        let s = self.store.push(obs, action, reward, next_obs, terminated);
        self.priorities[s] = self.state.max_priority;
        if self.flags[s] & IN_FRESH == 0 {
            self.flags[s] |= IN_FRESH;
            self.fresh.push(s as u32);
        }
        // Overwriting a sorted slot leaves its old place there stale.
        if s < self.sorted.len() {
            mark_stale(&mut self.flags, &mut self.stale, s);
        }
    }

    fn sample(&mut self, rng: &mut Pcg64Mcg, batch: &mut Batch) {
        self.store.check_sample(batch);
        self.rebuild_if_stale();
        // Step 4.
        let beta = self.state.next_beta();
        // Step 2: stratified draws of a rank from the CDF of eq. 5 for the current N.
        let n = self.store.len;
        let segment = self.cumulative[n - 1] / batch.batch_size() as f64;
        // Step 3: (N·P(r))^−β / (N·P(N))^−β = (r / N)^{αβ}.
        let exponent = self.state.config.alpha * beta;
        for k in 0..batch.batch_size() {
            let u = (k as f64 + rng.random::<f64>()) * segment;
            let r = find_rank(&self.cumulative, &self.coarse, n, u);
            let slot = self.slot_at(r);
            self.store.copy_to(slot, batch, k);
            batch.weights[k] = ((r + 1) as f64 / n as f64).powf(exponent) as f32;
        }
    }

    fn update_priorities(&mut self, indices: &[usize], td_errors: &[f32]) {
        // Step 5: record the new priorities; the order follows at the next rebuild.
        for (s, p) in self.state.updates(self.store.len, indices, td_errors) {
            self.priorities[s] = p;
            if self.flags[s] & (IN_FRESH | IN_DIRTY) == 0 {
                self.flags[s] |= IN_DIRTY;
                self.dirty.push(s as u32);
            }
            mark_stale(&mut self.flags, &mut self.stale, s);
        }
    }

    fn save(&self, w: &mut dyn Write) -> std::io::Result<()> {
        write_header(w, Kind::Rank)?;
        self.store.write(w)?;
        self.state.write(w)?;
        write_f64s(w, &self.priorities[..self.store.len])?;
        write_u64(w, self.sorted.len() as u64)?;
        write_u64s(w, &self.sorted)?;
        write_u64(w, self.fresh.len() as u64)?;
        write_u32s(w, &self.fresh)?;
        write_u64(w, self.dirty.len() as u64)?;
        write_u32s(w, &self.dirty)?;
        w.write_all(&self.flags[..self.store.len])
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64Mcg;

    use super::*;

    /// With `rank_stale_fraction = 0`, at every draw the rank positions list each stored slot
    /// once, in non-increasing priority: the lazy order is then the exact ranking.
    #[test]
    fn the_lazy_order_is_exact_when_rebuilt_on_every_change() {
        let config = PrioritizedConfig { rank_stale_fraction: 0.0, ..PrioritizedConfig::default() };
        let mut buf = RankReplay::new(37, 1, 1, config).unwrap();
        let mut rng = Pcg64Mcg::seed_from_u64(3);
        let mut batch = Batch::new(5, 1, 1);
        for t in 0..400 {
            buf.push(&[t as f32], &[0.0], 0.0, &[0.0], false);
            if t % 3 == 0 {
                buf.sample(&mut rng, &mut batch);
                let n = buf.len();
                let slots: Vec<usize> = (0..n).map(|r| buf.slot_at(r)).collect();
                let mut seen = vec![false; n];
                for &s in &slots {
                    assert!(!seen[s], "slot {s} ranked twice at step {t}");
                    seen[s] = true;
                }
                for w in slots.windows(2) {
                    assert!(buf.priorities[w[0]] >= buf.priorities[w[1]], "step {t}: order broken");
                }
                let td: Vec<f32> = (0..5).map(|_| rng.random::<f32>() * 4.0).collect();
                buf.update_priorities(&batch.indices.clone(), &td);
            }
        }
    }

    #[test]
    fn the_two_level_search_matches_a_plain_binary_search() {
        let cdf = cumulative(1000, 0.7);
        let coarse = coarse(&cdf);
        for n in [1, 2, 63, 64, 65, 127, 128, 129, 500, 1000] {
            let total = cdf[n - 1];
            for i in 0..=2000 {
                let u = total * i as f64 / 2000.0;
                let want = cdf[..n].partition_point(|&c| c <= u).min(n - 1);
                assert_eq!(find_rank(&cdf, &coarse, n, u), want, "n = {n}, u = {u}");
            }
            for &u in &cdf[..n] {
                let want = cdf[..n].partition_point(|&c| c <= u).min(n - 1);
                assert_eq!(find_rank(&cdf, &coarse, n, u), want, "n = {n} at a boundary");
            }
        }
    }

    /// With a lazy order, whatever the pending changes, the rank positions reach only stored
    /// slots and a rebuild restores a permutation.
    #[test]
    fn a_rebuild_after_many_pending_changes_is_a_permutation() {
        let config = PrioritizedConfig { rank_stale_fraction: 1.0, ..PrioritizedConfig::default() };
        let mut buf = RankReplay::new(50, 1, 1, config).unwrap();
        let mut rng = Pcg64Mcg::seed_from_u64(4);
        let mut batch = Batch::new(8, 1, 1);
        for t in 0..500 {
            buf.push(&[t as f32], &[0.0], 0.0, &[0.0], false);
            buf.sample(&mut rng, &mut batch);
            assert!(batch.indices.iter().all(|&i| i < buf.len()));
            let td: Vec<f32> = (0..8).map(|_| rng.random::<f32>()).collect();
            buf.update_priorities(&batch.indices.clone(), &td);
            if t % 97 == 0 {
                buf.rebuild_order();
                let mut slots: Vec<usize> = buf.sorted.iter().map(|&k| key_slot(k)).collect();
                slots.sort_unstable();
                assert_eq!(slots, (0..buf.len()).collect::<Vec<_>>());
                assert!(buf.fresh.is_empty() && buf.dirty.is_empty() && buf.stale == 0);
                assert!(buf.flags.iter().all(|&f| f == 0));
            }
        }
    }
}
