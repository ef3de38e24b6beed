//! Twin Delayed Deep Deterministic policy gradient (thesis §2.7.2, pseudocode 2.5; Fujimoto,
//! van Hoof & Meger 2018). Hyperparameters and their defaults follow Stable-Baselines3's
//! `TD3` (one exception: the exploration noise, which SB3 leaves off by default, is the
//! paper's N(0, 0.1²)).
//!
//! This file is also DDPG (thesis pseudocode 2.4; [`super::ddpg`]): DDPG is TD3 with one
//! critic, an actor update after every critic update and no target smoothing, which is how
//! Stable-Baselines3 builds it too. The three switches are `n_critics`, `policy_delay` and
//! `target_policy_noise`.
//!
//! Acting (pseudocode 2.5, lines 12–13): a = clip(μ(s) + ε, −1, 1), ε from
//! [`ActionNoise`], then scaled to the env's action box (see [`super::actor_critic`]).
//!
//! One update (lines 17–33), called by the training loop after every env step:
//! 1. sample a minibatch (s, a, r, s′, d) from the replay buffer (line 17), or with
//!    `critic_batch = "half_uniform"` half of it prioritized and half uniform (LA3P, see
//!    [`CriticBatch`]); the stored actions are mapped to [−1, 1];
//! 2. target policy smoothing: ã = clip(μ′(s′) + clip(ε′, −c, c), −1, 1), ε′ ~ N(0, σ′²)
//!    (line 19; σ′ = 0 turns it off, as in DDPG);
//! 3. clipped double-Q target: y = r + γ (1 − d) min_j Q′_j(s′, ã) (line 23; with one
//!    critic, DDPG's y = r + γ(1 − d) Q′(s′, μ′(s′)));
//! 4. every critic j takes one Adam step on L_j = (1/N) Σ w_i (Q_j(s_i, a_i) − y_i)² (lines
//!    25–26; w are prioritized replay's importance weights, all 1 for uniform replay), and
//!    |Q_1 − y| goes back to the buffer as new priorities; with LAP's settings
//!    (`critic_loss = "huber"`, `importance_weights = false`, `priority_floor = 1`) the loss
//!    is (1/N) Σ huber(Q_j − y) and the priorities max(|Q_1 − y|, 1);
//! 5. delayed policy update, every `policy_delay`-th critic update (line 28): the actor
//!    takes one Adam step on −(1/N) Σ Q_1(s_i, μ(s_i)), whose gradient ∇_a Q_1 · ∇_θ μ flows
//!    from the critic's input into the actor (line 30), plus the optional penalties
//!    λ_a·mean(a²) on its actions and λ_z·mean(z²) on its pre-tanh outputs; the states s_i
//!    are the batch's, or with `actor_batch = "uniform"` a batch of their own drawn uniformly
//!    from the buffer (see [`ActorBatch`]);
//! 6. with it, soft target updates θ′ ← τθ + (1 − τ)θ′ of the actor and every critic (lines
//!    32–33).
//!
//! [`Agent::save`] writes, in the network file format of [`crate::nn`], the actor with its
//! Adam state, the target actor, then per critic the critic with its Adam state and its
//! target; then a length-prefixed JSON object with the agent's generator, the update count,
//! the last actor loss and the Ornstein-Uhlenbeck state (floats as bit patterns).
//!
//! The actor may learn at its own rate (`actor_learning_rate`), slower than the critics: the
//! DDPG paper's 1e-4 against 1e-3, the two-timescale condition of actor-critic methods
//! (Konda & Tsitsiklis 2000), under which the actor follows a critic that has settled on its
//! current policy. Adam steps every parameter by about the learning rate whatever the size of
//! the gradient, so at one shared rate a tanh actor can follow an untrained critic's ∇_a Q
//! into saturation within a few hundred updates, where tanh′ ≈ 0 keeps it (robot-nav's
//! standstill, see its presets).
//!
//! Every buffer is allocated in [`Td3::new`]; an update allocates nothing. `layer_norm = true`
//! puts a layer normalization (learnable gain and bias) after every hidden linear map of the
//! actor and the critics, before the ReLU — the option some DDPG implementations offer
//! (Plappert et al. 2018 normalize both networks so).

use super::actor_critic::{ActionBox, ActionNoise, DeterministicPolicy};
use super::config_checks::{network_and_discount, soft_update_rate};
use super::critic::{critic_input, write_actions, write_observations, Critic};
use super::dqn::QLoss;
use super::persist::{self, Slot};
use super::{Agent, AgentError, OffPolicyAgent, UpdateStats};
use crate::nn::parallel::for_each_mut;
use crate::nn::{
    clip_grad_norm, huber, mse, polyak_update, Activation, Adam, AdamConfig, Cache, Mlp, MlpSpec,
};
use crate::policy::Policy;
use crate::replay::{Batch, ReplayBuffer};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};

/// TD3 hyperparameters; defaults are Stable-Baselines3's `TD3` (except `action_noise`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Td3Config {
    /// Hidden layer widths of the actor and of every critic, ReLU between them (default
    /// [400, 300], SB3's `net_arch` for TD3/DDPG).
    pub hidden: Vec<usize>,
    /// Adam learning rate of the critics, and of the actor unless `actor_learning_rate` is
    /// set (default 1e-3).
    pub learning_rate: f64,
    /// Adam learning rate of the actor (default: `learning_rate`; the DDPG paper used 1e-4
    /// for the actor against 1e-3 for the critic).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub actor_learning_rate: Option<f64>,
    /// L2 weight decay λ_w of the critics, added to their gradients as λ_w·θ (default 0; the
    /// DDPG paper used 1e-2).
    #[serde(skip_serializing_if = "is_zero")]
    pub critic_weight_decay: f64,
    /// λ_a of a penalty λ_a·mean(a²) on the actor's actions a ∈ [−1, 1]ᵈ in the actor loss,
    /// the mean over batch and coordinates (default 0; HER, Andrychowicz et al. 2017, uses 1).
    #[serde(skip_serializing_if = "is_zero")]
    pub action_l2: f64,
    /// λ_z of a penalty λ_z·mean(z²) on the actor's pre-tanh outputs z (a = tanh z) in the
    /// actor loss, the mean over batch and coordinates (default 0). Unlike `action_l2`, its
    /// gradient 2λ_z·z/(N·d) does not vanish where tanh saturates, so an actor driven to a
    /// bound by an early critic is always pulled back to where ∇_a Q reaches it again.
    #[serde(skip_serializing_if = "is_zero")]
    pub preactivation_l2: f64,
    /// Back-propagate ∇_a Q into the actor's pre-tanh outputs z with Hausknecht & Stone's
    /// inverting gradients (2016, "Deep Reinforcement Learning in Parameterized Action Space",
    /// §4.3.3) in place of tanh′(z) (default false). tanh′ = (1 − a)(1 + a) shrinks the
    /// gradient towards *both* bounds; the inverted factor shrinks it only towards the bound
    /// it points at: (1 − a)/2 where ∇_a Q asks for a larger a, (1 + a)/2 where it asks for a
    /// smaller one. An actor pinned at a bound by an early critic therefore moves off it at
    /// full rate as soon as the critic prefers the inside, instead of never (tanh′(−9) < 1e-7).
    #[serde(skip_serializing_if = "is_false")]
    pub inverting_gradients: bool,
    /// Minibatch size N (default 256).
    pub batch_size: usize,
    /// Discount γ (default 0.99).
    pub gamma: f64,
    /// Polyak coefficient τ of the soft target updates (default 0.005).
    pub tau: f64,
    /// Critic updates per actor and target update, d (default 2; 1 for DDPG).
    pub policy_delay: u64,
    /// σ′ of the target policy smoothing noise, in [−1, 1] action units (default 0.2; 0
    /// turns smoothing off).
    pub target_policy_noise: f64,
    /// c, the clip of the smoothing noise (default 0.5).
    pub target_noise_clip: f64,
    /// Number of critics whose minimum forms the target (default 2; 1 for DDPG).
    pub n_critics: usize,
    /// Exploration noise (default Gaussian σ = 0.1; SB3's default is none).
    pub action_noise: ActionNoise,
    /// Clip the gradient norm of the critics (jointly) and of the actor to this (default:
    /// no clipping, as SB3).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_grad_norm: Option<f64>,
    /// Layer normalization after every hidden linear map, before the ReLU, in the actor and
    /// every critic (default false, as SB3; see [`crate::nn::MlpSpec::layer_norm`]).
    pub layer_norm: bool,
    /// Which transitions the actor update uses (default `"shared"`: the critics' batch).
    #[serde(skip_serializing_if = "ActorBatch::is_shared")]
    pub actor_batch: ActorBatch,
    /// The critics' regression loss: `"mse"` (default, the TD3 and DDPG papers) or `"huber"`
    /// (smooth L1 with κ = 1). LAP (Fujimoto, Meger & Precup 2020) pairs the Huber loss with
    /// priorities floored at 1 (`priority_floor`) and no importance weights: prioritized
    /// draws under that loss have the expected gradient of uniform draws under MSE, so the
    /// prioritization no longer biases the critic.
    #[serde(skip_serializing_if = "QLoss::is_mse")]
    pub critic_loss: QLoss,
    /// Whether the critic loss is weighted by prioritized replay's importance-sampling
    /// weights (default true; false ignores them, as LAP does; no effect with uniform replay).
    #[serde(skip_serializing_if = "is_true")]
    pub importance_weights: bool,
    /// The TD errors handed back as priorities are raised to at least this, p = max(|δ|,
    /// floor) + ε (default 0: p = |δ| + ε). LAP's floor is 1, the Huber loss's κ: below it
    /// the loss is quadratic, so a transition is drawn no less often than one with |δ| = 1.
    #[serde(skip_serializing_if = "is_zero")]
    pub priority_floor: f64,
    /// Which transitions the critics learn from (default `"replay"`: one draw of the buffer's
    /// own law); see [`CriticBatch`].
    #[serde(skip_serializing_if = "CriticBatch::is_replay")]
    pub critic_batch: CriticBatch,
}

/// The critics' minibatch, `critic_batch` in the config.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CriticBatch {
    /// `batch_size` rows drawn by [`ReplayBuffer::sample`] (prioritized for a prioritized
    /// buffer).
    #[default]
    Replay,
    /// The first ⌈N/2⌉ rows drawn by [`ReplayBuffer::sample`], the other ⌊N/2⌋ by
    /// [`ReplayBuffer::sample_uniform`] with weight 1; the priorities of all rows are
    /// updated. The critic half of LA3P (Saglam et al. 2023, JAIR 78: uniform fraction
    /// λ = 0.5): uniform rows keep the critic fitted where the policy's states lie, which
    /// prioritized draws, concentrated on the largest errors, leave to bootstrap unchecked.
    HalfUniform,
}

impl CriticBatch {
    fn is_replay(&self) -> bool {
        *self == Self::Replay
    }
}

/// The minibatch of the actor update, `actor_batch` in the config.
///
/// With prioritized replay the critics' batch is drawn by TD error, so it is made of the
/// transitions the critic estimates worst (collisions, arrivals, the newest steps), where
/// ∇_a Q is least reliable; Saglam et al. (2023, Actor Prioritized Experience Replay, JAIR
/// 78) show that the policy gradient through such a critic departs from the true one by a
/// term growing with the TD error, and train the actor on uniformly drawn transitions
/// instead. With uniform replay both choices draw from the same law.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActorBatch {
    /// The states of the critics' minibatch (SB3, Hou et al. 2017): one draw per update.
    #[default]
    Shared,
    /// A minibatch of its own, drawn uniformly from the whole buffer with
    /// [`ReplayBuffer::sample_uniform`], whatever the buffer's priorities.
    Uniform,
}

impl ActorBatch {
    fn is_shared(&self) -> bool {
        *self == Self::Shared
    }
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn is_true(v: &bool) -> bool {
    *v
}

fn is_false(v: &bool) -> bool {
    !*v
}

impl Default for Td3Config {
    fn default() -> Self {
        Self {
            hidden: vec![400, 300],
            learning_rate: 1e-3,
            actor_learning_rate: None,
            critic_weight_decay: 0.0,
            action_l2: 0.0,
            preactivation_l2: 0.0,
            inverting_gradients: false,
            batch_size: 256,
            gamma: 0.99,
            tau: 0.005,
            policy_delay: 2,
            target_policy_noise: 0.2,
            target_noise_clip: 0.5,
            n_critics: 2,
            action_noise: ActionNoise::default(),
            max_grad_norm: None,
            layer_norm: false,
            actor_batch: ActorBatch::Shared,
            critic_loss: QLoss::Mse,
            importance_weights: true,
            priority_floor: 0.0,
            critic_batch: CriticBatch::Replay,
        }
    }
}

impl Td3Config {
    /// Checks the hyperparameters.
    pub fn validate(&self) -> Result<(), AgentError> {
        self.validate_in("td3")
    }

    /// [`Td3Config::validate`] naming the config section `section` in messages.
    pub(crate) fn validate_in(&self, section: &str) -> Result<(), AgentError> {
        network_and_discount(section, &self.hidden, self.learning_rate, self.batch_size, self.gamma)?;
        soft_update_rate(section, self.tau)?;
        if self.policy_delay == 0 {
            return Err(format!(
                "{section}.policy_delay must be at least 1 (1 updates the actor every step)"
            )
            .into());
        }
        if !(self.target_policy_noise.is_finite() && self.target_policy_noise >= 0.0) {
            return Err(format!(
                "{section}.target_policy_noise = {} must be a finite number ≥ 0 (0 turns smoothing off)",
                self.target_policy_noise
            )
            .into());
        }
        if !(self.target_noise_clip.is_finite() && self.target_noise_clip >= 0.0) {
            return Err(format!(
                "{section}.target_noise_clip = {} must be a finite number ≥ 0",
                self.target_noise_clip
            )
            .into());
        }
        if let Some(lr) = self.actor_learning_rate {
            if !(lr > 0.0 && lr.is_finite()) {
                return Err(format!(
                    "{section}.actor_learning_rate = {lr} must be > 0 (leave it out to use learning_rate)"
                )
                .into());
            }
        }
        for (name, v) in [
            ("critic_weight_decay", self.critic_weight_decay),
            ("action_l2", self.action_l2),
            ("preactivation_l2", self.preactivation_l2),
            ("priority_floor", self.priority_floor),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(
                    format!("{section}.{name} = {v} must be a finite number ≥ 0 (0 turns it off)").into()
                );
            }
        }
        if self.critic_batch == CriticBatch::HalfUniform && self.batch_size < 2 {
            return Err(format!(
                "{section}.critic_batch = \"half_uniform\" needs batch_size ≥ 2 (one row of each kind), not {}",
                self.batch_size
            ).into());
        }
        if self.n_critics == 0 || self.n_critics > 64 {
            return Err(
                format!("{section}.n_critics = {} must lie in 1..=64 (TD3 uses 2)", self.n_critics).into()
            );
        }
        if self.max_grad_norm.is_some_and(|m| m.is_nan() || m <= 0.0) {
            return Err(format!("{section}.max_grad_norm must be > 0 (leave it out for no clipping)").into());
        }
        self.action_noise.validate(section)
    }
}

/// Copies every row of `from` into `to` from row `at` on (`o` observation and `d` action
/// values a row).
fn copy_rows(from: &Batch, to: &mut Batch, at: usize, o: usize, d: usize) {
    let n = from.batch_size();
    to.obs[at * o..(at + n) * o].copy_from_slice(&from.obs);
    to.next_obs[at * o..(at + n) * o].copy_from_slice(&from.next_obs);
    to.actions[at * d..(at + n) * d].copy_from_slice(&from.actions);
    to.rewards[at..at + n].copy_from_slice(&from.rewards);
    to.terminated[at..at + n].copy_from_slice(&from.terminated);
    to.weights[at..at + n].copy_from_slice(&from.weights);
    to.indices[at..at + n].copy_from_slice(&from.indices);
}

/// The small state saved besides networks and optimizers; floats as bits, so that they
/// survive JSON exactly.
#[derive(Serialize, Deserialize)]
struct SavedState {
    rng: Pcg64Mcg,
    updates: u64,
    last_actor_loss_bits: u64,
    noise_bits: Vec<u64>,
}

/// A TD3 (or, through [`super::ddpg::Ddpg`], DDPG) agent for `obs_dim` observations and a
/// continuous action box.
pub struct Td3 {
    name: &'static str,
    config: Td3Config,
    bounds: ActionBox,
    obs_dim: usize,
    actor: Mlp,
    actor_target: Mlp,
    actor_adam: Adam,
    actor_cache: Cache,
    actor_grads: Vec<f32>,
    critics: Vec<Critic>,
    batch: Batch,
    /// With `critic_batch = "half_uniform"`: the prioritized and the uniform rows, before
    /// they are copied into `batch` (empty batches otherwise).
    half_prioritized: Batch,
    half_uniform: Batch,
    /// Critic inputs [s | a] (a in [−1, 1]) and [s′ | ã], `batch × (obs_dim + act_dim)`.
    sa: Vec<f32>,
    next_sa: Vec<f32>,
    /// μ′(s′) then ã, `batch × act_dim`.
    next_act: Vec<f32>,
    /// min_j Q′_j(s′, ã).
    target_q: Vec<f32>,
    /// TD targets y and |Q_1 − y|.
    y: Vec<f32>,
    td: Vec<f32>,
    /// dJ/d[s | a] through critic 1, and its action columns dJ/dμ.
    grad_sa: Vec<f32>,
    grad_actor_out: Vec<f32>,
    /// The actor's pre-tanh outputs z of the batch (for `preactivation_l2`).
    actor_z: Vec<f32>,
    /// Acting: μ(s) of one observation, the noisy action, the OU state.
    act_out: Vec<f32>,
    act_noisy: Vec<f64>,
    noise_state: Vec<f64>,
    /// Critic updates so far (the policy delay counts them).
    updates: u64,
    last_actor_loss: f64,
    rng: Pcg64Mcg,
}

impl Td3 {
    /// Builds the agent for actions in the box `[action_low, action_high]` (finite bounds,
    /// the env's `action_space()`). `total_steps` is accepted for a uniform constructor and
    /// unused: TD3 has no schedules.
    pub fn new(
        config: Td3Config,
        obs_dim: usize,
        action_low: &[f64],
        action_high: &[f64],
        total_steps: u64,
        seed: u64,
    ) -> Result<Self, AgentError> {
        Self::build("td3", "td3", config, obs_dim, action_low, action_high, total_steps, seed)
    }

    /// [`Td3::new`] with the agent's name and config section (DDPG reuses it).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn build(
        name: &'static str,
        section: &str,
        config: Td3Config,
        obs_dim: usize,
        action_low: &[f64],
        action_high: &[f64],
        _total_steps: u64,
        seed: u64,
    ) -> Result<Self, AgentError> {
        config.validate_in(section)?;
        if obs_dim == 0 {
            return Err("the observation needs at least one value".into());
        }
        let bounds = ActionBox::new(action_low, action_high)?;
        let act_dim = bounds.dim();
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        // Pseudocode 2.5, lines 1–6: actor μ, critics Q_1, Q_2, targets as copies.
        let actor_spec = MlpSpec {
            input: obs_dim,
            hidden: config.hidden.clone(),
            output: act_dim,
            activation: Activation::Relu,
            output_activation: Activation::Tanh,
            layer_norm: config.layer_norm,
        };
        let critic_spec = MlpSpec {
            input: obs_dim + act_dim,
            hidden: config.hidden.clone(),
            output: 1,
            activation: Activation::Relu,
            output_activation: Activation::Identity,
            layer_norm: config.layer_norm,
        };
        actor_spec.validate().map_err(|e| format!("{section}.hidden: {e}"))?;
        critic_spec.validate().map_err(|e| format!("{section}.hidden: {e}"))?;
        let adam = AdamConfig { lr: config.learning_rate as f32, ..AdamConfig::default() };
        let actor_adam =
            AdamConfig { lr: config.actor_learning_rate.unwrap_or(config.learning_rate) as f32, ..adam };
        let b = config.batch_size;
        let actor = Mlp::new(actor_spec.clone(), &mut rng);
        let critics: Vec<Critic> =
            (0..config.n_critics).map(|_| Critic::new(&critic_spec, adam, b, &mut rng)).collect();
        let sa_dim = obs_dim + act_dim;
        let half = config.critic_batch == CriticBatch::HalfUniform;
        Ok(Self {
            name,
            actor_target: actor.clone(),
            actor_adam: Adam::new(actor.num_params(), actor_adam),
            actor_cache: Cache::new(&actor_spec, b),
            actor_grads: vec![0.0; actor.num_params()],
            actor,
            critics,
            batch: Batch::new(b, obs_dim, act_dim),
            half_prioritized: Batch::new(if half { b - b / 2 } else { 0 }, obs_dim, act_dim),
            half_uniform: Batch::new(if half { b / 2 } else { 0 }, obs_dim, act_dim),
            sa: vec![0.0; b * sa_dim],
            next_sa: vec![0.0; b * sa_dim],
            next_act: vec![0.0; b * act_dim],
            target_q: vec![0.0; b],
            y: vec![0.0; b],
            td: vec![0.0; b],
            grad_sa: vec![0.0; b * sa_dim],
            grad_actor_out: vec![0.0; b * act_dim],
            actor_z: vec![0.0; b * act_dim],
            act_out: vec![0.0; act_dim],
            act_noisy: vec![0.0; act_dim],
            noise_state: vec![0.0; act_dim],
            updates: 0,
            last_actor_loss: 0.0,
            rng,
            obs_dim,
            bounds,
            config,
        })
    }

    /// The hyperparameters.
    pub fn config(&self) -> &Td3Config {
        &self.config
    }

    /// The action box.
    pub fn bounds(&self) -> &ActionBox {
        &self.bounds
    }

    /// The actor μ (outputs in [−1, 1]).
    pub fn actor(&self) -> &Mlp {
        &self.actor
    }

    /// The actor μ, writable (tests and experiments; its optimizer state is kept).
    pub fn actor_mut(&mut self) -> &mut Mlp {
        &mut self.actor
    }

    /// The target actor μ′.
    pub fn target_actor(&self) -> &Mlp {
        &self.actor_target
    }

    /// The target actor μ′, writable (tests and experiments).
    pub fn target_actor_mut(&mut self) -> &mut Mlp {
        &mut self.actor_target
    }

    /// Critic `j` (input [s | a] with a in [−1, 1]).
    ///
    /// # Panics
    /// If `j >= n_critics`.
    pub fn critic(&self, j: usize) -> &Mlp {
        &self.critics[j].net
    }

    /// Critic `j`, writable (tests and experiments; its optimizer state is kept).
    pub fn critic_mut(&mut self, j: usize) -> &mut Mlp {
        &mut self.critics[j].net
    }

    /// Target critic `j`.
    pub fn target_critic(&self, j: usize) -> &Mlp {
        &self.critics[j].target
    }

    /// Target critic `j`, writable (tests and experiments).
    pub fn target_critic_mut(&mut self, j: usize) -> &mut Mlp {
        &mut self.critics[j].target
    }

    /// Critic updates done so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// The Ornstein-Uhlenbeck state x (one value per action coordinate; stays 0 with
    /// Gaussian noise). [`Agent::on_episode_start`] sets it to 0.
    pub fn noise_state(&self) -> &[f64] {
        &self.noise_state
    }

    /// The TD targets y (steps 2–3 of an update) of a batch built with
    /// `Batch::new(batch_size, obs_dim, act_dim)`, actions in env units. Draws the target
    /// smoothing noise from the agent's generator, as an update does.
    ///
    /// # Panics
    /// If the batch has another shape.
    pub fn td_targets(&mut self, batch: &Batch) -> &[f32] {
        assert!(
            batch.batch_size() == self.config.batch_size
                && batch.obs.len() == self.batch.obs.len()
                && batch.actions.len() == self.batch.actions.len(),
            "Td3::td_targets: build the batch with Batch::new(batch_size, obs_dim, act_dim)"
        );
        self.batch.clone_from(batch);
        self.compute_targets();
        &self.y
    }

    /// Steps 2–3: ã from the target actor with clipped noise, y from the smallest target
    /// critic. Reads `self.batch`, writes `self.y`.
    fn compute_targets(&mut self) {
        let (b, o, d) = (self.config.batch_size, self.obs_dim, self.bounds.dim());
        // 2. Target policy smoothing (pseudocode 2.5, line 19):
        //    ã = clip(μ′(s′) + clip(ε′, −c, c), −1, 1), ε′ ~ N(0, σ′²).
        self.actor_target.predict(&self.batch.next_obs, b, &mut self.next_act);
        let (sigma, c) = (self.config.target_policy_noise as f32, self.config.target_noise_clip as f32);
        if sigma > 0.0 {
            for a in self.next_act.iter_mut() {
                let e: f32 = self.rng.sample(StandardNormal);
                *a = (*a + (sigma * e).clamp(-c, c)).clamp(-1.0, 1.0);
            }
        }
        critic_input(&mut self.next_sa, &self.batch.next_obs, &self.next_act, o, d);
        // 3. Clipped double-Q target (line 23): y = r + γ (1 − d) min_j Q′_j(s′, ã), each
        //    Q′_j into its critic's `q`, side by side with `loop.threads`.
        let next_sa = &self.next_sa;
        for_each_mut(&mut self.critics, |_, critic| {
            critic.target.predict(next_sa, b, &mut critic.q);
        });
        self.target_q.copy_from_slice(&self.critics[0].q);
        for critic in &self.critics[1..] {
            for (m, &q) in self.target_q.iter_mut().zip(&critic.q) {
                *m = m.min(q);
            }
        }
        let gamma = self.config.gamma as f32;
        for i in 0..b {
            self.y[i] = self.batch.rewards[i] + gamma * (1.0 - self.batch.terminated[i]) * self.target_q[i];
        }
    }

    /// Exploring action of pseudocode 2.5, line 13, in env units.
    fn explore(&mut self, obs: &[f32], action: &mut [f64]) {
        self.actor.predict(obs, 1, &mut self.act_out);
        for (n, &u) in self.act_noisy.iter_mut().zip(&self.act_out) {
            *n = u as f64;
        }
        self.config.action_noise.add(&mut self.rng, &mut self.noise_state, &mut self.act_noisy);
        for (i, (a, &u)) in action.iter_mut().zip(&self.act_noisy).enumerate() {
            *a = self.bounds.unscale(i, u.clamp(-1.0, 1.0));
        }
    }

    /// One critic update and, every `policy_delay`-th time, one actor and target update.
    fn learn(&mut self, replay: &mut dyn ReplayBuffer, rng: &mut Pcg64Mcg) -> UpdateStats {
        let (b, o, d) = (self.config.batch_size, self.obs_dim, self.bounds.dim());
        // 1. Sample a minibatch (pseudocode 2.5, line 17); actions to [−1, 1] for the critics.
        match self.config.critic_batch {
            CriticBatch::Replay => replay.sample(rng, &mut self.batch),
            CriticBatch::HalfUniform => {
                replay.sample(rng, &mut self.half_prioritized);
                replay.sample_uniform(rng, &mut self.half_uniform);
                let p = self.half_prioritized.batch_size();
                copy_rows(&self.half_prioritized, &mut self.batch, 0, o, d);
                copy_rows(&self.half_uniform, &mut self.batch, p, o, d);
            }
        }
        for row in self.batch.actions.chunks_exact_mut(d) {
            for (k, a) in row.iter_mut().enumerate() {
                *a = self.bounds.scale(k, *a);
            }
        }
        critic_input(&mut self.sa, &self.batch.obs, &self.batch.actions, o, d);

        // 2–3. Smoothed target actions and clipped double-Q targets (lines 19–23).
        self.compute_targets();

        // 4. Critic update (lines 25–26): one Adam step on each
        //    L_j = (1/N) Σ w_i (Q_j(s_i, a_i) − y_i)².
        let weights = self.config.importance_weights.then_some(&self.batch.weights[..]);
        let (sa, y, loss_kind, wd) =
            (&self.sa, &self.y, self.config.critic_loss, self.config.critic_weight_decay as f32);
        // Each critic's loss and gradient norm, side by side with `loop.threads`; summed below
        // in the critics' order, as one thread would.
        for_each_mut(&mut self.critics, |_, critic| {
            let q = critic.net.forward(sa, b, &mut critic.cache);
            critic.q.copy_from_slice(q);
            let loss = match loss_kind {
                QLoss::Mse => mse(&critic.q, y, weights, &mut critic.grad_q),
                QLoss::Huber => huber(&critic.q, y, weights, &mut critic.grad_q),
            } as f64;
            critic.net.backward_write(&mut critic.cache, &critic.grad_q, &mut critic.grads, None);
            if wd > 0.0 {
                for (g, &p) in critic.grads.iter_mut().zip(critic.net.params()) {
                    *g += wd * p;
                }
            }
            let norm = clip_grad_norm(&mut critic.grads, f32::INFINITY) as f64;
            critic.last.loss = loss;
            critic.last.norm = norm;
        });
        let (mut loss, mut norm_sq) = (0.0f64, 0.0f64);
        for critic in &self.critics {
            let (l, n) = (critic.last.loss, critic.last.norm);
            loss += l;
            norm_sq += n * n;
        }
        // One gradient norm over all critics (SB3 steps them with one optimizer).
        let grad_norm = norm_sq.sqrt();
        let coef = match self.config.max_grad_norm {
            Some(max) => (max / (grad_norm + 1e-6)) as f32,
            None => 1.0,
        };
        for_each_mut(&mut self.critics, |_, critic| {
            if coef < 1.0 {
                critic.grads.iter_mut().for_each(|g| *g *= coef);
            }
            critic.adam.step(critic.net.params_mut(), &critic.grads);
        });
        // New priorities |Q_1(s, a) − y| (Hou et al.'s prioritized DDPG; a no-op for uniform),
        // raised to `priority_floor` (LAP); a comparison rather than `max`, so that a NaN
        // still reaches the buffer's divergence check, and floor 0 changes nothing.
        let floor = self.config.priority_floor as f32;
        for i in 0..b {
            let td = (self.critics[0].q[i] - self.y[i]).abs();
            self.td[i] = if td < floor { floor } else { td };
        }
        replay.update_priorities(&self.batch.indices, &self.td);
        let batch_mean = |q: &[f32]| q.iter().map(|&v| v as f64).sum::<f64>() / b as f64;
        let mean_q = batch_mean(&self.critics[0].q);
        let mean_q2 = self.critics.get(1).map(|c| batch_mean(&c.q));

        // 5. Delayed policy update (lines 28–30), SB3's counting: the d-th, 2d-th, … update.
        self.updates += 1;
        if self.updates.is_multiple_of(self.config.policy_delay) {
            // The critics are done with the batch and its priorities are handed back, so a
            // batch of the actor's own can take its place.
            if self.config.actor_batch == ActorBatch::Uniform {
                replay.sample_uniform(rng, &mut self.batch);
                write_observations(&mut self.sa, &self.batch.obs, o, d);
            }
            // μ(s) into the action columns of the critic input (the stored actions are no
            // longer needed), then J = −(1/N) Σ Q_1(s, μ(s)).
            let mu = self.actor.forward(&self.batch.obs, b, &mut self.actor_cache);
            write_actions(&mut self.sa, mu, o, d);
            let critic = &mut self.critics[0];
            let q = critic.net.forward(&self.sa, b, &mut critic.cache);
            self.last_actor_loss = -q.iter().map(|&v| v as f64).sum::<f64>() / b as f64;
            critic.grad_q.fill(-1.0 / b as f32);
            // ∇_a Q_1 through the critic's input; the critic's parameters are not trained here.
            critic.net.backward_input(&mut critic.cache, &critic.grad_q, &mut self.grad_sa);
            for i in 0..b {
                self.grad_actor_out[i * d..(i + 1) * d]
                    .copy_from_slice(&self.grad_sa[i * (o + d) + o..(i + 1) * (o + d)]);
            }
            // Action and pre-activation penalties: dL/da += 2λ_a·a/(N·d), dL/dz += 2λ_z·z/(N·d).
            let (la, lz) = (self.config.action_l2, self.config.preactivation_l2);
            let scale = 2.0 / (b * d) as f32;
            let mut penalty = 0.0f64;
            if la > 0.0 {
                for (g, &u) in self.grad_actor_out.iter_mut().zip(self.actor_cache.output()) {
                    *g += la as f32 * scale * u;
                    penalty += la * (u as f64).powi(2);
                }
            }
            self.actor_grads.fill(0.0);
            let inverting = self.config.inverting_gradients;
            if lz > 0.0 || inverting {
                // dL/dz from dL/da: tanh′(z) = 1 − a², or the inverted factor of the
                // bound the descent direction −dL/da points at.
                if lz > 0.0 {
                    self.actor.output_preactivation(&self.actor_cache, &mut self.actor_z);
                }
                let u = self.actor_cache.output();
                for (i, (g, &a)) in self.grad_actor_out.iter_mut().zip(u).enumerate() {
                    *g *= if !inverting {
                        1.0 - a * a
                    } else if *g < 0.0 {
                        0.5 * (1.0 - a)
                    } else {
                        0.5 * (1.0 + a)
                    };
                    if lz > 0.0 {
                        let z = self.actor_z[i];
                        *g += lz as f32 * scale * z;
                        penalty += lz * (z as f64).powi(2);
                    }
                }
                self.actor.backward_preactivation(
                    &mut self.actor_cache,
                    &self.grad_actor_out,
                    &mut self.actor_grads,
                );
            } else {
                self.actor.backward(&mut self.actor_cache, &self.grad_actor_out, &mut self.actor_grads, None);
            }
            self.last_actor_loss += penalty / (b * d) as f64;
            if let Some(max) = self.config.max_grad_norm {
                clip_grad_norm(&mut self.actor_grads, max as f32);
            }
            self.actor_adam.step(self.actor.params_mut(), &self.actor_grads);

            // 6. Soft target updates (lines 32–33): θ′ ← τθ + (1 − τ)θ′.
            let tau = self.config.tau as f32;
            polyak_update(self.actor_target.params_mut(), self.actor.params(), tau);
            for critic in self.critics.iter_mut() {
                polyak_update(critic.target.params_mut(), critic.net.params(), tau);
            }
        }
        UpdateStats { loss, actor_loss: self.last_actor_loss, mean_q, mean_q2, grad_norm }
    }

    fn save_state(&self, w: &mut dyn Write) -> std::io::Result<()> {
        let mut nets = vec![(&self.actor, Some(&self.actor_adam)), (&self.actor_target, None)];
        for c in &self.critics {
            nets.extend([(&c.net, Some(&c.adam)), (&c.target, None)]);
        }
        let state = SavedState {
            rng: self.rng.clone(),
            updates: self.updates,
            last_actor_loss_bits: self.last_actor_loss.to_bits(),
            noise_bits: self.noise_state.iter().map(|v| v.to_bits()).collect(),
        };
        persist::save(w, &nets, &state)
    }

    fn load_state(&mut self, r: &mut dyn Read) -> Result<(), AgentError> {
        let actor_spec = self.actor.spec().clone();
        let critic_spec = self.critics[0].net.spec().clone();
        let mut slots = vec![Slot::trained("actor", &actor_spec), Slot::target("target actor", &actor_spec)];
        for j in 1..=self.critics.len() {
            slots.push(Slot::trained(format!("critic {j}"), &critic_spec));
            slots.push(Slot::target(format!("target critic {j}"), &critic_spec));
        }
        let (nets, state): (_, SavedState) = persist::load(r, &slots).map_err(AgentError::Load)?;
        if state.noise_bits.len() != self.noise_state.len() {
            return Err(AgentError::Load(format!(
                "agent state: the saved noise has {} coordinates, the action has {}",
                state.noise_bits.len(),
                self.noise_state.len()
            )));
        }
        let mut nets = nets.into_iter();
        let mut next = || nets.next().expect("load reads one network per slot");
        (self.actor, self.actor_adam) = next().trained();
        self.actor_target = next().net;
        for c in self.critics.iter_mut() {
            (c.net, c.adam) = next().trained();
            c.target = next().net;
        }
        self.rng = state.rng;
        self.updates = state.updates;
        self.last_actor_loss = f64::from_bits(state.last_actor_loss_bits);
        for (x, bits) in self.noise_state.iter_mut().zip(state.noise_bits) {
            *x = f64::from_bits(bits);
        }
        Ok(())
    }

    /// The deterministic policy μ as a snapshot, named `label` in tables.
    pub(crate) fn snapshot(&self, label: &str) -> DeterministicPolicy {
        DeterministicPolicy::new(label, self.actor.clone(), self.bounds.clone())
    }
}

impl Agent for Td3 {
    fn name(&self) -> &'static str {
        self.name
    }
    fn diagnostics(&self, _step: u64) -> Vec<(&'static str, f64)> {
        vec![("train/learning_rate", self.config.learning_rate)]
    }
    /// Restarts the Ornstein-Uhlenbeck process at 0 (SB3's `reset` of its action noise at
    /// every episode start); Gaussian noise has no state.
    fn on_episode_start(&mut self) {
        self.noise_state.fill(0.0);
    }
    fn policy(&self) -> Box<dyn Policy> {
        Box::new(self.snapshot(&self.name.to_uppercase()))
    }
    fn save(&self, w: &mut dyn Write) -> std::io::Result<()> {
        self.save_state(w)
    }
    fn load(&mut self, r: &mut dyn Read) -> Result<(), AgentError> {
        self.load_state(r)
    }
}

impl OffPolicyAgent for Td3 {
    fn act_explore(&mut self, obs: &[f32], _step: u64, action: &mut [f64]) {
        self.explore(obs, action);
    }
    /// r⁺/(1 − γ): every critic estimates a plain discounted return.
    fn q_bound(&self, reward_bound: f64) -> Option<f64> {
        super::discounted_return_bound(reward_bound, self.config.gamma)
    }
    fn update(&mut self, replay: &mut dyn ReplayBuffer, rng: &mut Pcg64Mcg) -> UpdateStats {
        self.learn(replay, rng)
    }
}
