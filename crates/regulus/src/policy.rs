//! Everything that acts is a [`Policy`]: random, zero, LQR, a trained actor, the hybrid — so
//! every evaluation and study can compare any of them on the same env. This module also runs
//! policies: whole recorded episodes ([`rollout`]) and batches of scored ones
//! ([`run_episodes`]). It depends on `env/` only, so `control/`, `agent/` and `study/` all
//! build on it.

use crate::env::{Action, Env, EnvError, Space};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

/// Maps what an env shows to an action.
///
/// The action buffer has the action space's dimension; for a `Discrete` space it has length 1
/// and holds the index as `f64` (see [`to_env_action`]). Continuous actions are in the env's
/// action units (for regulus's plant envs, [-1, 1]).
pub trait Policy: Send {
    /// A short name for tables and legends.
    fn name(&self) -> String;
    /// Writes the action for observation `obs` and raw plant state `state` into `action`.
    fn act(&mut self, obs: &[f64], state: &[f64], action: &mut [f64]) -> Result<(), EnvError>;
    /// Writes an action drawn from the policy's own distribution, as Stable-Baselines3's
    /// `predict(deterministic=False)`: SAC's squashed Gaussian, PPO's and A2C's Gaussian
    /// (clipped to the box), categorical or gSDE actions, DQN's ε-greedy choice with its
    /// final ε. The default is [`Policy::act`]: a policy with no distribution (LQR, the
    /// actors of TD3 and DDPG, whose noise is for training only, as in SB3) acts as always.
    fn act_sampled(
        &mut self,
        obs: &[f64],
        state: &[f64],
        action: &mut [f64],
        _rng: &mut Pcg64Mcg,
    ) -> Result<(), EnvError> {
        self.act(obs, state, action)
    }
    /// Called at the start of every episode (for policies with internal state or noise).
    fn reset(&mut self, _seed: Option<u64>) {}
    /// The policy as a network description for `regulus export`, where it is one (the
    /// trained agents' deterministic policies); `None` (the default) for anything else.
    fn network(&self) -> Option<crate::export::Network> {
        None
    }
}

/// A policy that acts on observations normalized by fixed statistics (a run trained with
/// `loop.normalize_observations`): `clip((o − μ) / √(σ² + 10⁻⁸), ±10)`, then `inner`.
pub struct NormalizedPolicy {
    inner: Box<dyn Policy>,
    stats: crate::env::RunningMeanStd,
    buffer: Vec<f64>,
}

impl NormalizedPolicy {
    /// `inner` behind the normalization by `stats`.
    pub fn new(inner: Box<dyn Policy>, stats: crate::env::RunningMeanStd) -> Self {
        Self { inner, stats, buffer: Vec::new() }
    }
}

impl NormalizedPolicy {
    /// The inner policy's action for the normalized `obs`, sampled when `rng` is given.
    fn normalized(
        &mut self,
        obs: &[f64],
        state: &[f64],
        action: &mut [f64],
        rng: Option<&mut Pcg64Mcg>,
    ) -> Result<(), EnvError> {
        check_observation(self.stats.mean().len(), obs)?;
        self.buffer.clear();
        self.buffer.extend(obs.iter().enumerate().map(|(i, &o)| self.stats.normalize_value(i, o) as f64));
        act_maybe_sampled(self.inner.as_mut(), &self.buffer, state, action, rng)
    }
}

/// `policy`'s action ([`Policy::act`]), or one drawn from it when `rng` is given
/// ([`Policy::act_sampled`]): for policies that wrap others.
pub fn act_maybe_sampled(
    policy: &mut dyn Policy,
    obs: &[f64],
    state: &[f64],
    action: &mut [f64],
    rng: Option<&mut Pcg64Mcg>,
) -> Result<(), EnvError> {
    match rng {
        Some(rng) => policy.act_sampled(obs, state, action, rng),
        None => policy.act(obs, state, action),
    }
}

impl Policy for NormalizedPolicy {
    fn name(&self) -> String {
        self.inner.name()
    }
    fn act(&mut self, obs: &[f64], state: &[f64], action: &mut [f64]) -> Result<(), EnvError> {
        self.normalized(obs, state, action, None)
    }
    fn act_sampled(
        &mut self,
        obs: &[f64],
        state: &[f64],
        action: &mut [f64],
        rng: &mut Pcg64Mcg,
    ) -> Result<(), EnvError> {
        self.normalized(obs, state, action, Some(rng))
    }
    fn reset(&mut self, seed: Option<u64>) {
        self.inner.reset(seed);
    }
    fn network(&self) -> Option<crate::export::Network> {
        let mut net = self.inner.network()?;
        if net.obs_norm.is_some() {
            return None;
        }
        net.obs_norm = Some(crate::export::ObsNorm::from_stats(&self.stats));
        Some(net)
    }
}

/// A policy that acts by sampling ([`Policy::act_sampled`]), its draws seeded afresh by
/// every episode's seed, so an episode's actions depend on its seed alone.
pub struct Sampled<'p> {
    inner: &'p mut dyn Policy,
    rng: Pcg64Mcg,
}

impl<'p> Sampled<'p> {
    /// `inner`, sampling; before the first reset its draws come from seed 0.
    pub fn new(inner: &'p mut dyn Policy) -> Self {
        Self { inner, rng: sampling_rng(0) }
    }
}

/// The generator of a policy's sampled actions for `seed` (an episode's, or one a user
/// sets): the seed mixed with a constant, so the draws are not the env's from the same seed.
pub fn sampling_rng(seed: u64) -> Pcg64Mcg {
    Pcg64Mcg::seed_from_u64(seed ^ 0x5eed_ac75)
}

impl Policy for Sampled<'_> {
    fn name(&self) -> String {
        self.inner.name()
    }
    fn act(&mut self, obs: &[f64], state: &[f64], action: &mut [f64]) -> Result<(), EnvError> {
        self.inner.act_sampled(obs, state, action, &mut self.rng)
    }
    fn reset(&mut self, seed: Option<u64>) {
        self.inner.reset(seed);
        self.rng = sampling_rng(seed.unwrap_or(0));
    }
}

/// Checks that an observation has the width a policy was built for (a policy loaded for
/// another env is the usual cause).
pub fn check_observation(expected: usize, obs: &[f64]) -> Result<(), EnvError> {
    if obs.len() == expected {
        return Ok(());
    }
    Err(EnvError::InvalidAction(format!(
        "the policy takes {expected} observation values, the env gives {}",
        obs.len()
    )))
}

/// Interprets an action buffer for `space` as an [`Action`].
pub fn to_env_action<'a>(space: &Space, action: &'a [f64]) -> Action<'a> {
    match space {
        Space::Discrete { .. } => Action::Discrete(action[0].max(0.0) as usize),
        Space::Box { .. } => Action::Continuous(action),
    }
}

/// Always the action 0 (for `Discrete` spaces, the index 0).
#[derive(Debug, Clone, Default)]
pub struct ZeroPolicy;

impl Policy for ZeroPolicy {
    fn name(&self) -> String {
        "zero".into()
    }
    fn act(&mut self, _obs: &[f64], _state: &[f64], action: &mut [f64]) -> Result<(), EnvError> {
        action.fill(0.0);
        Ok(())
    }
}

/// Uniform draws from the action space, from its own seeded generator.
#[derive(Debug, Clone)]
pub struct RandomPolicy {
    space: Space,
    rng: Pcg64Mcg,
}

impl RandomPolicy {
    /// A random policy over `space`, seeded with `seed`.
    pub fn new(space: Space, seed: u64) -> Self {
        Self { space, rng: Pcg64Mcg::seed_from_u64(seed) }
    }
}

impl Policy for RandomPolicy {
    fn name(&self) -> String {
        "random".into()
    }
    fn act(&mut self, _obs: &[f64], _state: &[f64], action: &mut [f64]) -> Result<(), EnvError> {
        self.space.sample(&mut self.rng, action);
        Ok(())
    }
    fn reset(&mut self, seed: Option<u64>) {
        if let Some(seed) = seed {
            self.rng = Pcg64Mcg::seed_from_u64(seed);
        }
    }
}

/// One recorded step of a [`rollout`].
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    /// Step number, from 1.
    pub step: usize,
    /// Time after the step, seconds.
    pub time: f64,
    /// Raw plant state after the step.
    pub state: Vec<f64>,
    /// Physical action applied during the step.
    pub action: Vec<f64>,
    /// Reward of the step.
    pub reward: f64,
    /// The step terminated the episode.
    pub terminated: bool,
    /// The step truncated the episode.
    pub truncated: bool,
    /// The env's `is_success` after the step (tasks with a goal).
    pub is_success: Option<bool>,
    /// Whether a safety filter corrected the step's action (`None` without a shield).
    pub shield_corrected: Option<bool>,
}

/// A recorded episode: the initial state and one [`Transition`] per step.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Raw plant state after the reset.
    pub initial_state: Vec<f64>,
    /// The steps.
    pub steps: Vec<Transition>,
}

impl Trajectory {
    /// Sum of the rewards.
    pub fn total_reward(&self) -> f64 {
        self.steps.iter().map(|s| s.reward).sum()
    }

    /// Whether the episode ended at the task's goal (`None` for tasks without one).
    pub fn is_success(&self) -> Option<bool> {
        self.steps.last().and_then(|s| s.is_success)
    }
}

/// What [`run_episodes`] measured.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeResults {
    /// The return of each episode.
    pub returns: Vec<f64>,
    /// The length of each episode in steps (shorter than the horizon when it terminated).
    pub lengths: Vec<usize>,
    /// The share of episodes that ended at the task's goal, for tasks with one.
    pub success_rate: Option<f64>,
}

/// `episodes` whole episodes of `policy`, episode k from the reset seeded `first_seed + k`
/// (the policy's generator reseeded alike). Nothing is recorded per step, so the training
/// loop's periodic evaluations ([`crate::train::evaluate`]) cost no allocation per step.
pub fn run_episodes(
    env: &mut dyn Env,
    policy: &mut dyn Policy,
    episodes: usize,
    first_seed: u64,
) -> Result<EpisodeResults, EnvError> {
    // Each episode's return and length are kept.
    crate::memory::check(episodes as u64, 16, || format!("{episodes} episodes' returns and lengths"))
        .map_err(|e| EnvError::InvalidConfig(e.to_string()))?;
    let space = env.action_space().clone();
    let mut action = vec![0.0; space.dim()];
    let mut obs = Vec::new();
    let mut returns = Vec::with_capacity(episodes);
    let mut lengths = Vec::with_capacity(episodes);
    let mut successes = Vec::new();
    for k in 0..episodes as u64 {
        let seed = Some(first_seed.wrapping_add(k));
        let (first, _) = env.reset(seed, &crate::env::ResetOptions::default())?;
        obs.clear();
        obs.extend_from_slice(first);
        policy.reset(seed);
        let (mut total, mut length) = (0.0, 0);
        loop {
            policy.act(&obs, env.state(), &mut action)?;
            let step = env.step(to_env_action(&space, &action))?;
            total += step.reward;
            length += 1;
            obs.copy_from_slice(step.obs);
            if step.terminated || step.truncated {
                successes.extend(step.info.is_success);
                break;
            }
        }
        returns.push(total);
        lengths.push(length);
    }
    let success_rate = (!successes.is_empty())
        .then(|| successes.iter().filter(|s| **s).count() as f64 / successes.len() as f64);
    Ok(EpisodeResults { returns, lengths, success_rate })
}

/// Runs `policy` in `env` for at most `max_steps` steps or until the episode ends, from a
/// reset with `seed` and `options`.
pub fn rollout(
    env: &mut dyn Env,
    policy: &mut dyn Policy,
    max_steps: usize,
    seed: Option<u64>,
    options: &crate::env::ResetOptions,
) -> Result<Trajectory, EnvError> {
    let (obs, _) = env.reset(seed, options)?;
    let mut obs = obs.to_vec();
    let initial_state = env.state().to_vec();
    policy.reset(seed);
    let space = env.action_space().clone();
    let mut action = vec![0.0; space.dim()];
    let mut steps = Vec::with_capacity(max_steps.min(100_000));
    for k in 1..=max_steps {
        policy.act(&obs, env.state(), &mut action)?;
        let step = env.step(to_env_action(&space, &action))?;
        obs.copy_from_slice(step.obs);
        let (reward, terminated, truncated) = (step.reward, step.terminated, step.truncated);
        let is_success = step.info.is_success;
        let shield_corrected = step.info.shield.map(|c| c.corrected);
        steps.push(Transition {
            step: k,
            time: k as f64 * env.dt(),
            state: env.state().to_vec(),
            action: env.applied_action().to_vec(),
            reward,
            terminated,
            truncated,
            is_success,
            shield_corrected,
        });
        if terminated || truncated {
            break;
        }
    }
    Ok(Trajectory { initial_state, steps })
}
