//! The slides' Algorithm 3, "Simple Actor-Critic" (after Sutton & Barto), as written: online,
//! one update per step, a Q-function critic Q_w and a softmax actor π_θ over discrete actions,
//! each with its own learning rate:
//! ```text
//! 1: initialize θ, w
//! 2: initialize s, sample a ~ π_θ(·|s)
//! 3: for t = 1 … T
//! 4:     r = R(s, a), s′ ~ P(·|s, a), a′ ~ π_θ(·|s′)
//! 5:     θ ← θ + α_θ Q_w(s, a) ∇_θ log π_θ(a|s)                (the policy)
//! 6:     δ = r + γ Q_w(s′, a′) − Q_w(s, a)                       (the SARSA TD error)
//! 7:     w ← w + α_w δ ∇_w Q_w(s, a)                             (the critic)
//! 8:     a ← a′, s ← s′
//! ```
//! It is the teaching baseline that A2C improves on: A2C weighs ∇ log π by the advantage
//! instead of Q, bootstraps over n steps and averages over many envs.
//!
//! Where the slides are silent: after a terminal step δ = r − Q_w(s, a), and s′, a′ are the
//! next episode's start and first action; a step cut by a time limit is bootstrapped with the
//! expected value Σ_a π(a|s′) Q_w(s′, a) of its final observation (the loop's rule for every
//! on-policy agent). Both updates are plain gradient steps as written (`optimizer = "sgd"`),
//! or Adam steps on the same gradients (`optimizer = "adam"`).
//!
//! Networks: the actor outputs the logits of π_θ(·|s), the critic the row Q_w(s, ·); with no
//! hidden layers (`hidden = []`, `critic_hidden = []`) both are linear in the observation,
//! which for the one-hot observations of a finite MDP (the slides' gridworld through
//! [`crate::mdp::env::MdpEnv`]) makes them a softmax policy table and a Q table, up to the
//! output bias every state shares. [`crate::mdp::actor_critic`] runs the same updates on
//! tables exactly (`regulus solve --method qac`).
//!
//! The loop drives it as an on-policy agent with rollouts of one step of one env copy; a row of
//! `updates.csv` averages `steps_per_row` steps.

use super::config_checks::network_and_discount;
use super::persist::{self, Slot};
use super::{Agent, AgentError, OnPolicyAgent, RolloutSpec, RolloutUpdate, UpdateStats};
use crate::env::{EnvError, Space};
use crate::nn::{
    categorical_backward, categorical_log_probs, categorical_sample, Activation, Adam, AdamConfig, Cache,
    Mlp, MlpSpec,
};
use crate::policy::{check_observation, Policy};
use crate::replay::RolloutBuffer;
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};

/// How the two updates step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QacOptimizer {
    /// Plain gradient steps, as the slides write them.
    #[default]
    Sgd,
    /// Adam on the same gradients.
    Adam,
}

/// The simple actor-critic's hyperparameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QacConfig {
    /// Hidden layer widths of the actor; empty for a linear (tabular on one-hot states)
    /// softmax policy (default [64, 64]).
    pub hidden: Vec<usize>,
    /// Hidden layer widths of the critic Q_w; empty for a linear (tabular) critic (default
    /// [64, 64]).
    pub critic_hidden: Vec<usize>,
    /// Hidden activation of both (default tanh).
    pub activation: Activation,
    /// The actor's learning rate α_θ (default 1e-3).
    pub actor_learning_rate: f64,
    /// The critic's learning rate α_w (default 1e-2).
    pub critic_learning_rate: f64,
    /// How the updates step (default sgd).
    pub optimizer: QacOptimizer,
    /// Discount γ (default 0.99).
    pub gamma: f64,
    /// Steps averaged into one row of `updates.csv` (default 1000).
    pub steps_per_row: usize,
}

impl Default for QacConfig {
    fn default() -> Self {
        Self {
            hidden: vec![64, 64],
            critic_hidden: vec![64, 64],
            activation: Activation::Tanh,
            actor_learning_rate: 1e-3,
            critic_learning_rate: 1e-2,
            optimizer: QacOptimizer::Sgd,
            gamma: 0.99,
            steps_per_row: 1000,
        }
    }
}

impl QacConfig {
    /// Checks the hyperparameters.
    pub fn validate(&self) -> Result<(), AgentError> {
        network_and_discount("qac", &self.hidden, self.actor_learning_rate, 1, self.gamma)?;
        network_and_discount("qac", &self.critic_hidden, self.critic_learning_rate, 1, self.gamma).map_err(
            |e| {
                e.replace("qac.hidden", "qac.critic_hidden")
                    .replace("qac.learning_rate", "qac.critic_learning_rate")
            },
        )?;
        if self.steps_per_row == 0 {
            return Err("qac.steps_per_row must be at least 1".into());
        }
        Ok(())
    }
}

/// A gradient step of one network: plain or Adam.
#[derive(Clone)]
enum Stepper {
    Sgd(f32),
    Adam(Adam),
}

impl Stepper {
    fn new(kind: QacOptimizer, lr: f64, n: usize) -> Self {
        match kind {
            QacOptimizer::Sgd => Self::Sgd(lr as f32),
            QacOptimizer::Adam => {
                Self::Adam(Adam::new(n, AdamConfig { lr: lr as f32, ..AdamConfig::default() }))
            }
        }
    }

    fn step(&mut self, params: &mut [f32], grads: &[f32]) {
        match self {
            Self::Sgd(lr) => params.iter_mut().zip(grads).for_each(|(p, g)| *p -= *lr * g),
            Self::Adam(adam) => adam.step(params, grads),
        }
    }

    fn adam(&self) -> Option<&Adam> {
        match self {
            Self::Sgd(_) => None,
            Self::Adam(a) => Some(a),
        }
    }
}

/// A simple actor-critic agent for `obs_dim` observations and `n` discrete actions.
pub struct Qac {
    config: QacConfig,
    obs_dim: usize,
    n: usize,
    actor: Mlp,
    critic: Mlp,
    actor_step: Stepper,
    critic_step: Stepper,
    rollout: RolloutBuffer,
    rng: Pcg64Mcg,
    /// a′, drawn in step 4 of the last update, and its log-probability: the next action.
    next_action: Option<(usize, f32)>,
    actor_cache: Cache,
    critic_cache: Cache,
    log_probs: Vec<f32>,
    q_row: Vec<f32>,
    grad_out: Vec<f32>,
    actor_grads: Vec<f32>,
    critic_grads: Vec<f32>,
}

fn mlp(input: usize, hidden: &[usize], output: usize, activation: Activation) -> MlpSpec {
    MlpSpec {
        input,
        hidden: hidden.to_vec(),
        output,
        activation,
        output_activation: Activation::Identity,
        layer_norm: false,
    }
}

impl Qac {
    /// Builds the agent for an env's action space, which must be discrete.
    pub fn new(config: QacConfig, obs_dim: usize, space: &Space, seed: u64) -> Result<Self, AgentError> {
        config.validate()?;
        let n = match space {
            Space::Discrete { n } if *n >= 2 => *n,
            other => {
                return Err(format!(
                    "the simple actor-critic (qac) needs at least 2 discrete actions; the env has {}",
                    other.describe()
                )
                .into())
            }
        };
        if obs_dim == 0 {
            return Err("qac needs at least one observation value".into());
        }
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let actor = Mlp::new(mlp(obs_dim, &config.hidden, n, config.activation), &mut rng);
        let critic = Mlp::new(mlp(obs_dim, &config.critic_hidden, n, config.activation), &mut rng);
        Ok(Self {
            actor_step: Stepper::new(config.optimizer, config.actor_learning_rate, actor.num_params()),
            critic_step: Stepper::new(config.optimizer, config.critic_learning_rate, critic.num_params()),
            rollout: RolloutBuffer::new(1, 1, obs_dim, 1),
            actor_cache: Cache::new(actor.spec(), 1),
            critic_cache: Cache::new(critic.spec(), 1),
            log_probs: vec![0.0; n],
            q_row: vec![0.0; n],
            grad_out: vec![0.0; n],
            actor_grads: vec![0.0; actor.num_params()],
            critic_grads: vec![0.0; critic.num_params()],
            next_action: None,
            actor,
            critic,
            config,
            obs_dim,
            n,
            rng,
        })
    }

    /// The actor (the logits of π_θ).
    pub fn actor(&self) -> &Mlp {
        &self.actor
    }

    /// The critic (the row Q_w(s, ·)).
    pub fn critic(&self) -> &Mlp {
        &self.critic
    }

    /// Draws an action from π_θ(·|obs) with its log-probability.
    fn sample(&mut self, obs: &[f32]) -> (usize, f32) {
        let mut logits = std::mem::take(&mut self.q_row);
        self.actor.predict(obs, 1, &mut logits);
        categorical_log_probs(&logits, self.n, &mut self.log_probs);
        self.q_row = logits;
        let mut a = [0usize];
        categorical_sample(&self.log_probs, self.n, &mut self.rng, &mut a);
        (a[0], self.log_probs[a[0]])
    }

    /// One step of the algorithm on the transition in the rollout (lines 4–8).
    pub fn update(&mut self) -> UpdateStats {
        assert!(self.rollout.is_full(), "Qac::update: collect a step first");
        let od = self.obs_dim;
        let s: Vec<f32> = self.rollout.obs()[..od].to_vec();
        let s_next: Vec<f32> = self.rollout.next_obs()[..od].to_vec();
        let a = self.rollout.actions()[0] as usize;
        let (r, done) = (self.rollout.rewards()[0], self.rollout.dones()[0] == 1.0);
        // 4. a′ ~ π_θ(·|s′), with θ before this step's update.
        let (a_next, log_p_next) = self.sample(&s_next);
        let mut q_next = vec![0.0f32; self.n];
        self.critic.predict(&s_next, 1, &mut q_next);

        // 5. θ ← θ + α_θ Q_w(s, a) ∇ log π_θ(a|s): a step on L = −Q_w(s, a) log π_θ(a|s).
        let q = self.critic.forward(&s, 1, &mut self.critic_cache);
        let q_sa = q[a];
        let logits = self.actor.forward(&s, 1, &mut self.actor_cache);
        categorical_log_probs(logits, self.n, &mut self.log_probs);
        let log_p = self.log_probs[a];
        categorical_backward(&self.log_probs, self.n, &[a], &[-q_sa], &[], &mut self.grad_out);
        self.actor.backward_write(&mut self.actor_cache, &self.grad_out, &mut self.actor_grads, None);
        let actor_norm = self.actor_grads.iter().map(|&g| (g as f64).powi(2)).sum::<f64>().sqrt();
        self.actor_step.step(self.actor.params_mut(), &self.actor_grads);

        // 6. δ = r + γ Q_w(s′, a′) − Q_w(s, a) (no bootstrap after a terminal step).
        let bootstrap = if done { 0.0 } else { self.config.gamma as f32 * q_next[a_next] };
        let delta = r + bootstrap - q_sa;

        // 7. w ← w + α_w δ ∇_w Q_w(s, a): a step with ∂/∂Q(s, a) = −δ.
        self.grad_out.fill(0.0);
        self.grad_out[a] = -delta;
        self.critic.backward_write(&mut self.critic_cache, &self.grad_out, &mut self.critic_grads, None);
        self.critic_step.step(self.critic.params_mut(), &self.critic_grads);

        // 8. a ← a′ (s ← s′ is the env's).
        self.next_action = Some((a_next, log_p_next));
        self.rollout.clear();
        UpdateStats {
            loss: (delta as f64).powi(2),
            actor_loss: -(q_sa * log_p) as f64,
            mean_q: q_sa as f64,
            mean_q2: None,
            grad_norm: actor_norm,
        }
    }
}

/// What a checkpoint holds besides the networks.
#[derive(Serialize, Deserialize)]
struct QacExtra {
    next_action: Option<(usize, u32)>,
    rng: Pcg64Mcg,
}

impl Agent for Qac {
    fn name(&self) -> &'static str {
        "qac"
    }
    fn policy(&self) -> Box<dyn Policy> {
        Box::new(GreedyPolicy {
            actor: self.actor.clone(),
            logits: vec![0.0; self.n],
            log_probs: vec![0.0; self.n],
            obs: vec![0.0; self.obs_dim],
        })
    }
    fn save(&self, w: &mut dyn Write) -> std::io::Result<()> {
        let extra =
            QacExtra { next_action: self.next_action.map(|(a, l)| (a, l.to_bits())), rng: self.rng.clone() };
        persist::save(
            w,
            &[(&self.actor, self.actor_step.adam()), (&self.critic, self.critic_step.adam())],
            &extra,
        )
    }
    fn load(&mut self, r: &mut dyn Read) -> Result<(), AgentError> {
        let adam = self.config.optimizer == QacOptimizer::Adam;
        let (a_spec, c_spec) = (self.actor.spec().clone(), self.critic.spec().clone());
        let slot =
            |what: &str, spec| if adam { Slot::trained(what, spec) } else { Slot::weights(what, spec) };
        let slots = [slot("actor", &a_spec), slot("critic", &c_spec)];
        let ([actor, critic], extra): (_, QacExtra) =
            persist::load_fixed(r, &slots).map_err(AgentError::Load)?;
        if extra.next_action.is_some_and(|(a, _)| a >= self.n) {
            return Err(AgentError::Load("the saved next action is not one of the env's actions".into()));
        }
        for (loaded, net, step) in [
            (actor, &mut self.actor, &mut self.actor_step),
            (critic, &mut self.critic, &mut self.critic_step),
        ] {
            if let (Stepper::Adam(a), Some(saved)) = (&mut *step, loaded.adam) {
                *a = saved;
            }
            *net = loaded.net;
        }
        self.next_action = extra.next_action.map(|(a, l)| (a, f32::from_bits(l)));
        self.rng = extra.rng;
        self.rollout.clear();
        Ok(())
    }
}

impl OnPolicyAgent for Qac {
    fn rollout_spec(&self) -> RolloutSpec {
        RolloutSpec {
            n_envs: 1,
            n_steps: 1,
            episodes: None,
            rollouts_per_row: self.config.steps_per_row,
            gamma: self.config.gamma,
            gae_lambda: 1.0,
        }
    }
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    fn act_dim(&self) -> usize {
        1
    }
    fn discrete_actions(&self) -> Option<usize> {
        Some(self.n)
    }
    fn rollout_mut(&mut self) -> &mut RolloutBuffer {
        &mut self.rollout
    }
    fn prepare_observations(&mut self, obs: &[f64], out: &mut [f32], _update_stats: bool) {
        out.iter_mut().zip(obs).for_each(|(o, &v)| *o = v as f32);
    }
    fn on_restart(&mut self) {
        // New episodes: a′ was drawn for an observation that is gone (line 2 draws anew).
        self.next_action = None;
    }
    fn act(&mut self, obs: &[f32], actions: &mut [f32], log_probs: &mut [f32], values: &mut [f32]) {
        let (a, log_p) = match self.next_action.take() {
            Some(next) => next,
            None => self.sample(obs),
        };
        actions[0] = a as f32;
        log_probs[0] = log_p;
        values.fill(0.0);
    }
    /// Σ_a π(a|s) Q_w(s, a), the value of s under the current policy.
    fn predict_values(&self, obs: &[f32], out: &mut [f32]) {
        let (mut logits, mut q, mut lp) = (vec![0.0; self.n], vec![0.0; self.n], vec![0.0; self.n]);
        for (row, o) in obs.chunks_exact(self.obs_dim).zip(out.iter_mut()) {
            self.actor.predict(row, 1, &mut logits);
            self.critic.predict(row, 1, &mut q);
            categorical_log_probs(&logits, self.n, &mut lp);
            *o = lp.iter().zip(&q).map(|(l, q)| l.exp() * q).sum();
        }
    }
    fn to_env_actions(&self, actions: &[f32], out: &mut [f64]) {
        for (a, o) in actions.iter().zip(out.iter_mut()) {
            *o = *a as f64;
        }
    }
    fn train_on_rollout(&mut self) -> RolloutUpdate {
        RolloutUpdate { stats: self.update(), gradient_steps: 1 }
    }
}

/// The most probable action of the actor.
struct GreedyPolicy {
    actor: Mlp,
    logits: Vec<f32>,
    /// The softmax's logarithms, for sampled actions.
    log_probs: Vec<f32>,
    obs: Vec<f32>,
}

impl Policy for GreedyPolicy {
    fn name(&self) -> String {
        "simple actor-critic".into()
    }
    fn act(&mut self, obs: &[f64], _state: &[f64], action: &mut [f64]) -> Result<(), EnvError> {
        check_observation(self.obs.len(), obs)?;
        self.obs.iter_mut().zip(obs).for_each(|(o, &v)| *o = v as f32);
        self.actor.predict(&self.obs, 1, &mut self.logits);
        let best =
            self.logits
                .iter()
                .enumerate()
                .fold((0, f32::NEG_INFINITY), |b, (i, &v)| if v > b.1 { (i, v) } else { b });
        action[0] = best.0 as f64;
        Ok(())
    }

    /// A draw from the actor's softmax, as the slides' actor-critic acts while it learns.
    fn act_sampled(
        &mut self,
        obs: &[f64],
        _state: &[f64],
        action: &mut [f64],
        rng: &mut Pcg64Mcg,
    ) -> Result<(), EnvError> {
        check_observation(self.obs.len(), obs)?;
        self.obs.iter_mut().zip(obs).for_each(|(o, &v)| *o = v as f32);
        self.actor.predict(&self.obs, 1, &mut self.logits);
        let n = self.logits.len();
        self.log_probs.resize(n, 0.0);
        categorical_log_probs(&self.logits, n, &mut self.log_probs);
        let mut index = [0usize];
        categorical_sample(&self.log_probs, n, rng, &mut index);
        action[0] = index[0] as f64;
        Ok(())
    }

    fn network(&self) -> Option<crate::export::Network> {
        let head = crate::export::Head::Argmax { n: self.logits.len(), dueling: false };
        Some(crate::export::Network::from_mlp(&self.actor, head))
    }
}
