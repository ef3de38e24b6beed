//! The FP32 peak of the core this runs on, measured rather than looked up: the machines that
//! run regulus differ (one 256-bit FMA pipe on Zen 1, two on Zen 3, two 512-bit ones on
//! AVX-512 Intel cores), and a speed is only meaningful as a share of what the core can do.
//!
//! The peak is the rate of many independent chains of fused multiply-adds at the widest
//! vector width the processor supports: enough chains that each pipe always has one whose
//! previous result is ready (pipes × latency), and few enough to stay in registers. Several
//! chain counts are tried and the best kept, so the count need not be known in advance. The
//! clock comes from a chain of dependent integer additions, one per cycle on every x86 core;
//! their ratio gives the vector FMAs the core retires per cycle, a check on the figure.

use std::hint::black_box;
use std::time::Instant;

/// What was measured.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Peak {
    /// The instructions used: `AVX-512F`, `AVX2 + FMA`, or `portable` (whatever the compiler
    /// makes of `f32::mul_add` on arrays).
    pub isa: &'static str,
    /// f32 lanes of one vector.
    pub lanes: usize,
    /// The number of independent chains that reached the peak.
    pub chains: usize,
    /// FP32 operations per second, in units of 10⁹ (a multiply-add is two).
    pub gflops: f64,
    /// The clock while the integer chain ran, in GHz (x86-64 only).
    pub clock_ghz: Option<f64>,
    /// Vector FMAs per cycle: `gflops / (2 · lanes · clock)`, the number of FMA pipes when the
    /// clock holds under vector load.
    pub fma_per_cycle: Option<f64>,
}

/// Seconds each timed repetition aims at: long enough to dwarf the timer, short enough that
/// the whole measurement takes about a second.
const TARGET_SECONDS: f64 = 0.02;
/// Repetitions per setting; the fastest counts (others were interrupted by something else).
const REPETITIONS: usize = 9;

/// Measures this core's FP32 peak and clock (about a second).
pub fn measure() -> Peak {
    let (isa, lanes, chains, gflops) = fma_peak();
    let clock_ghz = clock_ghz();
    let fma_per_cycle = clock_ghz.map(|ghz| gflops / (2.0 * lanes as f64 * ghz));
    Peak { isa, lanes, chains, gflops, clock_ghz, fma_per_cycle }
}

/// The fastest of [`REPETITIONS`] runs of `f(iters)` (which does `work_per_iter` flops per
/// iteration), in flops per second, with `iters` sized to [`TARGET_SECONDS`].
fn best_rate(work_per_iter: f64, f: impl Fn(u64)) -> f64 {
    let mut iters = 1u64 << 16;
    loop {
        let t = Instant::now();
        f(iters);
        let s = t.elapsed().as_secs_f64();
        if s > TARGET_SECONDS / 8.0 || iters > 1 << 40 {
            iters = ((iters as f64) * TARGET_SECONDS / s.max(1e-9)).max(1.0) as u64;
            break;
        }
        iters *= 8;
    }
    let mut best = f64::INFINITY;
    for _ in 0..REPETITIONS {
        let t = Instant::now();
        f(iters);
        best = best.min(t.elapsed().as_secs_f64());
    }
    work_per_iter * iters as f64 / best
}

/// (isa, lanes, chains, GFLOP/s) of the best chain count at the widest width.
fn fma_peak() -> (&'static str, usize, usize, f64) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return best_of(
                "AVX-512F",
                16,
                &[
                    (8, &|n| unsafe { x86::chains512::<8>(n) }),
                    (12, &|n| unsafe { x86::chains512::<12>(n) }),
                    (16, &|n| unsafe { x86::chains512::<16>(n) }),
                    (24, &|n| unsafe { x86::chains512::<24>(n) }),
                ],
            );
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            return best_of(
                "AVX2 + FMA",
                8,
                &[
                    (8, &|n| unsafe { x86::chains256::<8>(n) }),
                    (10, &|n| unsafe { x86::chains256::<10>(n) }),
                    (12, &|n| unsafe { x86::chains256::<12>(n) }),
                    (14, &|n| unsafe { x86::chains256::<14>(n) }),
                ],
            );
        }
    }
    best_of("portable", 8, &[(8, &portable_chains::<8>), (16, &portable_chains::<16>)])
}

/// One run of `chains` chains of `lanes` lanes for `n` iterations.
type ChainRun<'a> = &'a dyn Fn(u64);

fn best_of(
    isa: &'static str,
    lanes: usize,
    settings: &[(usize, ChainRun<'_>)],
) -> (&'static str, usize, usize, f64) {
    let mut best = (isa, lanes, 0, 0.0);
    for &(chains, run) in settings {
        let rate = best_rate(2.0 * (lanes * chains) as f64, run) * 1e-9;
        if rate > best.3 {
            best = (isa, lanes, chains, rate);
        }
    }
    best
}

/// `C` chains of 8 lanes in plain arrays, for processors without AVX2.
fn portable_chains<const C: usize>(n: u64) {
    let a = black_box(0.999_999f32);
    let b = black_box(1e-6f32);
    let mut acc = [[black_box(1.0f32); 8]; C];
    for _ in 0..n {
        for chain in acc.iter_mut() {
            for x in chain.iter_mut() {
                *x = x.mul_add(a, b);
            }
        }
    }
    black_box(acc);
}

/// The clock from `add` chains: each addition needs the previous one's result, so the core
/// retires one per cycle.
fn clock_ghz() -> Option<f64> {
    #[cfg(target_arch = "x86_64")]
    {
        let rate = best_rate(x86::ADDS_PER_ITER as f64, x86::add_chain);
        Some(rate * 1e-9)
    }
    #[cfg(not(target_arch = "x86_64"))]
    None
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;
    use std::hint::black_box;

    /// Dependent additions per loop iteration in [`add_chain`].
    pub(super) const ADDS_PER_ITER: usize = 64;

    /// `n` × [`ADDS_PER_ITER`] dependent integer additions (the loop counter runs on a second,
    /// independent chain beside them).
    pub(super) fn add_chain(n: u64) {
        let mut x: u64 = black_box(0);
        let mut left = n.max(1);
        // SAFETY: registers only; no memory, no stack.
        unsafe {
            std::arch::asm!(
                "2:",
                ".rept 64",
                "add {x}, 1",
                ".endr",
                "dec {n}",
                "jnz 2b",
                x = inout(reg) x,
                n = inout(reg) left,
                options(nomem, nostack),
            );
        }
        black_box((x, left));
    }

    /// `C` independent chains of 256-bit FMAs, `n` steps each.
    ///
    /// # Safety
    /// The processor must have AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn chains256<const C: usize>(n: u64) {
        let a = _mm256_set1_ps(black_box(0.999_999));
        let b = _mm256_set1_ps(black_box(1e-6));
        let mut acc = [_mm256_set1_ps(black_box(1.0)); C];
        for _ in 0..n {
            for x in acc.iter_mut() {
                *x = _mm256_fmadd_ps(*x, a, b);
            }
        }
        black_box(acc);
    }

    /// `C` independent chains of 512-bit FMAs, `n` steps each.
    ///
    /// # Safety
    /// The processor must have AVX-512F.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn chains512<const C: usize>(n: u64) {
        let a = _mm512_set1_ps(black_box(0.999_999));
        let b = _mm512_set1_ps(black_box(1e-6));
        let mut acc = [_mm512_set1_ps(black_box(1.0)); C];
        for _ in 0..n {
            for x in acc.iter_mut() {
                *x = _mm512_fmadd_ps(*x, a, b);
            }
        }
        black_box(acc);
    }
}
