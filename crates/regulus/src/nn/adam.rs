//! Adam (Kingma & Ba, 2015) over a flat parameter vector, with PyTorch's `torch.optim.Adam`
//! semantics (no weight decay, no AMSGrad):
//!
//! ```text
//! t ← t + 1
//! m ← β₁ m + (1 − β₁) g
//! v ← β₂ v + (1 − β₂) g²
//! θ ← θ − (lr / (1 − β₁ᵗ)) · m / (√v / √(1 − β₂ᵗ) + ε)
//! ```
//!
//! ε is added after the bias correction of √v, as PyTorch does (not to √v̂ before it, as the
//! paper's efficient form would).
//!
//! A moment that falls below f32's smallest normal number (1.18 × 10⁻³⁸) is stored as zero,
//! as TensorFlow computes on CPUs and PyTorch after `torch.set_flush_denormal(True)` (flush to
//! zero). Where a gradient stays exactly zero, at the weights of a ReLU unit that is off for
//! the whole batch, m shrinks by β₁ every step and is subnormal after several hundred of them
//! (PyTorch's default keeps it so); arithmetic on subnormal numbers takes the processor's
//! slow path. In a DQN run on CartPole (`regulus bench dqn-zoo`) more than half of m was
//! subnormal, and on a Zen 5 core a step over subnormal moments took two to two and a half
//! times as long per element as over normal ones. Such a moment moves no parameter: with
//! ε = 10⁻⁸ its step is under 1.2 × 10⁻³⁰ times the step size lr / (1 − β₁ᵗ).

use super::parallel::{for_each_run, Disjoint};
use serde::{Deserialize, Serialize};

/// Adam's hyperparameters; every field has PyTorch's default.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct AdamConfig {
    /// Learning rate. Default `1e-3`.
    pub lr: f32,
    /// Decay of the first-moment estimate. Default `0.9`.
    pub beta1: f32,
    /// Decay of the second-moment estimate. Default `0.999`.
    pub beta2: f32,
    /// Added to the denominator for numerical stability. Default `1e-8`.
    pub eps: f32,
}

impl Default for AdamConfig {
    fn default() -> Self {
        Self { lr: 1e-3, beta1: 0.9, beta2: 0.999, eps: 1e-8 }
    }
}

/// Adam's state for one parameter vector: the moment estimates and the step count.
///
/// Both moments live in one buffer, m from a fixed offset and v 2 KiB further modulo 4 KiB. Large
/// vectors are page-aligned by the allocator at the same offset, so separate `Vec`s for the
/// parameters, the gradients, m and v put element i of all four at the same address modulo
/// 4 KiB; the processor then takes each load of v\[i\] or p\[i\] for a read of the store to
/// m\[i\] or v\[i\] just before it ("4K aliasing") and waits for it: one step over the 67,586 parameters of
/// a 4-256-256-2 network took 222 µs that way against 56 µs with the moments staggered.
#[derive(Clone, Debug, PartialEq)]
pub struct Adam {
    config: AdamConfig,
    moments: Vec<f32>,
    n: usize,
    v_at: usize,
    step: u64,
}

/// Where m starts in the moment buffer: 1 KiB in, away from the parameters and gradients at
/// the start of their own pages.
const M_AT: usize = 256;

/// Where v starts for `n` parameters: after m, at a distance from m of 2 KiB modulo 4 KiB.
fn v_at(n: usize) -> usize {
    const FLOATS_2K: usize = 512;
    const FLOATS_4K: usize = 1024;
    let end = M_AT + n;
    let gap = (M_AT + FLOATS_2K + FLOATS_4K - end % FLOATS_4K) % FLOATS_4K;
    end + gap
}

impl Adam {
    /// Fresh state (zero moments, step 0) for `num_params` parameters.
    pub fn new(num_params: usize, config: AdamConfig) -> Self {
        let v_at = v_at(num_params);
        Self { config, moments: vec![0.0; v_at + num_params], n: num_params, v_at, step: 0 }
    }

    /// State restored from a file; the caller has checked that `m` and `v` have equal lengths.
    pub(crate) fn from_state(config: AdamConfig, step: u64, m: Vec<f32>, v: Vec<f32>) -> Self {
        debug_assert_eq!(m.len(), v.len());
        let mut adam = Self { step, ..Self::new(m.len(), config) };
        adam.moments[M_AT..M_AT + adam.n].copy_from_slice(&m);
        adam.moments[adam.v_at..].copy_from_slice(&v);
        adam
    }

    /// One update of `params` with gradient `grads`.
    ///
    /// # Panics
    /// If `params` or `grads` do not have the length this state was made for.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) {
        assert_eq!(params.len(), self.n, "Adam::step: params length differs from the optimizer's");
        assert_eq!(grads.len(), self.n, "Adam::step: grads length differs from the optimizer's");
        self.step += 1;
        let AdamConfig { lr, beta1, beta2, eps } = self.config;
        // PyTorch computes the bias corrections as Python floats (f64).
        let t = self.step as f64;
        let bias1 = 1.0 - (beta1 as f64).powf(t);
        let bias2_sqrt = (1.0 - (beta2 as f64).powf(t)).sqrt();
        let step_size = (lr as f64 / bias1) as f32;
        let inv_bias2_sqrt = (1.0 / bias2_sqrt) as f32;
        let (one_m_b1, one_m_b2) = (1.0 - beta1, 1.0 - beta2);
        let (head, v) = self.moments.split_at_mut(self.v_at);
        let m = &mut head[M_AT..M_AT + self.n];
        let c = Coefficients { beta1, beta2, one_m_b1, one_m_b2, inv_bias2_sqrt, eps, step_size };
        let v = &mut v[..self.n];
        let n = self.n;
        // Over threads, a large vector is cut into runs handed out to the next thread free.
        // Each element's update is its own, so the bits are those of one pass; a thread's
        // share of the gradient may sit in its own cache, written by a split backward pass.
        {
            let (p, mm, vv) = (Disjoint::new(params), Disjoint::new(m), Disjoint::new(v));
            let split = for_each_run(n, |from, to| {
                // SAFETY: the runs are disjoint, each taken once.
                let (p, m, v) =
                    unsafe { (p.part(from, to - from), mm.part(from, to - from), vv.part(from, to - from)) };
                step_on(&c, p, &grads[from..to], m, v);
            });
            if split {
                return;
            }
        }
        step_on(&c, params, grads, m, v);
    }

    /// The hyperparameters.
    pub fn config(&self) -> &AdamConfig {
        &self.config
    }

    /// Changes the learning rate (for schedules such as PPO's linear decay).
    pub fn set_lr(&mut self, lr: f32) {
        self.config.lr = lr;
    }

    /// How many steps have been taken.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// The number of parameters this state is for.
    pub fn num_params(&self) -> usize {
        self.n
    }

    /// The first-moment estimate `m`.
    pub fn first_moment(&self) -> &[f32] {
        &self.moments[M_AT..M_AT + self.n]
    }

    /// The second-moment estimate `v`.
    pub fn second_moment(&self) -> &[f32] {
        &self.moments[self.v_at..]
    }
}

/// One step over equal-length slices, on the widest instruction set the processor has.
fn step_on(c: &Coefficients, params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    match super::isa() {
        // SAFETY: the processor has the instruction set (`isa` checked); the four slices
        // have one length (the caller's asserts, or one run of them).
        super::Isa::Avx512 => return unsafe { avx::step512(c, params, grads, m, v) },
        super::Isa::Avx2 => return unsafe { avx::step(c, params, grads, m, v) },
        super::Isa::Portable => {}
    }
    step_portable(c, params, grads, m, v);
}

/// The per-step constants of an update.
struct Coefficients {
    beta1: f32,
    beta2: f32,
    one_m_b1: f32,
    one_m_b2: f32,
    inv_bias2_sqrt: f32,
    eps: f32,
    step_size: f32,
}

/// The update, element by element; [`avx::step`] does the same operations on 8 at a time.
fn step_portable(c: &Coefficients, params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32]) {
    for (((p, &g), m), v) in params.iter_mut().zip(grads).zip(m).zip(v) {
        *m = flush_subnormal(c.beta1 * *m + c.one_m_b1 * g);
        *v = flush_subnormal(c.beta2 * *v + c.one_m_b2 * g * g);
        let denom = v.sqrt() * c.inv_bias2_sqrt + c.eps;
        *p -= c.step_size * *m / denom;
    }
}

/// `x`, or +0 where it is subnormal (NaN stays NaN, so a diverged step still shows).
fn flush_subnormal(x: f32) -> f32 {
    if x.abs() < f32::MIN_POSITIVE {
        0.0
    } else {
        x
    }
}

/// The update on 256-bit vectors: the portable loop's multiplications, additions, square
/// root and division, each correctly rounded and none fused, so the bits are the same. The
/// compiler leaves the portable loop at 128 bits without a `target-cpu` flag; a network's
/// parameters are one long loop, and the square root and division dominate it.
#[cfg(target_arch = "x86_64")]
mod avx {
    use super::{step_portable, Coefficients};
    use std::arch::x86_64::*;

    #[target_feature(enable = "avx")]
    pub(super) unsafe fn step(
        c: &Coefficients,
        params: &mut [f32],
        grads: &[f32],
        m: &mut [f32],
        v: &mut [f32],
    ) {
        let n = params.len().min(grads.len()).min(m.len()).min(v.len());
        let full = n / 8 * 8;
        let (pp, pg, pm, pv) = (params.as_mut_ptr(), grads.as_ptr(), m.as_mut_ptr(), v.as_mut_ptr());
        let set = |x: f32| _mm256_set1_ps(x);
        let (b1, b2, omb1, omb2) = (set(c.beta1), set(c.beta2), set(c.one_m_b1), set(c.one_m_b2));
        let (inv, eps, step) = (set(c.inv_bias2_sqrt), set(c.eps), set(c.step_size));
        let mut i = 0;
        while i < full {
            // SAFETY (all loads and stores): i + 8 <= full <= n, inside every slice.
            let g = _mm256_loadu_ps(pg.add(i));
            let mv = flush256(_mm256_add_ps(
                _mm256_mul_ps(b1, _mm256_loadu_ps(pm.add(i))),
                _mm256_mul_ps(omb1, g),
            ));
            let vv = flush256(_mm256_add_ps(
                _mm256_mul_ps(b2, _mm256_loadu_ps(pv.add(i))),
                _mm256_mul_ps(_mm256_mul_ps(omb2, g), g),
            ));
            let denom = _mm256_add_ps(_mm256_mul_ps(_mm256_sqrt_ps(vv), inv), eps);
            let delta = _mm256_div_ps(_mm256_mul_ps(step, mv), denom);
            _mm256_storeu_ps(pm.add(i), mv);
            _mm256_storeu_ps(pv.add(i), vv);
            _mm256_storeu_ps(pp.add(i), _mm256_sub_ps(_mm256_loadu_ps(pp.add(i)), delta));
            i += 8;
        }
        step_portable(c, &mut params[full..n], &grads[full..n], &mut m[full..n], &mut v[full..n]);
    }

    /// [`super::flush_subnormal`] on 8 lanes: a lane is kept unless its magnitude is below the
    /// smallest normal number (an unordered compare, so NaN is kept).
    #[target_feature(enable = "avx")]
    #[inline]
    fn flush256(x: __m256) -> __m256 {
        let magnitude = _mm256_andnot_ps(_mm256_set1_ps(-0.0), x);
        _mm256_and_ps(x, _mm256_cmp_ps::<_CMP_NLT_UQ>(magnitude, _mm256_set1_ps(f32::MIN_POSITIVE)))
    }

    /// [`flush256`] on 16 lanes.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn flush512(x: __m512) -> __m512 {
        let keep = _mm512_cmp_ps_mask::<_CMP_NLT_UQ>(_mm512_abs_ps(x), _mm512_set1_ps(f32::MIN_POSITIVE));
        _mm512_maskz_mov_ps(keep, x)
    }

    /// [`step`] on 512-bit vectors, the same operations on 16 at a time.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn step512(
        c: &Coefficients,
        params: &mut [f32],
        grads: &[f32],
        m: &mut [f32],
        v: &mut [f32],
    ) {
        let n = params.len().min(grads.len()).min(m.len()).min(v.len());
        let full = n / 16 * 16;
        let (pp, pg, pm, pv) = (params.as_mut_ptr(), grads.as_ptr(), m.as_mut_ptr(), v.as_mut_ptr());
        let set = |x: f32| _mm512_set1_ps(x);
        let (b1, b2, omb1, omb2) = (set(c.beta1), set(c.beta2), set(c.one_m_b1), set(c.one_m_b2));
        let (inv, eps, step) = (set(c.inv_bias2_sqrt), set(c.eps), set(c.step_size));
        let mut i = 0;
        while i < full {
            // SAFETY (all loads and stores): i + 16 <= full <= n, inside every slice.
            let g = _mm512_loadu_ps(pg.add(i));
            let mv = flush512(_mm512_add_ps(
                _mm512_mul_ps(b1, _mm512_loadu_ps(pm.add(i))),
                _mm512_mul_ps(omb1, g),
            ));
            let vv = flush512(_mm512_add_ps(
                _mm512_mul_ps(b2, _mm512_loadu_ps(pv.add(i))),
                _mm512_mul_ps(_mm512_mul_ps(omb2, g), g),
            ));
            let denom = _mm512_add_ps(_mm512_mul_ps(_mm512_sqrt_ps(vv), inv), eps);
            let delta = _mm512_div_ps(_mm512_mul_ps(step, mv), denom);
            _mm512_storeu_ps(pm.add(i), mv);
            _mm512_storeu_ps(pv.add(i), vv);
            _mm512_storeu_ps(pp.add(i), _mm512_sub_ps(_mm512_loadu_ps(pp.add(i)), delta));
            i += 16;
        }
        step_portable(c, &mut params[full..n], &grads[full..n], &mut m[full..n], &mut v[full..n]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_split_over_threads_gives_the_bits_of_one_pass() {
        // Above the split's threshold, of a length no run divides evenly.
        let n = crate::nn::parallel::ELEMENTWISE_MIN * 3 + 7;
        let run = |threads: usize| {
            crate::nn::parallel::with_threads(threads, || {
                let mut adam = Adam::new(n, AdamConfig::default());
                let mut params: Vec<f32> = (0..n).map(|i| (i as f32 * 0.11).cos()).collect();
                for step in 0..3 {
                    let grads: Vec<f32> = (0..n).map(|i| ((i + step) as f32 * 0.37).sin()).collect();
                    adam.step(&mut params, &grads);
                }
                (params, adam)
            })
        };
        let (params, adam) = run(1);
        for threads in [2, 3] {
            let (p, a) = run(threads);
            assert!(
                p.iter().map(|x| x.to_bits()).eq(params.iter().map(|x| x.to_bits())),
                "{threads} threads"
            );
            assert!(a == adam, "{threads} threads: the moments differ");
        }
    }

    #[test]
    fn the_moments_sit_2_kib_apart_modulo_4_kib_and_survive_a_round_trip() {
        for n in [1, 3, 1000, 4_481, 67_586] {
            let mut adam = Adam::new(n, AdamConfig::default());
            let grads: Vec<f32> = (0..n).map(|i| (i as f32 * 0.37).sin()).collect();
            let mut params = vec![0.5f32; n];
            adam.step(&mut params, &grads);
            let gap = adam.second_moment().as_ptr() as usize - adam.first_moment().as_ptr() as usize;
            assert_eq!(gap % 4096, 2048, "n = {n}");
            assert_eq!((adam.first_moment().len(), adam.second_moment().len()), (n, n));
            let back = Adam::from_state(
                *adam.config(),
                adam.step_count(),
                adam.first_moment().to_vec(),
                adam.second_moment().to_vec(),
            );
            assert_eq!(back, adam, "n = {n}");
        }
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_avx_steps_give_the_portable_steps_bits() {
        if !super::super::Isa::Avx2.available() {
            return;
        }
        let wide = super::super::Isa::Avx512.available();
        for n in [1, 7, 8, 9, 17, 100, 1027] {
            // Every fifth gradient is zero and every fifth moment starts near the smallest
            // normal number, so the moments fall below it and are flushed, in every lane;
            // gradient 8 diverged, which must stay visible through the flush.
            let grads: Vec<f32> = (0..n)
                .map(|i| match i {
                    8 => f32::NAN,
                    _ if i % 5 == 2 => 0.0,
                    _ => (i as f32 * 0.37).sin() * 10f32.powi(i % 7 - 3),
                })
                .collect();
            let c = Coefficients {
                beta1: 0.9,
                beta2: 0.999,
                one_m_b1: 1.0 - 0.9,
                one_m_b2: 1.0 - 0.999,
                inv_bias2_sqrt: 31.6,
                eps: 1e-8,
                step_size: 1e-3,
            };
            let start = |salt: f32| (0..n).map(|i| ((i as f32 + salt) * 0.11).cos()).collect::<Vec<f32>>();
            let tiny = |v: Vec<f32>, scale: f32| -> Vec<f32> {
                v.iter().enumerate().map(|(i, &x)| if i % 5 == 2 { x * scale } else { x }).collect()
            };
            let (mut p1, mut m1, mut v1) = (
                start(0.0),
                tiny(start(1.0), 1.3e-38),
                tiny(start(2.0).iter().map(|x| x * x).collect(), 1.2e-38),
            );
            let (mut p2, mut m2, mut v2) = (p1.clone(), m1.clone(), v1.clone());
            let (mut p3, mut m3, mut v3) = (p1.clone(), m1.clone(), v1.clone());
            for _ in 0..3 {
                step_portable(&c, &mut p1, &grads, &mut m1, &mut v1);
                // SAFETY: AVX (and AVX-512F for the second) are present, checked above.
                unsafe { avx::step(&c, &mut p2, &grads, &mut m2, &mut v2) };
                if wide {
                    unsafe { avx::step512(&c, &mut p3, &grads, &mut m3, &mut v3) };
                }
            }
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert!(m1.iter().chain(&v1).all(|x| !x.is_subnormal()), "n = {n}: a subnormal moment was kept");
            if n > 2 {
                assert_eq!((m1[2], v1[2]), (0.0, 0.0), "n = {n}: the decayed moments were not flushed");
            }
            if n > 8 {
                assert!(m1[8].is_nan() && v1[8].is_nan() && p1[8].is_nan(), "n = {n}: NaN was flushed");
            }
            assert_eq!((bits(&p1), bits(&m1), bits(&v1)), (bits(&p2), bits(&m2), bits(&v2)), "n = {n}");
            if wide {
                assert_eq!(
                    (bits(&p1), bits(&m1), bits(&v1)),
                    (bits(&p3), bits(&m3), bits(&v3)),
                    "512, n = {n}"
                );
            }
        }
    }
}
