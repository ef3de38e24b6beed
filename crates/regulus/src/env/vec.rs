//! N copies of an env stepped together.
//!
//! **Autoreset rule (same-step, as Stable-Baselines3's `VecEnv`):** when copy i terminates or
//! is truncated in a `step`, it is reset at once within that same call. The returned
//! observation row i is then the *first observation of the new episode*, while `reward`,
//! `terminated` and `truncated` still describe the step that ended the old one; the last
//! observation of the old episode is kept in [`VecEnv::final_observation`] (needed to
//! bootstrap a value target on truncation). Copy i is seeded with `seed + i` on a seeded
//! reset, as Gymnasium's vector envs do; autoresets continue each copy's own generator.

use super::{Action, Env, EnvError, ResetOptions, Space};

/// A batch of envs with the same spaces.
pub struct VecEnv {
    envs: Vec<Box<dyn Env>>,
    obs_dim: usize,
    observations: Vec<f64>,
    final_observations: Vec<f64>,
    rewards: Vec<f64>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    corrected: Vec<bool>,
    ended: Vec<bool>,
}

/// What one [`VecEnv::step`] returns; row i of `observations` belongs to copy i.
#[derive(Debug, Clone, Copy)]
pub struct VecStep<'a> {
    /// Observations, row-major `num_envs × obs_dim` (after autoreset where an episode ended).
    pub observations: &'a [f64],
    /// Rewards.
    pub rewards: &'a [f64],
    /// Terminated flags.
    pub terminated: &'a [bool],
    /// Truncated flags.
    pub truncated: &'a [bool],
    /// Whether a safety filter corrected the copy's action ([`Info::shield`](super::Info)).
    pub corrected: &'a [bool],
}

impl VecEnv {
    /// Builds a batch from envs that share observation and action spaces.
    pub fn new(envs: Vec<Box<dyn Env>>) -> Result<Self, EnvError> {
        let first = envs
            .first()
            .ok_or_else(|| EnvError::InvalidConfig("a vector env needs at least one env".into()))?;
        if envs.iter().any(|e| {
            e.observation_space() != first.observation_space() || e.action_space() != first.action_space()
        }) {
            return Err(EnvError::InvalidConfig(
                "every env of a vector env must have the same spaces".into(),
            ));
        }
        let n = envs.len();
        let obs_dim = first.observation_space().dim();
        Ok(Self {
            obs_dim,
            observations: vec![0.0; n * obs_dim],
            final_observations: vec![0.0; n * obs_dim],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            corrected: vec![false; n],
            ended: vec![false; n],
            envs,
        })
    }

    /// Number of copies.
    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// The observation space of one copy.
    pub fn observation_space(&self) -> &Space {
        self.envs[0].observation_space()
    }

    /// The action space of one copy.
    pub fn action_space(&self) -> &Space {
        self.envs[0].action_space()
    }

    /// The copies.
    pub fn envs(&self) -> &[Box<dyn Env>] {
        &self.envs
    }

    /// Resets every copy (copy i with `seed + i` when seeded); returns the observations.
    pub fn reset(&mut self, seed: Option<u64>) -> Result<&[f64], EnvError> {
        let d = self.obs_dim;
        for (i, env) in self.envs.iter_mut().enumerate() {
            let (obs, _) = env.reset(seed.map(|s| s.wrapping_add(i as u64)), &ResetOptions::default())?;
            self.observations[i * d..(i + 1) * d].copy_from_slice(obs);
        }
        self.ended.fill(false);
        Ok(&self.observations)
    }

    /// Steps every copy with its action; see the module docs for the autoreset rule.
    pub fn step(&mut self, actions: &[Action<'_>]) -> Result<VecStep<'_>, EnvError> {
        if actions.len() != self.envs.len() {
            return Err(EnvError::InvalidAction(format!(
                "{} actions for {} envs: give one per env",
                actions.len(),
                self.envs.len()
            )));
        }
        let d = self.obs_dim;
        for (i, (env, action)) in self.envs.iter_mut().zip(actions).enumerate() {
            let step = env.step(*action)?;
            self.rewards[i] = step.reward;
            self.terminated[i] = step.terminated;
            self.truncated[i] = step.truncated;
            self.corrected[i] = step.info.shield.is_some_and(|c| c.corrected);
            let row = i * d..(i + 1) * d;
            if step.terminated || step.truncated {
                self.final_observations[row.clone()].copy_from_slice(step.obs);
                let (obs, _) = env.reset(None, &ResetOptions::default())?;
                self.observations[row].copy_from_slice(obs);
                self.ended[i] = true;
            } else {
                self.observations[row].copy_from_slice(step.obs);
                self.ended[i] = false;
            }
        }
        Ok(VecStep {
            observations: &self.observations,
            rewards: &self.rewards,
            terminated: &self.terminated,
            truncated: &self.truncated,
            corrected: &self.corrected,
        })
    }

    /// The last observation of the episode copy i ended in the latest step, if it ended.
    pub fn final_observation(&self, i: usize) -> Option<&[f64]> {
        self.ended
            .get(i)
            .copied()
            .unwrap_or(false)
            .then(|| &self.final_observations[i * self.obs_dim..(i + 1) * self.obs_dim])
    }
}
