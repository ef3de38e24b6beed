//! A value function over beliefs as a set of α-vectors, V(b) = max_k α_k · b, and the policy
//! it gives: act as the maximizing vector's action.

use serde::Serialize;

/// α-vectors with their actions: what every POMDP solver here returns.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AlphaVectors {
    /// One vector per entry, a value per state.
    pub vectors: Vec<Vec<f64>>,
    /// The action of each vector.
    pub actions: Vec<usize>,
    /// V at the initial belief.
    pub value: f64,
    /// How far the last iteration may leave V from the solver's fixed point, by its last
    /// change: γδ/(1 − γ).
    pub bound: f64,
    /// Iterations done.
    pub iterations: usize,
}

impl AlphaVectors {
    /// The best vector's index and value at `b`.
    pub fn best(&self, b: &[f64]) -> (usize, f64) {
        let mut best = (0, f64::NEG_INFINITY);
        for (k, alpha) in self.vectors.iter().enumerate() {
            let v: f64 = alpha.iter().zip(b).map(|(a, p)| a * p).sum();
            if v > best.1 {
                best = (k, v);
            }
        }
        best
    }

    /// V(b).
    pub fn value_at(&self, b: &[f64]) -> f64 {
        self.best(b).1
    }

    /// The policy's action at `b`.
    pub fn action_at(&self, b: &[f64]) -> usize {
        self.actions[self.best(b).0]
    }
}
