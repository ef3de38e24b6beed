//! What changes a parameter or gradient vector besides the optimizer: gradient-norm clipping
//! and Polyak (soft target) averaging.

use super::parallel::{for_each_run, Disjoint};

/// Floats per block of [`sum_sq`], and lanes and chains within one.
const BLOCK: usize = 256;
const LANES: usize = 16;
const CHAINS: usize = 4;

/// `Σ g²`: blocks of 256 are summed in f32, each in four independent chains of 16 lanes (four
/// squares deep, so no addition waits on a long chain: one chain per block waited 16 of
/// them), and the blocks' lane sums are added into 16 f64 lanes, so a long vector loses no
/// precision. The 512- and 256-bit versions do these operations lane by lane in the same
/// order, so every path gives the same bits.
fn sum_sq(g: &[f32]) -> f64 {
    let mut total = [0.0f64; LANES];
    let whole = g.len() / BLOCK * BLOCK;
    #[cfg(target_arch = "x86_64")]
    match super::isa() {
        // SAFETY: the processor has the instruction set (`isa` checked).
        super::Isa::Avx512 => unsafe { simd::blocks512(&g[..whole], &mut total) },
        super::Isa::Avx2 => unsafe { simd::blocks256(&g[..whole], &mut total) },
        super::Isa::Portable => blocks(&g[..whole], &mut total),
    }
    #[cfg(not(target_arch = "x86_64"))]
    blocks(&g[..whole], &mut total);
    let mut width = LANES / 2;
    while width > 0 {
        for l in 0..width {
            total[l] += total[l + width];
        }
        width /= 2;
    }
    total[0] + g[whole..].iter().map(|&x| (x as f64) * (x as f64)).sum::<f64>()
}

/// The blocks of [`sum_sq`] (`g`: a whole number of them) added into `total`, in plain loops.
fn blocks(g: &[f32], total: &mut [f64; LANES]) {
    for block in g.chunks_exact(BLOCK) {
        let mut acc = [[0.0f32; LANES]; CHAINS];
        for group in block.chunks_exact(CHAINS * LANES) {
            for (a, c) in acc.iter_mut().zip(group.chunks_exact(LANES)) {
                for l in 0..LANES {
                    a[l] += c[l] * c[l];
                }
            }
        }
        for l in 0..LANES {
            total[l] += ((acc[0][l] + acc[1][l]) + (acc[2][l] + acc[3][l])) as f64;
        }
    }
}

/// [`blocks`] on explicit vectors: the compiler makes 128-bit code of the plain loops, whose
/// 64 accumulators do not fit in its registers.
#[cfg(target_arch = "x86_64")]
mod simd {
    use super::{BLOCK, LANES};
    use std::arch::x86_64::*;

    /// One 512-bit vector per chain.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn blocks512(g: &[f32], total: &mut [f64; LANES]) {
        let (mut lo, mut hi) = (_mm512_loadu_pd(total.as_ptr()), _mm512_loadu_pd(total.as_ptr().add(8)));
        for block in g.chunks_exact(BLOCK) {
            let p = block.as_ptr();
            let mut acc = [_mm512_setzero_ps(); 4];
            for group in 0..BLOCK / 64 {
                for (c, a) in acc.iter_mut().enumerate() {
                    // SAFETY: inside the block (group · 64 + c · 16 + 16 <= 256).
                    let v = _mm512_loadu_ps(p.add(group * 64 + c * 16));
                    *a = _mm512_add_ps(*a, _mm512_mul_ps(v, v));
                }
            }
            let s = _mm512_add_ps(_mm512_add_ps(acc[0], acc[1]), _mm512_add_ps(acc[2], acc[3]));
            lo = _mm512_add_pd(lo, _mm512_cvtps_pd(_mm512_castps512_ps256(s)));
            hi = _mm512_add_pd(
                hi,
                _mm512_cvtps_pd(_mm256_castpd_ps(_mm512_extractf64x4_pd::<1>(_mm512_castps_pd(s)))),
            );
        }
        _mm512_storeu_pd(total.as_mut_ptr(), lo);
        _mm512_storeu_pd(total.as_mut_ptr().add(8), hi);
    }

    /// Two 256-bit vectors (lanes 0–7 and 8–15) per chain.
    #[target_feature(enable = "avx")]
    pub(super) unsafe fn blocks256(g: &[f32], total: &mut [f64; LANES]) {
        let t = total.as_mut_ptr();
        let mut tot = [
            _mm256_loadu_pd(t),
            _mm256_loadu_pd(t.add(4)),
            _mm256_loadu_pd(t.add(8)),
            _mm256_loadu_pd(t.add(12)),
        ];
        for block in g.chunks_exact(BLOCK) {
            let p = block.as_ptr();
            let mut acc = [_mm256_setzero_ps(); 8];
            for group in 0..BLOCK / 64 {
                for (i, a) in acc.iter_mut().enumerate() {
                    // SAFETY: inside the block; chain i / 2, lanes 8 · (i % 2) onwards.
                    let v = _mm256_loadu_ps(p.add(group * 64 + i * 8));
                    *a = _mm256_add_ps(*a, _mm256_mul_ps(v, v));
                }
            }
            for half in 0..2 {
                let s = _mm256_add_ps(
                    _mm256_add_ps(acc[half], acc[2 + half]),
                    _mm256_add_ps(acc[4 + half], acc[6 + half]),
                );
                tot[2 * half] = _mm256_add_pd(tot[2 * half], _mm256_cvtps_pd(_mm256_castps256_ps128(s)));
                tot[2 * half + 1] =
                    _mm256_add_pd(tot[2 * half + 1], _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(s)));
            }
        }
        for (i, v) in tot.iter().enumerate() {
            _mm256_storeu_pd(t.add(4 * i), *v);
        }
    }
}

/// Scales `grads` so that their 2-norm is at most `max_norm` and returns the norm **before**
/// clipping, as `torch.nn.utils.clip_grad_norm_`: the scale is `max_norm / (norm + 1e-6)`,
/// applied only when it is below 1. A non-finite norm is returned and the gradients are left
/// as they are.
pub fn clip_grad_norm(grads: &mut [f32], max_norm: f32) -> f32 {
    clip_grad_norm_many(&mut [grads], max_norm)
}

/// [`clip_grad_norm`] over several gradient vectors taken together (one norm over all of
/// them), as PyTorch does over all parameters of a module — e.g. PPO's actor, critic and
/// `log_std` when they share one optimizer.
pub fn clip_grad_norm_many(groups: &mut [&mut [f32]], max_norm: f32) -> f32 {
    let norm = groups.iter().map(|g| sum_sq(g)).sum::<f64>().sqrt() as f32;
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        for g in groups.iter_mut() {
            g.iter_mut().for_each(|x| *x *= coef);
        }
    }
    norm
}

/// Soft target update `θ' ← τ θ + (1 − τ) θ'` (DDPG, TD3, SAC); `τ = 1` copies.
///
/// # Panics
/// If the two vectors differ in length.
pub fn polyak_update(target: &mut [f32], source: &[f32], tau: f32) {
    assert_eq!(target.len(), source.len(), "polyak_update: target and source differ in length");
    let keep = 1.0 - tau;
    let blend = |target: &mut [f32], source: &[f32]| {
        for (t, &s) in target.iter_mut().zip(source) {
            *t = *t * keep + s * tau;
        }
    };
    // Over threads, a large network's runs go to the next thread free; each element's blend
    // is its own, so the bits are those of one pass.
    {
        let shared = Disjoint::new(target);
        // SAFETY: the runs are disjoint, each taken once.
        if for_each_run(source.len(), |from, to| {
            blend(unsafe { shared.part(from, to - from) }, &source[from..to])
        }) {
            return;
        }
    }
    blend(target, source);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_soft_update_split_over_threads_gives_the_bits_of_one_pass() {
        // Above the split's threshold, of a length no run divides evenly.
        let n = crate::nn::parallel::ELEMENTWISE_MIN * 3 + 7;
        let source: Vec<f32> = (0..n).map(|i| (i as f32 * 0.37).sin()).collect();
        let run = |threads: usize| {
            crate::nn::parallel::with_threads(threads, || {
                let mut target: Vec<f32> = (0..n).map(|i| (i as f32 * 0.11).cos()).collect();
                polyak_update(&mut target, &source, 0.005);
                target
            })
        };
        let one = run(1);
        assert!(one[n - 1] != (((n - 1) as f32) * 0.11).cos(), "the last element is blended");
        for threads in [2, 3] {
            assert!(
                run(threads).iter().map(|x| x.to_bits()).eq(one.iter().map(|x| x.to_bits())),
                "{threads} threads"
            );
        }
    }

    /// The 512- and 256-bit sums give the plain loops' bits, with and without a tail past the
    /// blocks.
    #[test]
    fn every_path_of_the_squared_norm_gives_the_same_bits() {
        for n in [0, 5, 256, 300, 1024, 67_586] {
            let g: Vec<f32> = (0..n).map(|i| (i as f32 * 0.37).sin() * (1.0 + i as f32 * 1e-3)).collect();
            let whole = n / BLOCK * BLOCK;
            let mut plain = [0.0f64; LANES];
            blocks(&g[..whole], &mut plain);
            #[cfg(target_arch = "x86_64")]
            for isa in [super::super::Isa::Avx2, super::super::Isa::Avx512] {
                if !isa.available() {
                    continue;
                }
                let mut t = [0.0f64; LANES];
                // SAFETY: the processor has the instruction set, checked above.
                unsafe {
                    if isa == super::super::Isa::Avx512 {
                        simd::blocks512(&g[..whole], &mut t)
                    } else {
                        simd::blocks256(&g[..whole], &mut t)
                    }
                }
                assert_eq!(t.map(f64::to_bits), plain.map(f64::to_bits), "{isa}, n = {n}");
            }
            let exact: f64 = g.iter().map(|&x| (x as f64) * (x as f64)).sum();
            assert!((sum_sq(&g) - exact).abs() <= 1e-6 * exact.max(1e-30), "n = {n}");
        }
    }
}
