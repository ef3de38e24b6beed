//! Generalized state-dependent exploration (gSDE; Raffin, Kober & Stulp, 2022, "Smooth
//! Exploration for Robotic Reinforcement Learning"), as Stable-Baselines3's
//! `StateDependentNoiseDistribution` with its defaults (`full_std`, `exp` for σ, features
//! not learned, no squashing, ε = 1e-6).
//!
//! The noise is a linear function of features z(s) of the state (the actor's last hidden
//! layer): `a = μ(s) + z(s) · E` with an exploration matrix `E` (`p × d`, p features, d action
//! coordinates) drawn entry by entry from `N(0, σ_jk²)`, `σ = exp(L)` for a learned matrix `L`,
//! and kept for many steps — so a state is answered by the same perturbation each time it
//! comes back, instead of white noise from step to step. Over the draw of `E`, the action is
//! Gaussian per coordinate with the state-dependent variance
//! `σ_k(s)² = Σ_j z_j(s)² σ_jk²`, and SB3 learns from `N(μ(s), √(σ_k(s)² + ε))`: that is the
//! log-probability and entropy here.
//!
//! The gradients stop at z: SB3 detaches the features, so σ only trains `L`. The backward pass
//! is split as the chain rule runs, loss → (μ, σ²) → L, so that the entropy's term joins the
//! log-probability's at σ².
//!
//! Row-major throughout: features `batch × p`, `L` and each `E` `p × d`, means, actions and
//! variances `batch × d`.

use rand::Rng;
use rand_distr::StandardNormal;

/// `½ log(2π)`.
const HALF_LOG_2PI: f32 = 0.918_938_5;

/// What SB3 adds to σ(s)² before its square root, so that a state whose features are all 0
/// still has a proper distribution.
pub const SDE_EPSILON: f32 = 1e-6;

fn dims(latent: &[f32], log_std: &[f32], d: usize, what: &str) -> (usize, usize) {
    assert!(d > 0 && log_std.len().is_multiple_of(d), "{what}: log_std is not features × action_dim");
    let p = log_std.len() / d;
    assert!(p > 0 && latent.len().is_multiple_of(p), "{what}: latent is not batch × features");
    (p, latent.len() / p)
}

/// The variance of each action coordinate, `σ_k(s)² + ε = Σ_j z_j² exp(L_jk)² + ε`, of every
/// row of features `latent` (`batch × p`) under `log_std` (`L`, `p × d`), into `variance`
/// (`batch × d`).
///
/// # Panics
/// If a buffer has the wrong length.
pub fn sde_variance(latent: &[f32], log_std: &[f32], action_dim: usize, variance: &mut [f32]) {
    let d = action_dim;
    let (p, batch) = dims(latent, log_std, d, "sde_variance");
    assert_eq!(variance.len(), batch * d, "sde_variance: variance is not batch × action_dim");
    for (z, v) in latent.chunks_exact(p).zip(variance.chunks_exact_mut(d)) {
        v.fill(0.0);
        for (j, &zj) in z.iter().enumerate() {
            let z2 = zj * zj;
            for (vk, &l) in v.iter_mut().zip(&log_std[j * d..(j + 1) * d]) {
                let s = l.exp();
                *vk += z2 * (s * s);
            }
        }
        v.iter_mut().for_each(|vk| *vk += SDE_EPSILON);
    }
}

/// `log N(a; μ, diag v)` of each row, `Σ_k −(a_k − μ_k)²/(2 v_k) − ½ log v_k − ½ log 2π`, for
/// means, actions and variances ([`sde_variance`]) of `batch × d`, into `out` (`batch`).
///
/// # Panics
/// If a buffer has the wrong length.
pub fn sde_log_prob(mean: &[f32], variance: &[f32], actions: &[f32], out: &mut [f32]) {
    let batch = out.len();
    assert!(batch > 0 && mean.len().is_multiple_of(batch), "sde_log_prob: mean is not batch × action_dim");
    let d = mean.len() / batch;
    assert!(d > 0, "sde_log_prob: no action coordinates");
    assert_eq!(variance.len(), mean.len(), "sde_log_prob: variance and mean differ in length");
    assert_eq!(actions.len(), mean.len(), "sde_log_prob: actions and mean differ in length");
    for (((m, v), a), o) in
        mean.chunks_exact(d).zip(variance.chunks_exact(d)).zip(actions.chunks_exact(d)).zip(out.iter_mut())
    {
        let mut s = 0.0f32;
        for k in 0..d {
            let u = a[k] - m[k];
            s += -(u * u) / (2.0 * v[k]) - 0.5 * v[k].ln() - HALF_LOG_2PI;
        }
        *o = s;
    }
}

/// The entropy of each row's Gaussian, `Σ_k ½ log(2πe v_k)`, for variances of `batch × d`,
/// into `out` (`batch`).
///
/// # Panics
/// If the lengths do not fit.
pub fn sde_entropy(variance: &[f32], action_dim: usize, out: &mut [f32]) {
    assert_eq!(variance.len(), out.len() * action_dim, "sde_entropy: variance is not batch × action_dim");
    for (v, o) in variance.chunks_exact(action_dim).zip(out.iter_mut()) {
        *o = v.iter().map(|&vk| 0.5 + HALF_LOG_2PI + 0.5 * vk.ln()).sum();
    }
}

/// Backward of [`sde_log_prob`] and [`sde_entropy`] (actions held fixed): from dL/dlog p and
/// dL/dH of each row (`batch` each; `grad_entropy` may be empty for none) **writes** dL/dμ
/// and dL/dv (`batch × d` each): `∂log p/∂μ_k = (a_k − μ_k)/v_k`,
/// `∂log p/∂v_k = ((a_k − μ_k)²/v_k − 1)/(2 v_k)` and `∂H/∂v_k = 1/(2 v_k)`.
///
/// # Panics
/// If a buffer has the wrong length.
pub fn sde_log_prob_backward(
    mean: &[f32],
    variance: &[f32],
    actions: &[f32],
    grad_log_prob: &[f32],
    grad_entropy: &[f32],
    grad_mean: &mut [f32],
    grad_variance: &mut [f32],
) {
    let batch = grad_log_prob.len();
    assert!(
        batch > 0 && mean.len().is_multiple_of(batch),
        "sde_log_prob_backward: mean is not batch × action_dim"
    );
    let d = mean.len() / batch;
    for (buf, what) in [(variance, "variance"), (actions, "actions")] {
        assert_eq!(buf.len(), mean.len(), "sde_log_prob_backward: {what} and mean differ in length");
    }
    assert_eq!(grad_mean.len(), mean.len(), "sde_log_prob_backward: grad_mean and mean differ in length");
    assert_eq!(
        grad_variance.len(),
        mean.len(),
        "sde_log_prob_backward: grad_variance and mean differ in length"
    );
    assert!(
        grad_entropy.is_empty() || grad_entropy.len() == batch,
        "sde_log_prob_backward: grad_entropy is neither empty nor batch"
    );
    for (i, &g) in grad_log_prob.iter().enumerate() {
        let h = grad_entropy.get(i).copied().unwrap_or(0.0);
        for k in i * d..(i + 1) * d {
            let (u, v) = (actions[k] - mean[k], variance[k]);
            grad_mean[k] = g * u / v;
            grad_variance[k] = (g * (u * u / v - 1.0) + h) / (2.0 * v);
        }
    }
}

/// Backward of [`sde_variance`] with respect to `L` (the features are constants): from dL/dv
/// (`batch × d`) **adds** `Σ_i dL/dv_ik · 2 z_ij² exp(L_jk)²` into `grad_log_std` (`p × d`).
///
/// # Panics
/// If a buffer has the wrong length.
pub fn sde_variance_backward(
    latent: &[f32],
    log_std: &[f32],
    action_dim: usize,
    grad_variance: &[f32],
    grad_log_std: &mut [f32],
) {
    let d = action_dim;
    let (p, batch) = dims(latent, log_std, d, "sde_variance_backward");
    assert_eq!(
        grad_variance.len(),
        batch * d,
        "sde_variance_backward: grad_variance is not batch × action_dim"
    );
    assert_eq!(
        grad_log_std.len(),
        log_std.len(),
        "sde_variance_backward: grad_log_std and log_std differ in length"
    );
    for j in 0..p {
        for k in 0..d {
            let mut acc = 0.0f32;
            for i in 0..batch {
                let z = latent[i * p + j];
                acc += grad_variance[i * d + k] * (z * z);
            }
            let s = log_std[j * d + k].exp();
            grad_log_std[j * d + k] += 2.0 * (s * s) * acc;
        }
    }
}

/// Draws one exploration matrix `E` (`p × d`) per env copy into `out` (`copies × p × d`),
/// matrix by matrix, row-major: `E_jk = exp(L_jk) ε` with ε ~ N(0, 1) (SB3's
/// `Normal(0, σ).rsample`).
///
/// # Panics
/// If `out` is not a whole number of matrices of `log_std`'s size.
pub fn sde_exploration_matrices(log_std: &[f32], rng: &mut impl Rng, out: &mut [f32]) {
    assert!(
        !log_std.is_empty() && out.len().is_multiple_of(log_std.len()),
        "sde_exploration_matrices: out is not copies × features × action_dim"
    );
    for e in out.chunks_exact_mut(log_std.len()) {
        for (x, &l) in e.iter_mut().zip(log_std) {
            let eps: f32 = rng.sample(StandardNormal);
            *x = l.exp() * eps;
        }
    }
}

/// The actions `a_i = μ_i + z_i · E_i` of rows whose copy `i` has the exploration matrix `E_i`
/// (`matrices`: `batch × p × d`, one per row), for means `batch × d` and features `batch × p`,
/// into `out` (`batch × d`).
///
/// # Panics
/// If a buffer has the wrong length.
pub fn sde_sample(mean: &[f32], latent: &[f32], matrices: &[f32], action_dim: usize, out: &mut [f32]) {
    let d = action_dim;
    assert!(d > 0 && mean.len().is_multiple_of(d), "sde_sample: mean is not batch × action_dim");
    assert_eq!(out.len(), mean.len(), "sde_sample: out and mean differ in length");
    let batch = mean.len() / d;
    assert!(batch > 0 && latent.len().is_multiple_of(batch), "sde_sample: latent is not batch × features");
    let p = latent.len() / batch;
    assert_eq!(matrices.len(), batch * p * d, "sde_sample: matrices is not batch × features × action_dim");
    for (((m, z), e), o) in mean
        .chunks_exact(d)
        .zip(latent.chunks_exact(p))
        .zip(matrices.chunks_exact(p * d))
        .zip(out.chunks_exact_mut(d))
    {
        // The noise z · E first, then the mean: SB3's `mean + noise`.
        o.fill(0.0);
        for (j, &zj) in z.iter().enumerate() {
            for (ok, &ejk) in o.iter_mut().zip(&e[j * d..(j + 1) * d]) {
                *ok += zj * ejk;
            }
        }
        o.iter_mut().zip(m).for_each(|(ok, &mk)| *ok += mk);
    }
}
