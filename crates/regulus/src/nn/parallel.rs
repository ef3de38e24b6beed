//! Large matrix products split over threads, opt-in per run (`loop.threads`).
//!
//! Every element of a product is one chain of multiply-adds over the inner dimension, whichever
//! thread computes it (the kernels of `nn::matmul`), so a product split by its result's columns (the
//! panels of a packed product) or rows gives the same bits as unsplit: a run's results do not
//! depend on its thread count, and need no reduction. That is stronger than a fixed partition
//! of the batch with an ordered reduction, whose sums change with the partition.
//!
//! The count is a property of the calling thread, set for the length of a closure by
//! [`with_threads`]: the training loop sets it for its run, and the threads that compute the
//! pieces leave it at 1, so a piece never splits again. One piece runs on the calling thread
//! and the others on a `Team` of one thread fewer, kept for the process.
//!
//! An update is dozens of products a few hundred microseconds each, with a little serial
//! work between them. A worker that went to sleep after each takes tens of microseconds to
//! wake, so the team's workers spin for a while (`SPIN`) before they sleep, as OpenMP's
//! active wait does: a run that asked for N threads keeps N cores busy while it updates.

use std::cell::{Cell, UnsafeCell};
use std::marker::PhantomData;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, OnceLock};
use std::time::{Duration, Instant};

/// The most threads a run may ask for.
pub const MAX_THREADS: usize = 64;

/// Products of fewer multiply-adds run on the calling thread: handing one to the pool costs
/// some microseconds, which a product this small does not repay. A [256, 256] layer at batch
/// 64 is 4 M.
pub(crate) const MIN_WORK: usize = 1 << 20;

thread_local! {
    static THREADS: Cell<usize> = const { Cell::new(1) };
}

/// Runs `f` with this thread's large products split over `n` threads (1: not split).
pub fn with_threads<R>(n: usize, f: impl FnOnce() -> R) -> R {
    let before = THREADS.with(|t| t.replace(n.clamp(1, MAX_THREADS)));
    // Restored on unwind too, so a caught panic leaves the thread as it was.
    struct Restore(usize);
    impl Drop for Restore {
        fn drop(&mut self) {
            THREADS.with(|t| t.set(self.0));
        }
    }
    let _restore = Restore(before);
    f()
}

/// This thread's count.
pub(crate) fn threads() -> usize {
    THREADS.with(Cell::get)
}

/// How long a worker spins for the next piece before it sleeps.
const SPIN: Duration = Duration::from_micros(500);

/// A piece of work, by its index, with its lifetime erased: [`Team::run`] waits for every
/// worker to finish it before the borrow it came from ends.
type Job = *const (dyn Fn(usize) + Sync + 'static);

/// What the caller and a team's workers share.
struct Board {
    /// Bumped for every job; a worker runs the job once per new value.
    epoch: AtomicUsize,
    /// The current job: written by the caller before it bumps `epoch`, read by the workers
    /// after they see the bump.
    job: UnsafeCell<Option<Job>>,
    /// Workers done with the current job.
    done: AtomicUsize,
    /// A piece panicked.
    panicked: AtomicBool,
    /// The multiply-adds the workers' pieces of the current job counted on their threads
    /// (`nn::flops` counts per thread), for the caller's count to take over: a run's count
    /// then does not depend on its thread count.
    work: AtomicU64,
    /// Workers asleep or about to be, and what wakes them.
    sleepers: AtomicUsize,
    sleep: Mutex<()>,
    wake: Condvar,
}

// SAFETY: `job` is written only by the caller holding the team's lock, while no worker reads
// it (every worker has finished the previous job), and published through `epoch`.
unsafe impl Sync for Board {}
unsafe impl Send for Board {}

/// Threads kept for the process that run the pieces of one product at a time.
pub(crate) struct Team {
    workers: usize,
    board: Arc<Board>,
    /// One caller at a time: a second caller (another run's thread) runs its product whole.
    busy: Mutex<()>,
}

impl Team {
    /// A team of `workers` threads; `None` when the system will not start them.
    fn start(workers: usize) -> Option<Team> {
        let board = Arc::new(Board {
            epoch: AtomicUsize::new(0),
            job: UnsafeCell::new(None),
            done: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            work: AtomicU64::new(0),
            sleepers: AtomicUsize::new(0),
            sleep: Mutex::new(()),
            wake: Condvar::new(),
        });
        for index in 0..workers {
            let board = Arc::clone(&board);
            std::thread::Builder::new()
                .name(format!("regulus-product-{index}"))
                .spawn(move || work(&board, index + 1))
                .ok()?;
        }
        Some(Team { workers, board, busy: Mutex::new(()) })
    }

    /// Runs `piece(i)` for i in `0..=workers`, `0` on the calling thread and the others on
    /// the workers, and returns when all are done; `false` (nothing run) when another caller
    /// has the team.
    pub(crate) fn run(&self, piece: &(dyn Fn(usize) + Sync)) -> bool {
        let Ok(_busy) = self.busy.try_lock() else { return false };
        let board = &*self.board;
        // SAFETY: the erased lifetime is not outlived: this call returns only once every
        // worker has finished the job, and clears it before.
        let job: Job = unsafe { std::mem::transmute::<&(dyn Fn(usize) + Sync), Job>(piece) };
        board.done.store(0, Ordering::Relaxed);
        board.work.store(0, Ordering::Relaxed);
        // SAFETY: no worker reads `job` now: all finished the previous one (waited for below).
        unsafe { *board.job.get() = Some(job) };
        board.epoch.fetch_add(1, Ordering::SeqCst);
        if board.sleepers.load(Ordering::SeqCst) > 0 {
            let _g = board.sleep.lock().unwrap_or_else(|e| e.into_inner());
            board.wake.notify_all();
        }
        let mine = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| piece(0)));
        let mut spins = 0u32;
        while board.done.load(Ordering::Acquire) < self.workers {
            spins = spins.saturating_add(1);
            if spins < 1 << 16 {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        // SAFETY: every worker is done with it.
        unsafe { *board.job.get() = None };
        super::flops::add(board.work.load(Ordering::Relaxed) as usize);
        if let Err(payload) = mine {
            std::panic::resume_unwind(payload);
        }
        assert!(!board.panicked.swap(false, Ordering::Relaxed), "a piece of a split matrix product panicked");
        true
    }
}

/// A worker's life: wait for each new job, run its piece `index`, say so.
fn work(board: &Board, index: usize) {
    let mut seen = 0;
    loop {
        let mut since = None::<Instant>;
        let mut spins = 0u32;
        loop {
            let now = board.epoch.load(Ordering::Acquire);
            if now != seen {
                seen = now;
                break;
            }
            spins = spins.wrapping_add(1);
            if !spins.is_multiple_of(1024) {
                std::hint::spin_loop();
                continue;
            }
            let started = *since.get_or_insert_with(Instant::now);
            if started.elapsed() < SPIN {
                continue;
            }
            let mut g = board.sleep.lock().unwrap_or_else(|e| e.into_inner());
            board.sleepers.fetch_add(1, Ordering::SeqCst);
            while board.epoch.load(Ordering::SeqCst) == seen {
                g = board.wake.wait(g).unwrap_or_else(|e| e.into_inner());
            }
            board.sleepers.fetch_sub(1, Ordering::SeqCst);
            drop(g);
            since = None;
        }
        // SAFETY: published before the epoch this thread just saw, and kept until `done`
        // counts this thread.
        if let Some(job) = unsafe { *board.job.get() } {
            // SAFETY: the caller keeps the closure alive until every worker is done.
            let piece = unsafe { &*job };
            let before = super::flops::multiply_adds();
            if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| piece(index))).is_err() {
                board.panicked.store(true, Ordering::Relaxed);
            }
            board.work.fetch_add(super::flops::multiply_adds() - before, Ordering::Relaxed);
        }
        board.done.fetch_add(1, Ordering::Release);
    }
}

/// The process's team for runs of `threads` threads (`threads − 1` workers), started on
/// first use; `None` when the system will not start it.
pub(crate) fn team(threads: usize) -> Option<Arc<Team>> {
    static TEAMS: OnceLock<Mutex<Vec<Arc<Team>>>> = OnceLock::new();
    let mut teams = TEAMS.get_or_init(|| Mutex::new(Vec::new())).lock().unwrap_or_else(|e| e.into_inner());
    if let Some(t) = teams.iter().find(|t| t.workers + 1 == threads) {
        return Some(Arc::clone(t));
    }
    let started = Arc::new(Team::start(threads - 1)?);
    teams.push(Arc::clone(&started));
    Some(started)
}

/// A slice the pieces of one job share, each writing its own elements: the rows of a split
/// product, the panels of a layer, the runs of an Adam step. It holds the slice's borrow for
/// as long as the pieces run.
pub(crate) struct Disjoint<'a> {
    ptr: *mut f32,
    len: usize,
    _slice: PhantomData<&'a mut [f32]>,
}

// SAFETY: the pieces take disjoint parts (the contract of `part`), and the job that shares it
// returns only after every piece.
unsafe impl Sync for Disjoint<'_> {}

impl<'a> Disjoint<'a> {
    pub(crate) fn new(slice: &'a mut [f32]) -> Self {
        Disjoint { ptr: slice.as_mut_ptr(), len: slice.len(), _slice: PhantomData }
    }

    /// Elements `from..from + len` of the slice.
    ///
    /// # Safety
    /// No two parts in use at the same time may overlap.
    #[allow(clippy::mut_from_ref)]
    pub(crate) unsafe fn part(&self, from: usize, len: usize) -> &mut [f32] {
        assert!(from + len <= self.len, "a part beyond the shared slice");
        // SAFETY: within the slice (asserted), which this borrows; disjoint by the contract.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(from), len) }
    }
}

/// Bands of rows per thread that a split product is cut into. Each thread takes the next
/// band as it finishes one, so a thread on a slower core (the two cores of one shared host
/// differ by up to a fifth for seconds at a time) takes fewer; with halves, the faster
/// thread would wait for the slower one at every product.
const BANDS_PER_THREAD: usize = 4;

/// Runs `piece(r0, r1, c_rows)` for the row ranges of [`row_pieces`] (`BANDS_PER_THREAD`
/// per thread of this thread's count), each band taken by the next thread free
/// ([`for_each_index`]), where `c_rows` is C's rows r0..r1 (`ldc` apart; the last band's to the end of
/// `c`); `false` (nothing run) when there is no team free. Which thread computes a band does
/// not change its bits.
pub(crate) fn split_rows(
    m: usize,
    block: usize,
    ldc: usize,
    c: &mut [f32],
    piece: impl Fn(usize, usize, &mut [f32]) + Sync,
) -> bool {
    let bands = row_pieces(m, threads() * BANDS_PER_THREAD, block);
    let len = c.len();
    let rows = Disjoint::new(c);
    for_each_index(bands.len(), |i| {
        let (r0, r1) = bands[i];
        let from = (r0 * ldc).min(len);
        let to = if r1 < m { (r1 * ldc).min(len) } else { len };
        // SAFETY: the bands' ranges are disjoint, and each is taken once.
        piece(r0, r1, unsafe { rows.part(from, to - from) });
    })
}

/// Row ranges of `m` rows in at most `n` pieces whose sizes are multiples of `block` (the
/// last takes the rest), so that no piece but the last ends in a partial register block.
pub(crate) fn row_pieces(m: usize, n: usize, block: usize) -> Vec<(usize, usize)> {
    let per = m.div_ceil(n).div_ceil(block) * block;
    let mut out = Vec::with_capacity(n);
    let mut start = 0;
    while start < m {
        let end = (start + per).min(m);
        out.push((start, end));
        start = end;
    }
    out
}

/// Runs `piece(i)` for every i in `0..count` on the team of this thread's count of threads,
/// each index taken by the next thread free, and returns when all are done; `false` (nothing
/// run) with one thread or no team free. A piece's products run whole (they are not split
/// again), so the bits are those of the loop.
pub(crate) fn for_each_index(count: usize, piece: impl Fn(usize) + Sync) -> bool {
    let threads = threads();
    let Some(team) = (if threads > 1 && count > 1 { team(threads) } else { None }) else { return false };
    let next = AtomicUsize::new(0);
    team.run(&|_| {
        with_threads(1, || loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            if i >= count {
                break;
            }
            piece(i);
        })
    })
}

/// Elements from which an elementwise pass (an Adam step, a soft target update) is split
/// over the run's threads: 32 Ki of them, 128 KiB of each vector, are some microseconds of
/// work.
pub(crate) const ELEMENTWISE_MIN: usize = 1 << 15;

/// Runs `piece(from, to)` over runs of `0..n`, `RUNS_PER_THREAD` per thread of this thread's
/// count (multiples of 16 elements, a 512-bit vector), each taken by the next thread free;
/// `false` (nothing run) below [`ELEMENTWISE_MIN`], with one thread, or with no team free.
/// For elementwise passes, whose elements are each their own: the bits are those of one pass.
pub(crate) fn for_each_run(n: usize, piece: impl Fn(usize, usize) + Sync) -> bool {
    const RUNS_PER_THREAD: usize = 4;
    let threads = threads();
    if n < ELEMENTWISE_MIN || threads < 2 {
        return false;
    }
    let run = n.div_ceil(threads * RUNS_PER_THREAD).next_multiple_of(16);
    for_each_index(n.div_ceil(run), |i| piece(i * run, ((i + 1) * run).min(n)))
}

/// Runs `f(i, &mut items[i])` for every item, the items shared out over this thread's count
/// of threads (item i on thread i mod N, each thread's in order), and returns when all are
/// done: for independent pieces of an update, such as the twin critics of TD3 and SAC, whose
/// serial parts (thin layers, Adam) then run side by side too. Each item's work is what it
/// would be alone (its products are not split again), so the bits are those of the loop.
pub fn for_each_mut<T: Send>(items: &mut [T], f: impl Fn(usize, &mut T) + Sync) {
    let threads = threads();
    let team = if threads > 1 && items.len() > 1 { team(threads) } else { None };
    if let Some(team) = team {
        let (base, len) = (Items(items.as_mut_ptr()), items.len());
        let ran = team.run(&|piece| {
            let base = &base;
            // The products of a piece run whole: the team is this call's.
            with_threads(1, || {
                for i in (piece..len).step_by(threads) {
                    // SAFETY: i < len, and each index belongs to exactly one piece (i mod N),
                    // so no item is borrowed twice; `run` returns after every piece.
                    f(i, unsafe { &mut *base.0.add(i) });
                }
            })
        });
        if ran {
            return;
        }
    }
    for (i, item) in items.iter_mut().enumerate() {
        f(i, item);
    }
}

/// The items of [`for_each_mut`] as a pointer its pieces share; each takes its own indices.
struct Items<T>(*mut T);
// SAFETY: the pieces touch disjoint items, each of which may move to another thread (T: Send).
unsafe impl<T: Send> Sync for Items<T> {}
