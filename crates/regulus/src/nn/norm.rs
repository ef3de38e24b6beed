//! Layer normalization (Ba, Kiros & Hinton 2016), as PyTorch's `nn.LayerNorm(width)`: per
//! row of a batch, over the layer's `width` units,
//!
//! ```text
//! μ = mean(z),  σ² = mean((z − μ)²),  ẑ = (z − μ) / √(σ² + ε),  y = g ⊙ ẑ + β
//! ```
//!
//! with learnable gain g (initialized to 1) and bias β (initialized to 0), ε = 1e-5 and the
//! biased variance. The backward pass, derived by hand, for dL/dy = δ:
//!
//! ```text
//! dL/dg = Σ_rows δ ⊙ ẑ,   dL/dβ = Σ_rows δ,
//! d = δ ⊙ g,   dL/dz = (d − mean(d) − ẑ ⊙ mean(d ⊙ ẑ)) / √(σ² + ε)
//! ```
//!
//! (the two means remove what flows through μ and through σ²). The forward pass keeps ẑ and
//! 1/√(σ² + ε) per row for it.

/// ε of the variance, PyTorch's default.
pub(crate) const EPS: f32 = 1e-5;

/// Independent partial sums per reduction: one serial chain of additions waits on each
/// add's latency (4 cycles), which made a normalized DDPG update 1.8× slower than a plain one.
const LANES: usize = 8;

/// `Σ f(a_k, b_k)` over `LANES` partial sums, added pairwise, then the tail in order.
#[inline(always)]
fn lane_sum(a: &[f32], b: &[f32], f: impl Fn(f32, f32) -> f32) -> f32 {
    let b = &b[..a.len()];
    let mut acc = [0.0f32; LANES];
    let (mut ac, mut bc) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    for (x, y) in (&mut ac).zip(&mut bc) {
        for k in 0..LANES {
            acc[k] += f(x[k], y[k]);
        }
    }
    let mut width = LANES / 2;
    while width > 0 {
        for k in 0..width {
            acc[k] += acc[k + width];
        }
        width /= 2;
    }
    acc[0] + ac.remainder().iter().zip(bc.remainder()).map(|(&x, &y)| f(x, y)).sum::<f32>()
}

/// Normalizes each row of `y` (`rows × width`) in place and applies gain and bias; with
/// `keep`, also writes ẑ (`rows × width`) and 1/√(σ² + ε) (`rows`) for the backward pass.
pub(crate) fn forward(
    y: &mut [f32],
    width: usize,
    gain: &[f32],
    bias: &[f32],
    keep: Option<(&mut [f32], &mut [f32])>,
) {
    let inv_n = 1.0 / width as f32;
    let mut keep = keep;
    for (i, row) in y.chunks_exact_mut(width).enumerate() {
        // Two passes (mean, then squared deviations): no cancellation when |μ| ≫ σ.
        let mean = lane_sum(row, row, |z, _| z) * inv_n;
        let var = lane_sum(row, row, |z, _| (z - mean) * (z - mean)) * inv_n;
        let rstd = 1.0 / (var + EPS).sqrt();
        match keep.as_mut() {
            Some((zhat, rstds)) => {
                rstds[i] = rstd;
                let zrow = &mut zhat[i * width..(i + 1) * width];
                for (((v, zh), &g), &b) in row.iter_mut().zip(zrow).zip(gain).zip(bias) {
                    *zh = (*v - mean) * rstd;
                    *v = g * *zh + b;
                }
            }
            None => {
                for ((v, &g), &b) in row.iter_mut().zip(gain).zip(bias) {
                    *v = g * ((*v - mean) * rstd) + b;
                }
            }
        }
    }
}

/// Turns δ = dL/dy (`rows × width`, in place) into dL/dz, from the ẑ and 1/√(σ² + ε) that
/// [`forward`] kept; with `param_grads`, **adds** dL/dg and dL/dβ into them.
pub(crate) fn backward(
    delta: &mut [f32],
    width: usize,
    gain: &[f32],
    zhat: &[f32],
    rstd: &[f32],
    param_grads: Option<(&mut [f32], &mut [f32])>,
) {
    let inv_n = 1.0 / width as f32;
    let mut param_grads = param_grads;
    for (i, row) in delta.chunks_exact_mut(width).enumerate() {
        let zrow = &zhat[i * width..(i + 1) * width];
        if let Some((dg, db)) = param_grads.as_mut() {
            for (((g, b), &d), &zh) in dg.iter_mut().zip(db.iter_mut()).zip(row.iter()).zip(zrow) {
                *g += d * zh;
                *b += d;
            }
        }
        for (d, &g) in row.iter_mut().zip(gain) {
            *d *= g;
        }
        let mean_d = lane_sum(row, row, |d, _| d) * inv_n;
        let mean_dz = lane_sum(row, zrow, |d, zh| d * zh) * inv_n;
        for (d, &zh) in row.iter_mut().zip(zrow) {
            *d = (*d - mean_d - zh * mean_dz) * rstd[i];
        }
    }
}
