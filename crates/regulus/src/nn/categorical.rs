//! The categorical policy head of discrete actions: a network's raw row `z` of `n` logits
//! gives `π(j) = softmax(z)_j`. Log-probabilities, sampling, entropy and the backward pass of
//! a loss built from them, as `torch.distributions.Categorical(logits=z)` defines them.
//!
//! Every function works on a batch of rows (`batch × n`, row-major) and writes into caller
//! buffers. Softmax subtracts each row's maximum first, so any finite logits are safe.

use rand::Rng;

fn check(logits: &[f32], n: usize, what: &str) -> usize {
    assert!(n > 0 && logits.len().is_multiple_of(n), "{what}: logits are not batch × {n}");
    logits.len() / n
}

/// `log softmax(z)` of each row into `out` (`batch × n`).
pub fn categorical_log_probs(logits: &[f32], n: usize, out: &mut [f32]) {
    check(logits, n, "categorical_log_probs");
    assert_eq!(out.len(), logits.len(), "categorical_log_probs: out and logits differ in length");
    for (z, o) in logits.chunks_exact(n).zip(out.chunks_exact_mut(n)) {
        let max = z.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let sum: f32 = z.iter().map(|&v| (v - max).exp()).sum();
        let log_norm = max + sum.ln();
        for (oj, &zj) in o.iter_mut().zip(z) {
            *oj = zj - log_norm;
        }
    }
}

/// `log π(a)` of each row's action `actions[i]` (< n) into `out` (`batch`), given the rows'
/// [`categorical_log_probs`].
pub fn categorical_log_prob(log_probs: &[f32], n: usize, actions: &[usize], out: &mut [f32]) {
    let batch = check(log_probs, n, "categorical_log_prob");
    assert_eq!(actions.len(), batch, "categorical_log_prob: actions is not batch");
    assert_eq!(out.len(), batch, "categorical_log_prob: out is not batch");
    for ((lp, &a), o) in log_probs.chunks_exact(n).zip(actions).zip(out.iter_mut()) {
        assert!(a < n, "categorical_log_prob: action {a} is not below {n}");
        *o = lp[a];
    }
}

/// Draws one action per row from `π = exp(log_probs)` by inverting its cumulative sum with one
/// uniform number, into `out` (`batch`).
pub fn categorical_sample(log_probs: &[f32], n: usize, rng: &mut impl Rng, out: &mut [usize]) {
    let batch = check(log_probs, n, "categorical_sample");
    assert_eq!(out.len(), batch, "categorical_sample: out is not batch");
    for (lp, o) in log_probs.chunks_exact(n).zip(out.iter_mut()) {
        let u: f32 = rng.random();
        let mut acc = 0.0f32;
        // The last action takes whatever rounding leaves above the cumulative sum.
        *o = n - 1;
        for (j, &l) in lp.iter().enumerate() {
            acc += l.exp();
            if u < acc {
                *o = j;
                break;
            }
        }
    }
}

/// The entropy `H = −Σ_j π_j log π_j` of each row into `out` (`batch`).
pub fn categorical_entropy(log_probs: &[f32], n: usize, out: &mut [f32]) {
    let batch = check(log_probs, n, "categorical_entropy");
    assert_eq!(out.len(), batch, "categorical_entropy: out is not batch");
    for (lp, o) in log_probs.chunks_exact(n).zip(out.iter_mut()) {
        *o = -lp.iter().map(|&l| l.exp() * l).sum::<f32>();
    }
}

/// Backward through the head of a loss `L = Σ_i (g_i log π(a_i) + h_i H_i)`: from
/// `grad_log_prob` (g, `batch`) and `grad_entropy` (h, `batch`; empty for none) **writes**
/// dL/dz (`batch × n`), with `∂log π(a)/∂z_j = 1[j = a] − π_j` and
/// `∂H/∂z_j = −π_j (log π_j + H)`.
pub fn categorical_backward(
    log_probs: &[f32],
    n: usize,
    actions: &[usize],
    grad_log_prob: &[f32],
    grad_entropy: &[f32],
    grad_logits: &mut [f32],
) {
    let batch = check(log_probs, n, "categorical_backward");
    assert_eq!(actions.len(), batch, "categorical_backward: actions is not batch");
    assert_eq!(grad_log_prob.len(), batch, "categorical_backward: grad_log_prob is not batch");
    assert!(
        grad_entropy.is_empty() || grad_entropy.len() == batch,
        "categorical_backward: grad_entropy is neither empty nor batch"
    );
    assert_eq!(grad_logits.len(), log_probs.len(), "categorical_backward: grad_logits and log_probs differ");
    for (i, (lp, gz)) in log_probs.chunks_exact(n).zip(grad_logits.chunks_exact_mut(n)).enumerate() {
        let (a, g) = (actions[i], grad_log_prob[i]);
        assert!(a < n, "categorical_backward: action {a} is not below {n}");
        let h_weight = grad_entropy.get(i).copied().unwrap_or(0.0);
        let entropy = if h_weight != 0.0 { -lp.iter().map(|&l| l.exp() * l).sum::<f32>() } else { 0.0 };
        for (j, (&l, out)) in lp.iter().zip(gz.iter_mut()).enumerate() {
            let p = l.exp();
            let d_log_prob = if j == a { 1.0 - p } else { -p };
            *out = g * d_log_prob - h_weight * p * (l + entropy);
        }
    }
}
