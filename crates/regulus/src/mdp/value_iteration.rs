//! Value iteration (slides "Algorithm 1 Value Iteration", thesis pseudocode 2.1).
//!
//! ```text
//! 1  initialize V(s) = 0 for all s
//! 2  loop until max_s |V(s) − V′(s)| < ε
//! 3      V′ := V
//! 4      for s ∈ S
//! 5          for a ∈ A(s):  Q(s,a) := R(s,a) + γ Σ_{s′} P(s′|s,a) V′(s′)
//! 8          V(s) := max_a Q(s,a)
//! ```
//!
//! Stopping rule (thesis §2.5.1, after Williams & Baird 1993): once successive value functions
//! differ by less than ε in the max norm, the greedy policy of V loses at most 2εγ/(1 − γ)
//! against the optimal one, and V itself is within εγ/(1 − γ) of V*. The result reports both
//! bounds for the δ actually reached.

use serde::{Deserialize, Serialize};

use super::{Mdp, MdpError, Solution};

/// Value-iteration settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ValueIterationConfig {
    /// Stop once max_s |V_k(s) − V_{k−1}(s)| < ε. Default 1e-10 (so V is within 1e-9 of V*
    /// at γ = 0.9).
    pub epsilon: f64,
    /// Give up (with `converged = false`) after this many sweeps. Default 100 000.
    pub max_iterations: usize,
    /// Run exactly this many sweeps and ignore ε (the slides' tables: iteration 1 is the first
    /// sweep from V = 0). Default: none.
    pub sweeps: Option<usize>,
    /// Keep V after every sweep in [`ValueIterationResult::history`]. Default false.
    pub keep_history: bool,
}

impl Default for ValueIterationConfig {
    fn default() -> Self {
        Self { epsilon: 1e-10, max_iterations: 100_000, sweeps: None, keep_history: false }
    }
}

/// What value iteration returns.
#[derive(Clone, Debug, PartialEq)]
pub struct ValueIterationResult {
    /// V after the last sweep, Q from one more backup of it, and the greedy policy of that Q.
    pub solution: Solution,
    /// Sweeps done.
    pub iterations: usize,
    /// max_s |V_k(s) − V_{k−1}(s)| of the last sweep (∞ if no sweep was done).
    pub delta: f64,
    /// Whether δ < ε was reached.
    pub converged: bool,
    /// γδ/(1 − γ): a bound on max_s |V(s) − V*(s)|.
    pub value_error_bound: f64,
    /// 2γδ/(1 − γ) (thesis §2.5.1): a bound on how much the greedy policy loses against π*.
    pub policy_loss_bound: f64,
    /// V after sweep 1, 2, … (empty unless `keep_history`).
    pub history: Vec<Vec<f64>>,
}

/// One synchronous Bellman sweep: `v_new(s) = max_a R(s,a) + γ Σ P(s′|s,a) v_old(s′)`, 0 at
/// terminal states. Returns max_s |v_new(s) − v_old(s)|. Allocates nothing. Both slices must
/// have `mdp.n_states()` entries (it panics otherwise: a caller bug, not bad input).
///
/// Synchronous (reading only the previous sweep, thesis line 3's V′) rather than in place:
/// that is what reproduces the slides' tables after 2, 3 and 4 iterations.
pub fn bellman_sweep(mdp: &Mdp, v_old: &[f64], v_new: &mut [f64]) -> f64 {
    let mut delta: f64 = 0.0;
    for s in 0..mdp.n_states() {
        let mut best = f64::NEG_INFINITY;
        for g in mdp.action_ids(s) {
            best = best.max(mdp.backup_global(g, v_old));
        }
        // A terminal state has no action: the episode has ended, nothing more is earned.
        let v = if best == f64::NEG_INFINITY { 0.0 } else { best };
        delta = delta.max((v - v_old[s]).abs());
        v_new[s] = v;
    }
    delta
}

/// Runs value iteration on `mdp`.
pub fn value_iteration(mdp: &Mdp, config: &ValueIterationConfig) -> Result<ValueIterationResult, MdpError> {
    if !(config.epsilon.is_finite() && config.epsilon > 0.0) {
        return Err(MdpError::InvalidParameter {
            name: "epsilon",
            value: config.epsilon,
            expected: "the stopping tolerance must be a positive number (e.g. 1e-10)",
        });
    }
    let limit = config.sweeps.unwrap_or(config.max_iterations);
    let n = mdp.n_states();
    if config.keep_history {
        crate::memory::check(limit as u64, 8 * n as u64, || format!("the values of {limit} sweeps"))
            .map_err(|e| MdpError::Problem(e.to_string()))?;
    }

    // 1: V(s) = 0, as the slides' first table shows (the thesis's −∞ start would make the
    // iteration-k tables meaningless).
    let mut v = vec![0.0; n];
    let mut v_prev = vec![0.0; n];
    let mut history = Vec::new();
    let mut delta = f64::INFINITY;
    let mut iterations = 0;

    // 2: loop until |V − V′| < ε (or exactly `sweeps` times).
    while iterations < limit {
        // 3: V′ := V — swap buffers instead of copying.
        std::mem::swap(&mut v, &mut v_prev);
        // 4–8: every state's V from the Q of V′.
        delta = bellman_sweep(mdp, &v_prev, &mut v);
        iterations += 1;
        if config.keep_history {
            history.push(v.clone());
        }
        if config.sweeps.is_none() && delta < config.epsilon {
            break;
        }
        // A sweep that changed nothing is a fixed point: every later sweep gives the same
        // bits, so asking for any number of sweeps ends here, with the same result.
        if delta == 0.0 && !config.keep_history {
            iterations = limit;
            break;
        }
    }

    let gamma = mdp.gamma();
    let value_error_bound = gamma * delta / (1.0 - gamma);
    Ok(ValueIterationResult {
        solution: Solution::from_values(mdp, v),
        iterations,
        delta,
        converged: delta < config.epsilon,
        value_error_bound,
        policy_loss_bound: 2.0 * value_error_bound,
        history,
    })
}
