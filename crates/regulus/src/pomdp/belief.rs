//! The exact Bayes update of a belief.

use super::{Pomdp, PomdpError};

/// P(o | b, a) = Σ_s′ O(o|s′,a) Σ_s T(s′|s,a) b(s), and the unnormalized b′ into `out`.
fn predicted(pomdp: &Pomdp, b: &[f64], a: usize, o: usize, out: &mut [f64]) -> f64 {
    let t = &pomdp.transition[a];
    for (s2, slot) in out.iter_mut().enumerate() {
        let reach: f64 = b.iter().enumerate().map(|(s, &p)| p * t[s][s2]).sum();
        *slot = pomdp.observation[a][s2][o] * reach;
    }
    out.iter().sum()
}

/// P(o | b, a): how likely observation `o` is after action `a` from belief `b`.
pub fn observation_probability(pomdp: &Pomdp, b: &[f64], a: usize, o: usize) -> f64 {
    let mut scratch = vec![0.0; pomdp.n_states()];
    predicted(pomdp, b, a, o, &mut scratch)
}

/// b′(s′) ∝ O(o|s′,a) Σ_s T(s′|s,a) b(s). An observation of probability 0 (or below 1e-300,
/// where the quotient would overflow) is an error, not a NaN.
pub fn update(pomdp: &Pomdp, b: &[f64], a: usize, o: usize) -> Result<Vec<f64>, PomdpError> {
    let mut next = vec![0.0; pomdp.n_states()];
    let total = predicted(pomdp, b, a, o, &mut next);
    if total.is_nan() || total <= 1e-300 {
        return Err(PomdpError::ImpossibleObservation {
            action: pomdp.actions[a].clone(),
            observation: pomdp.observations[o].clone(),
        });
    }
    next.iter_mut().for_each(|p| *p /= total);
    Ok(next)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn listening_to_the_tiger_moves_the_belief_by_bayes_rule() {
        let tiger = super::super::tiger();
        let b = update(&tiger, &[0.5, 0.5], 0, 0).unwrap();
        assert!((b[0] - 0.85).abs() < 1e-12 && (b[1] - 0.15).abs() < 1e-12);
        // Twice the same side: 0.85² / (0.85² + 0.15²).
        let b = update(&tiger, &b, 0, 0).unwrap();
        assert!((b[0] - 0.7225 / (0.7225 + 0.0225)).abs() < 1e-12);
        // Opening a door resets the tiger: back to uniform whatever is heard.
        let b = update(&tiger, &b, 1, 1).unwrap();
        assert!((b[0] - 0.5).abs() < 1e-12);
        assert!((observation_probability(&tiger, &[0.5, 0.5], 0, 1) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn an_impossible_observation_is_an_error() {
        let mut tiger = super::super::tiger();
        // A perfect ear: hearing the tiger on the left when it is surely right cannot happen.
        tiger.observation[0] = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
        let err = update(&tiger, &[0.0, 1.0], 0, 0).unwrap_err().to_string();
        assert!(err.contains("probability 0"), "{err}");
    }
}
