//! Advantage actor-critic, synchronous (A2C; Mnih et al., 2016, "Asynchronous Methods for
//! Deep Reinforcement Learning", as the slides' "Advantage Actor Critic"): N actors run the
//! current policy for n steps each, and one gradient step on the whole batch updates the actor
//! with the advantage and the critic with the n-step return. Hyperparameters and defaults are
//! Stable-Baselines3's `A2C` with `MlpPolicy`: separate actor and critic networks ([64, 64],
//! tanh, orthogonal initialization), RMSprop (α = 0.99, ε = 1e-5, PyTorch's form) over all
//! parameters, one gradient-norm clip over all of them.
//!
//! In the slides' notation (Algorithm 3 with the advantage instead of Q_w, n steps and many
//! envs), one iteration, as this file and [`crate::train::on_policy::train`] run it:
//! ```text
//! 1. every actor i = 1 … N runs π_θ for n steps              (the rollout)
//! 2. Â_t = GAE(γ, λ) of δ_t = r_t + γ V_w(s_{t+1}) − V_w(s_t)  (λ = 1: the n-step return
//!    R_t = r_t + γ r_{t+1} + … + γⁿ V_w(s_{t+n}), and Â_t = R_t − V_w(s_t))
//! 3. L(θ, w) = −mean(Â_t log π_θ(a_t|s_t)) − c_H mean H[π_θ(·|s_t)] + c_V mean (V_w(s_t) − R_t)²
//! 4. (θ, w) ← (θ, w) − RMSprop(clip(∇L, max_grad_norm))        (one step per rollout)
//! ```
//! A truncated episode is bootstrapped with γ V_w of its final observation; a terminated one
//! is not (the loop's rule). The learning rate may decay linearly to 0 over the run (the
//! zoo's `lin_7e-4`): `lr · (1 − steps / total_steps)`, with the steps after this rollout.
//!
//! With `use_sde`, a continuous policy explores by gSDE (SB3's `use_sde=True`,
//! `sde_sample_freq = -1`): `a = μ(s) + z(s) · E` with the actor's last hidden features z(s)
//! and one exploration matrix E per env copy, drawn anew for every rollout, and step 3 learns
//! from the state-dependent Gaussian it implies ([`crate::nn::sde_variance`]).

use super::config_checks::{actor_critic_loss, network_and_discount, rollout_shape};
use super::persist::{self, Slot};
use super::policy_value::{
    on_policy_nets_methods, HeadState, NetsSpec, OnPolicyPolicy, PolicyGradient, PolicyValue,
};
use super::{Agent, AgentError, OnPolicyAgent, RolloutSpec, RolloutUpdate, UpdateStats};
use crate::env::{RunningMeanStd, Space};
use crate::nn::{clip_grad_norm_many, mse, Activation, Cache, Mlp, Rmsprop, RmspropConfig};
use crate::policy::Policy;
use crate::replay::RolloutBuffer;
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};

/// How the learning rate moves over a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LearningRateSchedule {
    /// The same rate throughout (SB3's default).
    #[default]
    Constant,
    /// `lr · (1 − steps / total_steps)`: from `lr` down to 0 at the end of the run (the zoo's
    /// `lin_…` rates).
    Linear,
}

/// A2C hyperparameters and rollout settings; defaults are Stable-Baselines3's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct A2cConfig {
    /// Hidden layer widths of the actor and (separately) of the critic (default [64, 64]).
    pub hidden: Vec<usize>,
    /// Hidden activation (default tanh).
    pub activation: Activation,
    /// RMSprop learning rate (default 7e-4).
    pub learning_rate: f64,
    /// How the learning rate moves over the run (default constant).
    pub learning_rate_schedule: LearningRateSchedule,
    /// Env copies stepped together, N (default 1).
    pub n_envs: usize,
    /// Steps per env copy per rollout, n (default 5).
    pub n_steps: usize,
    /// Discount γ (default 0.99).
    pub gamma: f64,
    /// GAE λ (default 1: plain n-step returns).
    pub gae_lambda: f64,
    /// Entropy coefficient c_H (default 0).
    pub ent_coef: f64,
    /// Value-loss coefficient c_V (default 0.5).
    pub vf_coef: f64,
    /// Gradient-norm clip over all parameters (default 0.5).
    pub max_grad_norm: f64,
    /// RMSprop's decay α (default 0.99).
    pub rms_prop_alpha: f64,
    /// RMSprop's ε (default 1e-5).
    pub rms_prop_eps: f64,
    /// Normalize the rollout's advantages to mean 0, std 1 (default false).
    pub normalize_advantage: bool,
    /// Normalize observations by running statistics (SB3's `VecNormalize`; default false).
    pub normalize_observations: bool,
    /// Scale rewards by a running estimate of the discounted return's spread (SB3's
    /// `VecNormalize(norm_reward=True)`, with this config's γ; default false).
    pub normalize_rewards: bool,
    /// Initial log σ of every action coordinate, in [−1, 1] action units (default 0).
    pub log_std_init: f64,
    /// Orthogonal initialization, as SB3's `ortho_init` (default true).
    pub ortho_init: bool,
    /// Generalized state-dependent exploration (gSDE; SB3's `use_sde`, redrawn once per
    /// rollout), for an action box: the noise is `z(s) · E`, the actor's last hidden features
    /// times a matrix per env copy drawn from `N(0, σ²)` at the start of every rollout, and
    /// `log_std_init` starts every entry of the learned `features × action_dim` log σ matrix
    /// (default false: a state-independent Gaussian).
    #[serde(skip_serializing_if = "is_false")]
    pub use_sde: bool,
}

/// Leaves a setting at its default out of a written config (runs from before it stay as they
/// were written).
fn is_false(v: &bool) -> bool {
    !*v
}

impl Default for A2cConfig {
    fn default() -> Self {
        Self {
            hidden: vec![64, 64],
            activation: Activation::Tanh,
            learning_rate: 7e-4,
            learning_rate_schedule: LearningRateSchedule::Constant,
            n_envs: 1,
            n_steps: 5,
            gamma: 0.99,
            gae_lambda: 1.0,
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            rms_prop_alpha: 0.99,
            rms_prop_eps: 1e-5,
            normalize_advantage: false,
            normalize_observations: false,
            normalize_rewards: false,
            log_std_init: 0.0,
            ortho_init: true,
            use_sde: false,
        }
    }
}

impl A2cConfig {
    /// Checks the hyperparameters.
    pub fn validate(&self) -> Result<(), AgentError> {
        let batch = self.n_envs.saturating_mul(self.n_steps).max(1);
        network_and_discount("a2c", &self.hidden, self.learning_rate, batch, self.gamma)?;
        rollout_shape("a2c", self.n_envs, self.n_steps, self.gae_lambda)?;
        actor_critic_loss("a2c", self.ent_coef, self.vf_coef, self.max_grad_norm, self.log_std_init)?;
        if !(self.rms_prop_alpha > 0.0 && self.rms_prop_alpha < 1.0) {
            return Err(format!("a2c.rms_prop_alpha = {} must lie in (0, 1)", self.rms_prop_alpha).into());
        }
        if !(self.rms_prop_eps > 0.0 && self.rms_prop_eps.is_finite()) {
            return Err(format!("a2c.rms_prop_eps = {} must be > 0", self.rms_prop_eps).into());
        }
        if self.normalize_advantage && self.n_envs * self.n_steps < 2 {
            return Err("a2c: advantage normalization needs n_steps × n_envs ≥ 2".into());
        }
        Ok(())
    }
}

/// What one [`A2c::update`] reports.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct A2cStats {
    /// Policy loss −mean(Â log π).
    pub policy_loss: f64,
    /// Value loss (mean squared error, before `vf_coef`).
    pub value_loss: f64,
    /// Mean entropy of the policy on the rollout (before the step).
    pub entropy: f64,
    /// Gradient norm before clipping.
    pub grad_norm: f64,
    /// Mean value estimate of the rollout.
    pub mean_value: f64,
    /// 1 − Var(R − V) / Var(R) over the rollout, with V from collection time.
    pub explained_variance: f64,
    /// The learning rate of the step.
    pub learning_rate: f64,
}

impl From<A2cStats> for UpdateStats {
    fn from(s: A2cStats) -> Self {
        UpdateStats {
            loss: s.value_loss,
            actor_loss: s.policy_loss,
            mean_q: s.mean_value,
            mean_q2: None,
            grad_norm: s.grad_norm,
        }
    }
}

/// An A2C agent for `obs_dim` observations and a continuous action box or discrete actions.
pub struct A2c {
    config: A2cConfig,
    nets: PolicyValue,
    actor_opt: Rmsprop,
    critic_opt: Rmsprop,
    log_std_opt: Rmsprop,
    rollout: RolloutBuffer,
    rng: Pcg64Mcg,
    total_steps: u64,
    /// Env steps of every rollout learned from so far (SB3's `num_timesteps` at the update).
    steps_seen: u64,
    // Preallocated buffers of the update.
    policy_gradient: PolicyGradient,
    critic_cache: Cache,
    advantages: Vec<f32>,
    grad_values: Vec<f32>,
    critic_grads: Vec<f32>,
}

impl A2c {
    /// Builds the agent for an env's action space (a Gaussian policy for a box, a categorical
    /// one for discrete actions), for a run of `total_steps` env steps (what a linear
    /// learning-rate schedule decays over).
    pub fn new(
        config: A2cConfig,
        obs_dim: usize,
        space: &Space,
        total_steps: u64,
        seed: u64,
    ) -> Result<Self, AgentError> {
        config.validate()?;
        if obs_dim == 0 {
            return Err("A2C needs at least one observation value".into());
        }
        if config.use_sde && !matches!(space, Space::Box { .. }) {
            return Err(format!(
                "a2c.use_sde = true explores by perturbing a Gaussian policy, which needs an action box; \
                 the env has {} actions: set a2c.use_sde = false (discrete actions sample the categorical policy)",
                space.describe()
            )
            .into());
        }
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let spec = NetsSpec {
            hidden: &config.hidden,
            activation: config.activation,
            ortho_init: config.ortho_init,
            log_std_init: config.log_std_init,
            state_dependent_noise: config.use_sde,
            normalize_observations: config.normalize_observations,
            critic: true,
            reward_scaling: config.normalize_rewards.then_some((config.n_envs, config.gamma)),
        };
        let nets = PolicyValue::new(&spec, obs_dim, space, config.n_envs, &mut rng)?;
        let critic = nets.critic.as_ref().expect("A2C builds a critic");
        let rmsprop = |n| {
            Rmsprop::new(
                n,
                RmspropConfig {
                    lr: config.learning_rate as f32,
                    alpha: config.rms_prop_alpha as f32,
                    eps: config.rms_prop_eps as f32,
                },
            )
        };
        let (ad, d_std) = (nets.head.action_dim(), nets.head.log_std().len());
        let rows = config.n_steps * config.n_envs;
        Ok(Self {
            actor_opt: rmsprop(nets.actor.num_params()),
            critic_opt: rmsprop(critic.num_params()),
            log_std_opt: rmsprop(d_std),
            rollout: RolloutBuffer::new(config.n_steps, config.n_envs, obs_dim, ad),
            policy_gradient: PolicyGradient::new(&nets, rows),
            critic_cache: Cache::new(critic.spec(), rows),
            advantages: vec![0.0; rows],
            grad_values: vec![0.0; rows],
            critic_grads: vec![0.0; critic.num_params()],
            nets,
            config,
            rng,
            total_steps,
            steps_seen: 0,
        })
    }

    /// The hyperparameters.
    pub fn config(&self) -> &A2cConfig {
        &self.config
    }

    /// The actor network (the Gaussian's mean in [−1, 1] units, or the logits).
    pub fn actor(&self) -> &Mlp {
        &self.nets.actor
    }

    /// The critic network V(o).
    pub fn critic(&self) -> &Mlp {
        self.nets.critic.as_ref().expect("A2C builds a critic")
    }

    /// log σ: one per action coordinate, gSDE's `features × action_dim` matrix (row-major),
    /// or empty for discrete actions.
    pub fn log_std(&self) -> &[f32] {
        self.nets.head.log_std()
    }

    /// gSDE's exploration matrices, one `features × action_dim` matrix per env copy (zeros
    /// before the first action); `None` without `use_sde`.
    pub fn exploration_matrices(&self) -> Option<&[f32]> {
        self.nets.exploration_matrices()
    }

    /// The observation statistics, when observations are normalized.
    pub fn obs_rms(&self) -> Option<&RunningMeanStd> {
        self.nets.obs_rms.as_ref()
    }

    /// The rollout being collected.
    pub fn rollout(&self) -> &RolloutBuffer {
        &self.rollout
    }

    /// The learning rate of the next update.
    fn next_learning_rate(&self) -> f64 {
        let lr = self.config.learning_rate;
        match self.config.learning_rate_schedule {
            LearningRateSchedule::Constant => lr,
            LearningRateSchedule::Linear => {
                let done = self.steps_seen + self.rollout.len() as u64 * self.config.n_envs as u64;
                lr * (1.0 - done as f64 / self.total_steps.max(1) as f64).max(0.0)
            }
        }
    }

    /// One gradient step on the full rollout (advantages computed), then empties it.
    /// Allocates nothing.
    ///
    /// # Panics
    /// If the rollout is not full.
    pub fn update(&mut self) -> A2cStats {
        assert!(self.rollout.is_full(), "A2c::update: collect a full rollout first");
        let lr = self.next_learning_rate();
        for opt in [&mut self.actor_opt, &mut self.critic_opt, &mut self.log_std_opt] {
            opt.set_lr(lr as f32);
        }
        let c = &self.config;
        let nets = &mut self.nets;
        let ad = nets.head.action_dim();
        let m = c.n_steps * c.n_envs;
        let mut stats = A2cStats {
            explained_variance: self.rollout.explained_variance(),
            learning_rate: lr,
            ..A2cStats::default()
        };
        let (obs, actions) = (self.rollout.obs(), &self.rollout.actions()[..m * ad]);
        let adv = &mut self.advantages[..m];
        adv.copy_from_slice(self.rollout.advantages());
        if c.normalize_advantage {
            let mean = adv.iter().map(|&a| a as f64).sum::<f64>() / m as f64;
            let var = adv.iter().map(|&a| (a as f64 - mean).powi(2)).sum::<f64>() / (m - 1) as f64;
            let (mean, std) = (mean as f32, var.sqrt() as f32);
            adv.iter_mut().for_each(|a| *a = (*a - mean) / (std + 1e-8));
        }

        // 3a. Policy loss −mean(Â log π_θ(a|s)) and the entropy bonus −c_H mean H.
        let (policy_loss, entropy) =
            self.policy_gradient.backward(nets, obs, actions, adv, c.ent_coef as f32);
        stats.policy_loss = policy_loss;
        stats.entropy = entropy;

        // 3b. Value loss c_V mean (V_w(s) − R)².
        let critic = nets.critic.as_mut().expect("A2C builds a critic");
        let values = critic.forward(obs, m, &mut self.critic_cache);
        stats.mean_value = values.iter().map(|&v| v as f64).sum::<f64>() / m as f64;
        let grad_values = &mut self.grad_values[..m];
        stats.value_loss = mse(values, self.rollout.returns(), None, grad_values) as f64;
        grad_values.iter_mut().for_each(|g| *g *= c.vf_coef as f32);
        critic.backward_write(&mut self.critic_cache, grad_values, &mut self.critic_grads, None);

        // 4. One RMSprop step over all parameters after one norm clip over all of them.
        let norm = clip_grad_norm_many(
            &mut [
                &mut self.policy_gradient.actor_grads,
                &mut self.critic_grads,
                &mut self.policy_gradient.log_std_grads,
            ],
            c.max_grad_norm as f32,
        );
        stats.grad_norm = norm as f64;
        self.actor_opt.step(nets.actor.params_mut(), &self.policy_gradient.actor_grads);
        self.critic_opt.step(critic.params_mut(), &self.critic_grads);
        self.log_std_opt.step(nets.head.log_std_mut(), &self.policy_gradient.log_std_grads);

        self.steps_seen += m as u64;
        self.rollout.clear();
        nets.end_rollout();
        stats
    }

    /// The deterministic policy (the Gaussian's mean clipped and scaled, or the most probable
    /// action), as a snapshot.
    pub fn snapshot(&self) -> OnPolicyPolicy {
        self.nets.snapshot("A2C")
    }
}

/// One RMSprop state as bits.
#[derive(Serialize, Deserialize)]
struct RmspropBits {
    step: u64,
    square_avg: Vec<u32>,
}

impl RmspropBits {
    fn of(opt: &Rmsprop) -> Self {
        Self { step: opt.step_count(), square_avg: opt.square_avg().iter().map(|v| v.to_bits()).collect() }
    }

    fn restore(&self, into: &Rmsprop, what: &str) -> Result<Rmsprop, AgentError> {
        if self.square_avg.len() != into.square_avg().len() {
            return Err(AgentError::Load(format!(
                "the saved {what} optimizer has {} values, the agent {}",
                self.square_avg.len(),
                into.square_avg().len()
            )));
        }
        let v = self.square_avg.iter().map(|&b| f32::from_bits(b)).collect();
        Ok(Rmsprop::from_state(*into.config(), self.step, v))
    }
}

/// What an A2C checkpoint holds besides the networks.
#[derive(Serialize, Deserialize)]
struct A2cExtra {
    head: HeadState,
    actor_opt: RmspropBits,
    critic_opt: RmspropBits,
    log_std_opt: RmspropBits,
    steps_seen: u64,
    rng: Pcg64Mcg,
}

impl Agent for A2c {
    /// The rate of the next update, under the schedule.
    fn diagnostics(&self, _step: u64) -> Vec<(&'static str, f64)> {
        vec![("train/learning_rate", self.next_learning_rate())]
    }
    fn name(&self) -> &'static str {
        "a2c"
    }
    fn policy(&self) -> Box<dyn Policy> {
        Box::new(self.snapshot())
    }
    fn save(&self, w: &mut dyn Write) -> std::io::Result<()> {
        let extra = A2cExtra {
            head: self.nets.head_state(),
            actor_opt: RmspropBits::of(&self.actor_opt),
            critic_opt: RmspropBits::of(&self.critic_opt),
            log_std_opt: RmspropBits::of(&self.log_std_opt),
            steps_seen: self.steps_seen,
            rng: self.rng.clone(),
        };
        persist::save(w, &[(&self.nets.actor, None), (self.critic(), None)], &extra)
    }
    fn load(&mut self, r: &mut dyn Read) -> Result<(), AgentError> {
        let (actor_spec, critic_spec) = (self.actor().spec().clone(), self.critic().spec().clone());
        let slots = [Slot::weights("actor", &actor_spec), Slot::weights("critic", &critic_spec)];
        let ([actor, critic], extra): (_, A2cExtra) =
            persist::load_fixed(r, &slots).map_err(AgentError::Load)?;
        let actor_opt = extra.actor_opt.restore(&self.actor_opt, "actor")?;
        let critic_opt = extra.critic_opt.restore(&self.critic_opt, "critic")?;
        let log_std_opt = extra.log_std_opt.restore(&self.log_std_opt, "log σ")?;
        self.nets.restore_head_state(&extra.head)?;
        self.nets.actor = actor.net;
        self.nets.critic = Some(critic.net);
        (self.actor_opt, self.critic_opt, self.log_std_opt) = (actor_opt, critic_opt, log_std_opt);
        self.steps_seen = extra.steps_seen;
        self.rng = extra.rng;
        self.rollout.clear();
        Ok(())
    }
}

impl OnPolicyAgent for A2c {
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
        RolloutUpdate { stats: UpdateStats::from(stats), gradient_steps: 1 }
    }
}
