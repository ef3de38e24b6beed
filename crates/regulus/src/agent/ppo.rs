//! Proximal Policy Optimization with the clipped surrogate objective (Schulman et al., 2017,
//! "Proximal Policy Optimization Algorithms", Algorithm 1), generalized advantage estimation
//! (Schulman et al., 2016), a value loss and an entropy bonus; hyperparameters and their
//! defaults follow Stable-Baselines3's `PPO` with `MlpPolicy`: separate actor and critic
//! networks ([64, 64], tanh, orthogonal initialization with gains √2 / 0.01 / 1), a
//! state-independent log σ, one Adam (ε = 1e-5) over all parameters, and one gradient-norm
//! clip over all of them.
//!
//! Algorithm 1, as this file and [`crate::train::on_policy::train`] run it:
//! ```text
//! for iteration = 1, 2, …
//!     for actor = 1 … N                                  (the N copies of a VecEnv)
//!         run π_θold for T time steps                    (RolloutBuffer::push)
//!         compute advantage estimates Â_1 … Â_T          (compute_gae)
//!     optimize L^CLIP+VF+S w.r.t. θ, K epochs, minibatch M ≤ NT   (Ppo::update)
//!     θold ← θ
//! ```
//! with `L = −mean(min(r Â, clip(r, 1 − ε, 1 + ε) Â)) + c₁ mean((V(o) − R̂)²) − c₂ H[π]`,
//! `r = π_θ(a|o) / π_θold(a|o)` and `R̂ = Â + V_old(o)` (SB3's returns).
//!
//! Actions: the Gaussian lives in [−1, 1] units: a sample `a ~ N(μ(o), σ²)` is stored
//! unclipped (its log-probability is the one of the unclipped value), and the env receives
//! `clip(a, −1, 1)` mapped linearly onto the action box `[action_low, action_high]` — SB3's
//! clipping, in normalized units. For an env whose box is [−1, 1] (regulus's plant envs)
//! this is exactly SB3; for a wider box (Pendulum-v1's [−2, 2]) SB3's Gaussian lives in env
//! units, which `log_std_init = ln(2 / (high − low))` reproduces at the start.
//!
//! Optionally, observations are normalized by running statistics as SB3's `VecNormalize`
//! does (`normalize_observations`, off by default): `clip((o − μ) / √(σ² + 1e-8), ±10)`, the
//! statistics updated with every observation the rollouts see and frozen in evaluation.

use super::actor_critic::ActionBox;
use super::config_checks::network_and_discount;
use super::persist::{self, Slot};
use super::{Agent, AgentError, OnPolicyAgent, RolloutSpec, RolloutUpdate, UpdateStats};
use crate::env::{EnvError, RunningMeanStd};
use crate::nn::{
    clip_grad_norm_many, diag_gaussian_entropy, diag_gaussian_log_prob, diag_gaussian_log_prob_backward,
    diag_gaussian_sample, mse, orthogonal_init, Activation, Adam, AdamConfig, Cache, Mlp, MlpSpec,
};
use crate::policy::{check_observation, Policy};
use crate::replay::RolloutBuffer;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};

/// PPO hyperparameters and rollout settings; defaults are Stable-Baselines3's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    /// Hidden layer widths of the actor and (separately) of the critic (default [64, 64]).
    pub hidden: Vec<usize>,
    /// Hidden activation (default tanh).
    pub activation: Activation,
    /// Adam learning rate (default 3e-4).
    pub learning_rate: f64,
    /// Env copies stepped together (default 1).
    pub n_envs: usize,
    /// Steps per env copy per rollout, T (default 2048).
    pub n_steps: usize,
    /// Minibatch size M (default 64).
    pub batch_size: usize,
    /// Epochs K over each rollout (default 10).
    pub n_epochs: usize,
    /// Discount γ (default 0.99).
    pub gamma: f64,
    /// GAE λ (default 0.95).
    pub gae_lambda: f64,
    /// Clip range ε of the probability ratio (default 0.2).
    pub clip_range: f64,
    /// Entropy coefficient c₂ (default 0).
    pub ent_coef: f64,
    /// Value-loss coefficient c₁ (default 0.5).
    pub vf_coef: f64,
    /// Gradient-norm clip over all parameters (default 0.5).
    pub max_grad_norm: f64,
    /// Normalize the advantages of each minibatch to mean 0, std 1 (default true).
    pub normalize_advantage: bool,
    /// Normalize observations by running statistics (SB3's `VecNormalize`; default false).
    pub normalize_observations: bool,
    /// Stop an update's epochs early once the approximate KL exceeds 1.5 × this (default:
    /// none).
    pub target_kl: Option<f64>,
    /// Initial log σ of every action coordinate, in [−1, 1] action units (default 0).
    pub log_std_init: f64,
    /// Orthogonal initialization (gains √2, 0.01 for the action mean, 1 for the value; biases
    /// 0), as SB3's `ortho_init` (default true); false keeps PyTorch's default init.
    pub ortho_init: bool,
    /// Adam's ε (default 1e-5, what SB3 sets for its actor-critic policies).
    pub adam_eps: f64,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            hidden: vec![64, 64],
            activation: Activation::Tanh,
            learning_rate: 3e-4,
            n_envs: 1,
            n_steps: 2048,
            batch_size: 64,
            n_epochs: 10,
            gamma: 0.99,
            gae_lambda: 0.95,
            clip_range: 0.2,
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            normalize_advantage: true,
            normalize_observations: false,
            target_kl: None,
            log_std_init: 0.0,
            ortho_init: true,
            adam_eps: 1e-5,
        }
    }
}

impl PpoConfig {
    /// Checks the hyperparameters.
    pub fn validate(&self) -> Result<(), AgentError> {
        let finite_nonneg = |v: f64| v.is_finite() && v >= 0.0;
        network_and_discount("ppo", &self.hidden, self.learning_rate, self.batch_size, self.gamma)?;
        if self.n_envs == 0 || self.n_steps == 0 || self.n_epochs == 0 {
            return Err("ppo.n_envs, n_steps and n_epochs must each be at least 1".into());
        }
        // A rollout keeps n_steps × n_envs samples of about ten f32 values each at least, and
        // every copy of the env is built.
        let samples = (self.n_steps as u64).saturating_mul(self.n_envs as u64);
        crate::memory::check(samples, 40, || {
            format!("ppo.n_steps × ppo.n_envs = {} × {}", self.n_steps, self.n_envs)
        })
        .map_err(|e| AgentError::from(e.to_string()))?;
        if self.n_envs > 4096 {
            return Err(
                format!("ppo.n_envs = {} copies of the env are too many: at most 4096", self.n_envs).into()
            );
        }
        if self.normalize_advantage && self.n_envs * self.n_steps < 2 {
            return Err("ppo: advantage normalization needs n_steps × n_envs ≥ 2".into());
        }
        if !(0.0..=1.0).contains(&self.gae_lambda) {
            return Err(format!("ppo.gae_lambda = {} must lie in [0, 1]", self.gae_lambda).into());
        }
        if !(self.clip_range > 0.0 && self.clip_range.is_finite()) {
            return Err(format!("ppo.clip_range = {} must be > 0", self.clip_range).into());
        }
        if !finite_nonneg(self.ent_coef) || !finite_nonneg(self.vf_coef) {
            return Err("ppo.ent_coef and ppo.vf_coef must be ≥ 0".into());
        }
        if self.max_grad_norm.is_nan() || self.max_grad_norm <= 0.0 {
            return Err("ppo.max_grad_norm must be > 0".into());
        }
        if self.target_kl.is_some_and(|k| k.is_nan() || k <= 0.0) {
            return Err("ppo.target_kl must be > 0 when set".into());
        }
        if !self.log_std_init.is_finite() {
            return Err("ppo.log_std_init must be finite".into());
        }
        if !(self.adam_eps > 0.0 && self.adam_eps.is_finite()) {
            return Err("ppo.adam_eps must be > 0".into());
        }
        Ok(())
    }
}

/// The clipped surrogate of one sample as a loss, `−min(r Â, clip(r, 1 − ε, 1 + ε) Â)`, and
/// its derivative with respect to log π_θ(a|o) (`∂r/∂log π = r`): `−Â r` where the unclipped
/// term is the minimum, 0 where the clipped one is (r outside [1 − ε, 1 + ε] on the side that
/// Â favours) — the gradient that keeps the policy from moving further.
pub fn clipped_surrogate(ratio: f32, advantage: f32, clip: f32) -> (f32, f32) {
    let unclipped = ratio * advantage;
    let clipped = ratio.clamp(1.0 - clip, 1.0 + clip) * advantage;
    if unclipped <= clipped {
        (-unclipped, -advantage * ratio)
    } else {
        (-clipped, 0.0)
    }
}

/// Writes observations (`rows × dim`) as f32, normalized when `rms` is given.
fn prepare_obs(rms: Option<&RunningMeanStd>, obs: &[f64], out: &mut [f32]) {
    match rms {
        Some(r) => r.normalize(obs, out),
        None => out.iter_mut().zip(obs).for_each(|(o, v)| *o = *v as f32),
    }
}

/// What one [`Ppo::update`] reports (means over its minibatches).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct PpoStats {
    /// Clipped surrogate loss.
    pub policy_loss: f64,
    /// Value loss (mean squared error, before `vf_coef`).
    pub value_loss: f64,
    /// Entropy of the policy (after the update).
    pub entropy: f64,
    /// Approximate KL(π_old ‖ π) of the last minibatch, `mean((r − 1) − log r)`.
    pub approx_kl: f64,
    /// Fraction of samples whose ratio left [1 − ε, 1 + ε].
    pub clip_fraction: f64,
    /// Gradient norm before clipping.
    pub grad_norm: f64,
    /// Mean value estimate of the minibatches.
    pub mean_value: f64,
    /// 1 − Var(R̂ − V) / Var(R̂) over the rollout, with V from collection time.
    pub explained_variance: f64,
    /// Gradient steps taken (fewer than epochs × minibatches when `target_kl` stopped it).
    pub gradient_steps: u64,
}

impl From<PpoStats> for UpdateStats {
    fn from(s: PpoStats) -> Self {
        UpdateStats {
            loss: s.value_loss,
            actor_loss: s.policy_loss,
            mean_q: s.mean_value,
            mean_q2: None,
            grad_norm: s.grad_norm,
        }
    }
}

/// A PPO agent for `obs_dim` observations and a continuous action box.
pub struct Ppo {
    config: PpoConfig,
    obs_dim: usize,
    act_dim: usize,
    bounds: ActionBox,
    actor: Mlp,
    critic: Mlp,
    log_std: Vec<f32>,
    actor_adam: Adam,
    critic_adam: Adam,
    log_std_adam: Adam,
    obs_rms: Option<RunningMeanStd>,
    rollout: RolloutBuffer,
    rng: Pcg64Mcg,
    // Preallocated buffers of one update.
    perm: Vec<usize>,
    mb_obs: Vec<f32>,
    mb_actions: Vec<f32>,
    mb_old_log_probs: Vec<f32>,
    mb_advantages: Vec<f32>,
    mb_returns: Vec<f32>,
    actor_cache: Cache,
    critic_cache: Cache,
    log_probs: Vec<f32>,
    grad_log_probs: Vec<f32>,
    grad_mean: Vec<f32>,
    grad_values: Vec<f32>,
    actor_grads: Vec<f32>,
    critic_grads: Vec<f32>,
    log_std_grads: Vec<f32>,
    // Buffers of acting.
    act_mean: Vec<f32>,
    act_obs: Vec<f32>,
    act_sample: Vec<f32>,
}

impl Ppo {
    /// Builds the agent for actions in the box `[action_low, action_high]` (finite bounds).
    pub fn new(
        config: PpoConfig,
        obs_dim: usize,
        action_low: &[f64],
        action_high: &[f64],
        seed: u64,
    ) -> Result<Self, AgentError> {
        config.validate()?;
        if obs_dim == 0 {
            return Err("PPO needs at least one observation value".into());
        }
        let bounds = ActionBox::new(action_low, action_high)?;
        let act_dim = bounds.dim();
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let spec = |output| MlpSpec {
            input: obs_dim,
            hidden: config.hidden.clone(),
            output,
            activation: config.activation,
            output_activation: Activation::Identity,
            layer_norm: false,
        };
        let mut actor = Mlp::new(spec(act_dim), &mut rng);
        let mut critic = Mlp::new(spec(1), &mut rng);
        if config.ortho_init {
            orthogonal_init(&mut actor, 2f64.sqrt(), 0.01, &mut rng);
            orthogonal_init(&mut critic, 2f64.sqrt(), 1.0, &mut rng);
        }
        let adam = |n| {
            Adam::new(
                n,
                AdamConfig {
                    lr: config.learning_rate as f32,
                    eps: config.adam_eps as f32,
                    ..AdamConfig::default()
                },
            )
        };
        let (n_total, mb) = (config.n_steps * config.n_envs, config.batch_size);
        let n_envs = config.n_envs;
        Ok(Self {
            log_std: vec![config.log_std_init as f32; act_dim],
            actor_adam: adam(actor.num_params()),
            critic_adam: adam(critic.num_params()),
            log_std_adam: adam(act_dim),
            obs_rms: config.normalize_observations.then(|| RunningMeanStd::new(obs_dim)),
            rollout: RolloutBuffer::new(config.n_steps, n_envs, obs_dim, act_dim),
            perm: (0..n_total).collect(),
            mb_obs: vec![0.0; mb * obs_dim],
            mb_actions: vec![0.0; mb * act_dim],
            mb_old_log_probs: vec![0.0; mb],
            mb_advantages: vec![0.0; mb],
            mb_returns: vec![0.0; mb],
            actor_cache: Cache::new(actor.spec(), mb),
            critic_cache: Cache::new(critic.spec(), mb),
            log_probs: vec![0.0; mb],
            grad_log_probs: vec![0.0; mb],
            grad_mean: vec![0.0; mb * act_dim],
            grad_values: vec![0.0; mb],
            actor_grads: vec![0.0; actor.num_params()],
            critic_grads: vec![0.0; critic.num_params()],
            log_std_grads: vec![0.0; act_dim],
            act_mean: vec![0.0; n_envs.max(1) * act_dim],
            act_obs: vec![0.0; obs_dim],
            act_sample: vec![0.0; act_dim],
            actor,
            critic,
            config,
            obs_dim,
            act_dim,
            bounds,
            rng,
        })
    }

    /// The hyperparameters.
    pub fn config(&self) -> &PpoConfig {
        &self.config
    }

    /// The actor network (output: the Gaussian's mean in [−1, 1] units).
    pub fn actor(&self) -> &Mlp {
        &self.actor
    }

    /// The critic network V(o).
    pub fn critic(&self) -> &Mlp {
        &self.critic
    }

    /// The state-independent log σ.
    pub fn log_std(&self) -> &[f32] {
        &self.log_std
    }

    /// The rollout being collected.
    pub fn rollout(&self) -> &RolloutBuffer {
        &self.rollout
    }

    /// The observation statistics, when observations are normalized.
    pub fn obs_rms(&self) -> Option<&RunningMeanStd> {
        self.obs_rms.as_ref()
    }

    /// A stochastic action for one raw observation (converted to f32), clipped and scaled
    /// onto the box; the observation statistics are not updated.
    pub fn explore(&mut self, obs: &[f32], action: &mut [f64]) {
        let d = self.act_dim;
        match &self.obs_rms {
            Some(rms) => {
                for (i, (o, v)) in self.act_obs.iter_mut().zip(obs).enumerate() {
                    *o = rms.normalize_value(i, *v as f64);
                }
            }
            None => self.act_obs.copy_from_slice(obs),
        }
        let mean = &mut self.act_mean[..d];
        self.actor.predict(&self.act_obs, 1, mean);
        diag_gaussian_sample(mean, &self.log_std, &mut self.rng, &mut self.act_sample);
        for (i, out) in action.iter_mut().enumerate() {
            *out = self.bounds.unscale(i, self.act_sample[i].clamp(-1.0, 1.0) as f64);
        }
    }

    /// Optimizes the clipped objective on the full rollout (advantages computed) for
    /// `n_epochs` epochs of shuffled minibatches, then empties the rollout. Allocates nothing.
    ///
    /// # Panics
    /// If the rollout is not full.
    pub fn update(&mut self) -> PpoStats {
        assert!(self.rollout.is_full(), "Ppo::update: collect a full rollout first");
        let c = &self.config;
        let (od, ad, mb) = (self.obs_dim, self.act_dim, c.batch_size);
        let n_total = c.n_steps * c.n_envs;
        let clip = c.clip_range as f32;
        let (ent_coef, vf_coef) = (c.ent_coef as f32, c.vf_coef as f32);
        let mut stats =
            PpoStats { explained_variance: explained_variance(&self.rollout), ..PpoStats::default() };
        let (mut clipped, mut samples) = (0u64, 0u64);
        for (i, p) in self.perm.iter_mut().enumerate() {
            *p = i;
        }
        'epochs: for _epoch in 0..c.n_epochs {
            self.perm.shuffle(&mut self.rng);
            for start in (0..n_total).step_by(mb) {
                let m = mb.min(n_total - start);
                // Gather the minibatch.
                for (j, &k) in self.perm[start..start + m].iter().enumerate() {
                    self.mb_obs[j * od..(j + 1) * od]
                        .copy_from_slice(&self.rollout.obs()[k * od..(k + 1) * od]);
                    self.mb_actions[j * ad..(j + 1) * ad]
                        .copy_from_slice(&self.rollout.actions()[k * ad..(k + 1) * ad]);
                    self.mb_old_log_probs[j] = self.rollout.log_probs()[k];
                    self.mb_advantages[j] = self.rollout.advantages()[k];
                    self.mb_returns[j] = self.rollout.returns()[k];
                }
                let adv = &mut self.mb_advantages[..m];
                if c.normalize_advantage && m > 1 {
                    let mean = adv.iter().map(|&a| a as f64).sum::<f64>() / m as f64;
                    let var = adv.iter().map(|&a| (a as f64 - mean).powi(2)).sum::<f64>() / (m - 1) as f64;
                    let (mean, std) = (mean as f32, var.sqrt() as f32);
                    adv.iter_mut().for_each(|a| *a = (*a - mean) / (std + 1e-8));
                }
                let obs = &self.mb_obs[..m * od];
                let actions = &self.mb_actions[..m * ad];

                // The ratio r = exp(log π_θ(a|o) − log π_θold(a|o)) and the clipped surrogate.
                let mean = self.actor.forward(obs, m, &mut self.actor_cache);
                let log_probs = &mut self.log_probs[..m];
                diag_gaussian_log_prob(mean, &self.log_std, actions, log_probs);
                let inv_m = 1.0 / m as f32;
                let (mut policy_loss, mut approx_kl) = (0.0f64, 0.0f64);
                #[allow(clippy::needless_range_loop)]
                for j in 0..m {
                    let log_ratio = log_probs[j] - self.mb_old_log_probs[j];
                    let ratio = log_ratio.exp();
                    let (loss, grad) = clipped_surrogate(ratio, self.mb_advantages[j], clip);
                    policy_loss += loss as f64;
                    self.grad_log_probs[j] = grad * inv_m;
                    approx_kl += ((ratio - 1.0) - log_ratio) as f64;
                    if (ratio - 1.0).abs() > clip {
                        clipped += 1;
                    }
                }
                samples += m as u64;
                approx_kl /= m as f64;
                stats.approx_kl = approx_kl;
                if c.target_kl.is_some_and(|k| approx_kl > 1.5 * k) {
                    break 'epochs;
                }

                // Backward of L^CLIP through the Gaussian into the actor and log σ; the entropy
                // bonus −c₂ H adds −c₂ to every ∂L/∂log σ_i (H = Σ log σ_i + const).
                self.log_std_grads.fill(-ent_coef);
                let grad_mean = &mut self.grad_mean[..m * ad];
                diag_gaussian_log_prob_backward(
                    mean,
                    &self.log_std,
                    actions,
                    &self.grad_log_probs[..m],
                    grad_mean,
                    &mut self.log_std_grads,
                );
                self.actor_grads.fill(0.0);
                self.actor.backward(&mut self.actor_cache, grad_mean, &mut self.actor_grads, None);

                // Value loss c₁ mse(V(o), R̂).
                let values = self.critic.forward(obs, m, &mut self.critic_cache);
                stats.mean_value += values.iter().map(|&v| v as f64).sum::<f64>() / m as f64;
                let grad_values = &mut self.grad_values[..m];
                let value_loss = mse(values, &self.mb_returns[..m], None, grad_values);
                grad_values.iter_mut().for_each(|g| *g *= vf_coef);
                self.critic_grads.fill(0.0);
                self.critic.backward(&mut self.critic_cache, grad_values, &mut self.critic_grads, None);

                // One Adam step over all parameters after one norm clip over all of them.
                let norm = clip_grad_norm_many(
                    &mut [&mut self.actor_grads, &mut self.critic_grads, &mut self.log_std_grads],
                    c.max_grad_norm as f32,
                );
                self.actor_adam.step(self.actor.params_mut(), &self.actor_grads);
                self.critic_adam.step(self.critic.params_mut(), &self.critic_grads);
                self.log_std_adam.step(&mut self.log_std, &self.log_std_grads);

                stats.policy_loss += policy_loss / m as f64;
                stats.value_loss += value_loss as f64;
                stats.grad_norm += norm as f64;
                stats.gradient_steps += 1;
            }
        }
        let n = stats.gradient_steps.max(1) as f64;
        stats.policy_loss /= n;
        stats.value_loss /= n;
        stats.grad_norm /= n;
        stats.mean_value /= n;
        stats.clip_fraction = clipped as f64 / samples.max(1) as f64;
        stats.entropy = diag_gaussian_entropy(&self.log_std) as f64;
        self.rollout.clear();
        stats
    }

    /// The deterministic policy (the Gaussian's mean, clipped and scaled), as a snapshot.
    pub fn snapshot(&self) -> PpoPolicy {
        PpoPolicy {
            actor: self.actor.clone(),
            obs_rms: self.obs_rms.clone(),
            bounds: self.bounds.clone(),
            obs: vec![0.0; self.obs_dim],
            mean: vec![0.0; self.act_dim],
        }
    }
}

/// `1 − Var(R̂ − V) / Var(R̂)` (NaN when Var(R̂) = 0), SB3's explained variance.
fn explained_variance(r: &RolloutBuffer) -> f64 {
    let n = r.returns().len() as f64;
    let mean = |f: &dyn Fn(usize) -> f64| (0..r.returns().len()).map(f).sum::<f64>() / n;
    let m_ret = mean(&|i| r.returns()[i] as f64);
    let var_ret = mean(&|i| (r.returns()[i] as f64 - m_ret).powi(2));
    let m_err = mean(&|i| (r.returns()[i] - r.values()[i]) as f64);
    let var_err = mean(&|i| ((r.returns()[i] - r.values()[i]) as f64 - m_err).powi(2));
    if var_ret == 0.0 {
        f64::NAN
    } else {
        1.0 - var_err / var_ret
    }
}

impl Agent for Ppo {
    fn name(&self) -> &'static str {
        "ppo"
    }
    fn policy(&self) -> Box<dyn Policy> {
        Box::new(self.snapshot())
    }
    fn save(&self, w: &mut dyn Write) -> std::io::Result<()> {
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
        let extra = PpoExtra {
            log_std: bits(&self.log_std),
            log_std_adam_step: self.log_std_adam.step_count(),
            log_std_adam_m: bits(self.log_std_adam.first_moment()),
            log_std_adam_v: bits(self.log_std_adam.second_moment()),
            obs_rms: self.obs_rms.as_ref().map(RunningMeanStd::to_bits),
            rng: self.rng.clone(),
        };
        persist::save(
            w,
            &[(&self.actor, Some(&self.actor_adam)), (&self.critic, Some(&self.critic_adam))],
            &extra,
        )
    }
    fn load(&mut self, r: &mut dyn Read) -> Result<(), AgentError> {
        let (actor_spec, critic_spec) = (self.actor.spec().clone(), self.critic.spec().clone());
        let slots = [Slot::trained("actor", &actor_spec), Slot::trained("critic", &critic_spec)];
        let ([actor, critic], extra): (_, PpoExtra) =
            persist::load_fixed(r, &slots).map_err(AgentError::Load)?;
        let d = self.act_dim;
        if extra.log_std.len() != d || extra.log_std_adam_m.len() != d || extra.log_std_adam_v.len() != d {
            return Err(AgentError::Load(format!(
                "the saved log σ has {} values, the agent {d}",
                extra.log_std.len()
            )));
        }
        if extra.obs_rms.is_some() != self.obs_rms.is_some()
            || extra
                .obs_rms
                .as_ref()
                .is_some_and(|(m, v, _)| m.len() != self.obs_dim || v.len() != self.obs_dim)
        {
            return Err(AgentError::Load("the saved observation statistics do not match normalize_observations / the observation width of the config".into()));
        }
        (self.actor, self.actor_adam) = actor.trained();
        (self.critic, self.critic_adam) = critic.trained();
        let floats = |v: &[u32]| v.iter().map(|&b| f32::from_bits(b)).collect::<Vec<f32>>();
        self.log_std = floats(&extra.log_std);
        self.log_std_adam = Adam::from_state(
            *self.log_std_adam.config(),
            extra.log_std_adam_step,
            floats(&extra.log_std_adam_m),
            floats(&extra.log_std_adam_v),
        );
        self.obs_rms = extra.obs_rms.map(|(m, v, c)| RunningMeanStd::from_bits(&m, &v, c));
        self.rng = extra.rng;
        self.rollout.clear();
        Ok(())
    }
}

impl OnPolicyAgent for Ppo {
    fn rollout_spec(&self) -> RolloutSpec {
        let c = &self.config;
        RolloutSpec { n_envs: c.n_envs, n_steps: c.n_steps, gamma: c.gamma, gae_lambda: c.gae_lambda }
    }

    /// Width of an observation.
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Width of an action.
    fn act_dim(&self) -> usize {
        self.act_dim
    }

    /// The rollout, writable (what the loop pushes steps into).
    fn rollout_mut(&mut self) -> &mut RolloutBuffer {
        &mut self.rollout
    }

    /// Turns raw observations (`rows × obs_dim`) into network inputs `out`; with
    /// observation normalization, `update_stats` first adds them to the running statistics.
    fn prepare_observations(&mut self, obs: &[f64], out: &mut [f32], update_stats: bool) {
        if update_stats {
            if let Some(rms) = self.obs_rms.as_mut() {
                rms.update(obs);
            }
        }
        prepare_obs(self.obs_rms.as_ref(), obs, out);
    }

    /// For network inputs `obs` (`n_envs × obs_dim`) draws actions `a ~ N(μ(o), σ²)`
    /// (unclipped, [−1, 1] units), their log-probabilities and the values V(o).
    fn act(&mut self, obs: &[f32], actions: &mut [f32], log_probs: &mut [f32], values: &mut [f32]) {
        let rows = obs.len() / self.obs_dim;
        let mean = &mut self.act_mean[..rows * self.act_dim];
        self.actor.predict(obs, rows, mean);
        diag_gaussian_sample(mean, &self.log_std, &mut self.rng, actions);
        diag_gaussian_log_prob(mean, &self.log_std, actions, log_probs);
        self.critic.predict(obs, rows, values);
    }

    /// V(o) of network inputs `obs` (`rows × obs_dim`) into `out` (`rows`).
    fn predict_values(&self, obs: &[f32], out: &mut [f32]) {
        self.critic.predict(obs, out.len(), out);
    }

    /// Maps policy actions (`rows × act_dim`, [−1, 1] units) to env actions: clipped to
    /// [−1, 1], then scaled onto the action box.
    fn to_env_actions(&self, actions: &[f32], out: &mut [f64]) {
        let d = self.act_dim;
        for (a, o) in actions.chunks_exact(d).zip(out.chunks_exact_mut(d)) {
            for i in 0..d {
                o[i] = self.bounds.unscale(i, a[i].clamp(-1.0, 1.0) as f64);
            }
        }
    }

    fn train_on_rollout(&mut self) -> RolloutUpdate {
        let stats = self.update();
        RolloutUpdate { stats: UpdateStats::from(stats), gradient_steps: stats.gradient_steps }
    }
}

/// What a PPO checkpoint holds besides the networks (floats as bits: exact round trips).
#[derive(Serialize, Deserialize)]
struct PpoExtra {
    log_std: Vec<u32>,
    log_std_adam_step: u64,
    log_std_adam_m: Vec<u32>,
    log_std_adam_v: Vec<u32>,
    obs_rms: Option<(Vec<u64>, Vec<u64>, u64)>,
    rng: Pcg64Mcg,
}

/// The deterministic PPO policy: the Gaussian's mean μ(o) (of the normalized observation,
/// when the agent normalizes), clipped to [−1, 1] and mapped onto the action box.
#[derive(Clone)]
pub struct PpoPolicy {
    actor: Mlp,
    obs_rms: Option<RunningMeanStd>,
    bounds: ActionBox,
    obs: Vec<f32>,
    mean: Vec<f32>,
}

impl Policy for PpoPolicy {
    fn name(&self) -> String {
        "PPO".into()
    }
    fn act(&mut self, obs: &[f64], _state: &[f64], action: &mut [f64]) -> Result<(), EnvError> {
        check_observation(self.obs.len(), obs)?;
        prepare_obs(self.obs_rms.as_ref(), obs, &mut self.obs);
        self.actor.predict(&self.obs, 1, &mut self.mean);
        for (i, out) in action.iter_mut().enumerate() {
            *out = self.bounds.unscale(i, self.mean[i].clamp(-1.0, 1.0) as f64);
        }
        Ok(())
    }
}
