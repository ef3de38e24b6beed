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
#[derive(Clone, Debug, PartialEq)]
pub struct Adam {
    config: AdamConfig,
    m: Vec<f32>,
    v: Vec<f32>,
    step: u64,
}

impl Adam {
    /// Fresh state (zero moments, step 0) for `num_params` parameters.
    pub fn new(num_params: usize, config: AdamConfig) -> Self {
        Self { config, m: vec![0.0; num_params], v: vec![0.0; num_params], step: 0 }
    }

    /// State restored from a file; the caller has checked that `m` and `v` have equal lengths.
    pub(crate) fn from_state(config: AdamConfig, step: u64, m: Vec<f32>, v: Vec<f32>) -> Self {
        debug_assert_eq!(m.len(), v.len());
        Self { config, m, v, step }
    }

    /// One update of `params` with gradient `grads`.
    ///
    /// # Panics
    /// If `params` or `grads` do not have the length this state was made for.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) {
        assert_eq!(params.len(), self.m.len(), "Adam::step: params length differs from the optimizer's");
        assert_eq!(grads.len(), self.m.len(), "Adam::step: grads length differs from the optimizer's");
        self.step += 1;
        let AdamConfig { lr, beta1, beta2, eps } = self.config;
        // PyTorch computes the bias corrections as Python floats (f64).
        let t = self.step as f64;
        let bias1 = 1.0 - (beta1 as f64).powf(t);
        let bias2_sqrt = (1.0 - (beta2 as f64).powf(t)).sqrt();
        let step_size = (lr as f64 / bias1) as f32;
        let inv_bias2_sqrt = (1.0 / bias2_sqrt) as f32;
        let (one_m_b1, one_m_b2) = (1.0 - beta1, 1.0 - beta2);
        for (((p, &g), m), v) in params.iter_mut().zip(grads).zip(&mut self.m).zip(&mut self.v) {
            *m = beta1 * *m + one_m_b1 * g;
            *v = beta2 * *v + one_m_b2 * g * g;
            let denom = v.sqrt() * inv_bias2_sqrt + eps;
            *p -= step_size * *m / denom;
        }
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
        self.m.len()
    }

    /// The first-moment estimate `m`.
    pub fn first_moment(&self) -> &[f32] {
        &self.m
    }

    /// The second-moment estimate `v`.
    pub fn second_moment(&self) -> &[f32] {
        &self.v
    }
}
