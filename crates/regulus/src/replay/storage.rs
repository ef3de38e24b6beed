//! The ring of transitions every buffer shares, and the little-endian codec of the file
//! format described in the module docs.

use std::io::{self, Read, Write};

use rand::Rng;
use rand_pcg::Pcg64Mcg;

use super::{Batch, ReplayError};

const MAGIC: [u8; 8] = *b"RGRPLAY\0";
const VERSION: u32 = 1;

/// Slot indices are kept as `u32` in the rank order (half the memory of `usize`), so every
/// kind shares that limit and a file's capacity can be checked before anything is allocated.
pub(crate) const MAX_CAPACITY: usize = u32::MAX as usize;

/// The kind tag of the file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    Uniform = 0,
    Proportional = 1,
    Rank = 2,
}

impl Kind {
    pub(crate) fn name(self) -> &'static str {
        match self {
            Kind::Uniform => "uniform",
            Kind::Proportional => "proportional",
            Kind::Rank => "rank",
        }
    }
}

pub(crate) fn write_header(w: &mut dyn Write, kind: Kind) -> io::Result<()> {
    w.write_all(&MAGIC)?;
    w.write_all(&VERSION.to_le_bytes())?;
    w.write_all(&[kind as u8])
}

pub(crate) fn read_header(r: &mut dyn Read) -> Result<Kind, ReplayError> {
    let mut magic = [0u8; 8];
    read_exact(r, &mut magic, "the magic bytes")?;
    if magic != MAGIC {
        return Err(ReplayError::BadMagic);
    }
    let version = read_u32(r, "the format version")?;
    if version != VERSION {
        return Err(ReplayError::UnsupportedVersion { found: version, supported: VERSION });
    }
    let mut tag = [0u8; 1];
    read_exact(r, &mut tag, "the kind tag")?;
    match tag[0] {
        0 => Ok(Kind::Uniform),
        1 => Ok(Kind::Proportional),
        2 => Ok(Kind::Rank),
        t => Err(ReplayError::UnknownKind { tag: t }),
    }
}

/// Reads the header of a file meant for `ReplayBuffer::load` on a buffer of `expected` kind.
pub(crate) fn expect_header(r: &mut dyn Read, expected: Kind) -> Result<(), ReplayError> {
    let found = read_header(r)?;
    if found != expected {
        return Err(ReplayError::KindMismatch { expected: expected.name(), found: found.name() });
    }
    Ok(())
}

pub(crate) fn check_dims(store: &Storage, obs_dim: usize, act_dim: usize) -> Result<(), ReplayError> {
    if store.obs_dim != obs_dim || store.act_dim != act_dim {
        return Err(ReplayError::DimensionMismatch {
            obs_dim,
            act_dim,
            found_obs: store.obs_dim,
            found_act: store.act_dim,
        });
    }
    Ok(())
}

/// The transitions, in preallocated flat arrays indexed by slot; slot `pos` is written next.
#[derive(Clone, Debug)]
pub(crate) struct Storage {
    pub(crate) capacity: usize,
    pub(crate) obs_dim: usize,
    pub(crate) act_dim: usize,
    pub(crate) len: usize,
    pub(crate) pos: usize,
    obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    next_obs: Vec<f32>,
    /// Kept as 0.0 / 1.0 so a batch copies it without a branch.
    terminated: Vec<f32>,
}

fn check_sizes(capacity: usize, obs_dim: usize, act_dim: usize) -> Result<(), ReplayError> {
    if capacity == 0 {
        return Err(ReplayError::ZeroCapacity);
    }
    if obs_dim == 0 {
        return Err(ReplayError::ZeroDimension { what: "obs_dim" });
    }
    if act_dim == 0 {
        return Err(ReplayError::ZeroDimension { what: "act_dim" });
    }
    // One row is 2·obs_dim + act_dim + 2 f32s; refuse sizes whose byte count overflows
    // rather than wrapping into a small allocation, or that the machine cannot hold.
    let row = obs_dim.saturating_mul(2).saturating_add(act_dim).saturating_add(2);
    let in_memory = usize::try_from(crate::memory::limit() / 4).unwrap_or(usize::MAX) / row;
    let max = (isize::MAX as usize / 4 / row).min(MAX_CAPACITY).min(in_memory);
    if capacity > max {
        return Err(ReplayError::CapacityTooLarge { capacity, max });
    }
    Ok(())
}

impl Storage {
    pub(crate) fn new(capacity: usize, obs_dim: usize, act_dim: usize) -> Result<Self, ReplayError> {
        check_sizes(capacity, obs_dim, act_dim)?;
        // `vec![0.0; n]` comes from zeroed pages the OS maps on first touch, so a large
        // capacity costs memory only as it fills.
        Ok(Self {
            capacity,
            obs_dim,
            act_dim,
            len: 0,
            pos: 0,
            obs: vec![0.0; capacity * obs_dim],
            actions: vec![0.0; capacity * act_dim],
            rewards: vec![0.0; capacity],
            next_obs: vec![0.0; capacity * obs_dim],
            terminated: vec![0.0; capacity],
        })
    }

    /// Writes the transition into slot `pos` and returns that slot.
    pub(crate) fn push(
        &mut self,
        obs: &[f32],
        action: &[f32],
        reward: f32,
        next_obs: &[f32],
        terminated: bool,
    ) -> usize {
        let (od, ad) = (self.obs_dim, self.act_dim);
        assert_eq!(obs.len(), od, "push: obs has {} values, the replay buffer stores {od}", obs.len());
        assert_eq!(
            next_obs.len(),
            od,
            "push: next_obs has {} values, the replay buffer stores {od}",
            next_obs.len()
        );
        assert_eq!(
            action.len(),
            ad,
            "push: action has {} values, the replay buffer stores {ad}",
            action.len()
        );
        let i = self.pos;
        self.obs[i * od..(i + 1) * od].copy_from_slice(obs);
        self.next_obs[i * od..(i + 1) * od].copy_from_slice(next_obs);
        self.actions[i * ad..(i + 1) * ad].copy_from_slice(action);
        self.rewards[i] = reward;
        self.terminated[i] = if terminated { 1.0 } else { 0.0 };
        self.pos = if i + 1 == self.capacity { 0 } else { i + 1 };
        self.len = (self.len + 1).min(self.capacity);
        i
    }

    /// Copies slot `i` into row `k` of the batch (all but the weight).
    #[inline]
    pub(crate) fn copy_to(&self, i: usize, batch: &mut Batch, k: usize) {
        let (od, ad) = (self.obs_dim, self.act_dim);
        batch.obs[k * od..(k + 1) * od].copy_from_slice(&self.obs[i * od..(i + 1) * od]);
        batch.next_obs[k * od..(k + 1) * od].copy_from_slice(&self.next_obs[i * od..(i + 1) * od]);
        batch.actions[k * ad..(k + 1) * ad].copy_from_slice(&self.actions[i * ad..(i + 1) * ad]);
        batch.rewards[k] = self.rewards[i];
        batch.terminated[k] = self.terminated[i];
        batch.indices[k] = i;
    }

    /// Fills every row of `batch` with a slot drawn uniformly with replacement, weight 1.
    ///
    /// The slots are drawn first (in the same order, so the same ones) and their rows asked
    /// of memory before any is copied: a buffer of 50k CartPole transitions is 2 MB, beyond
    /// L2, and copying row by row waited on each row's cache misses in turn.
    pub(crate) fn sample_uniform(&self, rng: &mut Pcg64Mcg, batch: &mut Batch) {
        self.check_sample(batch);
        for k in 0..batch.batch_size() {
            let i = rng.random_range(0..self.len);
            batch.indices[k] = i;
            self.prefetch(i);
        }
        for k in 0..batch.batch_size() {
            self.copy_to(batch.indices[k], batch, k);
        }
        batch.weights.fill(1.0);
    }

    /// Asks for slot `i`'s rows to be brought into the cache (a hint: nothing is read).
    fn prefetch(&self, i: usize) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            let (od, ad) = (self.obs_dim, self.act_dim);
            let rows = [
                self.obs[i * od..].as_ptr(),
                self.next_obs[i * od..].as_ptr(),
                self.actions[i * ad..].as_ptr(),
                self.rewards[i..].as_ptr(),
                self.terminated[i..].as_ptr(),
            ];
            for row in rows {
                // SAFETY: a prefetch reads nothing and cannot fault; SSE is part of x86-64.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(row.cast::<i8>()) };
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = i;
    }

    /// Panics with a clear message unless a draw is possible into `batch`.
    pub(crate) fn check_sample(&self, batch: &Batch) {
        assert!(
            self.len > 0,
            "cannot sample from an empty replay buffer: push at least one transition first"
        );
        batch.check_shape(self.obs_dim, self.act_dim);
    }

    pub(crate) fn write(&self, w: &mut dyn Write) -> io::Result<()> {
        for v in [self.capacity, self.obs_dim, self.act_dim, self.len, self.pos] {
            w.write_all(&(v as u64).to_le_bytes())?;
        }
        let n = self.len;
        write_f32s(w, &self.obs[..n * self.obs_dim])?;
        write_f32s(w, &self.actions[..n * self.act_dim])?;
        write_f32s(w, &self.rewards[..n])?;
        write_f32s(w, &self.next_obs[..n * self.obs_dim])?;
        let flags: Vec<u8> = self.terminated[..n].iter().map(|&t| (t != 0.0) as u8).collect();
        w.write_all(&flags)
    }

    pub(crate) fn read(r: &mut dyn Read) -> Result<Self, ReplayError> {
        let capacity = read_usize(r, "the capacity")?;
        let obs_dim = read_usize(r, "obs_dim")?;
        let act_dim = read_usize(r, "act_dim")?;
        let len = read_usize(r, "the length")?;
        let pos = read_usize(r, "the write position")?;
        check_sizes(capacity, obs_dim, act_dim).map_err(|e| ReplayError::Corrupt(e.to_string()))?;
        if len > capacity {
            return Err(ReplayError::Corrupt(format!("length {len} exceeds capacity {capacity}")));
        }
        // Slots fill in order, so until the ring wraps the write position is the length.
        if (len < capacity && pos != len) || pos >= capacity {
            return Err(ReplayError::Corrupt(format!(
                "write position {pos} is impossible for length {len} and capacity {capacity}"
            )));
        }
        // Read the stored rows before reserving the rest of the capacity, so a truncated or
        // damaged file fails with memory in proportion to what it really holds; the rest is
        // zeroed by the system and costs memory only as it fills.
        let obs = read_f32s(r, len * obs_dim, capacity * obs_dim, "the observations")?;
        let actions = read_f32s(r, len * act_dim, capacity * act_dim, "the actions")?;
        let rewards = read_f32s(r, len, capacity, "the rewards")?;
        let next_obs = read_f32s(r, len * obs_dim, capacity * obs_dim, "the next observations")?;
        let mut flags = vec![0u8; len];
        read_exact(r, &mut flags, "the terminated flags")?;
        if let Some(b) = flags.iter().find(|&&b| b > 1) {
            return Err(ReplayError::Corrupt(format!("a terminated flag is {b}, not 0 or 1")));
        }
        let terminated = zero_extended(flags.iter().map(|&b| b as f32).collect(), capacity);
        Ok(Self { capacity, obs_dim, act_dim, len, pos, obs, actions, rewards, next_obs, terminated })
    }
}

/// Bytes per chunk when encoding arrays: large enough that an unbuffered writer sees few
/// calls, small enough to live on the stack.
const CHUNK: usize = 8192;

/// Writes `xs` little-endian, `N` bytes each, through a stack buffer.
fn write_le<T: Copy, const N: usize>(
    w: &mut dyn Write,
    xs: &[T],
    to_le: impl Fn(T) -> [u8; N],
) -> io::Result<()> {
    let mut buf = [0u8; CHUNK];
    for chunk in xs.chunks(CHUNK / N) {
        for (b, x) in buf.chunks_exact_mut(N).zip(chunk) {
            b.copy_from_slice(&to_le(*x));
        }
        w.write_all(&buf[..chunk.len() * N])?;
    }
    Ok(())
}

pub(crate) fn write_f32s(w: &mut dyn Write, xs: &[f32]) -> io::Result<()> {
    write_le(w, xs, f32::to_le_bytes)
}

pub(crate) fn write_f64s(w: &mut dyn Write, xs: &[f64]) -> io::Result<()> {
    write_le(w, xs, f64::to_le_bytes)
}

pub(crate) fn write_u64s(w: &mut dyn Write, xs: &[u64]) -> io::Result<()> {
    write_le(w, xs, u64::to_le_bytes)
}

pub(crate) fn write_u32s(w: &mut dyn Write, xs: &[u32]) -> io::Result<()> {
    write_le(w, xs, u32::to_le_bytes)
}

pub(crate) fn write_u64(w: &mut dyn Write, v: u64) -> io::Result<()> {
    w.write_all(&v.to_le_bytes())
}

pub(crate) fn write_f64(w: &mut dyn Write, v: f64) -> io::Result<()> {
    w.write_all(&v.to_le_bytes())
}

pub(crate) fn read_exact(r: &mut dyn Read, buf: &mut [u8], what: &'static str) -> Result<(), ReplayError> {
    r.read_exact(buf).map_err(|e| match e.kind() {
        io::ErrorKind::UnexpectedEof => ReplayError::Truncated { what },
        _ => ReplayError::Io(e),
    })
}

pub(crate) fn read_u32(r: &mut dyn Read, what: &'static str) -> Result<u32, ReplayError> {
    let mut b = [0u8; 4];
    read_exact(r, &mut b, what)?;
    Ok(u32::from_le_bytes(b))
}

pub(crate) fn read_u64(r: &mut dyn Read, what: &'static str) -> Result<u64, ReplayError> {
    let mut b = [0u8; 8];
    read_exact(r, &mut b, what)?;
    Ok(u64::from_le_bytes(b))
}

pub(crate) fn read_usize(r: &mut dyn Read, what: &'static str) -> Result<usize, ReplayError> {
    let v = read_u64(r, what)?;
    usize::try_from(v).map_err(|_| ReplayError::Corrupt(format!("{what} = {v} does not fit this machine")))
}

pub(crate) fn read_f64(r: &mut dyn Read, what: &'static str) -> Result<f64, ReplayError> {
    Ok(f64::from_bits(read_u64(r, what)?))
}

/// The [`ReplayBuffer`](super::ReplayBuffer) methods every kind answers from its transition
/// ring `self.store` alone, and `load`, which differs only by the kind tag `$kind`.
macro_rules! store_methods {
    ($kind:expr) => {
        fn len(&self) -> usize {
            self.store.len
        }

        fn capacity(&self) -> usize {
            self.store.capacity
        }

        fn obs_dim(&self) -> usize {
            self.store.obs_dim
        }

        fn act_dim(&self) -> usize {
            self.store.act_dim
        }

        fn sample_uniform(&mut self, rng: &mut Pcg64Mcg, batch: &mut Batch) {
            self.store.sample_uniform(rng, batch);
        }

        fn load(&mut self, r: &mut dyn Read) -> Result<(), ReplayError> {
            expect_header(r, $kind)?;
            let loaded = Self::read_body(r)?;
            check_dims(&loaded.store, self.store.obs_dim, self.store.act_dim)?;
            *self = loaded;
            Ok(())
        }
    };
}
pub(crate) use store_methods;

/// `prefix` followed by zeros up to `total` entries, in memory freshly zeroed by the system:
/// its pages are mapped on first touch, so the unused rest of a large capacity costs no memory
/// until it fills (as in [`Storage::new`]), whatever capacity a file claims.
pub(crate) fn zero_extended<T: Copy + Default>(prefix: Vec<T>, total: usize) -> Vec<T> {
    if total <= prefix.len() {
        return prefix;
    }
    let mut out = vec![T::default(); total];
    out[..prefix.len()].copy_from_slice(&prefix);
    out
}

/// Generates a chunked reader of `n` little-endian values into a vector that is then grown to
/// `total` (zero-filled), reserving only as the data arrives.
macro_rules! chunked_reader {
    ($name:ident, $t:ty, $size:expr) => {
        pub(crate) fn $name(
            r: &mut dyn Read,
            n: usize,
            total: usize,
            what: &'static str,
        ) -> Result<Vec<$t>, ReplayError> {
            let mut out: Vec<$t> = Vec::new();
            let mut buf = [0u8; CHUNK];
            let mut left = n;
            while left > 0 {
                let k = left.min(CHUNK / $size);
                read_exact(r, &mut buf[..k * $size], what)?;
                out.extend(
                    buf[..k * $size].chunks_exact($size).map(|b| <$t>::from_le_bytes(b.try_into().unwrap())),
                );
                left -= k;
            }
            Ok(zero_extended(out, total))
        }
    };
}

chunked_reader!(read_f32s, f32, 4);
chunked_reader!(read_f64s, f64, 8);
chunked_reader!(read_u64s, u64, 8);
chunked_reader!(read_u32s, u32, 4);
