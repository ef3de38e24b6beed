//! Deep Deterministic Policy Gradient (thesis §2.7.1.2, pseudocode 2.4; Lillicrap et al.
//! 2015), and with `replay = { kind = "rank" }` DDPG with rank-based prioritized experience
//! replay (survey §3.2; Hou et al. 2017). Hyperparameters and their defaults follow
//! Stable-Baselines3's `DDPG` (except `action_noise`, which SB3 leaves off by default).
//!
//! DDPG is TD3 with one critic, an actor update after every critic update and no target
//! smoothing — how Stable-Baselines3 builds it too — so the algorithm lives once, in
//! [`super::td3`]; this file maps pseudocode 2.4 onto it:
//!
//! | pseudocode 2.4 | where |
//! |---|---|
//! | 1–2 critic Q, actor μ, targets Q′, μ′ as copies | [`Td3::new`](super::td3::Td3::new) |
//! | 3 replay memory R | the training loop's buffer ([`crate::replay`]) |
//! | 5, 8 random process 𝒩, a_t = μ(s_t) + 𝒩_t | [`ActionNoise`]: Ornstein-Uhlenbeck or Gaussian |
//! | 9–10 execute, store | [`crate::train::off_policy::train`] |
//! | 11 sample a minibatch | update step 1 (prioritized: by rank, with IS weights w_i) |
//! | 12 y_i = r_i + γ Q′(s_{i+1}, μ′(s_{i+1})) | steps 2–3 with σ′ = 0 and one critic; (1 − d_i) stops at terminal states |
//! | 13–14 critic on L = (1/N) Σ (y_i − Q(s_i, a_i))² | step 4, each term weighted by w_i; \|δ_i\| become the new priorities |
//! | 15–16 actor on ∇_θ (1/N) Σ Q(s, μ(s)) | step 5, every update (d = 1); the batch's states, or uniformly drawn ones with `actor_batch = "uniform"` |
//! | 18–20 soft target updates | step 6 |
//!
//! The paper's other settings are options: the actor's own learning rate
//! (`actor_learning_rate`; 1e-4 there against the critic's 1e-3) and the critic's L2 weight
//! decay (`critic_weight_decay`; 1e-2 there). The defaults keep SB3's one rate and no decay.
//!
//! The original paper normalized with batch normalization; `layer_norm = true` offers layer
//! normalization instead (after every hidden linear map of actor and critic, before the
//! ReLU, with learnable gain and bias), which needs no batch statistics when acting.

use super::actor_critic::ActionNoise;
use super::dqn::QLoss;
use super::td3::{ActorBatch, CriticBatch, Td3, Td3Config};
use super::{Agent, AgentError, OffPolicyAgent, UpdateStats};
use crate::policy::Policy;
use crate::replay::ReplayBuffer;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};

/// DDPG hyperparameters; defaults are Stable-Baselines3's `DDPG` (except `action_noise`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DdpgConfig {
    /// Hidden layer widths of actor and critic (default [400, 300]).
    pub hidden: Vec<usize>,
    /// Adam learning rate of the critic, and of the actor unless `actor_learning_rate` is set
    /// (default 1e-3).
    pub learning_rate: f64,
    /// Adam learning rate of the actor (default: `learning_rate`; the DDPG paper used 1e-4).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub actor_learning_rate: Option<f64>,
    /// L2 weight decay of the critic (default 0; the DDPG paper used 1e-2); see
    /// [`Td3Config::critic_weight_decay`].
    #[serde(skip_serializing_if = "is_zero")]
    pub critic_weight_decay: f64,
    /// λ_a of the penalty λ_a·mean(a²) on the actor's actions (default 0); see
    /// [`Td3Config::action_l2`].
    #[serde(skip_serializing_if = "is_zero")]
    pub action_l2: f64,
    /// λ_z of the penalty λ_z·mean(z²) on the actor's pre-tanh outputs (default 0); see
    /// [`Td3Config::preactivation_l2`].
    #[serde(skip_serializing_if = "is_zero")]
    pub preactivation_l2: f64,
    /// Inverting gradients through the actor's tanh (default false); see
    /// [`Td3Config::inverting_gradients`].
    #[serde(skip_serializing_if = "is_false")]
    pub inverting_gradients: bool,
    /// Minibatch size N (default 256).
    pub batch_size: usize,
    /// Discount γ (default 0.99).
    pub gamma: f64,
    /// Polyak coefficient τ of the soft target updates (default 0.005).
    pub tau: f64,
    /// Exploration noise (default Gaussian σ = 0.1; the DDPG paper used Ornstein-Uhlenbeck
    /// with θ = 0.15, σ = 0.2).
    pub action_noise: ActionNoise,
    /// Clip the gradient norms of critic and actor to this (default: no clipping, as SB3).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_grad_norm: Option<f64>,
    /// Layer normalization after every hidden linear map of actor and critic, before the
    /// ReLU (default false, as SB3).
    pub layer_norm: bool,
    /// The actor's minibatch: `"shared"` (default), the critic's, or `"uniform"`, one of its
    /// own drawn uniformly from the buffer; see [`ActorBatch`].
    #[serde(skip_serializing_if = "is_shared")]
    pub actor_batch: ActorBatch,
    /// The critic's loss, `"mse"` (default) or `"huber"`; see [`Td3Config::critic_loss`].
    #[serde(skip_serializing_if = "QLoss::is_mse")]
    pub critic_loss: QLoss,
    /// Whether prioritized replay's importance weights scale the critic loss (default true);
    /// see [`Td3Config::importance_weights`].
    #[serde(skip_serializing_if = "is_true")]
    pub importance_weights: bool,
    /// The least priority handed back, p = max(|δ|, floor) + ε (default 0); see
    /// [`Td3Config::priority_floor`].
    #[serde(skip_serializing_if = "is_zero")]
    pub priority_floor: f64,
    /// The critic's minibatch, `"replay"` (default) or `"half_uniform"`; see [`CriticBatch`].
    #[serde(skip_serializing_if = "is_replay")]
    pub critic_batch: CriticBatch,
}

fn is_replay(b: &CriticBatch) -> bool {
    *b == CriticBatch::Replay
}

fn is_true(v: &bool) -> bool {
    *v
}

fn is_false(v: &bool) -> bool {
    !*v
}

fn is_shared(b: &ActorBatch) -> bool {
    *b == ActorBatch::Shared
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Default for DdpgConfig {
    fn default() -> Self {
        let td3 = Td3Config::default();
        Self {
            hidden: td3.hidden,
            learning_rate: td3.learning_rate,
            actor_learning_rate: td3.actor_learning_rate,
            critic_weight_decay: td3.critic_weight_decay,
            action_l2: td3.action_l2,
            preactivation_l2: td3.preactivation_l2,
            inverting_gradients: td3.inverting_gradients,
            batch_size: td3.batch_size,
            gamma: td3.gamma,
            tau: td3.tau,
            action_noise: td3.action_noise,
            max_grad_norm: td3.max_grad_norm,
            layer_norm: td3.layer_norm,
            actor_batch: td3.actor_batch,
            critic_loss: td3.critic_loss,
            importance_weights: td3.importance_weights,
            priority_floor: td3.priority_floor,
            critic_batch: td3.critic_batch,
        }
    }
}

impl DdpgConfig {
    /// The equivalent TD3 config: one critic, policy delay 1, no target smoothing.
    pub fn to_td3(&self) -> Td3Config {
        Td3Config {
            hidden: self.hidden.clone(),
            learning_rate: self.learning_rate,
            actor_learning_rate: self.actor_learning_rate,
            critic_weight_decay: self.critic_weight_decay,
            action_l2: self.action_l2,
            preactivation_l2: self.preactivation_l2,
            inverting_gradients: self.inverting_gradients,
            batch_size: self.batch_size,
            gamma: self.gamma,
            tau: self.tau,
            policy_delay: 1,
            target_policy_noise: 0.0,
            target_noise_clip: 0.0,
            n_critics: 1,
            action_noise: self.action_noise,
            max_grad_norm: self.max_grad_norm,
            layer_norm: self.layer_norm,
            actor_batch: self.actor_batch,
            critic_loss: self.critic_loss,
            importance_weights: self.importance_weights,
            priority_floor: self.priority_floor,
            critic_batch: self.critic_batch,
        }
    }

    /// Checks the hyperparameters.
    pub fn validate(&self) -> Result<(), AgentError> {
        self.to_td3().validate_in("ddpg")
    }
}

/// A DDPG agent: a [`Td3`] with one critic, no delay and no smoothing, named `ddpg`.
pub struct Ddpg(Td3);

impl Ddpg {
    /// Builds the agent for actions in the box `[action_low, action_high]` (finite bounds).
    /// `total_steps` is unused (no schedules).
    pub fn new(
        config: DdpgConfig,
        obs_dim: usize,
        action_low: &[f64],
        action_high: &[f64],
        total_steps: u64,
        seed: u64,
    ) -> Result<Self, AgentError> {
        Td3::build("ddpg", "ddpg", config.to_td3(), obs_dim, action_low, action_high, total_steps, seed)
            .map(Ddpg)
    }

    /// The underlying TD3 machinery (networks, targets, [`Td3::td_targets`]).
    pub fn inner(&self) -> &Td3 {
        &self.0
    }

    /// The underlying TD3 machinery, writable.
    pub fn inner_mut(&mut self) -> &mut Td3 {
        &mut self.0
    }
}

impl Agent for Ddpg {
    fn name(&self) -> &'static str {
        self.0.name()
    }
    fn on_episode_start(&mut self) {
        self.0.on_episode_start()
    }
    fn diagnostics(&self, step: u64) -> Vec<(&'static str, f64)> {
        self.0.diagnostics(step)
    }
    fn policy(&self) -> Box<dyn Policy> {
        self.0.policy()
    }
    fn save(&self, w: &mut dyn Write) -> std::io::Result<()> {
        self.0.save(w)
    }
    fn load(&mut self, r: &mut dyn Read) -> Result<(), AgentError> {
        self.0.load(r)
    }
}

impl OffPolicyAgent for Ddpg {
    fn act_explore(&mut self, obs: &[f32], step: u64, action: &mut [f64]) {
        self.0.act_explore(obs, step, action)
    }
    fn q_bound(&self, reward_bound: f64) -> Option<f64> {
        self.0.q_bound(reward_bound)
    }
    fn update(&mut self, replay: &mut dyn ReplayBuffer, rng: &mut Pcg64Mcg) -> UpdateStats {
        self.0.update(replay, rng)
    }
}
