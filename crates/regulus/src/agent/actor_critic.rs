//! Pieces shared by the deterministic actor-critic agents ([`super::td3`], [`super::ddpg`]):
//! the action box and its scaling, exploration noise, and the deterministic policy snapshot.
//!
//! **Action units.** The actor ends in `tanh`, so it outputs a ∈ [−1, 1]ᵈ; the env receives
//! `low + (a + 1)/2 · (high − low)` (Stable-Baselines3's `unscale_action`), which is the
//! identity for regulus's plant envs (box [−1, 1]) and `2a` for Gymnasium's `Pendulum-v1`
//! (box [−2, 2]). The training loop stores what the env received, so the replay buffer holds
//! actions in env units; the agents map them back to [−1, 1] before the critic sees them.
//! Critics therefore always work in [−1, 1], where exploration noise, target-policy noise and
//! its clipping are defined — as in Stable-Baselines3, whose σ = 0.1 means 10 % of the
//! half-range of every action coordinate.

use super::AgentError;
use crate::env::EnvError;
use crate::nn::Mlp;
use crate::policy::Policy;
use rand::Rng;
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

/// Exploration noise added to the actor's output (in [−1, 1] units) while training;
/// `action_noise = { kind = "gaussian", sigma = 0.1 }` in TOML.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ActionNoise {
    /// No noise: exploration only from the loop's random warm-up steps.
    None,
    /// Independent draws ε ~ N(0, σ²) per step and coordinate (TD3 paper; thesis
    /// pseudocode 2.5, line 13).
    Gaussian {
        /// Standard deviation σ (≥ 0).
        sigma: f64,
    },
    /// The Ornstein-Uhlenbeck process of the DDPG paper (thesis pseudocode 2.4, line 5),
    /// discretized as Stable-Baselines3 does:
    /// `x ← x + θ(0 − x)·dt + σ·√dt·N(0, 1)`.
    ///
    /// The process restarts from x = 0 at every episode start
    /// ([`crate::agent::Agent::on_episode_start`], called by the training loop after each
    /// reset), as SB3's does; within an episode it tends to the stationary standard deviation
    /// σ·√(dt / 2θ).
    OrnsteinUhlenbeck {
        /// Diffusion σ (≥ 0).
        sigma: f64,
        /// Mean-reversion rate θ (> 0; Lillicrap et al. used 0.15).
        #[serde(default = "default_ou_theta")]
        theta: f64,
        /// Time step of the discretization (> 0; SB3's default 0.01).
        #[serde(default = "default_ou_dt")]
        dt: f64,
    },
}

fn default_ou_theta() -> f64 {
    0.15
}

fn default_ou_dt() -> f64 {
    1e-2
}

impl Default for ActionNoise {
    /// Gaussian with σ = 0.1 (the TD3 paper's and the zoo's setting).
    fn default() -> Self {
        ActionNoise::Gaussian { sigma: 0.1 }
    }
}

impl ActionNoise {
    /// Checks σ, θ and dt; `section` names the config section in messages.
    pub fn validate(&self, section: &str) -> Result<(), AgentError> {
        let ok = |v: f64| v.is_finite() && v >= 0.0;
        match *self {
            ActionNoise::None => Ok(()),
            ActionNoise::Gaussian { sigma } if ok(sigma) => Ok(()),
            ActionNoise::Gaussian { sigma } => {
                Err(format!("{section}.action_noise.sigma = {sigma} must be a finite number ≥ 0 (e.g. 0.1)")
                    .into())
            }
            ActionNoise::OrnsteinUhlenbeck { sigma, theta, dt } => {
                if !ok(sigma) {
                    return Err(format!(
                        "{section}.action_noise.sigma = {sigma} must be a finite number ≥ 0 (e.g. 0.1)"
                    )
                    .into());
                }
                if !(theta.is_finite() && theta > 0.0 && dt.is_finite() && dt > 0.0) {
                    return Err(format!(
                        "{section}.action_noise: theta = {theta} and dt = {dt} must be finite and > 0 (defaults 0.15, 0.01)"
                    ).into());
                }
                Ok(())
            }
        }
    }

    /// Adds one draw of the noise to `a` (length of the action), advancing the OU state
    /// `state` (same length; unused otherwise).
    pub(crate) fn add(&self, rng: &mut Pcg64Mcg, state: &mut [f64], a: &mut [f64]) {
        match *self {
            ActionNoise::None => {}
            ActionNoise::Gaussian { sigma } => {
                for v in a.iter_mut() {
                    let e: f64 = rng.sample(StandardNormal);
                    *v += sigma * e;
                }
            }
            ActionNoise::OrnsteinUhlenbeck { sigma, theta, dt } => {
                let diffusion = sigma * dt.sqrt();
                for (v, x) in a.iter_mut().zip(state.iter_mut()) {
                    let e: f64 = rng.sample(StandardNormal);
                    *x += -theta * *x * dt + diffusion * e;
                    *v += *x;
                }
            }
        }
    }
}

/// A finite action box and the affine maps between it and [−1, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct ActionBox {
    low: Vec<f64>,
    high: Vec<f64>,
    /// `2 / (high − low)` and `−(high + low)/(high − low)`: env units → [−1, 1], in f32.
    to_unit_mul: Vec<f32>,
    to_unit_add: Vec<f32>,
}

impl ActionBox {
    /// The box `[low, high]`; every bound finite, `low < high`, at least one coordinate.
    pub fn new(low: &[f64], high: &[f64]) -> Result<Self, AgentError> {
        if low.is_empty() || low.len() != high.len() {
            return Err(format!(
                "the action box needs as many lower as upper bounds, and at least one (got {} and {})",
                low.len(),
                high.len()
            )
            .into());
        }
        for (i, (l, h)) in low.iter().zip(high).enumerate() {
            if !(l.is_finite() && h.is_finite() && l < h) {
                return Err(format!(
                    "action coordinate {i} has bounds [{l}, {h}]; a continuous-action agent needs finite bounds with low < high"
                ).into());
            }
        }
        let to_unit_mul = low.iter().zip(high).map(|(l, h)| (2.0 / (h - l)) as f32).collect();
        let to_unit_add = low.iter().zip(high).map(|(l, h)| (-(h + l) / (h - l)) as f32).collect();
        Ok(Self { low: low.to_vec(), high: high.to_vec(), to_unit_mul, to_unit_add })
    }

    /// Number of action coordinates.
    pub fn dim(&self) -> usize {
        self.low.len()
    }

    /// Lower bounds (env units).
    pub fn low(&self) -> &[f64] {
        &self.low
    }

    /// Upper bounds (env units).
    pub fn high(&self) -> &[f64] {
        &self.high
    }

    /// `u ∈ [−1, 1]` of coordinate `i` to env units: `low + (u + 1)/2 · (high − low)`.
    #[inline]
    pub fn unscale(&self, i: usize, u: f64) -> f64 {
        self.low[i] + 0.5 * (u + 1.0) * (self.high[i] - self.low[i])
    }

    /// An env-unit value of coordinate `i` to [−1, 1] (f32, what the critic sees).
    #[inline]
    pub fn scale(&self, i: usize, a: f32) -> f32 {
        a * self.to_unit_mul[i] + self.to_unit_add[i]
    }

    /// An env-unit value of coordinate `i` to [−1, 1] as `2(a − low)/(high − low) − 1` in f32.
    ///
    /// SAC has always mapped its replay actions this way (it lands on ±1 exactly at the bounds,
    /// where [`scale`](Self::scale) may miss by an ulp); keeping both forms keeps every agent's
    /// numbers what they were.
    #[inline]
    pub fn scale_by_span(&self, i: usize, a: f32) -> f32 {
        let (l, h) = (self.low[i] as f32, self.high[i] as f32);
        2.0 * (a - l) / (h - l) - 1.0
    }
}

/// The deterministic policy of a trained actor: `a = unscale(μ(o))`, no noise.
#[derive(Clone)]
pub struct DeterministicPolicy {
    name: String,
    actor: Mlp,
    bounds: ActionBox,
    obs: Vec<f32>,
    out: Vec<f32>,
}

impl DeterministicPolicy {
    /// The policy of `actor` (ending in `tanh`) acting in `bounds`, called `name` in tables.
    pub fn new(name: impl Into<String>, actor: Mlp, bounds: ActionBox) -> Self {
        Self {
            name: name.into(),
            obs: vec![0.0; actor.spec().input],
            out: vec![0.0; actor.spec().output],
            actor,
            bounds,
        }
    }

    /// The actor network.
    pub fn actor(&self) -> &Mlp {
        &self.actor
    }
}

impl Policy for DeterministicPolicy {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn act(&mut self, obs: &[f64], _state: &[f64], action: &mut [f64]) -> Result<(), EnvError> {
        if obs.len() != self.obs.len() || action.len() != self.out.len() {
            return Err(EnvError::InvalidAction(format!(
                "the policy takes {} observation values and gives {} actions; the env has {} and {}",
                self.obs.len(),
                self.out.len(),
                obs.len(),
                action.len()
            )));
        }
        for (d, s) in self.obs.iter_mut().zip(obs) {
            *d = *s as f32;
        }
        self.actor.predict(&self.obs, 1, &mut self.out);
        for (i, (a, &u)) in action.iter_mut().zip(&self.out).enumerate() {
            *a = self.bounds.unscale(i, u as f64);
        }
        Ok(())
    }

    fn network(&self) -> Option<crate::export::Network> {
        Some(crate::export::Network::from_mlp(&self.actor, crate::export::Head::Direct))
    }
}
