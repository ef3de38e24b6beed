//! Soft Actor-Critic (Haarnoja et al., 2018, "Soft Actor-Critic Algorithms and Applications",
//! arXiv:1812.05905 v2, Algorithm 1) with a tanh-squashed Gaussian policy, twin critics with
//! target networks, and automatic tuning of the entropy coefficient α towards a target entropy
//! H̄ = −dim(A). Hyperparameters and their defaults follow Stable-Baselines3's `SAC`; the loop
//! settings (buffer size 1e6, learning_starts 100, train_freq 1, gradient_steps 1 in SB3) come
//! from the `[loop]` table of the run ([`crate::train::LoopConfig`]).
//!
//! One gradient step (Algorithm 1, in the order SB3 computes it):
//! 1. sample a batch (o, a, r, o′, d) from the replay buffer;
//! 2. draw ã ~ π(·|o) with the reparameterization ã = tanh(μ + σ ε) and its log π(ã|o);
//! 3. **temperature step** (eq. 18): J(α) = E[−log α · (log π(ã|o) + H̄)], one Adam step on
//!    log α; the α used in this step's losses is exp(log α) from *before* that step;
//! 4. **soft Q targets** (eq. 3–5): ã′ ~ π(·|o′),
//!    y = r + γ (1 − d) (min_j Q̄_j(o′, ã′) − α log π(ã′|o′)) with the target critics Q̄_j;
//! 5. **critic step** (eq. 6): J_Q = ½ Σ_j E[(Q_j(o, a) − y)²], one Adam step per critic;
//! 6. **policy step** (eq. 7 / 17): J_π = E[α log π(ã|o) − min_j Q_j(o, ã)] with the updated
//!    critics, its gradient flowing through the critics' input into ã and through the
//!    reparameterization into the actor;
//! 7. **target step**: Q̄_j ← τ Q_j + (1 − τ) Q̄_j every `target_update_interval` updates.
//!
//! Actions: the policy acts in [−1, 1] (tanh), and [`Sac`] maps that linearly onto the env's
//! action box `[action_low, action_high]` (SB3's `unscale_action`). The replay buffer stores
//! env-unit actions (what the loop steps the env with); the critics see them mapped back to
//! [−1, 1] (SB3 stores the scaled action instead — the same numbers).

use super::actor_critic::ActionBox;
use super::config_checks::{network_and_discount, soft_update_rate};
use super::critic::{critic_input, Critic};
use super::persist::{self, Slot};
use super::{Agent, AgentError, OffPolicyAgent, UpdateStats};
use crate::env::EnvError;
use crate::nn::parallel::for_each_mut;
use crate::nn::{
    clip_grad_norm, mse, polyak_update, Activation, Adam, AdamConfig, Cache, Mlp, MlpSpec, TanhGaussian,
};
use crate::policy::{check_observation, Policy};
use crate::replay::{Batch, ReplayBuffer};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};

/// The entropy coefficient α: learned (`"auto"`, starting at 1, or `"auto_0.1"`, starting at
/// 0.1 — SB3's spelling) or fixed (a number).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "EntCoefRepr", into = "EntCoefRepr")]
pub enum EntCoef {
    /// Learned by the temperature step, starting from `init`.
    Auto {
        /// α before the first update.
        init: f64,
    },
    /// A constant α.
    Fixed(f64),
}

#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum EntCoefRepr {
    Number(f64),
    Text(String),
}

impl TryFrom<EntCoefRepr> for EntCoef {
    type Error = String;
    fn try_from(r: EntCoefRepr) -> Result<Self, String> {
        match r {
            EntCoefRepr::Number(v) => Ok(EntCoef::Fixed(v)),
            EntCoefRepr::Text(s) if s == "auto" => Ok(EntCoef::Auto { init: 1.0 }),
            EntCoefRepr::Text(s) => s
                .strip_prefix("auto_")
                .and_then(|v| v.parse::<f64>().ok())
                .map(|init| EntCoef::Auto { init })
                .ok_or_else(|| {
                    format!("ent_coef = \"{s}\": write \"auto\", \"auto_<initial value>\" (e.g. \"auto_0.1\") or a number")
                }),
        }
    }
}

impl From<EntCoef> for EntCoefRepr {
    fn from(e: EntCoef) -> Self {
        match e {
            EntCoef::Auto { init: 1.0 } => EntCoefRepr::Text("auto".into()),
            EntCoef::Auto { init } => EntCoefRepr::Text(format!("auto_{init}")),
            EntCoef::Fixed(v) => EntCoefRepr::Number(v),
        }
    }
}

/// SAC hyperparameters; defaults are Stable-Baselines3's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SacConfig {
    /// Hidden layer widths of the actor and of each critic (default [256, 256], ReLU).
    pub hidden: Vec<usize>,
    /// Adam learning rate of actor, critics and α (default 3e-4).
    pub learning_rate: f64,
    /// Batch size (default 256).
    pub batch_size: usize,
    /// Discount γ (default 0.99).
    pub gamma: f64,
    /// Polyak coefficient τ of the target critics (default 0.005).
    pub tau: f64,
    /// Entropy coefficient (default `"auto"`: learned, starting at 1).
    pub ent_coef: EntCoef,
    /// Target entropy H̄ of the temperature step (default: −dim(A)).
    pub target_entropy: Option<f64>,
    /// Move the target critics every this many updates (default 1).
    pub target_update_interval: u64,
}

impl Default for SacConfig {
    fn default() -> Self {
        Self {
            hidden: vec![256, 256],
            learning_rate: 3e-4,
            batch_size: 256,
            gamma: 0.99,
            tau: 0.005,
            ent_coef: EntCoef::Auto { init: 1.0 },
            target_entropy: None,
            target_update_interval: 1,
        }
    }
}

impl SacConfig {
    /// Checks the hyperparameters.
    pub fn validate(&self) -> Result<(), AgentError> {
        network_and_discount("sac", &self.hidden, self.learning_rate, self.batch_size, self.gamma)?;
        soft_update_rate("sac", self.tau)?;
        match self.ent_coef {
            EntCoef::Auto { init } | EntCoef::Fixed(init) if !(init > 0.0 && init.is_finite()) => {
                return Err(format!("sac.ent_coef: the coefficient {init} must be > 0").into());
            }
            _ => {}
        }
        if self.target_entropy.is_some_and(|h| !h.is_finite()) {
            return Err("sac.target_entropy must be finite".into());
        }
        if self.target_update_interval == 0 {
            return Err("sac.target_update_interval must be at least 1".into());
        }
        Ok(())
    }
}

/// A SAC agent for `obs_dim` observations and a continuous action box.
pub struct Sac {
    config: SacConfig,
    obs_dim: usize,
    act_dim: usize,
    total_steps: u64,
    bounds: ActionBox,
    target_entropy: f32,
    actor: Mlp,
    /// Q_1 and Q_2 with their targets.
    critics: [Critic; 2],
    actor_adam: Adam,
    /// log α as one parameter (SB3's `log_ent_coef`), with its own Adam.
    log_alpha: [f32; 1],
    alpha_adam: Adam,
    updates: u64,
    rng: Pcg64Mcg,
    // Preallocated buffers of one update.
    batch: Batch,
    actor_cache: Cache,
    head: TanhGaussian,
    next_head: TanhGaussian,
    next_raw: Vec<f32>,
    q_in: Vec<f32>,
    y: Vec<f32>,
    grad_action: Vec<f32>,
    grad_log_prob: Vec<f32>,
    grad_raw: Vec<f32>,
    actor_grads: Vec<f32>,
    // Buffers of acting.
    act_obs: Vec<f32>,
    act_raw: Vec<f32>,
    act_head: TanhGaussian,
}

fn actor_spec(obs_dim: usize, act_dim: usize, hidden: &[usize]) -> MlpSpec {
    MlpSpec {
        input: obs_dim,
        hidden: hidden.to_vec(),
        output: 2 * act_dim,
        activation: Activation::Relu,
        output_activation: Activation::Identity,
        layer_norm: false,
    }
}

/// One of the actor's two passes of an update, which run side by side.
enum ActorPass<'a> {
    /// On o, keeping what the policy step's backward pass needs.
    Train(&'a mut Cache),
    /// On o′, for the soft Q targets.
    Next(&'a mut [f32]),
}

fn critic_spec(obs_dim: usize, act_dim: usize, hidden: &[usize]) -> MlpSpec {
    MlpSpec {
        input: obs_dim + act_dim,
        hidden: hidden.to_vec(),
        output: 1,
        activation: Activation::Relu,
        output_activation: Activation::Identity,
        layer_norm: false,
    }
}

impl Sac {
    /// Builds the agent for actions in the box `[action_low, action_high]` (finite bounds).
    /// `total_steps` is the run's length (kept for learning-rate schedules; SB3's defaults use
    /// none).
    pub fn new(
        config: SacConfig,
        obs_dim: usize,
        action_low: &[f64],
        action_high: &[f64],
        total_steps: u64,
        seed: u64,
    ) -> Result<Self, AgentError> {
        config.validate()?;
        if obs_dim == 0 {
            return Err("SAC needs at least one observation value".into());
        }
        let bounds = ActionBox::new(action_low, action_high)?;
        let act_dim = bounds.dim();
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let a_spec = actor_spec(obs_dim, act_dim, &config.hidden);
        let q_spec = critic_spec(obs_dim, act_dim, &config.hidden);
        let actor = Mlp::new(a_spec.clone(), &mut rng);
        let adam_config = AdamConfig { lr: config.learning_rate as f32, ..AdamConfig::default() };
        let adam = |n| Adam::new(n, adam_config);
        let b = config.batch_size;
        let critics = [(); 2].map(|()| Critic::new(&q_spec, adam_config, b, &mut rng));
        let init_alpha = match config.ent_coef {
            EntCoef::Auto { init } | EntCoef::Fixed(init) => init,
        };
        Ok(Self {
            target_entropy: config.target_entropy.unwrap_or(-(act_dim as f64)) as f32,
            actor_adam: adam(actor.num_params()),
            log_alpha: [(init_alpha as f32).ln()],
            alpha_adam: adam(1),
            updates: 0,
            batch: Batch::new(b, obs_dim, act_dim),
            actor_cache: Cache::new(&a_spec, b),
            head: TanhGaussian::new(act_dim, b),
            next_head: TanhGaussian::new(act_dim, b),
            next_raw: vec![0.0; b * 2 * act_dim],
            q_in: vec![0.0; b * (obs_dim + act_dim)],
            y: vec![0.0; b],
            grad_action: vec![0.0; b * act_dim],
            grad_log_prob: vec![0.0; b],
            grad_raw: vec![0.0; b * 2 * act_dim],
            actor_grads: vec![0.0; actor.num_params()],
            act_obs: vec![0.0; obs_dim],
            act_raw: vec![0.0; 2 * act_dim],
            act_head: TanhGaussian::new(act_dim, 1),
            actor,
            critics,
            config,
            obs_dim,
            act_dim,
            total_steps,
            bounds,
            rng,
        })
    }

    /// The hyperparameters.
    pub fn config(&self) -> &SacConfig {
        &self.config
    }

    /// The current entropy coefficient α.
    pub fn ent_coef(&self) -> f64 {
        match self.config.ent_coef {
            EntCoef::Fixed(v) => v,
            EntCoef::Auto { .. } => (self.log_alpha[0] as f64).exp(),
        }
    }

    /// The target entropy H̄ of the temperature step.
    pub fn target_entropy(&self) -> f64 {
        self.target_entropy as f64
    }

    /// The actor network (output: means, then raw log σ).
    pub fn actor(&self) -> &Mlp {
        &self.actor
    }

    /// The two online critics.
    pub fn critics(&self) -> (&Mlp, &Mlp) {
        (&self.critics[0].net, &self.critics[1].net)
    }

    /// The run length given at construction.
    pub fn total_steps(&self) -> u64 {
        self.total_steps
    }
}

impl Agent for Sac {
    fn diagnostics(&self, _step: u64) -> Vec<(&'static str, f64)> {
        vec![("train/learning_rate", self.config.learning_rate), ("train/entropy_coef", self.ent_coef())]
    }
    fn name(&self) -> &'static str {
        "sac"
    }
    fn policy(&self) -> Box<dyn Policy> {
        Box::new(SacPolicy::new(self.actor.clone(), self.bounds.clone()))
    }
    fn save(&self, w: &mut dyn Write) -> std::io::Result<()> {
        let [c1, c2] = &self.critics;
        let nets = [
            (&self.actor, Some(&self.actor_adam)),
            (&c1.net, Some(&c1.adam)),
            (&c2.net, Some(&c2.adam)),
            (&c1.target, None),
            (&c2.target, None),
        ];
        let extra = SacExtra {
            log_alpha_bits: self.log_alpha[0].to_bits(),
            alpha_adam_step: self.alpha_adam.step_count(),
            alpha_adam_m_bits: self.alpha_adam.first_moment()[0].to_bits(),
            alpha_adam_v_bits: self.alpha_adam.second_moment()[0].to_bits(),
            updates: self.updates,
            rng: self.rng.clone(),
        };
        persist::save(w, &nets, &extra)
    }
    fn load(&mut self, r: &mut dyn Read) -> Result<(), AgentError> {
        let (actor_spec, critic_spec) = (self.actor.spec().clone(), self.critics[0].net.spec().clone());
        let slots = [
            Slot::trained("actor", &actor_spec),
            Slot::trained("critic 1", &critic_spec),
            Slot::trained("critic 2", &critic_spec),
            Slot::target("target critic 1", &critic_spec),
            Slot::target("target critic 2", &critic_spec),
        ];
        let ([actor, q1, q2, q1_target, q2_target], extra): (_, SacExtra) =
            persist::load_fixed(r, &slots).map_err(AgentError::Load)?;
        (self.actor, self.actor_adam) = actor.trained();
        let [c1, c2] = &mut self.critics;
        (c1.net, c1.adam) = q1.trained();
        (c2.net, c2.adam) = q2.trained();
        c1.target = q1_target.net;
        c2.target = q2_target.net;
        self.log_alpha = [f32::from_bits(extra.log_alpha_bits)];
        self.alpha_adam = Adam::from_state(
            *self.alpha_adam.config(),
            extra.alpha_adam_step,
            vec![f32::from_bits(extra.alpha_adam_m_bits)],
            vec![f32::from_bits(extra.alpha_adam_v_bits)],
        );
        self.updates = extra.updates;
        self.rng = extra.rng;
        Ok(())
    }
}

impl OffPolicyAgent for Sac {
    fn act_explore(&mut self, obs: &[f32], _step: u64, action: &mut [f64]) {
        // a ~ π(·|o): a stochastic action from the squashed Gaussian, mapped onto the box.
        self.act_obs.copy_from_slice(obs);
        self.actor.predict(&self.act_obs, 1, &mut self.act_raw);
        let (a, _) = self.act_head.sample(&self.act_raw, 1, &mut self.rng);
        for (i, out) in action.iter_mut().enumerate() {
            *out = self.bounds.unscale(i, a[i] as f64);
        }
    }
    fn update(&mut self, replay: &mut dyn ReplayBuffer, rng: &mut Pcg64Mcg) -> UpdateStats {
        let (b, od, ad) = (self.config.batch_size, self.obs_dim, self.act_dim);
        let gamma = self.config.gamma as f32;

        // 1. Sample a batch; map its env-unit actions back to [−1, 1].
        replay.sample(rng, &mut self.batch);
        for row in self.batch.actions.chunks_exact_mut(ad) {
            for (i, a) in row.iter_mut().enumerate() {
                *a = self.bounds.scale_by_span(i, *a);
            }
        }

        // 2. ã ~ π(·|o) by reparameterization, and log π(ã|o); the actor's cache and the
        //    head keep what the policy step's backward pass needs. The actor's pass on o′ for
        //    step 4 does not depend on steps 2–3, so the two passes run side by side with
        //    `loop.threads` (each whole on its thread: their thin layers and output halve too);
        //    the heads draw their noise after, in the order one thread would.
        let (actor, obs, next_obs) = (&self.actor, &self.batch.obs, &self.batch.next_obs);
        let mut passes = [ActorPass::Train(&mut self.actor_cache), ActorPass::Next(&mut self.next_raw)];
        for_each_mut(&mut passes, |_, pass| match pass {
            ActorPass::Train(cache) => {
                actor.forward(obs, b, cache);
            }
            ActorPass::Next(out) => actor.predict(next_obs, b, out),
        });
        self.head.sample(self.actor_cache.output(), b, &mut self.rng);

        // 3. Temperature step: ∂J(α)/∂log α = −mean(log π + H̄). The losses below use α from
        //    before this step (as SB3 does).
        let alpha = (self.log_alpha[0]).exp();
        let alpha = match self.config.ent_coef {
            EntCoef::Fixed(v) => v as f32,
            EntCoef::Auto { .. } => {
                let mean_gap =
                    self.head.log_probs().iter().map(|&lp| (lp + self.target_entropy) as f64).sum::<f64>()
                        / b as f64;
                let grad = [-(mean_gap as f32)];
                self.alpha_adam.step(&mut self.log_alpha, &grad);
                alpha
            }
        };

        // 4. Soft Q targets from the target critics, with ã′ ~ π(·|o′) from the current actor
        //    (its pass on o′ made in step 2).
        let (next_a, next_logp) = self.next_head.sample(&self.next_raw, b, &mut self.rng);
        critic_input(&mut self.q_in, &self.batch.next_obs, next_a, od, ad);
        // The twin critics' work runs side by side with `loop.threads` (`for_each_mut`); what
        // they give is combined below in the critics' order, as one thread would.
        let q_in = &self.q_in;
        for_each_mut(&mut self.critics, |_, c| c.target.predict(q_in, b, &mut c.q));
        let [c1, c2] = &self.critics;
        #[allow(clippy::needless_range_loop)]
        for i in 0..b {
            let soft_v = c1.q[i].min(c2.q[i]) - alpha * next_logp[i];
            self.y[i] = self.batch.rewards[i] + gamma * (1.0 - self.batch.terminated[i]) * soft_v;
        }

        // 5. Critic step: J_Q = ½ Σ_j mse(Q_j(o, a), y).
        critic_input(&mut self.q_in, &self.batch.obs, &self.batch.actions, od, ad);
        let (q_in, y) = (&self.q_in, &self.y);
        for_each_mut(&mut self.critics, |_, c| {
            let q = c.net.forward(q_in, b, &mut c.cache);
            let batch_mean = q.iter().map(|&v| v as f64).sum::<f64>() / b as f64;
            let loss = 0.5 * mse(q, y, None, &mut c.grad_q) as f64;
            c.grad_q.iter_mut().for_each(|g| *g *= 0.5);
            c.net.backward_write(&mut c.cache, &c.grad_q, &mut c.grads, None);
            // The norm only, for the log (SAC clips nothing).
            let norm_sq = (clip_grad_norm(&mut c.grads, f32::INFINITY) as f64).powi(2);
            c.adam.step(c.net.params_mut(), &c.grads);
            c.last = super::critic::CriticStats { loss, norm: norm_sq, mean_q: batch_mean };
        });
        let (mut critic_loss, mut grad_norm) = (0.0f64, 0.0f64);
        let mut batch_means = [0.0f64; 2];
        for (c, batch_mean) in self.critics.iter().zip(&mut batch_means) {
            let (mean, loss, norm_sq) = (c.last.mean_q, c.last.loss, c.last.norm);
            *batch_mean = mean;
            critic_loss += loss;
            grad_norm += norm_sq;
        }
        let [mean_q, mean_q2] = batch_means;

        // 6. Policy step: J_π = mean(α log π(ã|o) − min_j Q_j(o, ã)) with the updated critics.
        //    dJ/dQ_j is −1/B on the row's smaller critic (the first on ties, like torch.min);
        //    dJ/dã sums what flows back through both critics' inputs; dJ/dlog π = α/B.
        critic_input(&mut self.q_in, &self.batch.obs, self.head.actions(), od, ad);
        let q_in = &self.q_in;
        for_each_mut(&mut self.critics, |_, c| {
            c.net.forward(q_in, b, &mut c.cache);
        });
        let inv_b = 1.0 / b as f32;
        let mut actor_loss = 0.0f64;
        {
            let [c1, c2] = &mut self.critics;
            let (q1, q2) = (c1.cache.output(), c2.cache.output());
            for i in 0..b {
                let min_q = q1[i].min(q2[i]);
                actor_loss += (alpha * self.head.log_probs()[i] - min_q) as f64;
                c1.grad_q[i] = if q1[i] <= q2[i] { -inv_b } else { 0.0 };
                c2.grad_q[i] = if q1[i] <= q2[i] { 0.0 } else { -inv_b };
            }
        }
        actor_loss /= b as f64;
        self.grad_action.fill(0.0);
        // Only dJ/dã: the critics' parameters are not trained by the policy step.
        for_each_mut(&mut self.critics, |_, c| {
            c.net.backward_input(&mut c.cache, &c.grad_q, &mut c.grad_input)
        });
        for c in &self.critics {
            for (ga, row) in self.grad_action.chunks_exact_mut(ad).zip(c.grad_input.chunks_exact(od + ad)) {
                for (g, r) in ga.iter_mut().zip(&row[od..]) {
                    *g += r;
                }
            }
        }
        self.grad_log_prob.fill(alpha * inv_b);
        self.head.backward(&self.grad_action, &self.grad_log_prob, &mut self.grad_raw);
        self.actor.backward_write(&mut self.actor_cache, &self.grad_raw, &mut self.actor_grads, None);
        self.actor_adam.step(self.actor.params_mut(), &self.actor_grads);

        // 7. Target step.
        self.updates += 1;
        if self.updates.is_multiple_of(self.config.target_update_interval) {
            let tau = self.config.tau as f32;
            for_each_mut(&mut self.critics, |_, c| polyak_update(c.target.params_mut(), c.net.params(), tau));
        }
        UpdateStats {
            loss: critic_loss,
            actor_loss,
            mean_q,
            mean_q2: Some(mean_q2),
            grad_norm: grad_norm.sqrt(),
        }
    }
    /// Soft Q values include the entropy bonus: V(s′) = E[Q − α log π] ≤ Q_max + α·d·ln 2
    /// (no density on [−1, 1]ᵈ has more entropy than the uniform one), so
    /// Q_max ≤ (r⁺ + γ·α·d·ln 2)/(1 − γ), with the current α.
    fn q_bound(&self, reward_bound: f64) -> Option<f64> {
        let gamma = self.config.gamma;
        let bonus = gamma * self.ent_coef() * self.act_dim as f64 * std::f64::consts::LN_2;
        super::discounted_return_bound(reward_bound.max(0.0) + bonus, gamma)
    }
}

/// What a SAC checkpoint holds besides the networks (f32 values as their bits, so that the
/// JSON round trip is exact).
#[derive(Serialize, Deserialize)]
struct SacExtra {
    log_alpha_bits: u32,
    alpha_adam_step: u64,
    alpha_adam_m_bits: u32,
    alpha_adam_v_bits: u32,
    updates: u64,
    rng: Pcg64Mcg,
}

/// The deterministic SAC policy: `tanh(μ(o))` mapped onto the action box.
#[derive(Clone)]
pub struct SacPolicy {
    actor: Mlp,
    bounds: ActionBox,
    obs: Vec<f32>,
    raw: Vec<f32>,
    action: Vec<f32>,
    /// The squashed Gaussian, for sampled actions.
    gaussian: TanhGaussian,
}

impl SacPolicy {
    /// The deterministic policy of `actor` for the action box `bounds`.
    pub fn new(actor: Mlp, bounds: ActionBox) -> Self {
        let d = bounds.dim();
        Self {
            obs: vec![0.0; actor.spec().input],
            raw: vec![0.0; 2 * d],
            action: vec![0.0; d],
            gaussian: TanhGaussian::new(d, 1),
            bounds,
            actor,
        }
    }

    /// The actor's raw output (means, then log σ) for `obs`.
    fn forward(&mut self, obs: &[f64]) -> Result<(), EnvError> {
        check_observation(self.obs.len(), obs)?;
        for (d, s) in self.obs.iter_mut().zip(obs) {
            *d = *s as f32;
        }
        self.actor.predict(&self.obs, 1, &mut self.raw);
        Ok(())
    }

    /// Writes `squashed` (in [−1, 1]) in the env's action units.
    fn unscale(&self, squashed: &[f32], action: &mut [f64]) {
        for (i, out) in action.iter_mut().enumerate() {
            *out = self.bounds.unscale(i, squashed[i] as f64);
        }
    }
}

impl Policy for SacPolicy {
    fn name(&self) -> String {
        "SAC".into()
    }
    fn act(&mut self, obs: &[f64], _state: &[f64], action: &mut [f64]) -> Result<(), EnvError> {
        self.forward(obs)?;
        TanhGaussian::mean_action(&self.raw, 1, self.bounds.dim(), &mut self.action);
        self.unscale(&self.action, action);
        Ok(())
    }

    /// `tanh(μ + σ ε)`, as SB3's SAC samples.
    fn act_sampled(
        &mut self,
        obs: &[f64],
        _state: &[f64],
        action: &mut [f64],
        rng: &mut Pcg64Mcg,
    ) -> Result<(), EnvError> {
        self.forward(obs)?;
        let (squashed, _) = self.gaussian.sample(&self.raw, 1, rng);
        self.action.copy_from_slice(squashed);
        self.unscale(&self.action, action);
        Ok(())
    }

    fn network(&self) -> Option<crate::export::Network> {
        Some(crate::export::Network::from_mlp(&self.actor, crate::export::Head::TanhMean))
    }
}
