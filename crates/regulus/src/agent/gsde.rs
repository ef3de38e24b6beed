//! The state of gSDE's exploration (see [`crate::nn::sde_sample`]): one exploration matrix per
//! env copy, and whether the next rollout must draw new ones.
//!
//! Stable-Baselines3 redraws the matrices at the start of every rollout
//! (`policy.reset_noise(n_envs)` in `collect_rollouts`, with `sde_sample_freq = -1`), from log σ
//! as the last update left it. Here the update marks a redraw as due and the rollout's first
//! action makes it: the same draws at the same point, without a hook in the loop, so an agent
//! driven without the loop (tests) follows the same rule. Both the matrices and the flag
//! travel in checkpoints, so a resumed run draws exactly what the straight one did.

use super::AgentError;
use crate::nn::sde_exploration_matrices;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

/// The exploration matrices of every env copy (`copies × features × action_dim`).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ExplorationMatrices {
    copies: usize,
    matrices: Vec<f32>,
    redraw_due: bool,
}

impl ExplorationMatrices {
    /// Matrices for `copies` env copies of a `features × action_dim` log σ, to be drawn at the
    /// first action.
    pub fn new(copies: usize, features: usize, action_dim: usize) -> Self {
        Self { copies, matrices: vec![0.0; copies * features * action_dim], redraw_due: true }
    }

    /// The number of env copies (rows of an acting batch).
    pub fn copies(&self) -> usize {
        self.copies
    }

    /// The matrices for acting: redrawn from `log_std` first when a redraw is due.
    pub fn for_acting(&mut self, log_std: &[f32], rng: &mut Pcg64Mcg) -> &[f32] {
        if self.redraw_due {
            sde_exploration_matrices(log_std, rng, &mut self.matrices);
            self.redraw_due = false;
        }
        &self.matrices
    }

    /// The matrices as they are (zeros before the first draw).
    pub fn matrices(&self) -> &[f32] {
        &self.matrices
    }

    /// The rollout has been learned from: the next one draws new matrices.
    pub fn end_rollout(&mut self) {
        self.redraw_due = true;
    }

    /// The state as bits.
    pub fn to_bits(&self) -> ExplorationBits {
        ExplorationBits {
            matrices: self.matrices.iter().map(|x| x.to_bits()).collect(),
            redraw_due: self.redraw_due,
        }
    }

    /// Restores [`ExplorationMatrices::to_bits`], checking its shape.
    pub fn restore(&mut self, bits: &ExplorationBits) -> Result<(), AgentError> {
        if bits.matrices.len() != self.matrices.len() {
            return Err(AgentError::Load(format!(
                "the saved gSDE exploration matrices have {} values, the agent {} ({} env copies)",
                bits.matrices.len(),
                self.matrices.len(),
                self.copies
            )));
        }
        self.matrices = bits.matrices.iter().map(|&b| f32::from_bits(b)).collect();
        self.redraw_due = bits.redraw_due;
        Ok(())
    }
}

/// An [`ExplorationMatrices`]' saved state.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct ExplorationBits {
    matrices: Vec<u32>,
    redraw_due: bool,
}
