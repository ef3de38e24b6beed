//! QMDP (Littman, Cassandra & Kaelbling 1995): solve the underlying MDP as if the state were
//! seen, and act on beliefs with Q(b, a) = Σ_s b(s) Q*(s, a). Its value is an upper bound on
//! the POMDP's, since it assumes the uncertainty vanishes after one step.

use super::alpha::AlphaVectors;
use super::{Pomdp, PomdpError};

/// QMDP's α-vectors, one per action, Q*(·, a), by value iteration to `epsilon` (at most
/// `max_iterations` sweeps).
pub fn solve(pomdp: &Pomdp, epsilon: f64, max_iterations: usize) -> Result<AlphaVectors, PomdpError> {
    if !(epsilon.is_finite() && epsilon > 0.0) {
        return Err(PomdpError::Invalid(format!("the tolerance {epsilon} must be a positive number")));
    }
    let (ns, na, gamma) = (pomdp.n_states(), pomdp.n_actions(), pomdp.discount);
    let mut v = vec![0.0; ns];
    let mut q = vec![vec![0.0; ns]; na];
    let (mut delta, mut iterations) = (f64::INFINITY, 0);
    while iterations < max_iterations && delta >= epsilon {
        for (a, qa) in q.iter_mut().enumerate() {
            for (s, slot) in qa.iter_mut().enumerate() {
                let next: f64 = pomdp.transition[a][s].iter().zip(&v).map(|(p, vs)| p * vs).sum();
                *slot = pomdp.reward[a][s] + gamma * next;
            }
        }
        delta = 0.0;
        for (s, vs) in v.iter_mut().enumerate() {
            let best = (0..na).map(|a| q[a][s]).fold(f64::NEG_INFINITY, f64::max);
            delta = delta.max((best - *vs).abs());
            *vs = best;
        }
        iterations += 1;
    }
    let mut out = AlphaVectors { vectors: q, actions: (0..na).collect(), value: 0.0, bound: 0.0, iterations };
    out.value = out.value_at(&pomdp.initial_belief);
    out.bound = if gamma > 0.0 { gamma * delta / (1.0 - gamma) } else { 0.0 };
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn qmdp_on_the_tiger_bounds_the_value_from_above_and_opens_when_sure() {
        let tiger = super::super::tiger();
        let solved = solve(&tiger, 1e-10, 100_000).unwrap();
        // Seeing the state, the right door pays every step: V* = 10 / (1 − 0.95) = 200 in each
        // state. At the uniform belief opening is worth (−100 + 10)/2 + 0.95·200 = 145 and
        // listening −1 + 0.95·200 = 189: QMDP listens, counting on seeing the state after it.
        assert!((solved.value - 189.0).abs() < 1e-6, "{}", solved.value);
        assert_eq!(tiger.actions[solved.action_at(&[0.5, 0.5])], "listen");
        assert!(solved.bound < 1e-8);
        // Sure of the tiger's side, it opens the other door.
        assert_eq!(tiger.actions[solved.action_at(&[1.0, 0.0])], "open-right");
        assert_eq!(tiger.actions[solved.action_at(&[0.0, 1.0])], "open-left");
    }
}
