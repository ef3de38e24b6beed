//! The linear program of the slides ("Linear Programming"): from eq. (3)–(4), V* is the
//! smallest V satisfying every Bellman inequality,
//!
//! ```text
//! minimize    Σ_s V(s)
//! subject to  V(s) ≥ R(s,a) + γ Σ_{s′} P(s′|s,a) V(s′)   for every non-terminal s and a ∈ A(s)
//!             V(s) = 0                                   for every terminal s
//! ```
//!
//! Any V meeting the constraints dominates V* (the Bellman operator is monotone and V ≥ T V
//! implies V ≥ V*), and V* meets them with equality at its optimal actions, so the minimum of
//! any positive-weighted sum is V*. Q* and π* then follow from one backup of V*.
//!
//! Solved with good_lp's pure-Rust `microlp` simplex backend: a simplex vertex solves the tight
//! constraints exactly, so the values agree with the other solvers to round-off (an interior
//! point method would stop at its own tolerance).

use good_lp::{microlp, variable, Expression, ProblemVariables, SolverModel, Variable};

use super::{Mdp, MdpError, Solution};

/// Solves `mdp` by its linear program; returns V*, Q* and π*.
pub fn solve_lp(mdp: &Mdp) -> Result<Solution, MdpError> {
    let n = mdp.n_states();
    let gamma = mdp.gamma();

    // Variables: V(s) for the non-terminal states, free in sign (rewards may be negative).
    // Terminal values are the constant 0 and are left out of the program altogether.
    let mut vars = ProblemVariables::new();
    let var_of: Vec<Option<Variable>> =
        (0..n).map(|s| (!mdp.is_terminal(s)).then(|| vars.add(variable()))).collect();

    // Objective: minimize Σ_s V(s).
    let objective: Expression = var_of.iter().flatten().copied().sum();
    let mut model = vars.minimise(objective).using(microlp);

    // One constraint per (s, a): V(s) − γ Σ_{s′} P(s′|s,a) V(s′) ≥ R(s,a).
    for s in 0..n {
        let Some(vs) = var_of[s] else { continue };
        for a in 0..mdp.n_actions(s) {
            let mut lhs = Expression::from(vs);
            for t in mdp.transitions(s, a) {
                if let Some(vn) = var_of[t.next] {
                    lhs.add_mul(-gamma * t.prob, vn);
                }
            }
            model.add_constraint(lhs.geq(mdp.expected_reward(s, a)));
        }
    }

    let lp_solution = model.solve().map_err(|e| MdpError::Lp(format!("the solver failed: {e}")))?;
    let values: Vec<f64> =
        var_of.iter().map(|v| v.map_or(0.0, |v| good_lp::Solution::value(&lp_solution, v))).collect();
    Ok(Solution::from_values(mdp, values))
}
