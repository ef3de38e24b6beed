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

/// The rollout shape of an on-policy agent: at least one copy and one step, a rollout that
/// fits in memory, at most 4096 env copies, and λ ∈ [0, 1].
pub(crate) fn rollout_shape(
    section: &str,
    n_envs: usize,
    n_steps: usize,
    gae_lambda: f64,
) -> Result<(), String> {
    if n_envs == 0 || n_steps == 0 {
        return Err(format!("{section}.n_envs and {section}.n_steps must each be at least 1"));
    }
    // A rollout keeps n_steps × n_envs samples of about ten f32 values each at least, and
    // every copy of the env is built.
    let samples = (n_steps as u64).saturating_mul(n_envs as u64);
    crate::memory::check(samples, 40, || {
        format!("{section}.n_steps × {section}.n_envs = {n_steps} × {n_envs}")
    })
    .map_err(|e| e.to_string())?;
    if n_envs > 4096 {
        return Err(format!("{section}.n_envs = {n_envs} copies of the env are too many: at most 4096"));
    }
    if !(0.0..=1.0).contains(&gae_lambda) {
        return Err(format!("{section}.gae_lambda = {gae_lambda} must lie in [0, 1]"));
    }
    Ok(())
}

/// The loss weights of an actor-critic update: entropy and value coefficients ≥ 0, a gradient
/// clip > 0, and a finite initial log σ.
pub(crate) fn actor_critic_loss(
    section: &str,
    ent_coef: f64,
    vf_coef: f64,
    max_grad_norm: f64,
    log_std_init: f64,
) -> Result<(), String> {
    let finite_nonneg = |v: f64| v.is_finite() && v >= 0.0;
    if !finite_nonneg(ent_coef) || !finite_nonneg(vf_coef) {
        return Err(format!("{section}.ent_coef and {section}.vf_coef must be ≥ 0"));
    }
    if max_grad_norm.is_nan() || max_grad_norm <= 0.0 {
        return Err(format!("{section}.max_grad_norm must be > 0"));
    }
    if !log_std_init.is_finite() {
        return Err(format!("{section}.log_std_init must be finite"));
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
