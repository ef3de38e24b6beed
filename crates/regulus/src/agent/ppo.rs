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

use super::config_checks::{actor_critic_loss, network_and_discount, rollout_shape};
use super::persist::{self, Slot};
use super::policy_value::{
    on_policy_nets_methods, prepare_obs, ActionHead, HeadBatch, HeadState, NetsSpec, OnPolicyPolicy,
    PolicyValue, RewardScalerBits,
};
use super::{Agent, AgentError, OnPolicyAgent, RolloutSpec, RolloutUpdate, UpdateStats};
use crate::env::{RunningMeanStd, Space};
use crate::nn::{clip_grad_norm_many, diag_gaussian_entropy, mse, Activation, Adam, AdamConfig, Cache, Mlp};
use crate::policy::Policy;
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
    /// Scale rewards by a running estimate of the discounted return's spread (SB3's
    /// `VecNormalize(norm_reward=True)`, with this config's γ; default false).
    pub normalize_rewards: bool,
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
            normalize_rewards: false,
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
        network_and_discount("ppo", &self.hidden, self.learning_rate, self.batch_size, self.gamma)?;
        rollout_shape("ppo", self.n_envs, self.n_steps, self.gae_lambda)?;
        actor_critic_loss("ppo", self.ent_coef, self.vf_coef, self.max_grad_norm, self.log_std_init)?;
        if self.n_epochs == 0 {
            return Err("ppo.n_epochs must be at least 1".into());
        }
        if self.normalize_advantage && self.n_envs * self.n_steps < 2 {
            return Err("ppo: advantage normalization needs n_steps × n_envs ≥ 2".into());
        }
        if !(self.clip_range > 0.0 && self.clip_range.is_finite()) {
            return Err(format!("ppo.clip_range = {} must be > 0", self.clip_range).into());
        }
        if self.target_kl.is_some_and(|k| k.is_nan() || k <= 0.0) {
            return Err("ppo.target_kl must be > 0 when set".into());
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

/// A PPO agent for `obs_dim` observations and a continuous action box or discrete actions.
pub struct Ppo {
    config: PpoConfig,
    nets: PolicyValue,
    actor_adam: Adam,
    critic_adam: Adam,
    log_std_adam: Adam,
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
    head_batch: HeadBatch,
    log_probs: Vec<f32>,
    grad_log_probs: Vec<f32>,
    grad_out: Vec<f32>,
    grad_values: Vec<f32>,
    actor_grads: Vec<f32>,
    critic_grads: Vec<f32>,
    log_std_grads: Vec<f32>,
    // Buffers of acting one row.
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
        let space = Space::Box { low: action_low.to_vec(), high: action_high.to_vec() };
        Self::for_space(config, obs_dim, &space, seed)
    }

    /// Builds the agent for an env's action space: a Gaussian policy for a box, a
    /// categorical one for discrete actions.
    pub fn for_space(
        config: PpoConfig,
        obs_dim: usize,
        space: &Space,
        seed: u64,
    ) -> Result<Self, AgentError> {
        config.validate()?;
        if obs_dim == 0 {
            return Err("PPO needs at least one observation value".into());
        }
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let spec = NetsSpec {
            hidden: &config.hidden,
            activation: config.activation,
            ortho_init: config.ortho_init,
            log_std_init: config.log_std_init,
            state_dependent_noise: false,
            normalize_observations: config.normalize_observations,
            critic: true,
            reward_scaling: config.normalize_rewards.then_some((config.n_envs, config.gamma)),
        };
        let nets = PolicyValue::new(&spec, obs_dim, space, config.n_envs, &mut rng)?;
        let critic = nets.critic.as_ref().expect("PPO builds a critic");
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
        let (ad, out_dim, d_std) =
            (nets.head.action_dim(), nets.head.output_dim(), nets.head.log_std().len());
        let (n_total, mb) = (config.n_steps * config.n_envs, config.batch_size);
        Ok(Self {
            actor_adam: adam(nets.actor.num_params()),
            critic_adam: adam(critic.num_params()),
            log_std_adam: adam(d_std),
            rollout: RolloutBuffer::new(config.n_steps, config.n_envs, obs_dim, ad),
            perm: (0..n_total).collect(),
            mb_obs: vec![0.0; mb * obs_dim],
            mb_actions: vec![0.0; mb * ad],
            mb_old_log_probs: vec![0.0; mb],
            mb_advantages: vec![0.0; mb],
            mb_returns: vec![0.0; mb],
            actor_cache: Cache::new(nets.actor.spec(), mb),
            critic_cache: Cache::new(critic.spec(), mb),
            head_batch: HeadBatch::new(&nets.head, mb),
            log_probs: vec![0.0; mb],
            grad_log_probs: vec![0.0; mb],
            grad_out: vec![0.0; mb * out_dim],
            grad_values: vec![0.0; mb],
            actor_grads: vec![0.0; nets.actor.num_params()],
            critic_grads: vec![0.0; critic.num_params()],
            log_std_grads: vec![0.0; d_std],
            act_obs: vec![0.0; obs_dim],
            act_sample: vec![0.0; ad],
            nets,
            config,
            rng,
        })
    }

    /// The hyperparameters.
    pub fn config(&self) -> &PpoConfig {
        &self.config
    }

    /// The actor network (output: the Gaussian's mean in [−1, 1] units, or the logits).
    pub fn actor(&self) -> &Mlp {
        &self.nets.actor
    }

    /// The critic network V(o).
    pub fn critic(&self) -> &Mlp {
        self.nets.critic.as_ref().expect("PPO builds a critic")
    }

    /// The action distribution (with the Gaussian's log σ).
    pub fn head(&self) -> &ActionHead {
        &self.nets.head
    }

    /// The state-independent log σ (empty for discrete actions).
    pub fn log_std(&self) -> &[f32] {
        self.nets.head.log_std()
    }

    /// The rollout being collected.
    pub fn rollout(&self) -> &RolloutBuffer {
        &self.rollout
    }

    /// The observation statistics, when observations are normalized.
    pub fn obs_rms(&self) -> Option<&RunningMeanStd> {
        self.nets.obs_rms.as_ref()
    }

    /// A stochastic action for one raw observation (converted to f32), in env units; the
    /// observation statistics are not updated.
    pub fn explore(&mut self, obs: &[f32], action: &mut [f64]) {
        let raw: Vec<f64> = obs.iter().map(|&v| v as f64).collect();
        prepare_obs(self.nets.obs_rms.as_ref(), &raw, &mut self.act_obs);
        let mut log_prob = [0.0f32];
        self.nets.act(&self.act_obs, &mut self.rng, &mut self.act_sample, &mut log_prob, &mut []);
        self.nets.head.to_env_actions(&self.act_sample, action);
    }

    /// Optimizes the clipped objective on the full rollout (advantages computed) for
    /// `n_epochs` epochs of shuffled minibatches, then empties the rollout. Allocates nothing.
    ///
    /// # Panics
    /// If the rollout is not full.
    pub fn update(&mut self) -> PpoStats {
        assert!(self.rollout.is_full(), "Ppo::update: collect a full rollout first");
        let c = &self.config;
        let nets = &mut self.nets;
        let (od, ad, mb) = (nets.obs_dim(), nets.head.action_dim(), c.batch_size);
        let out_dim = nets.head.output_dim();
        let critic = nets.critic.as_mut().expect("PPO builds a critic");
        let n_total = c.n_steps * c.n_envs;
        let clip = c.clip_range as f32;
        let (ent_coef, vf_coef) = (c.ent_coef as f32, c.vf_coef as f32);
        let mut stats =
            PpoStats { explained_variance: self.rollout.explained_variance(), ..PpoStats::default() };
        let (mut clipped, mut samples) = (0u64, 0u64);
        let mut entropy = 0.0f64;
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
                nets.actor.forward(obs, m, &mut self.actor_cache);
                let (out, latent) = (self.actor_cache.output(), self.actor_cache.last_hidden());
                let log_probs = &mut self.log_probs[..m];
                self.head_batch.log_probs(&nets.head, out, latent, actions, log_probs);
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
                entropy = self.head_batch.mean_entropy(&nets.head, m);

                // Backward of L^CLIP − c₂ H through the action head into the actor (and log σ).
                let grad_out = &mut self.grad_out[..m * out_dim];
                self.head_batch.backward(
                    &nets.head,
                    out,
                    latent,
                    actions,
                    &self.grad_log_probs[..m],
                    ent_coef,
                    grad_out,
                    &mut self.log_std_grads,
                );
                nets.actor.backward_write(&mut self.actor_cache, grad_out, &mut self.actor_grads, None);

                // Value loss c₁ mse(V(o), R̂).
                let values = critic.forward(obs, m, &mut self.critic_cache);
                stats.mean_value += values.iter().map(|&v| v as f64).sum::<f64>() / m as f64;
                let grad_values = &mut self.grad_values[..m];
                let value_loss = mse(values, &self.mb_returns[..m], None, grad_values);
                grad_values.iter_mut().for_each(|g| *g *= vf_coef);
                critic.backward_write(&mut self.critic_cache, grad_values, &mut self.critic_grads, None);

                // One Adam step over all parameters after one norm clip over all of them.
                let norm = clip_grad_norm_many(
                    &mut [&mut self.actor_grads, &mut self.critic_grads, &mut self.log_std_grads],
                    c.max_grad_norm as f32,
                );
                self.actor_adam.step(nets.actor.params_mut(), &self.actor_grads);
                self.critic_adam.step(critic.params_mut(), &self.critic_grads);
                self.log_std_adam.step(nets.head.log_std_mut(), &self.log_std_grads);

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
        stats.entropy = match &nets.head {
            ActionHead::Gaussian { log_std, .. } => diag_gaussian_entropy(log_std) as f64,
            // The mean entropy of the last minibatch, before its step.
            ActionHead::StateDependent { .. } | ActionHead::Categorical { .. } => entropy,
        };
        self.rollout.clear();
        stats
    }

    /// The deterministic policy (the Gaussian's mean clipped and scaled, or the most probable
    /// action), as a snapshot.
    pub fn snapshot(&self) -> OnPolicyPolicy {
        self.nets.snapshot("PPO")
    }
}

impl Agent for Ppo {
    fn name(&self) -> &'static str {
        "ppo"
    }
    fn diagnostics(&self, _step: u64) -> Vec<(&'static str, f64)> {
        vec![("train/learning_rate", self.config.learning_rate)]
    }
    fn policy(&self) -> Box<dyn Policy> {
        Box::new(self.snapshot())
    }
    fn save(&self, w: &mut dyn Write) -> std::io::Result<()> {
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
        let head = self.nets.head_state();
        let extra = PpoExtra {
            log_std: head.log_std,
            log_std_adam_step: self.log_std_adam.step_count(),
            log_std_adam_m: bits(self.log_std_adam.first_moment()),
            log_std_adam_v: bits(self.log_std_adam.second_moment()),
            obs_rms: head.obs_rms,
            reward_scaler: head.reward_scaler,
            rng: self.rng.clone(),
        };
        persist::save(
            w,
            &[(&self.nets.actor, Some(&self.actor_adam)), (self.critic(), Some(&self.critic_adam))],
            &extra,
        )
    }
    fn load(&mut self, r: &mut dyn Read) -> Result<(), AgentError> {
        let (actor_spec, critic_spec) = (self.actor().spec().clone(), self.critic().spec().clone());
        let slots = [Slot::trained("actor", &actor_spec), Slot::trained("critic", &critic_spec)];
        let ([actor, critic], extra): (_, PpoExtra) =
            persist::load_fixed(r, &slots).map_err(AgentError::Load)?;
        let d = self.nets.head.log_std().len();
        if extra.log_std_adam_m.len() != d || extra.log_std_adam_v.len() != d {
            return Err(AgentError::Load(format!(
                "the saved log σ optimizer has {} values, the agent {d}",
                extra.log_std_adam_m.len()
            )));
        }
        self.nets.restore_head_state(&HeadState {
            log_std: extra.log_std,
            obs_rms: extra.obs_rms,
            reward_scaler: extra.reward_scaler,
            // PPO has no gSDE.
            exploration: None,
        })?;
        let (actor, actor_adam) = actor.trained();
        let (critic, critic_adam) = critic.trained();
        (self.nets.actor, self.actor_adam) = (actor, actor_adam);
        (self.nets.critic, self.critic_adam) = (Some(critic), critic_adam);
        let floats = |v: &[u32]| v.iter().map(|&b| f32::from_bits(b)).collect::<Vec<f32>>();
        self.log_std_adam = Adam::from_state(
            *self.log_std_adam.config(),
            extra.log_std_adam_step,
            floats(&extra.log_std_adam_m),
            floats(&extra.log_std_adam_v),
        );
        self.rng = extra.rng;
        self.rollout.clear();
        Ok(())
    }
}

impl OnPolicyAgent for Ppo {
    on_policy_nets_methods!();
    fn rollout_spec(&self) -> RolloutSpec {
        let c = &self.config;
        RolloutSpec {
            n_envs: c.n_envs,
            n_steps: c.n_steps,
            episodes: None,
            rollouts_per_row: 1,
            gamma: c.gamma,
            gae_lambda: c.gae_lambda,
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
    #[serde(default, skip_serializing_if = "Option::is_none")]
    reward_scaler: Option<RewardScalerBits>,
    rng: Pcg64Mcg,
}
