//! What every on-policy agent (PPO, A2C, REINFORCE) learns and acts with: a stochastic actor
//! π_θ(a|o), an optional critic V_φ(o), and the observation statistics when observations are
//! normalized. Stable-Baselines3's `ActorCriticPolicy` with separate networks.
//!
//! The actor is an MLP whose output row parameterizes the action distribution:
//! - a `Box` action space gets a **diagonal Gaussian** `N(μ(o), diag σ²)` with a
//!   state-independent log σ, living in [−1, 1] units; the env receives the sample clipped to
//!   [−1, 1] and mapped onto the box (SB3's clipping, in normalized units);
//! - with gSDE (`use_sde`), a `Box` space gets a **state-dependent Gaussian** instead
//!   (SB3's `StateDependentNoiseDistribution`, [`crate::nn::sde_variance`]): the same mean, a
//!   log σ matrix over the actor's last hidden features, and exploration noise `z(s) · E` with
//!   one matrix `E` per env copy, redrawn once per rollout (`agent/gsde.rs`);
//! - a `Discrete { n }` space gets a **categorical** `softmax(z(o))` over the n actions; the
//!   stored action is the index as f32.
//!
//! The deterministic policy of a trained actor is the Gaussian's mean (clipped and mapped) or
//! the most probable action.

use super::actor_critic::ActionBox;
use super::gsde::{ExplorationBits, ExplorationMatrices};
use super::AgentError;
use crate::env::{EnvError, RunningMeanStd, Space};
use crate::nn::{
    categorical_backward, categorical_entropy, categorical_log_prob, categorical_log_probs,
    categorical_sample, diag_gaussian_entropy, diag_gaussian_log_prob, diag_gaussian_log_prob_backward,
    diag_gaussian_sample, orthogonal_init, sde_entropy, sde_log_prob, sde_log_prob_backward, sde_sample,
    sde_variance, sde_variance_backward, Activation, Cache, Mlp, MlpSpec,
};
use crate::policy::{check_observation, Policy};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

/// The action distribution the actor's output parameterizes.
#[derive(Debug, Clone, PartialEq)]
pub enum ActionHead {
    /// A diagonal Gaussian in [−1, 1] units with a state-independent log σ, for an action box.
    Gaussian {
        /// The env's action box.
        bounds: ActionBox,
        /// log σ of every action coordinate.
        log_std: Vec<f32>,
    },
    /// gSDE's Gaussian in [−1, 1] units, whose variance depends on the state through the
    /// actor's last hidden features z(s): `σ_k(s)² = Σ_j z_j(s)² exp(log_std_jk)²`.
    StateDependent {
        /// The env's action box.
        bounds: ActionBox,
        /// The number of features (the width of the actor's last hidden layer).
        features: usize,
        /// The log σ matrix, `features × action_dim`, row-major.
        log_std: Vec<f32>,
    },
    /// A categorical distribution over `n` discrete actions (the actor outputs logits).
    Categorical {
        /// The number of actions.
        n: usize,
    },
}

impl ActionHead {
    /// The head for an env's action space; `log_std_init` is the Gaussian's initial log σ.
    pub fn for_space(space: &Space, log_std_init: f64) -> Result<Self, AgentError> {
        match space {
            Space::Box { low, high } => {
                let bounds = ActionBox::new(low, high)?;
                let log_std = vec![log_std_init as f32; bounds.dim()];
                Ok(Self::Gaussian { bounds, log_std })
            }
            Space::Discrete { n } if *n >= 2 => Ok(Self::Categorical { n: *n }),
            Space::Discrete { n } => {
                Err(format!("a discrete action space needs at least 2 actions to learn a choice (got {n})")
                    .into())
            }
        }
    }

    /// gSDE's head for an action box, over `features` features, every entry of its log σ
    /// matrix at `log_std_init`.
    pub fn state_dependent(space: &Space, log_std_init: f64, features: usize) -> Result<Self, AgentError> {
        match space {
            Space::Box { low, high } => {
                let bounds = ActionBox::new(low, high)?;
                let log_std = vec![log_std_init as f32; features * bounds.dim()];
                Ok(Self::StateDependent { bounds, features, log_std })
            }
            other => Err(format!(
                "gSDE perturbs a Gaussian policy and needs an action box; the env has {}",
                other.describe()
            )
            .into()),
        }
    }

    /// Width of the actor's output row (the mean, or the logits).
    pub fn output_dim(&self) -> usize {
        match self {
            Self::Gaussian { bounds, .. } | Self::StateDependent { bounds, .. } => bounds.dim(),
            Self::Categorical { n } => *n,
        }
    }

    /// Values per stored action (the action vector, or one index).
    pub fn action_dim(&self) -> usize {
        match self {
            Self::Gaussian { bounds, .. } | Self::StateDependent { bounds, .. } => bounds.dim(),
            Self::Categorical { .. } => 1,
        }
    }

    /// The number of discrete actions, for a categorical head.
    pub fn discrete_actions(&self) -> Option<usize> {
        match self {
            Self::Gaussian { .. } | Self::StateDependent { .. } => None,
            Self::Categorical { n } => Some(*n),
        }
    }

    /// log σ: a vector, gSDE's matrix (`features × action_dim`), or empty for a categorical
    /// head.
    pub fn log_std(&self) -> &[f32] {
        match self {
            Self::Gaussian { log_std, .. } | Self::StateDependent { log_std, .. } => log_std,
            Self::Categorical { .. } => &[],
        }
    }

    /// log σ, writable (empty for a categorical head).
    pub fn log_std_mut(&mut self) -> &mut [f32] {
        match self {
            Self::Gaussian { log_std, .. } | Self::StateDependent { log_std, .. } => log_std,
            Self::Categorical { .. } => &mut [],
        }
    }

    /// Maps stored actions (`rows × action_dim`) to env actions: a Gaussian sample clipped to
    /// [−1, 1] and scaled onto the box; a categorical index as it is.
    pub fn to_env_actions(&self, actions: &[f32], out: &mut [f64]) {
        match self {
            Self::Gaussian { bounds, .. } | Self::StateDependent { bounds, .. } => {
                let d = bounds.dim();
                for (a, o) in actions.chunks_exact(d).zip(out.chunks_exact_mut(d)) {
                    for i in 0..d {
                        o[i] = bounds.unscale(i, a[i].clamp(-1.0, 1.0) as f64);
                    }
                }
            }
            Self::Categorical { .. } => {
                for (a, o) in actions.iter().zip(out.iter_mut()) {
                    *o = *a as f64;
                }
            }
        }
    }
}

/// Scratch rows of a categorical head (log-probabilities of every action, sampled indices) or
/// of gSDE's (the variances σ(s)² + ε and their gradients), sized for the largest batch once.
#[derive(Debug, Clone, Default)]
pub(crate) struct HeadScratch {
    log_probs: Vec<f32>,
    indices: Vec<usize>,
    entropies: Vec<f32>,
    variances: Vec<f32>,
    grad_variances: Vec<f32>,
}

impl HeadScratch {
    fn new(head: &ActionHead, rows: usize) -> Self {
        match head {
            ActionHead::Gaussian { .. } => Self::default(),
            ActionHead::StateDependent { bounds, .. } => Self {
                entropies: vec![0.0; rows],
                variances: vec![0.0; rows * bounds.dim()],
                grad_variances: vec![0.0; rows * bounds.dim()],
                ..Self::default()
            },
            ActionHead::Categorical { n } => Self {
                log_probs: vec![0.0; rows * n],
                indices: vec![0; rows],
                entropies: vec![0.0; rows],
                ..Self::default()
            },
        }
    }

    fn ensure(&mut self, head: &ActionHead, rows: usize) {
        match head {
            ActionHead::Gaussian { .. } => {}
            ActionHead::StateDependent { .. } | ActionHead::Categorical { .. } => {
                if self.entropies.len() < rows {
                    *self = Self::new(head, rows);
                }
            }
        }
    }
}

/// How the actor and critic are built.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct NetsSpec<'a> {
    /// Hidden layer widths of each network.
    pub hidden: &'a [usize],
    /// Hidden activation.
    pub activation: Activation,
    /// SB3's orthogonal initialization (gains √2, 0.01 for the actor's output, 1 for the value).
    pub ortho_init: bool,
    /// The Gaussian's initial log σ (every entry of gSDE's matrix).
    pub log_std_init: f64,
    /// gSDE's state-dependent Gaussian instead of the plain one, for an action box, with one
    /// exploration matrix per acting row (`max_rows`, the env copies).
    pub state_dependent_noise: bool,
    /// Whether observations are normalized by running statistics.
    pub normalize_observations: bool,
    /// Whether a critic V(o) is built.
    pub critic: bool,
    /// Reward scaling for `(n_envs, γ)` copies, when rewards are normalized.
    pub reward_scaling: Option<(usize, f64)>,
}

/// The actor, its action head, the critic and the observation statistics of an on-policy
/// agent, with what acting needs.
#[derive(Clone)]
pub(crate) struct PolicyValue {
    /// The actor network (Gaussian mean or logits).
    pub actor: Mlp,
    /// The critic V(o), when the agent has one.
    pub critic: Option<Mlp>,
    /// The action distribution.
    pub head: ActionHead,
    /// Observation statistics, when observations are normalized.
    pub obs_rms: Option<RunningMeanStd>,
    /// Reward scaling, when rewards are normalized.
    pub reward_scaler: Option<RewardScaler>,
    /// gSDE's exploration matrices, for a state-dependent head.
    exploration: Option<ExplorationMatrices>,
    /// The actor's activations when acting with a state-dependent head, whose noise reads the
    /// last hidden layer.
    act_cache: Option<Cache>,
    obs_dim: usize,
    act_out: Vec<f32>,
    scratch: HeadScratch,
}

impl PolicyValue {
    /// Builds the networks for `obs_dim` observations and the env's action space, drawing the
    /// actor's weights, then the critic's, then their orthogonal initializations from `rng`.
    pub fn new(
        spec: &NetsSpec,
        obs_dim: usize,
        action_space: &Space,
        max_rows: usize,
        rng: &mut Pcg64Mcg,
    ) -> Result<Self, AgentError> {
        let features = spec.hidden.last().copied().unwrap_or(obs_dim);
        let head = if spec.state_dependent_noise {
            ActionHead::state_dependent(action_space, spec.log_std_init, features)?
        } else {
            ActionHead::for_space(action_space, spec.log_std_init)?
        };
        let mlp = |output| MlpSpec {
            input: obs_dim,
            hidden: spec.hidden.to_vec(),
            output,
            activation: spec.activation,
            output_activation: Activation::Identity,
            layer_norm: false,
        };
        let mut actor = Mlp::new(mlp(head.output_dim()), rng);
        let mut critic = spec.critic.then(|| Mlp::new(mlp(1), rng));
        if spec.ortho_init {
            orthogonal_init(&mut actor, 2f64.sqrt(), 0.01, rng);
            if let Some(c) = critic.as_mut() {
                orthogonal_init(c, 2f64.sqrt(), 1.0, rng);
            }
        }
        let rows = max_rows.max(1);
        let state_dependent = matches!(head, ActionHead::StateDependent { .. });
        Ok(Self {
            exploration: state_dependent.then(|| ExplorationMatrices::new(rows, features, head.action_dim())),
            act_cache: state_dependent.then(|| Cache::new(actor.spec(), rows)),
            act_out: vec![0.0; rows * head.output_dim()],
            scratch: HeadScratch::new(&head, rows),
            obs_rms: spec.normalize_observations.then(|| RunningMeanStd::new(obs_dim)),
            reward_scaler: spec.reward_scaling.map(|(n, gamma)| RewardScaler::new(n, gamma)),
            actor,
            critic,
            head,
            obs_dim,
        })
    }

    /// Observation values per row.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Turns raw observations (`rows × obs_dim`) into network inputs `out`; with observation
    /// normalization, `update_stats` first adds them to the running statistics.
    pub fn prepare_observations(&mut self, obs: &[f64], out: &mut [f32], update_stats: bool) {
        if update_stats {
            if let Some(rms) = self.obs_rms.as_mut() {
                rms.update(obs);
            }
        }
        prepare_obs(self.obs_rms.as_ref(), obs, out);
    }

    /// For network inputs `obs` (`rows × obs_dim`) draws actions from π (unclipped), their
    /// log-probabilities, and — unless `values` is empty — V(o) (0 without a critic).
    ///
    /// With gSDE, row `i` is env copy `i`, and the rows must be all the copies.
    pub fn act(
        &mut self,
        obs: &[f32],
        rng: &mut Pcg64Mcg,
        actions: &mut [f32],
        log_probs: &mut [f32],
        values: &mut [f32],
    ) {
        let rows = obs.len() / self.obs_dim;
        self.scratch.ensure(&self.head, rows);
        if let ActionHead::StateDependent { log_std, .. } = &self.head {
            let (exploration, cache) = (
                self.exploration.as_mut().expect("a state-dependent head has exploration matrices"),
                self.act_cache.as_mut().expect("a state-dependent head has an acting cache"),
            );
            assert_eq!(rows, exploration.copies(), "PolicyValue::act: gSDE acts for every env copy at once");
            self.actor.forward(obs, rows, cache);
            let (mean, latent) = (cache.output(), cache.last_hidden());
            sde_sample(mean, latent, exploration.for_acting(log_std, rng), mean.len() / rows, actions);
            let variances = &mut self.scratch.variances[..mean.len()];
            sde_variance(latent, log_std, mean.len() / rows, variances);
            sde_log_prob(mean, variances, actions, log_probs);
            self.values_into(obs, rows, values);
            return;
        }
        if self.act_out.len() < rows * self.head.output_dim() {
            self.act_out.resize(rows * self.head.output_dim(), 0.0);
        }
        let out = &mut self.act_out[..rows * self.head.output_dim()];
        self.actor.predict(obs, rows, out);
        match &self.head {
            ActionHead::Gaussian { log_std, .. } => {
                diag_gaussian_sample(out, log_std, rng, actions);
                diag_gaussian_log_prob(out, log_std, actions, log_probs);
            }
            ActionHead::StateDependent { .. } => unreachable!("acted above"),
            ActionHead::Categorical { n } => {
                let lp = &mut self.scratch.log_probs[..rows * n];
                categorical_log_probs(out, *n, lp);
                let idx = &mut self.scratch.indices[..rows];
                categorical_sample(lp, *n, rng, idx);
                categorical_log_prob(lp, *n, idx, log_probs);
                for (a, &i) in actions.iter_mut().zip(idx.iter()) {
                    *a = i as f32;
                }
            }
        }
        self.values_into(obs, rows, values);
    }

    /// V(o) of the acting rows into `values`, unless it is empty (0 without a critic).
    fn values_into(&self, obs: &[f32], rows: usize, values: &mut [f32]) {
        match (&self.critic, values.is_empty()) {
            (Some(critic), false) => critic.predict(obs, rows, values),
            (None, false) => values.fill(0.0),
            (_, true) => {}
        }
    }

    /// The rollout has been learned from: gSDE draws new exploration matrices at the next
    /// rollout's first action, from log σ as the update left it. Nothing for other heads.
    pub fn end_rollout(&mut self) {
        if let Some(e) = self.exploration.as_mut() {
            e.end_rollout();
        }
    }

    /// gSDE's exploration matrices (`copies × features × action_dim`; zeros before the first
    /// action), for a state-dependent head.
    pub fn exploration_matrices(&self) -> Option<&[f32]> {
        self.exploration.as_ref().map(ExplorationMatrices::matrices)
    }

    /// The rewards to learn from (see [`crate::agent::OnPolicyAgent::learning_rewards`]).
    pub fn learning_rewards(&mut self, raw: &[f64], dones: &[bool], out: &mut [f32]) {
        match self.reward_scaler.as_mut() {
            Some(s) => s.scale(raw, dones, out),
            None => out.iter_mut().zip(raw).for_each(|(o, &r)| *o = r as f32),
        }
    }

    /// New episodes in every copy: the returns in progress of the reward scaling end.
    pub fn restart_episodes(&mut self) {
        if let Some(s) = self.reward_scaler.as_mut() {
            s.restart();
        }
    }

    /// V(o) of network inputs `obs` (`rows × obs_dim`) into `out` (`rows`); zeros without a
    /// critic.
    pub fn predict_values(&self, obs: &[f32], out: &mut [f32]) {
        match &self.critic {
            Some(c) => c.predict(obs, out.len(), out),
            None => out.fill(0.0),
        }
    }

    /// The deterministic policy, as a snapshot.
    pub fn snapshot(&self, name: &'static str) -> OnPolicyPolicy {
        OnPolicyPolicy {
            name,
            actor: self.actor.clone(),
            obs_rms: self.obs_rms.clone(),
            head: self.head.clone(),
            obs: vec![0.0; self.obs_dim],
            out: vec![0.0; self.head.output_dim()],
            sampled: vec![0.0; self.head.output_dim()],
            gsde: None,
        }
    }

    /// The head's saved state (log σ, gSDE's exploration matrices, the observation and
    /// reward statistics, as bits).
    pub fn head_state(&self) -> HeadState {
        HeadState {
            log_std: self.head.log_std().iter().map(|x| x.to_bits()).collect(),
            obs_rms: self.obs_rms.as_ref().map(RunningMeanStd::to_bits),
            reward_scaler: self.reward_scaler.as_ref().map(RewardScaler::to_bits),
            exploration: self.exploration.as_ref().map(ExplorationMatrices::to_bits),
        }
    }

    /// Restores what [`PolicyValue::head_state`] saved, checking its shape.
    pub fn restore_head_state(&mut self, state: &HeadState) -> Result<(), AgentError> {
        let d = self.head.log_std().len();
        if state.log_std.len() != d {
            return Err(AgentError::Load(format!(
                "the saved log σ has {} values, the agent {d}",
                state.log_std.len()
            )));
        }
        if state.obs_rms.is_some() != self.obs_rms.is_some()
            || state
                .obs_rms
                .as_ref()
                .is_some_and(|(m, v, _)| m.len() != self.obs_dim || v.len() != self.obs_dim)
        {
            return Err(AgentError::Load(
                "the saved observation statistics do not match normalize_observations / the observation width of the config"
                    .into(),
            ));
        }
        match (self.exploration.as_mut(), &state.exploration) {
            (Some(e), Some(bits)) => e.restore(bits)?,
            (None, None) => {}
            _ => {
                return Err(AgentError::Load(
                    "the saved gSDE exploration matrices do not match use_sde of the config".into(),
                ))
            }
        }
        for (s, &b) in self.head.log_std_mut().iter_mut().zip(&state.log_std) {
            *s = f32::from_bits(b);
        }
        match (self.reward_scaler.as_mut(), &state.reward_scaler) {
            (Some(s), Some(bits)) => s.restore(bits)?,
            (None, None) => {}
            _ => {
                return Err(AgentError::Load(
                    "the saved reward statistics do not match normalize_rewards of the config".into(),
                ))
            }
        }
        self.obs_rms = state.obs_rms.as_ref().map(|(m, v, c)| RunningMeanStd::from_bits(m, v, *c));
        Ok(())
    }
}

/// Reward scaling by a running estimate of the spread of the discounted return, as SB3's
/// `VecNormalize(norm_reward=True)`: each copy keeps its return `R ← γ R + r` (reset when its
/// episode ends, and when the loop starts new episodes), the statistics take every step's
/// returns, and the reward the agent learns from is `clip(r / √(Var R + 1e-8), ±10)`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RewardScaler {
    rms: RunningMeanStd,
    returns: Vec<f64>,
    gamma: f64,
}

impl RewardScaler {
    /// A scaler for `n_envs` copies discounting with `gamma`.
    pub fn new(n_envs: usize, gamma: f64) -> Self {
        Self { rms: RunningMeanStd::new(1), returns: vec![0.0; n_envs], gamma }
    }

    /// Scales one vector step's raw rewards into `out`, updating the statistics first.
    pub fn scale(&mut self, raw: &[f64], dones: &[bool], out: &mut [f32]) {
        for (r, &x) in self.returns.iter_mut().zip(raw) {
            *r = *r * self.gamma + x;
        }
        self.rms.update(&self.returns);
        let std = (self.rms.var()[0] + 1e-8).sqrt();
        for ((o, &x), (r, &done)) in out.iter_mut().zip(raw).zip(self.returns.iter_mut().zip(dones)) {
            *o = (x / std).clamp(-CLIP_REWARD, CLIP_REWARD) as f32;
            if done {
                *r = 0.0;
            }
        }
    }

    /// Forgets the returns in progress (the loop has started new episodes).
    pub fn restart(&mut self) {
        self.returns.fill(0.0);
    }

    /// The state as bits: the statistics and the returns in progress.
    pub fn to_bits(&self) -> RewardScalerBits {
        RewardScalerBits {
            rms: self.rms.to_bits(),
            returns: self.returns.iter().map(|v| v.to_bits()).collect(),
        }
    }

    /// Restores [`RewardScaler::to_bits`], checking its shape.
    pub fn restore(&mut self, bits: &RewardScalerBits) -> Result<(), AgentError> {
        if bits.returns.len() != self.returns.len() || bits.rms.0.len() != 1 || bits.rms.1.len() != 1 {
            return Err(AgentError::Load(format!(
                "the saved reward statistics are for {} env copies, the config has {}",
                bits.returns.len(),
                self.returns.len()
            )));
        }
        self.rms = RunningMeanStd::from_bits(&bits.rms.0, &bits.rms.1, bits.rms.2);
        self.returns = bits.returns.iter().map(|&b| f64::from_bits(b)).collect();
        Ok(())
    }
}

/// Scaled rewards are clipped to ±this (SB3's `VecNormalize` `clip_reward`).
const CLIP_REWARD: f64 = 10.0;

/// A [`RewardScaler`]'s saved state.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct RewardScalerBits {
    rms: (Vec<u64>, Vec<u64>, u64),
    returns: Vec<u64>,
}

/// The saved part of a [`PolicyValue`] that is not a network.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct HeadState {
    pub log_std: Vec<u32>,
    pub obs_rms: Option<(Vec<u64>, Vec<u64>, u64)>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reward_scaler: Option<RewardScalerBits>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exploration: Option<ExplorationBits>,
}

/// The log-probabilities of a batch of stored actions under the actor's output `out` (and,
/// for gSDE, its last hidden features `latent`: [`Cache::last_hidden`] of the same forward
/// pass; other heads ignore them), and the backward pass of a loss built from them and the
/// entropy, for one update's minibatch.
#[derive(Debug, Clone, Default)]
pub(crate) struct HeadBatch {
    scratch: HeadScratch,
}

impl HeadBatch {
    /// Scratch for minibatches of up to `rows` rows.
    pub fn new(head: &ActionHead, rows: usize) -> Self {
        Self { scratch: HeadScratch::new(head, rows) }
    }

    /// `log π(a|o)` of each row into `log_probs` (`rows`), from the actor's output `out`.
    pub fn log_probs(
        &mut self,
        head: &ActionHead,
        out: &[f32],
        latent: &[f32],
        actions: &[f32],
        log_probs: &mut [f32],
    ) {
        match head {
            ActionHead::Gaussian { log_std, .. } => diag_gaussian_log_prob(out, log_std, actions, log_probs),
            ActionHead::StateDependent { bounds, log_std, .. } => {
                let variances = &mut self.scratch.variances[..out.len()];
                sde_variance(latent, log_std, bounds.dim(), variances);
                sde_log_prob(out, variances, actions, log_probs);
            }
            ActionHead::Categorical { n } => {
                let rows = log_probs.len();
                let lp = &mut self.scratch.log_probs[..rows * n];
                categorical_log_probs(out, *n, lp);
                let idx = &mut self.scratch.indices[..rows];
                for (i, &a) in idx.iter_mut().zip(actions) {
                    *i = a as usize;
                }
                categorical_log_prob(lp, *n, idx, log_probs);
            }
        }
    }

    /// The mean entropy of the rows whose log-probabilities [`HeadBatch::log_probs`] last
    /// computed (`rows` of them); a Gaussian's is the same for every row.
    pub fn mean_entropy(&mut self, head: &ActionHead, rows: usize) -> f64 {
        match head {
            ActionHead::Gaussian { log_std, .. } => diag_gaussian_entropy(log_std) as f64,
            ActionHead::StateDependent { bounds, .. } => {
                let h = &mut self.scratch.entropies[..rows];
                sde_entropy(&self.scratch.variances[..rows * bounds.dim()], bounds.dim(), h);
                h.iter().map(|&v| v as f64).sum::<f64>() / rows as f64
            }
            ActionHead::Categorical { n } => {
                let h = &mut self.scratch.entropies[..rows];
                categorical_entropy(&self.scratch.log_probs[..rows * n], *n, h);
                h.iter().map(|&v| v as f64).sum::<f64>() / rows as f64
            }
        }
    }

    /// Backward of `L = Σ_i g_i log π(a_i|o_i) − ent_coef · mean_i H_i` (after
    /// [`HeadBatch::log_probs`] on the same rows): **writes** dL/d`out` (`rows × output_dim`)
    /// and **writes** dL/dlog σ into `grad_log_std` (Gaussian heads only). gSDE's features get
    /// no gradient (SB3 detaches them).
    #[allow(clippy::too_many_arguments)]
    pub fn backward(
        &mut self,
        head: &ActionHead,
        out: &[f32],
        latent: &[f32],
        actions: &[f32],
        grad_log_prob: &[f32],
        ent_coef: f32,
        grad_out: &mut [f32],
        grad_log_std: &mut [f32],
    ) {
        match head {
            ActionHead::Gaussian { log_std, .. } => {
                // H = Σ log σ_i + const for every row, so −c H adds −c to every ∂L/∂log σ_i.
                grad_log_std.fill(-ent_coef);
                diag_gaussian_log_prob_backward(out, log_std, actions, grad_log_prob, grad_out, grad_log_std);
            }
            ActionHead::StateDependent { bounds, log_std, .. } => {
                let (rows, d) = (grad_log_prob.len(), bounds.dim());
                // H depends on the state here, so its term joins log π's at σ(s)² row by row.
                let grad_entropy = &mut self.scratch.entropies[..rows];
                grad_entropy.fill(-ent_coef / rows as f32);
                let variances = &self.scratch.variances[..rows * d];
                let grad_variances = &mut self.scratch.grad_variances[..rows * d];
                sde_log_prob_backward(
                    out,
                    variances,
                    actions,
                    grad_log_prob,
                    if ent_coef == 0.0 { &[] } else { grad_entropy },
                    grad_out,
                    grad_variances,
                );
                grad_log_std.fill(0.0);
                sde_variance_backward(latent, log_std, d, grad_variances, grad_log_std);
            }
            ActionHead::Categorical { n } => {
                let rows = grad_log_prob.len();
                let grad_entropy = &mut self.scratch.entropies[..rows];
                grad_entropy.fill(-ent_coef / rows as f32);
                categorical_backward(
                    &self.scratch.log_probs[..rows * n],
                    *n,
                    &self.scratch.indices[..rows],
                    grad_log_prob,
                    if ent_coef == 0.0 { &[] } else { grad_entropy },
                    grad_out,
                );
            }
        }
    }
}

/// The gradient of the plain policy-gradient loss `L = −mean_t(w_t log π(a_t|s_t)) −
/// c_H mean_t H[π(·|s_t)]` over one batch, with its buffers (A2C: w = Â; REINFORCE: w = Ψ).
pub(crate) struct PolicyGradient {
    cache: Cache,
    head_batch: HeadBatch,
    log_probs: Vec<f32>,
    grad_log_probs: Vec<f32>,
    grad_out: Vec<f32>,
    /// ∂L/∂θ of the actor, after [`PolicyGradient::backward`].
    pub actor_grads: Vec<f32>,
    /// ∂L/∂log σ (empty for a categorical head), after [`PolicyGradient::backward`].
    pub log_std_grads: Vec<f32>,
    rows: usize,
}

impl PolicyGradient {
    /// Buffers for batches of up to `rows` rows (more rows grow them).
    pub fn new(nets: &PolicyValue, rows: usize) -> Self {
        let rows = rows.max(1);
        Self {
            cache: Cache::new(nets.actor.spec(), rows),
            head_batch: HeadBatch::new(&nets.head, rows),
            log_probs: vec![0.0; rows],
            grad_log_probs: vec![0.0; rows],
            grad_out: vec![0.0; rows * nets.head.output_dim()],
            actor_grads: vec![0.0; nets.actor.num_params()],
            log_std_grads: vec![0.0; nets.head.log_std().len()],
            rows,
        }
    }

    /// Writes ∂L/∂θ and ∂L/∂log σ for the batch of `obs` (`m × obs_dim`), the stored
    /// `actions` and their weights `w` (`m`); returns `−mean(w log π)` and the mean entropy.
    pub fn backward(
        &mut self,
        nets: &mut PolicyValue,
        obs: &[f32],
        actions: &[f32],
        w: &[f32],
        ent_coef: f32,
    ) -> (f64, f64) {
        let m = w.len();
        if m > self.rows {
            *self = Self::new(nets, m.next_power_of_two());
        }
        let out_dim = nets.head.output_dim();
        nets.actor.forward(obs, m, &mut self.cache);
        let (out, latent) = (self.cache.output(), self.cache.last_hidden());
        let log_probs = &mut self.log_probs[..m];
        self.head_batch.log_probs(&nets.head, out, latent, actions, log_probs);
        let inv_m = 1.0 / m as f32;
        let mut loss = 0.0f64;
        for ((g, &wt), &lp) in self.grad_log_probs[..m].iter_mut().zip(w).zip(log_probs.iter()) {
            loss -= (wt * lp) as f64;
            *g = -wt * inv_m;
        }
        let entropy = self.head_batch.mean_entropy(&nets.head, m);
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
        nets.actor.backward_write(&mut self.cache, grad_out, &mut self.actor_grads, None);
        (loss / m as f64, entropy)
    }
}

/// The [`crate::agent::OnPolicyAgent`] methods of an agent whose `nets` field is a
/// [`PolicyValue`], whose `rollout` field is its rollout and whose `rng` field samples its
/// actions: they only pass through (PPO, A2C, REINFORCE).
macro_rules! on_policy_nets_methods {
    () => {
        fn obs_dim(&self) -> usize {
            self.nets.obs_dim()
        }
        fn act_dim(&self) -> usize {
            self.nets.head.action_dim()
        }
        fn discrete_actions(&self) -> Option<usize> {
            self.nets.head.discrete_actions()
        }
        fn rollout_mut(&mut self) -> &mut crate::replay::RolloutBuffer {
            &mut self.rollout
        }
        fn prepare_observations(&mut self, obs: &[f64], out: &mut [f32], update_stats: bool) {
            self.nets.prepare_observations(obs, out, update_stats);
        }
        fn act(&mut self, obs: &[f32], actions: &mut [f32], log_probs: &mut [f32], values: &mut [f32]) {
            self.nets.act(obs, &mut self.rng, actions, log_probs, values);
        }
        fn predict_values(&self, obs: &[f32], out: &mut [f32]) {
            self.nets.predict_values(obs, out);
        }
        fn learning_rewards(&mut self, raw: &[f64], dones: &[bool], out: &mut [f32]) {
            self.nets.learning_rewards(raw, dones, out);
        }
        fn on_restart(&mut self) {
            self.nets.restart_episodes();
        }
        fn to_env_actions(&self, actions: &[f32], out: &mut [f64]) {
            self.nets.head.to_env_actions(actions, out);
        }
    };
}
pub(crate) use on_policy_nets_methods;

/// Writes `a` (in [−1, 1] units) clipped to [−1, 1] and mapped onto the box.
fn write_clipped(bounds: &ActionBox, a: &[f32], action: &mut [f64]) {
    for (i, out) in action.iter_mut().enumerate() {
        *out = bounds.unscale(i, a[i].clamp(-1.0, 1.0) as f64);
    }
}

/// Writes observations (`rows × dim`) as f32, normalized when `rms` is given.
pub(crate) fn prepare_obs(rms: Option<&RunningMeanStd>, obs: &[f64], out: &mut [f32]) {
    match rms {
        Some(r) => r.normalize(obs, out),
        None => out.iter_mut().zip(obs).for_each(|(o, v)| *o = *v as f32),
    }
}

/// The deterministic policy of a trained on-policy actor: the Gaussian's mean μ(o) (of the
/// normalized observation, when the agent normalizes; gSDE's too), clipped to [−1, 1] and
/// mapped onto the action box; or the most probable discrete action.
#[derive(Clone)]
pub struct OnPolicyPolicy {
    name: &'static str,
    actor: Mlp,
    obs_rms: Option<RunningMeanStd>,
    head: ActionHead,
    obs: Vec<f32>,
    out: Vec<f32>,
    /// A sampled action, in [−1, 1] units before clipping (or a discrete index).
    sampled: Vec<f32>,
    /// gSDE's acting cache (for the features z(s)) and exploration matrix, drawn afresh at
    /// every episode's first sampled action; made at the first one.
    gsde: Option<(Cache, ExplorationMatrices)>,
}

impl OnPolicyPolicy {
    /// The actor network.
    pub fn actor(&self) -> &Mlp {
        &self.actor
    }

    /// The action head.
    pub fn head(&self) -> &ActionHead {
        &self.head
    }
}

impl Policy for OnPolicyPolicy {
    fn name(&self) -> String {
        self.name.into()
    }
    fn act(&mut self, obs: &[f64], _state: &[f64], action: &mut [f64]) -> Result<(), EnvError> {
        check_observation(self.obs.len(), obs)?;
        prepare_obs(self.obs_rms.as_ref(), obs, &mut self.obs);
        self.actor.predict(&self.obs, 1, &mut self.out);
        match &self.head {
            ActionHead::Gaussian { bounds, .. } | ActionHead::StateDependent { bounds, .. } => {
                write_clipped(bounds, &self.out, action);
            }
            ActionHead::Categorical { .. } => {
                // The first of equal maxima, as torch.argmax.
                let best = self
                    .out
                    .iter()
                    .enumerate()
                    .fold((0, f32::NEG_INFINITY), |(bi, bv), (i, &v)| if v > bv { (i, v) } else { (bi, bv) })
                    .0;
                action[0] = best as f64;
            }
        }
        Ok(())
    }

    /// A draw from π: the Gaussian (state-dependent under gSDE) clipped to the box, as SB3
    /// clips a sampled action, or a categorical draw from the logits.
    fn act_sampled(
        &mut self,
        obs: &[f64],
        _state: &[f64],
        action: &mut [f64],
        rng: &mut Pcg64Mcg,
    ) -> Result<(), EnvError> {
        check_observation(self.obs.len(), obs)?;
        prepare_obs(self.obs_rms.as_ref(), obs, &mut self.obs);
        match &self.head {
            ActionHead::Gaussian { bounds, log_std } => {
                self.actor.predict(&self.obs, 1, &mut self.out);
                diag_gaussian_sample(&self.out, log_std, rng, &mut self.sampled);
                write_clipped(bounds, &self.sampled, action);
            }
            ActionHead::StateDependent { bounds, features, log_std } => {
                let d = bounds.dim();
                let (cache, exploration) = self.gsde.get_or_insert_with(|| {
                    (Cache::new(self.actor.spec(), 1), ExplorationMatrices::new(1, *features, d))
                });
                self.actor.forward(&self.obs, 1, cache);
                let matrix = exploration.for_acting(log_std, rng);
                sde_sample(cache.output(), cache.last_hidden(), matrix, d, &mut self.sampled);
                write_clipped(bounds, &self.sampled, action);
            }
            ActionHead::Categorical { n } => {
                self.actor.predict(&self.obs, 1, &mut self.out);
                categorical_log_probs(&self.out, *n, &mut self.sampled);
                let mut index = [0usize];
                categorical_sample(&self.sampled, *n, rng, &mut index);
                action[0] = index[0] as f64;
            }
        }
        Ok(())
    }

    fn reset(&mut self, _seed: Option<u64>) {
        if let Some((_, exploration)) = self.gsde.as_mut() {
            exploration.end_rollout();
        }
    }

    fn network(&self) -> Option<crate::export::Network> {
        use crate::export::{Head, Network, ObsNorm};
        let head = match &self.head {
            ActionHead::Gaussian { .. } | ActionHead::StateDependent { .. } => Head::ClippedMean,
            ActionHead::Categorical { .. } => Head::Argmax { n: self.out.len(), dueling: false },
        };
        let mut net = Network::from_mlp(&self.actor, head);
        net.obs_norm = self.obs_rms.as_ref().map(ObsNorm::from_stats);
        Some(net)
    }
}

#[cfg(test)]
mod tests {
    use super::{ActionHead, HeadBatch, RewardScaler};
    use crate::env::Space;
    use rand::{Rng, SeedableRng};

    /// `Σ_i g_i log π(a_i|o_i) − c · mean_i H_i` of gSDE's head, as [`HeadBatch::backward`]
    /// differentiates it.
    fn sde_loss(head: &ActionHead, out: &[f32], latent: &[f32], actions: &[f32], g: &[f32], c: f32) -> f64 {
        let rows = g.len();
        let mut batch = HeadBatch::new(head, rows);
        let mut log_probs = vec![0.0; rows];
        batch.log_probs(head, out, latent, actions, &mut log_probs);
        let entropy = batch.mean_entropy(head, rows);
        log_probs.iter().zip(g).map(|(&lp, &gi)| (gi * lp) as f64).sum::<f64>() - c as f64 * entropy
    }

    #[test]
    fn the_sde_head_backward_matches_finite_differences() {
        // The entropy bonus is on (c ≠ 0), so its gradient through σ(s)² is checked too.
        let (rows, features, d, c) = (6, 4, 2, 0.3f32);
        let space = Space::Box { low: vec![-1.0; d], high: vec![1.0; d] };
        let mut head = ActionHead::state_dependent(&space, -0.5, features).unwrap();
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(11);
        let mut uniform =
            |n: usize, scale: f32| -> Vec<f32> { (0..n).map(|_| rng.random_range(-scale..scale)).collect() };
        let latent = uniform(rows * features, 1.0);
        let out = uniform(rows * d, 0.5);
        let actions = uniform(rows * d, 1.0);
        let g = uniform(rows, 1.0);
        head.log_std_mut().iter_mut().zip(uniform(features * d, 0.4)).for_each(|(l, x)| *l += x);

        let mut batch = HeadBatch::new(&head, rows);
        let mut log_probs = vec![0.0; rows];
        batch.log_probs(&head, &out, &latent, &actions, &mut log_probs);
        let (mut grad_out, mut grad_log_std) = (vec![0.0; rows * d], vec![f32::NAN; features * d]);
        batch.backward(&head, &out, &latent, &actions, &g, c, &mut grad_out, &mut grad_log_std);

        let h = 1e-3f32;
        let check = |analytic: f32, plus: f64, minus: f64, what: &str| {
            let numeric = (plus - minus) / (2.0 * h as f64);
            let tol = 2e-3 * numeric.abs().max(1.0);
            assert!((analytic as f64 - numeric).abs() <= tol, "{what}: {analytic} against {numeric}");
        };
        for i in 0..out.len() {
            let (mut up, mut down) = (out.clone(), out.clone());
            up[i] += h;
            down[i] -= h;
            let (lp, lm) = (
                sde_loss(&head, &up, &latent, &actions, &g, c),
                sde_loss(&head, &down, &latent, &actions, &g, c),
            );
            check(grad_out[i], lp, lm, &format!("dL/dμ[{i}]"));
        }
        for (i, &analytic) in grad_log_std.iter().enumerate() {
            let (mut up, mut down) = (head.clone(), head.clone());
            up.log_std_mut()[i] += h;
            down.log_std_mut()[i] -= h;
            let (lp, lm) = (
                sde_loss(&up, &out, &latent, &actions, &g, c),
                sde_loss(&down, &out, &latent, &actions, &g, c),
            );
            check(analytic, lp, lm, &format!("dL/dlog σ[{i}]"));
        }
    }

    #[test]
    fn reward_scaling_matches_sb3_vec_normalize() {
        // tools/make_vecnormalize_fixtures.py: two copies through SB3's VecNormalize.
        let path = format!("{}/../../tests/fixtures/vecnormalize/rewards.json", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        let f: serde_json::Value = serde_json::from_str(&text).unwrap();
        let rows = |k: &str| -> Vec<Vec<serde_json::Value>> {
            f[k].as_array().unwrap().iter().map(|r| r.as_array().unwrap().clone()).collect()
        };
        let (raw, dones, scaled) = (rows("raw"), rows("dones"), rows("scaled"));
        let mut scaler = RewardScaler::new(2, f["gamma"].as_f64().unwrap());
        for t in 0..raw.len() {
            let r: Vec<f64> = raw[t].iter().map(|v| v.as_f64().unwrap()).collect();
            let d: Vec<bool> = dones[t].iter().map(|v| v.as_bool().unwrap()).collect();
            let mut out = [0.0f32; 2];
            scaler.scale(&r, &d, &mut out);
            for e in 0..2 {
                let want = scaled[t][e].as_f64().unwrap();
                assert!(
                    (out[e] as f64 - want).abs() <= 1e-5 * want.abs().max(1.0),
                    "step {t}, copy {e}: {} vs {want}",
                    out[e]
                );
            }
        }
    }
}
