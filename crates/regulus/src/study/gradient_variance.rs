//! The variance of the policy-gradient estimate for the six choices of Ψ of the slides'
//! "generalized policy gradients" (Schulman et al. 2016, "High-Dimensional Continuous Control
//! Using Generalized Advantage Estimation", §2),
//! ```text
//! g = E[ Σ_t Ψ_t ∇_θ log π_θ(a_t | s_t) ]
//! ```
//! measured on the same batches of episodes of one frozen categorical policy π_θ for
//! 1. Ψ_t = Σ_{t'} γ^{t'} r_{t'}, the episode's total (discounted) reward;
//! 2. Ψ_t = Σ_{t'≥t} γ^{t'−t} r_{t'}, the reward following a_t (reward-to-go) G_t;
//! 3. Ψ_t = G_t − V̂(s_t), the reward-to-go minus a baseline;
//! 4. Ψ_t = Q̂(s_t, a_t);
//! 5. Ψ_t = Â(s_t, a_t) = Q̂(s_t, a_t) − V̂(s_t);
//! 6. Ψ_t = r_t + γ V̂(s_{t+1}) − V̂(s_t), the TD residual (V̂ = 0 after a terminal step; after
//!    a time limit, V̂ of the last observation, since the state is not terminal).
//!
//! [`measure`] does it in four steps:
//! 1. **Q̂**: `fit_episodes` episodes of π, apart from the measured ones (other reset seeds,
//!    another generator), give Monte-Carlo returns G_t that an MLP with one output per action
//!    (DQN's head) regresses on (s_t, a_t) by least squares on the taken action's output
//!    (Adam, targets standardized); the last fifth of the episodes is held out for its R².
//!    V̂(s) = Σ_a π(a|s) Q̂(s, a).
//! 2. **Batches**: B batches of M episodes of π, the same for every Ψ.
//! 3. **Estimates**: per batch and Ψ, ĝ_b = (1/M) Σ_episodes Σ_t Ψ_t ∇_θ log π_θ(a_t|s_t) —
//!    the slides' estimator of an expectation over trajectories of the per-trajectory sum,
//!    averaged over the batch's episodes (not over its steps, as the REINFORCE agent scales
//!    its step). The network engine's backward pass gives the sum in f32 (one forward pass per
//!    batch, one backward pass per Ψ); everything after is f64.
//! 4. **Statistics** per Ψ over the B estimates: the total variance tr Cov(ĝ) = Σ_j Var(ĝ_j)
//!    (sample variances, B − 1), the squared norm of the mean ‖ĝ̄‖², their ratio (the relative
//!    variance: B times the squared relative error of the mean of B batches), and the cosine
//!    between ĝ̄ and the mean of Ψ = 2's.
//!
//! Ψ 1–3 are unbiased for the same gradient only with γ = 1: with γ < 1, Ψ 1 estimates the
//! gradient of the discounted return, whose reward-to-go form is γ^t G_t, while Ψ 2's G_t
//! drops the γ^t (the usual "discounted" policy gradient, which is not a gradient of any
//! objective; Nota & Thomas 2020). Ψ 4–6 are biased by the fit's error. Why measure rather than
//! argue: the slides motivate Ψ 2–6 by lower variance, and how much lower, for a given policy,
//! is a number.

use super::StudyError;
use crate::env::{Action, Env, ResetOptions, Space};
use crate::nn::{
    categorical_backward, categorical_log_probs, categorical_sample, Activation, Adam, AdamConfig, Cache,
    Mlp, MlpSpec,
};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::Serialize;

/// One of the slides' six choices of Ψ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Psi {
    /// 1: the episode's total (discounted) reward, Σ_{t'} γ^{t'} r_{t'}.
    TotalReward,
    /// 2: the reward following a_t, G_t = Σ_{t'≥t} γ^{t'−t} r_{t'}.
    RewardToGo,
    /// 3: G_t − V̂(s_t).
    Baselined,
    /// 4: Q̂(s_t, a_t).
    StateActionValue,
    /// 5: Q̂(s_t, a_t) − V̂(s_t).
    Advantage,
    /// 6: r_t + γ V̂(s_{t+1}) − V̂(s_t).
    TdResidual,
}

impl Psi {
    /// The six, in the slides' order.
    pub const ALL: [Psi; 6] = [
        Psi::TotalReward,
        Psi::RewardToGo,
        Psi::Baselined,
        Psi::StateActionValue,
        Psi::Advantage,
        Psi::TdResidual,
    ];

    /// The slides' number, 1 to 6.
    pub fn number(self) -> usize {
        Self::ALL.iter().position(|&p| p == self).map_or(0, |i| i + 1)
    }

    /// A short name for tables (`reward-to-go`).
    pub fn name(self) -> &'static str {
        match self {
            Psi::TotalReward => "total-reward",
            Psi::RewardToGo => "reward-to-go",
            Psi::Baselined => "reward-to-go-minus-baseline",
            Psi::StateActionValue => "q",
            Psi::Advantage => "advantage",
            Psi::TdResidual => "td-residual",
        }
    }

    /// The formula, as the report prints it.
    pub fn formula(self) -> &'static str {
        match self {
            Psi::TotalReward => "Σ_{t'} γ^{t'} r_{t'} (total reward)",
            Psi::RewardToGo => "Σ_{t'≥t} γ^{t'−t} r_{t'} (reward-to-go G_t)",
            Psi::Baselined => "G_t − V̂(s_t) (reward-to-go minus a baseline)",
            Psi::StateActionValue => "Q̂(s_t, a_t)",
            Psi::Advantage => "Q̂(s_t, a_t) − V̂(s_t) (advantage)",
            Psi::TdResidual => "r_t + γ V̂(s_{t+1}) − V̂(s_t) (TD residual)",
        }
    }
}

/// One episode of a discrete-action policy.
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    /// The observations s_0 … s_{T−1} (`T × obs_dim`), as the network reads them.
    pub obs: Vec<f32>,
    /// The actions a_0 … a_{T−1}.
    pub actions: Vec<usize>,
    /// The rewards r_0 … r_{T−1}.
    pub rewards: Vec<f64>,
    /// The observation after the last step (`obs_dim`).
    pub final_obs: Vec<f32>,
    /// The last step reached a terminal state (else a time limit cut the episode).
    pub terminated: bool,
}

impl Episode {
    /// Steps T.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// Whether the episode has no step.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// G_t = Σ_{t'≥t} γ^{t'−t} r_{t'} for every t (a time limit ends the sum, as a plain
    /// Monte-Carlo return does).
    pub fn reward_to_go(&self, gamma: f64) -> Vec<f64> {
        let mut g = vec![0.0; self.len()];
        let mut acc = 0.0;
        for t in (0..self.len()).rev() {
            acc = self.rewards[t] + gamma * acc;
            g[t] = acc;
        }
        g
    }
}

/// Q̂ and V̂ along one episode.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeValues {
    /// Q̂(s_t, a_t) of the action taken, per step.
    pub q_taken: Vec<f64>,
    /// V̂(s_t) = Σ_a π(a|s_t) Q̂(s_t, a), per step.
    pub v: Vec<f64>,
    /// V̂ of the observation after the last step (used only when a time limit cut the episode).
    pub v_final: f64,
}

/// Ψ_t of every step of `episode` (see the module docs).
pub fn psi_values(psi: Psi, episode: &Episode, gamma: f64, values: &EpisodeValues) -> Vec<f64> {
    let g = episode.reward_to_go(gamma);
    let n = episode.len();
    match psi {
        Psi::TotalReward => vec![g.first().copied().unwrap_or(0.0); n],
        Psi::RewardToGo => g,
        Psi::Baselined => g.iter().zip(&values.v).map(|(g, v)| g - v).collect(),
        Psi::StateActionValue => values.q_taken.clone(),
        Psi::Advantage => values.q_taken.iter().zip(&values.v).map(|(q, v)| q - v).collect(),
        Psi::TdResidual => (0..n)
            .map(|t| {
                let next = if t + 1 < n {
                    values.v[t + 1]
                } else if episode.terminated {
                    0.0
                } else {
                    values.v_final
                };
                episode.rewards[t] + gamma * next - values.v[t]
            })
            .collect(),
    }
}

/// The number of actions of a categorical actor (its output width), checked against the
/// env's action space and observation width.
fn actions_of(env: &dyn Env, actor: &Mlp) -> Result<usize, StudyError> {
    let n = actor.spec().output;
    match env.action_space() {
        Space::Discrete { n: k } if *k == n && n >= 2 => {}
        space => {
            return Err(StudyError::Config(format!(
                "the gradient-variance measurement needs a discrete action space of {n} actions (the actor's logits), \
                 {} has {space:?}",
                env.id()
            )))
        }
    }
    if env.observation_space().dim() != actor.spec().input {
        return Err(StudyError::Config(format!(
            "the actor reads {} observation values, {} gives {}",
            actor.spec().input,
            env.id(),
            env.observation_space().dim()
        )));
    }
    Ok(n)
}

/// A cap on the length of an episode of an env without a time limit.
const MAX_EPISODE_STEPS: usize = 100_000;

/// `count` episodes of the stochastic policy softmax(actor(s)), each from a reset with a seed
/// drawn from `rng`, which also draws the actions.
pub fn sample_episodes(
    env: &mut dyn Env,
    actor: &Mlp,
    count: usize,
    rng: &mut Pcg64Mcg,
) -> Result<Vec<Episode>, StudyError> {
    let n = actions_of(env, actor)?;
    let limit = env.max_episode_steps().unwrap_or(MAX_EPISODE_STEPS);
    let mut logits = vec![0.0f32; n];
    let mut log_probs = vec![0.0f32; n];
    let mut action = [0usize];
    let mut episodes = Vec::with_capacity(count);
    for _ in 0..count {
        let seed: u64 = rng.random();
        let (first, _) = env.reset(Some(seed), &ResetOptions::default())?;
        let mut obs: Vec<f32> = first.iter().map(|&v| v as f32).collect();
        let mut ep = Episode {
            obs: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            final_obs: Vec::new(),
            terminated: false,
        };
        loop {
            actor.predict(&obs, 1, &mut logits);
            categorical_log_probs(&logits, n, &mut log_probs);
            categorical_sample(&log_probs, n, rng, &mut action);
            let step = env.step(Action::Discrete(action[0]))?;
            ep.obs.extend_from_slice(&obs);
            ep.actions.push(action[0]);
            ep.rewards.push(step.reward);
            obs.clear();
            obs.extend(step.obs.iter().map(|&v| v as f32));
            if step.terminated || step.truncated || ep.len() >= limit {
                ep.terminated = step.terminated;
                ep.final_obs = obs;
                break;
            }
        }
        episodes.push(ep);
    }
    Ok(episodes)
}

/// How Q̂ is fitted and the gradient's variance measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GradientVarianceConfig {
    /// Discount γ of every Ψ and of Q̂'s returns (1: Ψ 1–3 estimate the same gradient).
    pub gamma: f64,
    /// Episodes of the policy for fitting Q̂ (the last fifth held out).
    pub fit_episodes: usize,
    /// Adam steps of the fit.
    pub fit_steps: usize,
    /// Minibatch of each step.
    pub fit_batch: usize,
    /// Adam's learning rate.
    pub fit_learning_rate: f64,
    /// Hidden layers of Q̂ (tanh).
    pub q_hidden: Vec<usize>,
    /// Batches B.
    pub batches: usize,
    /// Episodes M per batch.
    pub episodes_per_batch: usize,
    /// The seed of every generator of the measurement.
    pub seed: u64,
}

impl Default for GradientVarianceConfig {
    fn default() -> Self {
        Self {
            gamma: 1.0,
            fit_episodes: 200,
            fit_steps: 3_000,
            fit_batch: 256,
            fit_learning_rate: 1e-3,
            q_hidden: vec![64, 64],
            batches: 100,
            episodes_per_batch: 8,
            seed: 0,
        }
    }
}

impl GradientVarianceConfig {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), StudyError> {
        let bad = |m: String| Err(StudyError::Config(format!("gradient variance: {m}")));
        if !(self.gamma > 0.0 && self.gamma <= 1.0) {
            return bad(format!("gamma = {} must lie in (0, 1]", self.gamma));
        }
        if self.fit_episodes < 2 {
            return bad("fit_episodes must be at least 2 (one is held out)".into());
        }
        if self.fit_steps == 0 || self.fit_batch == 0 {
            return bad("fit_steps and fit_batch must be at least 1".into());
        }
        if !(self.fit_learning_rate > 0.0 && self.fit_learning_rate.is_finite()) {
            return bad(format!("fit_learning_rate = {} must be > 0", self.fit_learning_rate));
        }
        if self.q_hidden.contains(&0) {
            return bad("every hidden layer of Q̂ needs at least one unit".into());
        }
        if self.batches < 2 || self.episodes_per_batch == 0 {
            return bad("a variance needs at least 2 batches of at least 1 episode".into());
        }
        Ok(())
    }
}

/// How well Q̂ fits the Monte-Carlo returns.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FitQuality {
    /// Steps of the episodes fitted on.
    pub fit_samples: usize,
    /// Steps of the held-out episodes.
    pub heldout_samples: usize,
    /// 1 − SSE / SST of Q̂(s_t, a_t) against G_t on the held-out steps.
    pub heldout_r2: f64,
    /// Mean squared error there.
    pub heldout_mse: f64,
    /// R² on the steps fitted on.
    pub fit_r2: f64,
}

/// Q̂ fitted to returns: `Q̂(s, ·) = mean + scale · net(s)`.
#[derive(Debug, Clone)]
pub struct QFit {
    /// One output per action, of the standardized returns.
    pub net: Mlp,
    /// The mean of the fitted returns.
    pub mean: f64,
    /// Their standard deviation.
    pub scale: f64,
    /// The fit's quality.
    pub quality: FitQuality,
}

impl QFit {
    /// Q̂(s, a) of every row of `obs` (`rows × obs_dim`) and action, row-major.
    pub fn q_values(&self, obs: &[f32]) -> Vec<f64> {
        let rows = obs.len() / self.net.spec().input.max(1);
        let mut out = vec![0.0f32; rows * self.net.spec().output];
        self.net.predict(obs, rows, &mut out);
        out.iter().map(|&y| self.mean + self.scale * y as f64).collect()
    }
}

/// The (obs, action, return) rows of `episodes`.
fn rows_of(episodes: &[Episode], gamma: f64) -> (Vec<f32>, Vec<usize>, Vec<f64>) {
    let mut obs = Vec::new();
    let mut actions = Vec::new();
    let mut returns = Vec::new();
    for ep in episodes {
        obs.extend_from_slice(&ep.obs);
        actions.extend_from_slice(&ep.actions);
        returns.extend(ep.reward_to_go(gamma));
    }
    (obs, actions, returns)
}

/// 1 − SSE/SST and SSE/n of Q̂ at the taken actions against the returns.
fn r2_mse(fit: &QFit, obs: &[f32], actions: &[usize], returns: &[f64]) -> (f64, f64) {
    let n_actions = fit.net.spec().output;
    let q = fit.q_values(obs);
    let m = returns.len().max(1) as f64;
    let mean = returns.iter().sum::<f64>() / m;
    let sse: f64 =
        actions.iter().zip(returns).enumerate().map(|(i, (&a, &g))| (q[i * n_actions + a] - g).powi(2)).sum();
    let sst: f64 = returns.iter().map(|g| (g - mean).powi(2)).sum();
    (if sst > 0.0 { 1.0 - sse / sst } else { f64::NAN }, sse / m)
}

/// Fits Q̂ to the Monte-Carlo returns of `episodes` (the last fifth held out); see the module
/// docs. `rng` draws the initial weights and the minibatches.
pub fn fit_q(
    episodes: &[Episode],
    obs_dim: usize,
    n_actions: usize,
    config: &GradientVarianceConfig,
    rng: &mut Pcg64Mcg,
) -> Result<QFit, StudyError> {
    config.validate()?;
    let held = (episodes.len() / 5).max(1);
    if episodes.len() <= held {
        return Err(StudyError::Config(format!(
            "fitting Q̂ needs at least 2 episodes, got {}",
            episodes.len()
        )));
    }
    let (fit_eps, held_eps) = episodes.split_at(episodes.len() - held);
    let (obs, actions, returns) = rows_of(fit_eps, config.gamma);
    let rows = actions.len();
    if rows == 0 || obs.len() != rows * obs_dim {
        return Err(StudyError::Config("fitting Q̂ needs steps of the observation width given".into()));
    }
    let mean = returns.iter().sum::<f64>() / rows as f64;
    let var = returns.iter().map(|g| (g - mean).powi(2)).sum::<f64>() / rows as f64;
    // Standardized targets keep the tanh network's output layer at its usual scale for returns
    // in the hundreds; a constant return leaves nothing to scale.
    let scale = if var > 1e-12 { var.sqrt() } else { 1.0 };
    let targets: Vec<f32> = returns.iter().map(|g| ((g - mean) / scale) as f32).collect();
    let spec = MlpSpec {
        input: obs_dim,
        hidden: config.q_hidden.clone(),
        output: n_actions,
        activation: Activation::Tanh,
        output_activation: Activation::Identity,
        layer_norm: false,
    };
    spec.validate().map_err(|e| StudyError::Config(format!("Q̂: {e}")))?;
    let mut net = Mlp::new(spec.clone(), rng);
    let batch = config.fit_batch.min(rows);
    let mut cache = Cache::new(&spec, batch);
    let mut adam = Adam::new(
        net.num_params(),
        AdamConfig { lr: config.fit_learning_rate as f32, ..AdamConfig::default() },
    );
    let mut grads = vec![0.0f32; net.num_params()];
    let mut grad_out = vec![0.0f32; batch * n_actions];
    let mut x = vec![0.0f32; batch * obs_dim];
    let mut order: Vec<usize> = (0..rows).collect();
    let mut next = rows;
    let mut picked = vec![0usize; batch];
    for _ in 0..config.fit_steps {
        // Minibatches walk through a fresh permutation every epoch.
        for p in picked.iter_mut() {
            if next == rows {
                order.shuffle(rng);
                next = 0;
            }
            *p = order[next];
            next += 1;
        }
        for (k, &i) in picked.iter().enumerate() {
            x[k * obs_dim..(k + 1) * obs_dim].copy_from_slice(&obs[i * obs_dim..(i + 1) * obs_dim]);
        }
        let out = net.forward(&x, batch, &mut cache);
        grad_out.fill(0.0);
        // d/dQ of mean_k (Q(s_k, a_k) − y_k)², on the taken action's output only.
        for (k, &i) in picked.iter().enumerate() {
            let j = k * n_actions + actions[i];
            grad_out[j] = 2.0 * (out[j] - targets[i]) / batch as f32;
        }
        grads.fill(0.0);
        net.backward(&mut cache, &grad_out, &mut grads, None);
        adam.step(net.params_mut(), &grads);
    }
    let mut fit = QFit {
        net,
        mean,
        scale,
        quality: FitQuality {
            fit_samples: rows,
            heldout_samples: 0,
            heldout_r2: f64::NAN,
            heldout_mse: f64::NAN,
            fit_r2: f64::NAN,
        },
    };
    fit.quality.fit_r2 = r2_mse(&fit, &obs, &actions, &returns).0;
    let (h_obs, h_actions, h_returns) = rows_of(held_eps, config.gamma);
    let (r2, mse) = r2_mse(&fit, &h_obs, &h_actions, &h_returns);
    fit.quality.heldout_samples = h_actions.len();
    fit.quality.heldout_r2 = r2;
    fit.quality.heldout_mse = mse;
    Ok(fit)
}

/// Q̂ and V̂ along `episode` under the policy softmax(actor(s)).
pub fn episode_values(actor: &Mlp, q: &QFit, episode: &Episode) -> EpisodeValues {
    let n = actor.spec().output;
    let mut obs = episode.obs.clone();
    obs.extend_from_slice(&episode.final_obs);
    let rows = episode.len() + 1;
    let qs = q.q_values(&obs);
    let mut logits = vec![0.0f32; rows * n];
    actor.predict(&obs, rows, &mut logits);
    let mut log_probs = vec![0.0f32; rows * n];
    categorical_log_probs(&logits, n, &mut log_probs);
    let v: Vec<f64> = (0..rows)
        .map(|r| (0..n).map(|a| (log_probs[r * n + a] as f64).exp() * qs[r * n + a]).sum())
        .collect();
    EpisodeValues {
        q_taken: episode.actions.iter().enumerate().map(|(t, &a)| qs[t * n + a]).collect(),
        v_final: v[episode.len()],
        v: v[..episode.len()].to_vec(),
    }
}

/// ĝ = (1/M) Σ_episodes Σ_t Ψ_t ∇_θ log π_θ(a_t|s_t) of one batch of M = `episodes.len()`
/// episodes for each weighting in `psis` (each the batch's Ψ_t, episode after episode), in
/// the layout of [`Mlp::params`].
///
/// # Panics
/// If there is no episode, or a weighting's length is not the batch's number of steps.
pub fn batch_gradients(actor: &Mlp, episodes: &[&Episode], psis: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let n = actor.spec().output;
    let rows: usize = episodes.iter().map(|e| e.len()).sum();
    assert!(!episodes.is_empty(), "batch_gradients: a batch needs an episode");
    assert!(psis.iter().all(|p| p.len() == rows), "batch_gradients: every Ψ needs one value per step");
    let mut obs = Vec::with_capacity(rows * actor.spec().input);
    let mut actions = Vec::with_capacity(rows);
    for ep in episodes {
        obs.extend_from_slice(&ep.obs);
        actions.extend_from_slice(&ep.actions);
    }
    let mut cache = Cache::new(actor.spec(), rows);
    let logits = actor.forward(&obs, rows, &mut cache);
    let mut log_probs = vec![0.0f32; rows * n];
    categorical_log_probs(logits, n, &mut log_probs);
    let inv_m = 1.0 / episodes.len() as f64;
    let mut weights = vec![0.0f32; rows];
    let mut grad_logits = vec![0.0f32; rows * n];
    let mut grads = vec![0.0f32; actor.num_params()];
    psis.iter()
        .map(|psi| {
            for (w, &p) in weights.iter_mut().zip(psi) {
                *w = (p * inv_m) as f32;
            }
            // ∂/∂z of Σ_t w_t log π(a_t|s_t), then through the network.
            categorical_backward(&log_probs, n, &actions, &weights, &[], &mut grad_logits);
            grads.fill(0.0);
            actor.backward(&mut cache, &grad_logits, &mut grads, None);
            grads.iter().map(|&g| g as f64).collect()
        })
        .collect()
}

/// Running mean and sum of squared deviations of vectors (Welford), in f64.
#[derive(Debug, Clone, PartialEq)]
pub struct Moments {
    n: usize,
    mean: Vec<f64>,
    m2: Vec<f64>,
}

impl Moments {
    /// No vectors of `dim` values yet.
    pub fn new(dim: usize) -> Self {
        Self { n: 0, mean: vec![0.0; dim], m2: vec![0.0; dim] }
    }

    /// Adds one vector.
    pub fn push(&mut self, x: &[f64]) {
        self.n += 1;
        let k = self.n as f64;
        for ((m, s), &v) in self.mean.iter_mut().zip(self.m2.iter_mut()).zip(x) {
            let d = v - *m;
            *m += d / k;
            *s += d * (v - *m);
        }
    }

    /// The vectors added.
    pub fn count(&self) -> usize {
        self.n
    }

    /// Their mean.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// tr Cov: the sum of every coordinate's sample variance (n − 1); NaN below two vectors.
    pub fn trace_cov(&self) -> f64 {
        if self.n < 2 {
            return f64::NAN;
        }
        self.m2.iter().sum::<f64>() / (self.n - 1) as f64
    }
}

/// The cosine of the angle between `a` and `b` (NaN when one is 0).
pub fn cosine(a: &[f64], b: &[f64]) -> f64 {
    let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let na: f64 = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    let nb: f64 = b.iter().map(|x| x * x).sum::<f64>().sqrt();
    if na == 0.0 || nb == 0.0 {
        f64::NAN
    } else {
        dot / (na * nb)
    }
}

/// The statistics of one Ψ's estimates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PsiStats {
    /// Which Ψ.
    pub psi: Psi,
    /// tr Cov(ĝ) over the batches.
    pub trace_cov: f64,
    /// ‖mean ĝ‖².
    pub mean_sq_norm: f64,
    /// tr Cov(ĝ) / ‖mean ĝ‖².
    pub relative_variance: f64,
    /// cos(mean ĝ, mean ĝ of Ψ = 2).
    pub cosine_to_reward_to_go: f64,
}

/// The statistics of every Ψ from its accumulated estimates, in [`Psi::ALL`]'s order.
pub fn psi_stats(moments: &[Moments]) -> Vec<PsiStats> {
    let reference = Psi::RewardToGo.number() - 1;
    Psi::ALL
        .iter()
        .zip(moments)
        .map(|(&psi, m)| {
            let mean_sq_norm: f64 = m.mean().iter().map(|x| x * x).sum();
            let trace_cov = m.trace_cov();
            PsiStats {
                psi,
                trace_cov,
                mean_sq_norm,
                relative_variance: trace_cov / mean_sq_norm,
                cosine_to_reward_to_go: moments
                    .get(reference)
                    .map_or(f64::NAN, |r| cosine(m.mean(), r.mean())),
            }
        })
        .collect()
}

/// What [`measure`] found for one policy.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GradientVariance {
    /// Per Ψ, in [`Psi::ALL`]'s order.
    pub psi: Vec<PsiStats>,
    /// How well Q̂ fits.
    pub fit: FitQuality,
    /// The undiscounted mean return of the measured episodes.
    pub mean_return: f64,
    /// Their mean length.
    pub mean_length: f64,
    /// Batches B.
    pub batches: usize,
    /// Episodes M per batch.
    pub episodes_per_batch: usize,
    /// Parameters θ of the policy (the gradient's dimension).
    pub parameters: usize,
}

impl GradientVariance {
    /// The statistics of `psi`.
    pub fn of(&self, psi: Psi) -> Option<&PsiStats> {
        self.psi.iter().find(|s| s.psi == psi)
    }
}

/// Generator streams of the measurement, apart for every purpose and from the seed's others.
const FIT_EPISODES: u64 = 0x5EED_0F17;
const FIT_NET: u64 = 0x5EED_0A7E;
const BATCHES: u64 = 0x5EED_BA7C;

/// Measures the variance of the gradient estimate of the categorical policy
/// softmax(`actor`(s)) on `env` for every Ψ (see the module docs).
pub fn measure(
    env: &mut dyn Env,
    actor: &Mlp,
    config: &GradientVarianceConfig,
) -> Result<GradientVariance, StudyError> {
    config.validate()?;
    let n_actions = actions_of(env, actor)?;
    let obs_dim = actor.spec().input;
    let mut rng = Pcg64Mcg::seed_from_u64(config.seed ^ FIT_EPISODES);
    let fit_episodes = sample_episodes(env, actor, config.fit_episodes, &mut rng)?;
    let q = fit_q(
        &fit_episodes,
        obs_dim,
        n_actions,
        config,
        &mut Pcg64Mcg::seed_from_u64(config.seed ^ FIT_NET),
    )?;
    drop(fit_episodes);
    let mut rng = Pcg64Mcg::seed_from_u64(config.seed ^ BATCHES);
    let mut moments: Vec<Moments> = Psi::ALL.iter().map(|_| Moments::new(actor.num_params())).collect();
    let (mut total_return, mut total_length) = (0.0, 0usize);
    for _ in 0..config.batches {
        let batch = sample_episodes(env, actor, config.episodes_per_batch, &mut rng)?;
        let values: Vec<EpisodeValues> = batch.iter().map(|ep| episode_values(actor, &q, ep)).collect();
        let psis: Vec<Vec<f64>> = Psi::ALL
            .iter()
            .map(|&psi| {
                batch.iter().zip(&values).flat_map(|(ep, v)| psi_values(psi, ep, config.gamma, v)).collect()
            })
            .collect();
        let refs: Vec<&Episode> = batch.iter().collect();
        for (m, g) in moments.iter_mut().zip(batch_gradients(actor, &refs, &psis)) {
            m.push(&g);
        }
        total_return += batch.iter().map(|e| e.rewards.iter().sum::<f64>()).sum::<f64>();
        total_length += batch.iter().map(Episode::len).sum::<usize>();
    }
    let episodes = (config.batches * config.episodes_per_batch) as f64;
    Ok(GradientVariance {
        psi: psi_stats(&moments),
        fit: q.quality,
        mean_return: total_return / episodes,
        mean_length: total_length as f64 / episodes,
        batches: config.batches,
        episodes_per_batch: config.episodes_per_batch,
        parameters: actor.num_params(),
    })
}
