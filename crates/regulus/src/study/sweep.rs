//! Region of attraction (thesis §3.3, Figs. 14, 15, 17): the total reward over the horizon
//! against the initial pole angle θ₀, every other state at its upright value, for any policy.
//!
//! Each run is one deterministic episode from exactly that state; it ends at the env's
//! horizon or at a termination (the cart-pole's track or fall limits), so a policy that drops
//! the pole stops collecting the offset reward.

use crate::control::hybrid::LinearityFactor;
use crate::env::{Env, EnvError, ResetOptions};
use crate::policy::{rollout, Policy};

/// The angles from −`max_deg` to +`max_deg` in steps of `step_deg`, in degrees (the thesis:
/// 45 and 0.5, 181 angles).
pub fn angle_grid(max_deg: f64, step_deg: f64) -> Vec<f64> {
    let n = (2.0 * max_deg / step_deg).round() as i64;
    (0..=n).map(|k| -max_deg + k as f64 * step_deg).collect()
}

/// The start state with the pole at `theta0` radians and everything else at the upright
/// equilibrium.
pub fn start_state(env: &dyn Env, theta0: f64) -> Result<Vec<f64>, EnvError> {
    let plant = env.plant().ok_or_else(|| {
        EnvError::InvalidConfig(format!("{} is not built on a regulus plant; the sweep needs one", env.id()))
    })?;
    let mut state = plant.upright().state;
    state[LinearityFactor::for_plant(plant).state_index] += theta0;
    Ok(state)
}

/// The total reward of `policy` from each of `angles_deg` over at most `horizon` steps.
pub fn total_rewards(
    env: &mut dyn Env,
    policy: &mut dyn Policy,
    angles_deg: &[f64],
    horizon: usize,
) -> Result<Vec<f64>, EnvError> {
    angles_deg
        .iter()
        .map(|deg| {
            let options = ResetOptions::from_state(start_state(env, deg.to_radians())?);
            Ok(rollout(env, policy, horizon, Some(0), &options)?.total_reward())
        })
        .collect()
}
