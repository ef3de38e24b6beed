//! REINFORCE (Williams, 1992), the Monte-Carlo policy gradient of the slides: the gradient
//! estimate of their "generalized policy gradients",
//! ```text
//! g = E[ Σ_t Ψ_t ∇_θ log π_θ(a_t | s_t) ]
//! ```
//! from whole episodes, with Ψ one of the slides' first three choices:
//! - Ψ_t = Σ_{t'} γ^{t'} r_{t'}, the episode's total (discounted) reward (`reward_to_go = false`);
//! - Ψ_t = Σ_{t' ≥ t} γ^{t'−t} r_{t'}, the reward following a_t (`reward_to_go = true`, the
//!   default);
//! - Ψ_t = Σ_{t' ≥ t} γ^{t'−t} r_{t'} − b(s_t) with a learned state value b = V_w
//!   (`baseline = "value"`), fitted by least squares to the same returns.
//!
//! One update, as this file and [`crate::train::on_policy::train`] run it:
//! ```text
//! 1. run π_θ for `episodes_per_update` whole episodes           (the rollout)
//! 2. G_t = r_t + γ G_{t+1} back from each episode's end; Ψ_t as above
//!    (optionally Ψ ← (Ψ − mean Ψ) / std Ψ over the batch: `normalize_returns`)
//! 3. θ ← θ + Adam(mean_t Ψ_t ∇_θ log π_θ(a_t|s_t) + c_H ∇_θ mean_t H[π_θ(·|s_t)])
//! 4. w ← w − Adam(∇_w mean_t (V_w(s_t) − G_t)²)                 (with a baseline)
//! ```
//! The gradient is averaged over the batch's steps (Spinning Up's VPG), not summed per episode:
//! the same direction, with a step size that does not grow with the episode length. An episode
//! cut by a time limit is bootstrapped with γ V_w of its final observation when there is a
//! baseline; without one it ends there, as a plain Monte-Carlo return does.
//!
//! The actor is [`super::policy_value`]'s: categorical for `Discrete` envs, a diagonal Gaussian
//! with a state-independent log σ for action boxes.

use super::config_checks::{actor_critic_loss, network_and_discount};
use super::persist::{self, Slot};
use super::policy_value::{
    on_policy_nets_methods, HeadState, NetsSpec, OnPolicyPolicy, PolicyGradient, PolicyValue,
};
use super::{Agent, AgentError, OnPolicyAgent, RolloutSpec, RolloutUpdate, UpdateStats};
use crate::env::Space;
use crate::nn::{mse, Activation, Adam, AdamConfig, Cache, Mlp};
use crate::policy::Policy;
use crate::replay::RolloutBuffer;
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};

/// What REINFORCE subtracts from the returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Baseline {
    /// Nothing: Ψ is the return itself.
    #[default]
    None,
    /// A learned state value V_w(s).
    Value,
}

/// REINFORCE hyperparameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReinforceConfig {
    /// Hidden layer widths of the policy (and of the value baseline) (default [64, 64]).
    pub hidden: Vec<usize>,
    /// Hidden activation (default tanh).
    pub activation: Activation,
    /// The policy's Adam learning rate (default 1e-3).
    pub learning_rate: f64,
    /// The value baseline's Adam learning rate (default 1e-3).
    pub value_learning_rate: f64,
    /// Gradient steps of the value baseline per update, each on the whole batch (default 5).
    pub value_gradient_steps: usize,
    /// Whole episodes per update (default 8).
    pub episodes_per_update: usize,
    /// Discount γ (default 0.99).
    pub gamma: f64,
    /// The baseline subtracted from the returns (default none).
    pub baseline: Baseline,
    /// Ψ_t is the return from step t on (default true), else the episode's whole return.
    pub reward_to_go: bool,
    /// Standardize Ψ over each batch (default false).
    pub normalize_returns: bool,
    /// Entropy coefficient c_H (default 0).
    pub ent_coef: f64,
    /// Initial log σ of every action coordinate, in [−1, 1] action units (default 0).
    pub log_std_init: f64,
    /// Orthogonal initialization as SB3's actor-critic policies (default true).
    pub ortho_init: bool,
}

impl Default for ReinforceConfig {
    fn default() -> Self {
        Self {
            hidden: vec![64, 64],
            activation: Activation::Tanh,
            learning_rate: 1e-3,
            value_learning_rate: 1e-3,
            value_gradient_steps: 5,
            episodes_per_update: 8,
            gamma: 0.99,
            baseline: Baseline::None,
            reward_to_go: true,
            normalize_returns: false,
            ent_coef: 0.0,
            log_std_init: 0.0,
            ortho_init: true,
        }
    }
}

impl ReinforceConfig {
    /// Checks the hyperparameters.
    pub fn validate(&self) -> Result<(), AgentError> {
        network_and_discount("reinforce", &self.hidden, self.learning_rate, 1, self.gamma)?;
        // No gradient clipping: the value 1 only passes the shared check.
        actor_critic_loss("reinforce", self.ent_coef, 0.0, 1.0, self.log_std_init)?;
        if !(self.value_learning_rate > 0.0 && self.value_learning_rate.is_finite()) {
            return Err(
                format!("reinforce.value_learning_rate = {} must be > 0", self.value_learning_rate).into()
            );
        }
        if self.episodes_per_update == 0 || self.episodes_per_update > 100_000 {
            return Err(format!(
                "reinforce.episodes_per_update = {} must lie in 1 ..= 100000",
                self.episodes_per_update
            )
            .into());
        }
        if self.baseline == Baseline::Value && self.value_gradient_steps == 0 {
            return Err("reinforce.value_gradient_steps must be at least 1 with baseline = \"value\"".into());
        }
        Ok(())
    }
}

/// What one [`Reinforce::update`] reports.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ReinforceStats {
    /// −mean(Ψ log π) of the batch.
    pub policy_loss: f64,
    /// The baseline's mean squared error before its steps (0 without one).
    pub value_loss: f64,
    /// Mean entropy of the policy on the batch.
    pub entropy: f64,
    /// Norm of the policy gradient.
    pub grad_norm: f64,
    /// Mean of Ψ before normalization.
    pub mean_psi: f64,
    /// Steps in the batch.
    pub steps: usize,
}

impl From<ReinforceStats> for UpdateStats {
    fn from(s: ReinforceStats) -> Self {
        UpdateStats {
            loss: s.value_loss,
            actor_loss: s.policy_loss,
            mean_q: s.mean_psi,
            mean_q2: None,
            grad_norm: s.grad_norm,
        }
    }
}

/// A REINFORCE agent for `obs_dim` observations and a continuous action box or discrete
/// actions.
pub struct Reinforce {
    config: ReinforceConfig,
    nets: PolicyValue,
    actor_adam: Adam,
    log_std_adam: Adam,
    critic_adam: Option<Adam>,
    rollout: RolloutBuffer,
    rng: Pcg64Mcg,
    // Buffers of the update, grown with the largest batch seen.
    policy_gradient: PolicyGradient,
    critic_cache: Option<Cache>,
    psi: Vec<f32>,
    grad_values: Vec<f32>,
    critic_grads: Vec<f32>,
    rows: usize,
}

impl Reinforce {
    /// Builds the agent for an env's action space.
    pub fn new(
        config: ReinforceConfig,
        obs_dim: usize,
        space: &Space,
        seed: u64,
    ) -> Result<Self, AgentError> {
        config.validate()?;
        if obs_dim == 0 {
            return Err("REINFORCE needs at least one observation value".into());
        }
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let with_baseline = config.baseline == Baseline::Value;
        let spec = NetsSpec {
            hidden: &config.hidden,
            activation: config.activation,
            ortho_init: config.ortho_init,
            log_std_init: config.log_std_init,
            state_dependent_noise: false,
            normalize_observations: false,
            critic: with_baseline,
            reward_scaling: None,
        };
        let nets = PolicyValue::new(&spec, obs_dim, space, 1, &mut rng)?;
        let adam = |n, lr: f64| Adam::new(n, AdamConfig { lr: lr as f32, ..AdamConfig::default() });
        let d_std = nets.head.log_std().len();
        let rows = 1;
        Ok(Self {
            actor_adam: adam(nets.actor.num_params(), config.learning_rate),
            log_std_adam: adam(d_std, config.learning_rate),
            critic_adam: nets.critic.as_ref().map(|c| adam(c.num_params(), config.value_learning_rate)),
            rollout: RolloutBuffer::growable(1024, 1, obs_dim, nets.head.action_dim()),
            policy_gradient: PolicyGradient::new(&nets, rows),
            critic_cache: nets.critic.as_ref().map(|c| Cache::new(c.spec(), rows)),
            psi: Vec::new(),
            grad_values: Vec::new(),
            critic_grads: vec![0.0; nets.critic.as_ref().map_or(0, Mlp::num_params)],
            nets,
            config,
            rng,
            rows,
        })
    }

    /// The hyperparameters.
    pub fn config(&self) -> &ReinforceConfig {
        &self.config
    }

    /// The policy network (the Gaussian's mean, or the logits).
    pub fn actor(&self) -> &Mlp {
        &self.nets.actor
    }

    /// The value baseline, when the config has one.
    pub fn baseline(&self) -> Option<&Mlp> {
        self.nets.critic.as_ref()
    }

    /// The rollout being collected.
    pub fn rollout(&self) -> &RolloutBuffer {
        &self.rollout
    }

    /// Sizes the update's buffers for a batch of `m` steps (they only grow).
    fn reserve(&mut self, m: usize) {
        if m <= self.rows {
            return;
        }
        let rows = m.next_power_of_two();
        self.policy_gradient = PolicyGradient::new(&self.nets, rows);
        self.critic_cache = self.nets.critic.as_ref().map(|c| Cache::new(c.spec(), rows));
        for v in [&mut self.psi, &mut self.grad_values] {
            v.resize(rows, 0.0);
        }
        self.rows = rows;
    }

    /// Ψ of every step of the batch into `self.psi[..m]`, from the rollout's returns G_t
    /// (computed by the loop with γ, λ = 1 and V as the values).
    fn fill_psi(&mut self, m: usize) {
        let returns = self.rollout.returns();
        let values = self.rollout.values();
        let dones = self.rollout.dones();
        let psi = &mut self.psi[..m];
        if self.config.reward_to_go {
            match self.config.baseline {
                // G_t − V(s_t): the returns are R̂ = Â + V with Â the λ = 1 advantage.
                Baseline::Value => psi.copy_from_slice(self.rollout.advantages()),
                Baseline::None => psi.copy_from_slice(returns),
            }
        } else {
            // The whole return G_0 of each step's episode, minus the baseline at that step.
            let mut start = 0;
            for t in 0..m {
                if t == m - 1 || dones[t] == 1.0 {
                    for (k, p) in psi[start..=t].iter_mut().enumerate() {
                        *p = returns[start] - values[start + k];
                    }
                    start = t + 1;
                }
            }
        }
    }

    /// One policy step (and the baseline's steps) on the batch of whole episodes collected,
    /// then empties it.
    ///
    /// # Panics
    /// If the rollout is empty.
    pub fn update(&mut self) -> ReinforceStats {
        let m = self.rollout.len();
        assert!(m > 0, "Reinforce::update: collect episodes first");
        self.reserve(m);
        self.fill_psi(m);
        let c = &self.config;
        let mut stats = ReinforceStats { steps: m, ..ReinforceStats::default() };
        let psi = &mut self.psi[..m];
        stats.mean_psi = psi.iter().map(|&v| v as f64).sum::<f64>() / m as f64;
        if c.normalize_returns && m > 1 {
            let mean = stats.mean_psi;
            let var = psi.iter().map(|&a| (a as f64 - mean).powi(2)).sum::<f64>() / (m - 1) as f64;
            let (mean, std) = (mean as f32, var.sqrt() as f32);
            psi.iter_mut().for_each(|a| *a = (*a - mean) / (std + 1e-8));
        }
        let nets = &mut self.nets;
        let ad = nets.head.action_dim();
        let (obs, actions) = (self.rollout.obs(), &self.rollout.actions()[..m * ad]);

        // 3. The policy: L = −mean(Ψ log π) − c_H mean H.
        let pg = &mut self.policy_gradient;
        (stats.policy_loss, stats.entropy) = pg.backward(nets, obs, actions, psi, c.ent_coef as f32);
        let sq: f64 = pg.actor_grads.iter().chain(&pg.log_std_grads).map(|&g| (g as f64).powi(2)).sum();
        stats.grad_norm = sq.sqrt();
        self.actor_adam.step(nets.actor.params_mut(), &pg.actor_grads);
        self.log_std_adam.step(nets.head.log_std_mut(), &pg.log_std_grads);

        // 4. The baseline: least squares to the returns G_t.
        if let (Some(critic), Some(cache), Some(adam)) =
            (nets.critic.as_mut(), self.critic_cache.as_mut(), self.critic_adam.as_mut())
        {
            for step in 0..c.value_gradient_steps {
                let values = critic.forward(obs, m, cache);
                let grad_values = &mut self.grad_values[..m];
                let loss = mse(values, self.rollout.returns(), None, grad_values);
                if step == 0 {
                    stats.value_loss = loss as f64;
                }
                critic.backward_write(cache, grad_values, &mut self.critic_grads, None);
                adam.step(critic.params_mut(), &self.critic_grads);
            }
        }
        self.rollout.clear();
        stats
    }

    /// The deterministic policy (the Gaussian's mean clipped and scaled, or the most probable
    /// action), as a snapshot.
    pub fn snapshot(&self) -> OnPolicyPolicy {
        self.nets.snapshot("REINFORCE")
    }
}

/// What a REINFORCE checkpoint holds besides the networks.
#[derive(Serialize, Deserialize)]
struct ReinforceExtra {
    head: HeadState,
    log_std_adam_step: u64,
    log_std_adam_m: Vec<u32>,
    log_std_adam_v: Vec<u32>,
    rng: Pcg64Mcg,
}

impl Agent for Reinforce {
    fn name(&self) -> &'static str {
        "reinforce"
    }
    fn policy(&self) -> Box<dyn Policy> {
        Box::new(self.snapshot())
    }
    fn save(&self, w: &mut dyn Write) -> std::io::Result<()> {
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
        let extra = ReinforceExtra {
            head: self.nets.head_state(),
            log_std_adam_step: self.log_std_adam.step_count(),
            log_std_adam_m: bits(self.log_std_adam.first_moment()),
            log_std_adam_v: bits(self.log_std_adam.second_moment()),
            rng: self.rng.clone(),
        };
        let mut nets = vec![(&self.nets.actor, Some(&self.actor_adam))];
        if let (Some(c), Some(a)) = (&self.nets.critic, &self.critic_adam) {
            nets.push((c, Some(a)));
        }
        persist::save(w, &nets, &extra)
    }
    fn load(&mut self, r: &mut dyn Read) -> Result<(), AgentError> {
        let actor_spec = self.nets.actor.spec().clone();
        let critic_spec = self.nets.critic.as_ref().map(|c| c.spec().clone());
        let mut slots = vec![Slot::trained("policy", &actor_spec)];
        if let Some(spec) = &critic_spec {
            slots.push(Slot::trained("value baseline", spec));
        }
        let (loaded, extra): (_, ReinforceExtra) = persist::load(r, &slots).map_err(AgentError::Load)?;
        let d = self.nets.head.log_std().len();
        if extra.log_std_adam_m.len() != d || extra.log_std_adam_v.len() != d {
            return Err(AgentError::Load(format!(
                "the saved log σ optimizer has {} values, the agent {d}",
                extra.log_std_adam_m.len()
            )));
        }
        self.nets.restore_head_state(&extra.head)?;
        let mut loaded = loaded.into_iter();
        (self.nets.actor, self.actor_adam) = loaded.next().expect("one network per slot").trained();
        if let Some(l) = loaded.next() {
            let (critic, adam) = l.trained();
            self.nets.critic = Some(critic);
            self.critic_adam = Some(adam);
        }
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

impl OnPolicyAgent for Reinforce {
    on_policy_nets_methods!();
    fn rollout_spec(&self) -> RolloutSpec {
        let c = &self.config;
        // λ = 1: the advantages are the Monte-Carlo returns minus V (minus 0 without a
        // baseline), bootstrapped only where a time limit cut an episode.
        RolloutSpec {
            n_envs: 1,
            n_steps: 1024,
            episodes: Some(c.episodes_per_update),
            rollouts_per_row: 1,
            gamma: c.gamma,
            gae_lambda: 1.0,
        }
    }
    fn train_on_rollout(&mut self) -> RolloutUpdate {
        let stats = self.update();
        RolloutUpdate { stats: UpdateStats::from(stats), gradient_steps: 1 }
    }
}
