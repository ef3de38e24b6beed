//! The engine's matrix products alone, at the shapes the workloads' layers give them: for a
//! layer of `input → output` at batch B, the forward pass (B × output × input, the weights
//! transposed, or the batch laid out feature by feature), the input gradient (B × input × output) and the weight gradient
//! (output × input × B, δ read transposed in place). Whole-run shares say how far a workload
//! is from the peak; these say how much of that gap the kernel itself leaves.

use super::Peak;
use crate::nn::feature_major;
use crate::nn::matmul::{gemm, gemm_weights, Epilogue, Init};
use serde::Serialize;
use std::time::Instant;

/// Which of a layer's three products.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Product {
    /// `Y = X Wᵀ + b` from W itself, with ReLU in the store.
    Forward,
    /// `Yᵀ = W Xᵀ + b`, the same forward pass with the batch laid out feature by feature
    /// (in panels of samples), W read as stored.
    ForwardInPanels,
    /// `dX = δ W`.
    InputGradient,
    /// `dW += δᵀ X`.
    WeightGradient,
}

/// One product timed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KernelTiming {
    /// The layer, `input→output`.
    pub layer: String,
    /// The batch.
    pub batch: usize,
    /// Which product.
    pub product: Product,
    /// Its shape, `m × n × k`.
    pub shape: (usize, usize, usize),
    /// GFLOP/s of the fastest repetition.
    pub gflops: f64,
    /// Its share of the peak of the cores it ran on.
    pub share_of_peak: f64,
}

/// The layers and batches of the workloads: (input, output, batch).
pub const LAYERS: &[(usize, usize, usize)] = &[
    (256, 256, 64),  // DQN zoo preset
    (64, 64, 100),   // TD3, RLtools' configuration
    (64, 64, 256),   // TD3 [64, 64]
    (400, 300, 256), // TD3 [400, 300]
    (256, 256, 256), // SAC [256, 256]
];

fn filled(n: usize, salt: f32) -> Vec<f32> {
    (0..n).map(|i| ((i as f32 + salt) * 0.618).sin()).collect()
}

/// Times every product of every layer in [`LAYERS`] (about a second each), each split over
/// `threads` as `loop.threads` would split it; shares are of `threads` × one core's peak.
pub fn run(peak: &Peak, threads: usize) -> Vec<KernelTiming> {
    crate::nn::parallel::with_threads(threads, || products(peak, threads))
}

fn products(peak: &Peak, threads: usize) -> Vec<KernelTiming> {
    let mut out = Vec::new();
    for &(input, output, batch) in LAYERS {
        let x = filled(batch * input, 0.0);
        let mut wt = filled(input * output, 1.0);
        let w = filled(output * input, 2.0);
        let bias = filled(output, 3.0);
        let delta = filled(batch * output, 4.0);
        let mut y = vec![0.0f32; batch * output];
        let mut dx = vec![0.0f32; batch * input];
        let mut dw = vec![0.0f32; output * input];
        let products =
            [Product::Forward, Product::ForwardInPanels, Product::InputGradient, Product::WeightGradient];
        for product in products {
            let (m, n, k) = match product {
                Product::Forward | Product::ForwardInPanels => (batch, output, input),
                Product::InputGradient => (batch, input, output),
                Product::WeightGradient => (output, input, batch),
            };
            let mut once = || match product {
                Product::Forward => gemm_weights(
                    batch,
                    output,
                    input,
                    &x,
                    &w,
                    &mut wt,
                    &mut y,
                    Init::Bias(&bias),
                    Epilogue::Relu,
                ),
                Product::ForwardInPanels => {
                    feature_major::layer_forward(&w, &bias, input, output, &x, batch, &mut y, Epilogue::Relu)
                }
                Product::InputGradient => gemm(
                    batch,
                    input,
                    output,
                    &delta,
                    output,
                    1,
                    &w,
                    input,
                    &mut dx,
                    input,
                    Init::Zero,
                    Epilogue::None,
                ),
                Product::WeightGradient => gemm(
                    output,
                    input,
                    batch,
                    &delta,
                    1,
                    output,
                    &x,
                    input,
                    &mut dw,
                    input,
                    Init::Acc,
                    Epilogue::None,
                ),
            };
            let flops = 2.0 * (m * n * k) as f64;
            // About 0.1 s a repetition, the fastest of five.
            let calls = ((0.1 * peak.gflops * threads as f64 * 1e9 / flops) as usize).max(1);
            let mut best = f64::INFINITY;
            for _ in 0..5 {
                let t = Instant::now();
                for _ in 0..calls {
                    once();
                }
                best = best.min(t.elapsed().as_secs_f64());
            }
            let gflops = flops * calls as f64 / best * 1e-9;
            out.push(KernelTiming {
                layer: format!("{input}→{output}"),
                batch,
                product,
                shape: (m, n, k),
                gflops,
                share_of_peak: gflops / (peak.gflops * threads as f64),
            });
        }
        std::hint::black_box((&y, &dx, &dw));
    }
    out
}
