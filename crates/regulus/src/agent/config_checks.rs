//! The range checks that every agent's config shares, with messages that name the setting as
//! it is written in a config file (`dqn.gamma`, `td3.tau`, …).

/// The network, optimizer and discounting settings every agent has.
pub(crate) fn network_and_discount(
    section: &str,
    hidden: &[usize],
    learning_rate: f64,
    batch_size: usize,
    gamma: f64,
) -> Result<(), String> {
    if hidden.contains(&0) {
        return Err(format!("{section}.hidden: every layer needs at least one unit"));
    }
    if !(learning_rate > 0.0 && learning_rate.is_finite()) {
        return Err(format!("{section}.learning_rate = {learning_rate} must be > 0"));
    }
    if batch_size == 0 {
        return Err(format!("{section}.batch_size must be at least 1"));
    }
    // A lower bound of what a batch costs: the activations and gradients of every layer, in
    // f32, for each sample. Enough to refuse a size that could only end in an abort.
    let per_sample = 16 * (hidden.iter().fold(1u64, |s, &h| s.saturating_add(h as u64)));
    crate::memory::check(batch_size as u64, per_sample, || format!("{section}.batch_size = {batch_size}"))
        .map_err(|e| e.to_string())?;
    // The weights between hidden layers, each kept four times (parameters, gradients and
    // Adam's two moments) in f32.
    let weights =
        hidden.windows(2).fold(0u64, |s, w| s.saturating_add((w[0] as u64).saturating_mul(w[1] as u64)));
    crate::memory::check(weights, 16, || format!("{section}.hidden = {hidden:?}"))
        .map_err(|e| e.to_string())?;
    if !(0.0..=1.0).contains(&gamma) {
        return Err(format!("{section}.gamma = {gamma} must lie in [0, 1]"));
    }
    Ok(())
}

/// The soft target update rate of the off-policy agents: τ ∈ (0, 1], 1 copies.
pub(crate) fn soft_update_rate(section: &str, tau: f64) -> Result<(), String> {
    if !(tau > 0.0 && tau <= 1.0) {
        return Err(format!("{section}.tau = {tau} must lie in (0, 1]"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_bad_setting_is_named_with_its_section() {
        assert!(network_and_discount("sac", &[64, 64], 3e-4, 256, 0.99).is_ok());
        for (hidden, lr, batch, gamma, setting) in [
            (vec![64, 0], 1e-3, 256, 0.99, "ppo.hidden"),
            (vec![64], 0.0, 256, 0.99, "ppo.learning_rate = 0"),
            (vec![64], f64::NAN, 256, 0.99, "ppo.learning_rate = NaN"),
            (vec![64], 1e-3, 0, 0.99, "ppo.batch_size"),
            (vec![64], 1e-3, 256, 1.5, "ppo.gamma = 1.5"),
        ] {
            let err = network_and_discount("ppo", &hidden, lr, batch, gamma).unwrap_err();
            assert!(err.starts_with(setting), "{err}");
        }
        assert!(soft_update_rate("dqn", 1.0).is_ok());
        for tau in [0.0, 1.5, f64::NAN] {
            assert!(soft_update_rate("dqn", tau).unwrap_err().starts_with("dqn.tau"));
        }
    }
}
