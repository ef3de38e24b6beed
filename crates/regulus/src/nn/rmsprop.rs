//! RMSprop (Tieleman & Hinton, 2012) over a flat parameter vector, with PyTorch's
//! `torch.optim.RMSprop` semantics (not centered, no momentum, no weight decay), the optimizer
//! Stable-Baselines3's A2C uses (`alpha = 0.99`, `eps = 1e-5`):
//!
//! ```text
//! v ← α v + (1 − α) g²
//! θ ← θ − lr · g / (√v + ε)
//! ```
//!
//! ε is added outside the square root, as PyTorch does; TensorFlow's RMSprop adds it inside
//! (SB3's `RMSpropTFLike`), which differs while v is small.

use serde::{Deserialize, Serialize};

/// RMSprop's hyperparameters; every field has PyTorch's default.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct RmspropConfig {
    /// Learning rate. Default `1e-2`.
    pub lr: f32,
    /// Decay α of the mean square. Default `0.99`.
    pub alpha: f32,
    /// Added to the root mean square for numerical stability. Default `1e-8`.
    pub eps: f32,
}

impl Default for RmspropConfig {
    fn default() -> Self {
        Self { lr: 1e-2, alpha: 0.99, eps: 1e-8 }
    }
}

/// RMSprop's state for one parameter vector: the running mean square of the gradients.
#[derive(Clone, Debug, PartialEq)]
pub struct Rmsprop {
    config: RmspropConfig,
    square_avg: Vec<f32>,
    step: u64,
}

impl Rmsprop {
    /// Fresh state (zero mean square, step 0) for `num_params` parameters.
    pub fn new(num_params: usize, config: RmspropConfig) -> Self {
        Self { config, square_avg: vec![0.0; num_params], step: 0 }
    }

    /// The state [`Rmsprop::step_count`] and [`Rmsprop::square_avg`] describe (a checkpoint's).
    pub fn from_state(config: RmspropConfig, step: u64, square_avg: Vec<f32>) -> Self {
        Self { config, square_avg, step }
    }

    /// One update of `params` with gradient `grads`.
    ///
    /// # Panics
    /// If `params` or `grads` do not have the length this state was made for.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) {
        let n = self.square_avg.len();
        assert_eq!(params.len(), n, "Rmsprop::step: params length differs from the optimizer's");
        assert_eq!(grads.len(), n, "Rmsprop::step: grads length differs from the optimizer's");
        self.step += 1;
        let RmspropConfig { lr, alpha, eps } = self.config;
        let one_m_alpha = 1.0 - alpha;
        for ((p, &g), v) in params.iter_mut().zip(grads).zip(&mut self.square_avg) {
            *v = alpha * *v + one_m_alpha * g * g;
            *p -= lr * g / (v.sqrt() + eps);
        }
    }

    /// The hyperparameters.
    pub fn config(&self) -> &RmspropConfig {
        &self.config
    }

    /// Changes the learning rate (for schedules such as A2C's linear decay).
    pub fn set_lr(&mut self, lr: f32) {
        self.config.lr = lr;
    }

    /// How many steps have been taken.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// The running mean square `v` of the gradients.
    pub fn square_avg(&self) -> &[f32] {
        &self.square_avg
    }
}
