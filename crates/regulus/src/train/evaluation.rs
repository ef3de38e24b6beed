//! A trained run scored over whole episodes, acting deterministically or sampling from the
//! policy: what `regulus eval` prints and Python's `regulus.evaluate` returns, from one place
//! so the two agree to the bit.

use super::{mean_std, TrainError};
use crate::env::Env;
use crate::policy::{run_episodes, EpisodeResults, Policy, Sampled};
use serde::Serialize;
use std::path::Path;

/// The scores of `episodes` episodes, episode k from the reset seeded `seed + k` (as the
/// training loop's evaluations), its sampled actions (when not deterministic) drawn from
/// that seed too.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// The env id.
    pub env: String,
    /// The agent (or policy) evaluated.
    pub agent: String,
    /// Mean of `returns`.
    pub mean_return: f64,
    /// Population standard deviation of `returns`.
    pub std_return: f64,
    /// Each episode's return.
    pub returns: Vec<f64>,
    /// Each episode's length in steps.
    pub lengths: Vec<usize>,
    /// Mean of `lengths`.
    pub mean_length: f64,
    /// Whether the policy acted deterministically (else each action was sampled from it).
    pub deterministic: bool,
    /// The share of episodes that reached the goal, on tasks with one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub success_rate: Option<f64>,
}

impl Evaluation {
    /// Scores `policy` on `env` (named `env_id`, the policy `agent`), acting
    /// deterministically or, when not, sampling each action ([`Policy::act_sampled`]).
    pub fn run(
        env_id: &str,
        agent: &str,
        env: &mut dyn Env,
        policy: &mut dyn Policy,
        episodes: usize,
        seed: u64,
        deterministic: bool,
    ) -> Result<Evaluation, TrainError> {
        if episodes == 0 {
            return Err(TrainError::Config("episodes must be at least 1".into()));
        }
        let EpisodeResults { returns, lengths, success_rate } = if deterministic {
            run_episodes(env, policy, episodes, seed)?
        } else {
            run_episodes(env, &mut Sampled::new(policy), episodes, seed)?
        };
        let (mean_return, std_return) = mean_std(&returns);
        let mean_length = lengths.iter().sum::<usize>() as f64 / lengths.len() as f64;
        Ok(Evaluation {
            env: env_id.to_string(),
            agent: agent.to_string(),
            mean_return,
            std_return,
            returns,
            lengths,
            mean_length,
            deterministic,
            success_rate,
        })
    }
}

/// Scores the trained policy of the run directory `dir` on its own env.
pub fn evaluate_run(
    dir: &Path,
    episodes: usize,
    seed: u64,
    deterministic: bool,
) -> Result<Evaluation, TrainError> {
    let super::run::TrainedRun { mut policy, mut env, config } = super::run::load_policy(dir)?;
    Evaluation::run(
        &config.env,
        config.agent.name(),
        env.as_mut(),
        policy.as_mut(),
        episodes,
        seed,
        deterministic,
    )
}
