//! Exact value iteration over α-vectors with incremental pruning (Cassandra, Littman & Zhang
//! 1997), for small POMDPs.
//!
//! A backup of V = {α} is, for each action a, the cross-sum over observations o of the sets
//! S^{a,o} = {R_a/|O| + γ Γ^{a,o} α}, where Γ^{a,o} α (s) = Σ_s′ T(s′|s,a) O(o|s′,a) α(s′); the
//! union over actions is the new V. Incremental pruning prunes every S^{a,o}, every partial
//! cross-sum and the union, so the sets stay as small as the value function allows. Pruning
//! keeps a vector only where it is strictly best somewhere on the belief simplex, which a
//! linear program decides (Lark's filter, White 1991): maximize δ such that α·b ≥ β·b + δ for
//! every vector β kept so far, over beliefs b.
//!
//! From the lower bound min R/(1 − γ) the iterates increase monotonically to V*, and the
//! largest gain of a backup, δ = max_b V_{n+1}(b) − V_n(b) (one linear program per vector),
//! bounds the distance left: ‖V* − V_{n+1}‖ ≤ γδ/(1 − γ).

use super::alpha::AlphaVectors;
use super::{Pomdp, PomdpError};
use good_lp::{microlp, variable, Expression, ProblemVariables, SolverModel, Variable};

/// Settings of exact value iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactConfig {
    /// Backups at most.
    pub iterations: usize,
    /// Stop when the bound γδ/(1 − γ) falls below this.
    pub epsilon: f64,
    /// Refuse to go on past this many vectors in one set (exact backups can grow
    /// exponentially; point-based solvers are the answer then).
    pub max_vectors: usize,
}

impl Default for ExactConfig {
    fn default() -> Self {
        Self { iterations: 1000, epsilon: 1e-6, max_vectors: 5000 }
    }
}

/// Two values closer than this are equal: a vector must beat the others by more than this
/// somewhere to be kept.
const TOLERANCE: f64 = 1e-9;

/// A vector and its action.
#[derive(Debug, Clone)]
struct Vector {
    values: Vec<f64>,
    action: usize,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Solves `pomdp` by exact value iteration with incremental pruning.
pub fn solve(pomdp: &Pomdp, config: &ExactConfig) -> Result<AlphaVectors, PomdpError> {
    let (ns, gamma) = (pomdp.n_states(), pomdp.discount);
    if gamma >= 1.0 {
        return Err(PomdpError::Invalid(format!(
            "exact value iteration needs a discount below 1 to converge, got {gamma}"
        )));
    }
    let worst = pomdp.reward.iter().flatten().copied().fold(f64::INFINITY, f64::min);
    let mut current = vec![Vector { values: vec![worst / (1.0 - gamma); ns], action: 0 }];
    let (mut bound, mut iterations) = (f64::INFINITY, 0);
    while iterations < config.iterations && bound > config.epsilon {
        let next = backup(pomdp, &current, config.max_vectors)?;
        let gain = largest_gain(&next, &current)?;
        bound = gamma * gain.max(0.0) / (1.0 - gamma);
        current = next;
        iterations += 1;
    }
    let vectors: Vec<Vec<f64>> = current.iter().map(|v| v.values.clone()).collect();
    let actions = current.iter().map(|v| v.action).collect();
    let mut out = AlphaVectors { vectors, actions, value: 0.0, bound, iterations };
    out.value = out.value_at(&pomdp.initial_belief);
    Ok(out)
}

/// One exact backup, pruned incrementally.
fn backup(pomdp: &Pomdp, current: &[Vector], max_vectors: usize) -> Result<Vec<Vector>, PomdpError> {
    let (ns, no, gamma) = (pomdp.n_states(), pomdp.n_observations(), pomdp.discount);
    let mut union = Vec::new();
    for a in 0..pomdp.n_actions() {
        let t = &pomdp.transition[a];
        let mut sum: Option<Vec<Vector>> = None;
        for o in 0..no {
            let projected: Vec<Vector> = current
                .iter()
                .map(|alpha| {
                    let values = (0..ns)
                        .map(|s| {
                            let future: f64 = (0..ns)
                                .map(|s2| t[s][s2] * pomdp.observation[a][s2][o] * alpha.values[s2])
                                .sum();
                            pomdp.reward[a][s] / no as f64 + gamma * future
                        })
                        .collect();
                    Vector { values, action: a }
                })
                .collect();
            let projected = prune(projected)?;
            sum = Some(match sum {
                None => projected,
                Some(acc) => {
                    if acc.len() * projected.len() > max_vectors.saturating_mul(4) {
                        return Err(too_many(acc.len() * projected.len(), max_vectors));
                    }
                    let crossed = acc
                        .iter()
                        .flat_map(|x| {
                            projected.iter().map(move |y| Vector {
                                values: x.values.iter().zip(&y.values).map(|(p, q)| p + q).collect(),
                                action: a,
                            })
                        })
                        .collect();
                    prune(crossed)?
                }
            });
        }
        union.extend(sum.unwrap_or_default());
    }
    let pruned = prune(union)?;
    if pruned.len() > max_vectors {
        return Err(too_many(pruned.len(), max_vectors));
    }
    Ok(pruned)
}

fn too_many(count: usize, max: usize) -> PomdpError {
    PomdpError::Invalid(format!(
        "exact value iteration reached {count} α-vectors in one set (the limit is {max}): the problem is too \
         large for exact backups; use pbvi or perseus"
    ))
}

/// The vectors best somewhere on the simplex: first those dominated point by point (and
/// duplicates) go, then Lark's filter keeps each vector whose linear program finds a belief
/// where it wins, with the best vector there.
fn prune(vectors: Vec<Vector>) -> Result<Vec<Vector>, PomdpError> {
    let mut candidates: Vec<Vector> = Vec::with_capacity(vectors.len());
    for v in vectors {
        if candidates.iter().any(|c| dominates(&c.values, &v.values)) {
            continue;
        }
        candidates.retain(|c| !dominates(&v.values, &c.values));
        candidates.push(v);
    }
    if candidates.len() <= 1 {
        return Ok(candidates);
    }
    let ns = candidates[0].values.len();
    let mut kept: Vec<Vector> = Vec::new();
    // The best vector at each corner of the simplex is kept for sure.
    for s in 0..ns {
        let corner: Vec<f64> = (0..ns).map(|i| if i == s { 1.0 } else { 0.0 }).collect();
        if let Some(k) = best_at(&candidates, &corner) {
            kept.push(candidates.swap_remove(k));
        }
    }
    while let Some(v) = candidates.pop() {
        if let Some(b) = witness(&v.values, &kept)? {
            // The best vector at the witness belief, among what is left and v itself.
            candidates.push(v);
            let k = best_at(&candidates, &b).expect("candidates holds v");
            kept.push(candidates.swap_remove(k));
        }
    }
    Ok(kept)
}

/// Whether `a` is at least `b` everywhere (a duplicate counts as dominated).
fn dominates(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| x + TOLERANCE >= *y)
}

/// The index of the best vector at `b` (the first of equals, by more than the tolerance).
fn best_at(vectors: &[Vector], b: &[f64]) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (k, v) in vectors.iter().enumerate() {
        let value = dot(&v.values, b);
        if best.is_none_or(|(_, bv)| value > bv + TOLERANCE) {
            best = Some((k, value));
        }
    }
    best.map(|(k, _)| k)
}

/// A belief where `alpha` beats every vector of `others` by more than the tolerance, if any:
/// max δ s.t. (α − β)·b ≥ δ for all β, Σ b = 1, b ≥ 0.
fn witness(alpha: &[f64], others: &[Vector]) -> Result<Option<Vec<f64>>, PomdpError> {
    let (delta, b) = max_margin(alpha, others.iter().map(|v| v.values.as_slice()))?;
    Ok((delta > TOLERANCE).then_some(b))
}

/// max over beliefs b of min_β (α − β)·b, and the maximizing belief.
fn max_margin<'a>(
    alpha: &[f64],
    others: impl Iterator<Item = &'a [f64]>,
) -> Result<(f64, Vec<f64>), PomdpError> {
    let others: Vec<&[f64]> = others.collect();
    let ns = alpha.len();
    // δ lies within the largest difference of two entries; bounding it so keeps the simplex
    // from reporting the free variable unbounded.
    let reach = others
        .iter()
        .flat_map(|beta| alpha.iter().zip(*beta).map(|(a, b)| (a - b).abs()))
        .fold(1.0, f64::max);
    let mut vars = ProblemVariables::new();
    let b: Vec<Variable> = (0..ns).map(|_| vars.add(variable().min(0.0).max(1.0))).collect();
    let delta = vars.add(variable().min(-reach).max(reach));
    let mut model = vars.maximise(delta).using(microlp);
    let total: Expression = b.iter().copied().sum();
    model.add_constraint(total.eq(1.0));
    for beta in others.iter() {
        let mut margin = Expression::from(0.0);
        for s in 0..ns {
            margin.add_mul(alpha[s] - beta[s], b[s]);
        }
        model.add_constraint((margin - delta).geq(0.0));
    }
    let solution =
        model.solve().map_err(|e| PomdpError::Invalid(format!("the pruning linear program failed: {e}")))?;
    let value = |v: Variable| good_lp::Solution::value(&solution, v);
    Ok((value(delta), b.iter().map(|&v| value(v)).collect()))
}

/// δ = max_b (V_next(b) − V_prev(b)), by one linear program per vector of `next`.
fn largest_gain(next: &[Vector], prev: &[Vector]) -> Result<f64, PomdpError> {
    let mut gain = f64::NEG_INFINITY;
    for v in next {
        let (margin, _) = max_margin(&v.values, prev.iter().map(|p| p.values.as_slice()))?;
        gain = gain.max(margin);
    }
    Ok(gain)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pruning_keeps_only_vectors_best_somewhere() {
        let v = |values: Vec<f64>| Vector { values, action: 0 };
        // (0, 1) and (1, 0) are each best at a corner; (0.4, 0.4) is below both everywhere
        // though no single one dominates it; (0.6, 0.6) wins in the middle.
        let kept =
            prune(vec![v(vec![0.0, 1.0]), v(vec![1.0, 0.0]), v(vec![0.4, 0.4]), v(vec![0.6, 0.6])]).unwrap();
        let mut got: Vec<Vec<f64>> = kept.into_iter().map(|k| k.values).collect();
        got.sort_by(|a, b| a[0].total_cmp(&b[0]));
        assert_eq!(got, vec![vec![0.0, 1.0], vec![0.6, 0.6], vec![1.0, 0.0]]);
        let kept = prune(vec![v(vec![0.0, 1.0]), v(vec![1.0, 0.0]), v(vec![0.4, 0.4])]).unwrap();
        assert_eq!(kept.len(), 2);
    }

    #[test]
    fn a_problem_too_large_for_exact_backups_is_refused_with_the_way_out() {
        let config = ExactConfig { max_vectors: 2, ..ExactConfig::default() };
        let err = solve(&super::super::tiger(), &config).unwrap_err().to_string();
        assert!(err.contains("pbvi or perseus"), "{err}");
    }
}
