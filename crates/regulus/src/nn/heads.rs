//! What turns an MLP's raw output into Q-values or a distribution over actions, with the
//! backward pass of each:
//!
//! - **dueling** (Wang et al., 2016): the raw row `[v, a₀ … a_{n−1}]` gives
//!   `q_j = v + a_j − mean(a)`;
//! - **tanh-squashed Gaussian** (SAC, Haarnoja et al., 2018, appendix C): the raw row
//!   `[μ₀ … μ_{d−1}, s₀ … s_{d−1}]` with `log σ = clamp(s, −20, 2)` gives the reparameterized
//!   sample `u = μ + σ ε`, `a = tanh u` and
//!   `log π(a) = Σ_i [log N(u_i; μ_i, σ_i) − log(1 − tanh² u_i)]`;
//! - **diagonal Gaussian** (PPO): mean from the network, `log σ` a state-independent
//!   parameter vector; log-probability, its gradient, sampling and entropy.
//!
//! Every function works on a batch of rows, row-major, and writes into caller buffers.

use rand::Rng;
use rand_distr::StandardNormal;

/// `½ log(2π)`.
const HALF_LOG_2PI: f32 = 0.918_938_5;

/// Lower clamp of SAC's `log σ` (Stable-Baselines3's `LOG_STD_MIN`).
pub const LOG_STD_MIN: f32 = -20.0;
/// Upper clamp of SAC's `log σ` (Stable-Baselines3's `LOG_STD_MAX`).
pub const LOG_STD_MAX: f32 = 2.0;

/// Dueling combination: `raw` is `batch × (1 + n_actions)` with the state value first in each
/// row; writes `q` (`batch × n_actions`) with `q_j = v + a_j − mean_k a_k`.
///
/// # Panics
/// If a buffer has the wrong length or `n_actions` is 0.
pub fn dueling_forward(raw: &[f32], batch: usize, n_actions: usize, q: &mut [f32]) {
    assert!(n_actions > 0, "dueling_forward: n_actions must be at least 1");
    assert_eq!(raw.len(), batch * (1 + n_actions), "dueling_forward: raw is not batch × (1 + n_actions)");
    assert_eq!(q.len(), batch * n_actions, "dueling_forward: q is not batch × n_actions");
    for (r, qr) in raw.chunks_exact(1 + n_actions).zip(q.chunks_exact_mut(n_actions)) {
        let (v, a) = (r[0], &r[1..]);
        let mean = a.iter().sum::<f32>() / n_actions as f32;
        for (qj, aj) in qr.iter_mut().zip(a) {
            *qj = v + aj - mean;
        }
    }
}

/// Backward of [`dueling_forward`]: from `grad_q` = dL/dq (`batch × n_actions`) **writes**
/// dL/draw (`batch × (1 + n_actions)`): `dL/dv = Σ_j g_j`, `dL/da_k = g_k − mean_j g_j`.
///
/// # Panics
/// If a buffer has the wrong length or `n_actions` is 0.
pub fn dueling_backward(grad_q: &[f32], batch: usize, n_actions: usize, grad_raw: &mut [f32]) {
    assert!(n_actions > 0, "dueling_backward: n_actions must be at least 1");
    assert_eq!(grad_q.len(), batch * n_actions, "dueling_backward: grad_q is not batch × n_actions");
    assert_eq!(
        grad_raw.len(),
        batch * (1 + n_actions),
        "dueling_backward: grad_raw is not batch × (1 + n_actions)"
    );
    for (g, gr) in grad_q.chunks_exact(n_actions).zip(grad_raw.chunks_exact_mut(1 + n_actions)) {
        let sum = g.iter().sum::<f32>();
        let mean = sum / n_actions as f32;
        gr[0] = sum;
        for (d, gk) in gr[1..].iter_mut().zip(g) {
            *d = gk - mean;
        }
    }
}

/// `softplus(x) = log(1 + eˣ)`, in a form that neither overflows nor loses precision.
fn softplus(x: f32) -> f32 {
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

/// `log(1 − tanh² u) = 2 (log 2 − u − softplus(−2u))`, exact where `1 − tanh² u` rounds to 0.
fn log_one_minus_tanh_sq(u: f32) -> f32 {
    2.0 * (std::f32::consts::LN_2 - u - softplus(-2.0 * u))
}

/// SAC's tanh-squashed Gaussian policy head: samples actions and their log-probabilities from
/// the actor's raw output and keeps what its backward pass needs. Sized for a maximum batch;
/// a larger batch makes it grow.
#[derive(Clone, Debug)]
pub struct TanhGaussian {
    dim: usize,
    batch: usize,
    /// The standard-normal noise ε of the last sample.
    noise: Vec<f32>,
    /// σ = exp(clamped log σ).
    std: Vec<f32>,
    /// 1 where the raw log σ was inside [LOG_STD_MIN, LOG_STD_MAX] (the clamp passes the
    /// gradient), 0 outside.
    pass: Vec<f32>,
    /// a = tanh(u).
    action: Vec<f32>,
    log_prob: Vec<f32>,
}

impl TanhGaussian {
    /// A head for `action_dim`-dimensional actions (the MLP's output is `2 × action_dim`).
    pub fn new(action_dim: usize, max_batch: usize) -> Self {
        assert!(action_dim > 0, "TanhGaussian::new: action_dim must be at least 1");
        let n = action_dim * max_batch;
        Self {
            dim: action_dim,
            batch: 0,
            noise: vec![0.0; n],
            std: vec![0.0; n],
            pass: vec![0.0; n],
            action: vec![0.0; n],
            log_prob: vec![0.0; max_batch],
        }
    }

    /// The action dimension.
    pub fn action_dim(&self) -> usize {
        self.dim
    }

    fn prepare(&mut self, raw: &[f32], batch: usize) {
        assert_eq!(raw.len(), batch * 2 * self.dim, "TanhGaussian: raw is not batch × 2·action_dim");
        let n = batch * self.dim;
        if self.noise.len() < n {
            for v in [&mut self.noise, &mut self.std, &mut self.pass, &mut self.action] {
                v.resize(n, 0.0);
            }
            self.log_prob.resize(batch, 0.0);
        }
        self.batch = batch;
    }

    /// Draws ε ~ N(0, I) (row by row, one value per action dimension) and returns the
    /// squashed actions (`batch × action_dim`, in (−1, 1)) and their log-probabilities
    /// (`batch`). `raw` is the actor's output, `batch × 2·action_dim`: means, then raw log σ.
    pub fn sample(&mut self, raw: &[f32], batch: usize, rng: &mut impl Rng) -> (&[f32], &[f32]) {
        self.prepare(raw, batch);
        for e in &mut self.noise[..batch * self.dim] {
            *e = rng.sample(StandardNormal);
        }
        self.compute(raw)
    }

    /// As [`TanhGaussian::sample`] with the noise ε given (`batch × action_dim`): for tests
    /// and for callers that draw the noise themselves.
    pub fn sample_with_noise(&mut self, raw: &[f32], batch: usize, noise: &[f32]) -> (&[f32], &[f32]) {
        self.prepare(raw, batch);
        assert_eq!(noise.len(), batch * self.dim, "TanhGaussian: noise is not batch × action_dim");
        self.noise[..noise.len()].copy_from_slice(noise);
        self.compute(raw)
    }

    fn compute(&mut self, raw: &[f32]) -> (&[f32], &[f32]) {
        let (d, batch) = (self.dim, self.batch);
        for b in 0..batch {
            let (mean, log_std) = raw[b * 2 * d..(b + 1) * 2 * d].split_at(d);
            let mut logp = 0.0f32;
            for i in 0..d {
                let k = b * d + i;
                let s = log_std[i];
                let ls = s.clamp(LOG_STD_MIN, LOG_STD_MAX);
                // PyTorch's clamp passes the gradient at the bounds themselves.
                self.pass[k] = if (LOG_STD_MIN..=LOG_STD_MAX).contains(&s) { 1.0 } else { 0.0 };
                let std = ls.exp();
                let e = self.noise[k];
                let u = mean[i] + std * e;
                self.std[k] = std;
                self.action[k] = u.tanh();
                // log N(u; μ, σ) with (u − μ)/σ = ε exactly.
                logp += -0.5 * e * e - ls - HALF_LOG_2PI - log_one_minus_tanh_sq(u);
            }
            self.log_prob[b] = logp;
        }
        (&self.action[..batch * d], &self.log_prob[..batch])
    }

    /// The actions of the last sample (`batch × action_dim`).
    pub fn actions(&self) -> &[f32] {
        &self.action[..self.batch * self.dim]
    }

    /// The log-probabilities of the last sample (`batch`).
    pub fn log_probs(&self) -> &[f32] {
        &self.log_prob[..self.batch]
    }

    /// Backward of the last sample with ε held fixed (the reparameterization trick): from
    /// dL/daction (`batch × action_dim`) and dL/dlog π (`batch`), **writes** dL/draw
    /// (`batch × 2·action_dim`, means then log σ — what [`crate::nn::Mlp::backward`] takes).
    ///
    /// With `u = μ + σε`: `∂a/∂u = 1 − a²`, `∂log π/∂u = 2a` (from the tanh correction; the
    /// Gaussian term does not depend on μ once ε is fixed), `∂log π/∂log σ = −1` directly,
    /// and `∂u/∂log σ = σε`. The clamp of log σ stops the gradient outside [−20, 2].
    pub fn backward(&self, grad_action: &[f32], grad_log_prob: &[f32], grad_raw: &mut [f32]) {
        let (d, batch) = (self.dim, self.batch);
        assert_eq!(
            grad_action.len(),
            batch * d,
            "TanhGaussian::backward: grad_action is not batch × action_dim"
        );
        assert_eq!(grad_log_prob.len(), batch, "TanhGaussian::backward: grad_log_prob is not batch");
        assert_eq!(
            grad_raw.len(),
            batch * 2 * d,
            "TanhGaussian::backward: grad_raw is not batch × 2·action_dim"
        );
        for b in 0..batch {
            let glp = grad_log_prob[b];
            let (gm, gs) = grad_raw[b * 2 * d..(b + 1) * 2 * d].split_at_mut(d);
            for i in 0..d {
                let k = b * d + i;
                let a = self.action[k];
                let gu = grad_action[k] * (1.0 - a * a) + glp * 2.0 * a;
                gm[i] = gu;
                gs[i] = (gu * self.std[k] * self.noise[k] - glp) * self.pass[k];
            }
        }
    }

    /// The deterministic (evaluation) action `tanh(μ)` of each row of `raw` into `out`
    /// (`batch × action_dim`).
    pub fn mean_action(raw: &[f32], batch: usize, action_dim: usize, out: &mut [f32]) {
        assert_eq!(
            raw.len(),
            batch * 2 * action_dim,
            "TanhGaussian::mean_action: raw is not batch × 2·action_dim"
        );
        assert_eq!(out.len(), batch * action_dim, "TanhGaussian::mean_action: out is not batch × action_dim");
        for (r, o) in raw.chunks_exact(2 * action_dim).zip(out.chunks_exact_mut(action_dim)) {
            for (oi, m) in o.iter_mut().zip(&r[..action_dim]) {
                *oi = m.tanh();
            }
        }
    }
}

/// Draws `a = μ + σ ε` for a diagonal Gaussian with state-independent `log_std` (length `d`)
/// and per-row means (`batch × d`), into `out` (`batch × d`), row by row.
pub fn diag_gaussian_sample(mean: &[f32], log_std: &[f32], rng: &mut impl Rng, out: &mut [f32]) {
    let d = log_std.len();
    assert!(d > 0 && mean.len().is_multiple_of(d), "diag_gaussian_sample: mean is not batch × log_std.len()");
    assert_eq!(out.len(), mean.len(), "diag_gaussian_sample: out and mean differ in length");
    for (m, o) in mean.chunks_exact(d).zip(out.chunks_exact_mut(d)) {
        for i in 0..d {
            let e: f32 = rng.sample(StandardNormal);
            o[i] = m[i] + log_std[i].exp() * e;
        }
    }
}

/// `log N(a; μ, diag σ²)` of each row: `Σ_i −½((a_i − μ_i)/σ_i)² − log σ_i − ½ log 2π`, with
/// means and actions `batch × d`, `log_std` of length `d`, into `out` (`batch`).
pub fn diag_gaussian_log_prob(mean: &[f32], log_std: &[f32], actions: &[f32], out: &mut [f32]) {
    let d = log_std.len();
    assert!(
        d > 0 && mean.len().is_multiple_of(d),
        "diag_gaussian_log_prob: mean is not batch × log_std.len()"
    );
    assert_eq!(actions.len(), mean.len(), "diag_gaussian_log_prob: actions and mean differ in length");
    assert_eq!(out.len(), mean.len() / d, "diag_gaussian_log_prob: out is not batch");
    for ((m, a), o) in mean.chunks_exact(d).zip(actions.chunks_exact(d)).zip(out.iter_mut()) {
        let mut s = 0.0f32;
        for i in 0..d {
            let z = (a[i] - m[i]) * (-log_std[i]).exp();
            s += -0.5 * z * z - log_std[i] - HALF_LOG_2PI;
        }
        *o = s;
    }
}

/// Backward of [`diag_gaussian_log_prob`] (actions held fixed): from dL/dlog p (`batch`)
/// **writes** dL/dmean (`batch × d`) and **adds** dL/dlog σ (length `d`, summed over the
/// batch): `∂log p/∂μ_i = (a_i − μ_i)/σ_i²`, `∂log p/∂log σ_i = ((a_i − μ_i)/σ_i)² − 1`.
pub fn diag_gaussian_log_prob_backward(
    mean: &[f32],
    log_std: &[f32],
    actions: &[f32],
    grad_log_prob: &[f32],
    grad_mean: &mut [f32],
    grad_log_std: &mut [f32],
) {
    let d = log_std.len();
    assert!(
        d > 0 && mean.len().is_multiple_of(d),
        "diag_gaussian_log_prob_backward: mean is not batch × log_std.len()"
    );
    assert_eq!(
        actions.len(),
        mean.len(),
        "diag_gaussian_log_prob_backward: actions and mean differ in length"
    );
    assert_eq!(
        grad_mean.len(),
        mean.len(),
        "diag_gaussian_log_prob_backward: grad_mean and mean differ in length"
    );
    assert_eq!(
        grad_log_prob.len(),
        mean.len() / d,
        "diag_gaussian_log_prob_backward: grad_log_prob is not batch"
    );
    assert_eq!(grad_log_std.len(), d, "diag_gaussian_log_prob_backward: grad_log_std is not log_std.len()");
    for (((m, a), &g), gm) in mean
        .chunks_exact(d)
        .zip(actions.chunks_exact(d))
        .zip(grad_log_prob)
        .zip(grad_mean.chunks_exact_mut(d))
    {
        for i in 0..d {
            let inv_std = (-log_std[i]).exp();
            let z = (a[i] - m[i]) * inv_std;
            gm[i] = g * z * inv_std;
            grad_log_std[i] += g * (z * z - 1.0);
        }
    }
}

/// Entropy of a diagonal Gaussian, `Σ_i log σ_i + ½(1 + log 2π)` — the same for every state
/// when `log σ` is state-independent. Its gradient is 1 for every `log σ_i`.
pub fn diag_gaussian_entropy(log_std: &[f32]) -> f32 {
    log_std.iter().map(|&s| s + 0.5 + HALF_LOG_2PI).sum()
}
