//! Policy iteration (slides "Algorithm 2 Policy Iteration", thesis pseudocode 2.2).
//!
//! ```text
//! 1  choose a policy π′ (here: the first action of every state)
//! 2  loop
//! 3    π := π′
//! 4–6  evaluate π exactly: solve V_π(s) = R(s,π(s)) + γ Σ_{s′} P(s′|s,π(s)) V_π(s′)
//! 7–8  improve: π′(s) := argmax_a R(s,a) + γ Σ_{s′} P(s′|s,a) V_π(s′)
//! 9  until π′ = π
//! ```
//!
//! The evaluation is one dense LU solve of (I − γ P_π) V = r_π with nalgebra, O(|S|³): exact,
//! and meant for the small MDPs policy iteration is used on here (a 100×100 gridworld belongs
//! to value iteration).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::model::TIE_TOLERANCE;
use super::{Mdp, MdpError, Solution};

/// Policy-iteration settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PolicyIterationConfig {
    /// Give up (with `converged = false`) after this many evaluate-improve rounds.
    /// Default 10 000 (policy iteration usually needs a handful).
    pub max_iterations: usize,
}

impl Default for PolicyIterationConfig {
    fn default() -> Self {
        Self { max_iterations: 10_000 }
    }
}

/// What policy iteration returns.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyIterationResult {
    /// V_π of the last policy evaluated, Q from it, and the greedy policy of that Q (the same
    /// as the last π up to ties, which are broken like the other solvers break them).
    pub solution: Solution,
    /// Evaluate-improve rounds done.
    pub iterations: usize,
    /// Whether the policy stopped changing.
    pub converged: bool,
}

/// Solves V_π = r_π + γ P_π V_π exactly (terminal states: V = 0). `policy` has one entry per
/// state, `None` exactly at terminal states (as in [`Solution::policy`]).
pub fn evaluate_policy(mdp: &Mdp, policy: &[Option<usize>]) -> Result<Vec<f64>, MdpError> {
    let n = mdp.n_states();
    let gamma = mdp.gamma();
    let mut a = DMatrix::<f64>::identity(n, n);
    let mut b = DVector::<f64>::zeros(n);
    for s in 0..n {
        // A terminal row stays V(s) = 0; the others get −γ P(s′|s,π(s)) off the identity.
        let Some(act) = policy[s] else { continue };
        b[s] = mdp.expected_reward(s, act);
        for t in mdp.transitions(s, act) {
            a[(s, t.next)] -= gamma * t.prob;
        }
    }
    let v = a.lu().solve(&b).ok_or(MdpError::SingularSystem)?;
    Ok(v.iter().copied().collect())
}

/// Runs policy iteration on `mdp`.
pub fn policy_iteration(
    mdp: &Mdp,
    config: &PolicyIterationConfig,
) -> Result<PolicyIterationResult, MdpError> {
    let n = mdp.n_states();
    // 1: an arbitrary but reproducible first policy.
    let mut policy: Vec<Option<usize>> = (0..n).map(|s| (mdp.n_actions(s) > 0).then_some(0)).collect();
    let mut iterations = 0;
    let mut converged = false;
    let mut v = vec![0.0; n];
    // 2: loop
    while iterations < config.max_iterations {
        iterations += 1;
        // 3–6: evaluate π exactly.
        v = evaluate_policy(mdp, &policy)?;
        // 7–8: improve greedily. π(s) is kept unless another action is better by more than
        // the tie tolerance: switching between equally good actions would never stop.
        let mut changed = false;
        for (s, slot) in policy.iter_mut().enumerate() {
            let Some(current) = *slot else { continue };
            let q_current = mdp.backup(s, current, &v);
            let mut best = current;
            let mut q_best = q_current;
            for a in 0..mdp.n_actions(s) {
                let q = mdp.backup(s, a, &v);
                if q > q_best {
                    best = a;
                    q_best = q;
                }
            }
            if best != current && q_best - q_current > TIE_TOLERANCE * q_current.abs().max(1.0) {
                *slot = Some(best);
                changed = true;
            }
        }
        // 9: until π′ = π.
        if !changed {
            converged = true;
            break;
        }
    }
    Ok(PolicyIterationResult { solution: Solution::from_values(mdp, v), iterations, converged })
}
