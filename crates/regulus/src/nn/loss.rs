//! Regression losses with their gradients, PyTorch's `reduction="mean"` semantics:
//!
//! - `mse`: `L = (1/N) Σ w_i (p_i − y_i)²`;
//! - `huber` (`smooth_l1_loss` with β = 1, what DQN uses): `L = (1/N) Σ w_i ℓ(p_i − y_i)`,
//!   `ℓ(d) = ½d²` for `|d| < 1` and `|d| − ½` otherwise.
//!
//! The optional weights `w` are prioritized replay's importance-sampling weights; without them
//! every `w_i = 1`. The mean divides by `N`, not by `Σ w` (Schaul et al., 2016, Algorithm 1).
//! Both functions return the loss and **write** dL/dprediction into `grad`, ready for
//! [`crate::nn::Mlp::backward`]. The TD errors `p − y` that update the priorities are the
//! caller's to compute.

fn check(name: &str, pred: &[f32], target: &[f32], weights: Option<&[f32]>, grad: &[f32]) {
    assert_eq!(target.len(), pred.len(), "{name}: target and prediction differ in length");
    assert_eq!(grad.len(), pred.len(), "{name}: grad and prediction differ in length");
    if let Some(w) = weights {
        assert_eq!(w.len(), pred.len(), "{name}: weights and prediction differ in length");
    }
}

/// Mean squared error; `grad_i = 2 w_i (p_i − y_i) / N`. Returns 0 for empty input.
///
/// # Panics
/// If the slices differ in length.
pub fn mse(pred: &[f32], target: &[f32], weights: Option<&[f32]>, grad: &mut [f32]) -> f32 {
    check("mse", pred, target, weights, grad);
    elementwise(pred, target, weights, grad, |d| (d * d, 2.0 * d))
}

/// Huber / smooth-L1 loss with δ = 1; `grad_i = w_i clamp(p_i − y_i, −1, 1) / N`. Returns 0
/// for empty input.
///
/// # Panics
/// If the slices differ in length.
pub fn huber(pred: &[f32], target: &[f32], weights: Option<&[f32]>, grad: &mut [f32]) -> f32 {
    check("huber", pred, target, weights, grad);
    elementwise(pred, target, weights, grad, |d| {
        if d.abs() < 1.0 {
            (0.5 * d * d, d)
        } else {
            (d.abs() - 0.5, d.signum())
        }
    })
}

/// `(1/N) Σ w_i ℓ(d_i)` with `grad_i = w_i ℓ'(d_i) / N`, where `f(d) = (ℓ(d), ℓ'(d))`; the
/// sum runs in f64 so that a large batch loses no precision in the reported loss.
fn elementwise(
    pred: &[f32],
    target: &[f32],
    weights: Option<&[f32]>,
    grad: &mut [f32],
    f: impl Fn(f32) -> (f32, f32),
) -> f32 {
    let n = pred.len();
    if n == 0 {
        return 0.0;
    }
    let scale = 1.0 / n as f32;
    let mut sum = 0.0f64;
    for i in 0..n {
        let w = weights.map_or(1.0, |w| w[i]);
        let (l, dl) = f(pred[i] - target[i]);
        sum += (w * l) as f64;
        grad[i] = w * dl * scale;
    }
    (sum / n as f64) as f32
}
