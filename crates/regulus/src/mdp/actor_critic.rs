//! The slides' Algorithm 3, "Simple Actor-Critic", on a finite MDP with tables: a softmax
//! policy π_θ(a|s) ∝ exp θ(s, a) and a Q table Q_w(s, a), one update of each per step:
//!
//! ```text
//! 1: θ ← 0, w ← 0                                     (π uniform, Q = 0)
//! 2: s ← start;  a ~ π_θ(·|s)
//! 3: for t = 1 … T
//! 4:     r, s′ ← sample(s, a);  a′ ~ π_θ(·|s′)
//! 5:     θ(s, ·) ← θ(s, ·) + α_θ Q_w(s, a) ∇_θ log π_θ(a|s)     ∇ = e_a − π_θ(·|s)
//! 6:     δ ← r + γ Q_w(s′, a′) − Q_w(s, a)                   (δ = r − Q_w(s, a) at a terminal s′)
//! 7:     w(s, a) ← w(s, a) + α_w δ
//! 8:     s, a ← s′, a′
//! ```
//!
//! It is the tabular twin of [`crate::agent::qac`] (the same updates through networks, for
//! env observations): with one-hot features and no bias, that agent's linear networks are
//! these tables. Here they are tables exactly, so that no bias couples the states.
//!
//! Where the slides are silent:
//! - after a terminal step, or after `max_steps` steps (truncation: that last target has
//!   bootstrapped), the next episode starts, at the MDP's start state or, with
//!   `exploring_starts`, at a uniformly drawn non-terminal state, with a ~ π_θ;
//! - the step sizes are constant or fall linearly to 0 over the T steps (`schedule`); the
//!   linear fall averages the critic's sampling noise out at the end, as Robbins–Monro
//!   step sizes do.
//!
//! The learned policy is the actor's: π(s) = argmax_a θ(s, a). The critic's greedy policy,
//! argmax_a Q_w(s, a), is reported next to it.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use super::tabular::episodes_can_start;
use super::{Mdp, MdpError, QTable, Solution};

/// How the two step sizes change over the run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RateSchedule {
    /// α_θ and α_w as given, every step.
    Constant,
    /// α·(1 − t/T) at step t of T (Stable-Baselines3's linear schedule).
    #[default]
    Linear,
}

/// Settings of the tabular simple actor-critic; the defaults are the ones measured on the
/// slides' gridworld (BENCHMARKS.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActorCriticConfig {
    /// Env steps T over all episodes. Default 20 000.
    pub steps: usize,
    /// Steps after which an episode is truncated. Default 200.
    pub max_steps: usize,
    /// α_θ of the actor's step (line 5), > 0. Default 0.5.
    pub actor_learning_rate: f64,
    /// α_w of the critic's step (line 7), in (0, 1]. Default 0.1.
    pub critic_learning_rate: f64,
    /// Default: linear to 0.
    pub schedule: RateSchedule,
    /// Start each episode at a uniformly drawn non-terminal state instead of the MDP's start
    /// (so that every state keeps being visited once the policy settles). Default true.
    pub exploring_starts: bool,
    /// Seed of the `Pcg64Mcg` generator. Default 0.
    pub seed: u64,
}

impl Default for ActorCriticConfig {
    fn default() -> Self {
        Self {
            steps: 20_000,
            max_steps: 200,
            actor_learning_rate: 0.5,
            critic_learning_rate: 0.1,
            schedule: RateSchedule::Linear,
            exploring_starts: true,
            seed: 0,
        }
    }
}

/// What the tabular simple actor-critic learned.
#[derive(Clone, Debug, PartialEq)]
pub struct ActorCriticResult {
    /// The critic's Q_w, V(s) = Σ_a π_θ(a|s) Q_w(s, a) (the value of the actor's own
    /// stochastic policy as the critic sees it) and the actor's greedy policy argmax_a θ(s, a).
    pub solution: Solution,
    /// The actor's preferences θ(s, a) (the logits of π_θ).
    pub preferences: QTable,
    /// The critic's greedy policy argmax_a Q_w(s, a).
    pub critic_policy: Vec<Option<usize>>,
    /// The undiscounted sum of rewards of every finished or truncated episode.
    pub episode_returns: Vec<f64>,
}

/// π_θ(·|s) into `out` (a softmax of the preferences, shifted by their max so that exp()
/// stays finite).
fn softmax(theta: &[f64], out: &mut Vec<f64>) {
    let max = theta.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    out.clear();
    out.extend(theta.iter().map(|&z| (z - max).exp()));
    let total: f64 = out.iter().sum();
    out.iter_mut().for_each(|p| *p /= total);
}

fn sample(probs: &[f64], rng: &mut Pcg64Mcg) -> usize {
    let mut u: f64 = rng.random();
    for (a, &p) in probs.iter().enumerate() {
        u -= p;
        if u < 0.0 {
            return a;
        }
    }
    probs.len() - 1
}

/// Runs the slides' Algorithm 3 on `mdp` from samples only ([`Mdp::sample`]).
pub fn simple_actor_critic(mdp: &Mdp, config: &ActorCriticConfig) -> Result<ActorCriticResult, MdpError> {
    validate(mdp, config)?;
    let gamma = mdp.gamma();
    let mut rng = Pcg64Mcg::seed_from_u64(config.seed);
    let mut theta = QTable::filled(mdp, 0.0);
    let mut q = QTable::filled(mdp, 0.0);
    let non_terminal: Vec<usize> = (0..mdp.n_states()).filter(|&s| !mdp.is_terminal(s)).collect();
    let start = |rng: &mut Pcg64Mcg| match (config.exploring_starts, mdp.start()) {
        (false, Some(s)) => s,
        _ => non_terminal[rng.random_range(0..non_terminal.len())],
    };
    let (mut pi, mut pi_next) = (Vec::new(), Vec::new());
    let mut episode_returns = Vec::new();
    let (mut ret, mut elapsed) = (0.0, 0);

    // Line 2.
    let mut s = start(&mut rng);
    softmax(theta.row(s), &mut pi);
    let mut a = sample(&pi, &mut rng);
    for t in 0..config.steps {
        let fall = match config.schedule {
            RateSchedule::Constant => 1.0,
            RateSchedule::Linear => 1.0 - t as f64 / config.steps as f64,
        };
        // Line 4; a new episode begins after a terminal or truncated step.
        let (next, r) = mdp.sample(s, a, &mut rng);
        ret += r;
        elapsed += 1;
        let terminal = mdp.is_terminal(next);
        let ends = terminal || elapsed == config.max_steps;
        let s2 = if ends { start(&mut rng) } else { next };
        // π_θ(·|s) before this step's actor update, for line 5.
        softmax(theta.row(s), &mut pi);
        let q_sa = q.row(s)[a];
        softmax(theta.row(s2), &mut pi_next);
        let a2 = sample(&pi_next, &mut rng);
        // Line 6: a truncated step bootstraps on its own next state, whose a′ is drawn apart
        // from the next episode's first action.
        let bootstrap = if terminal {
            0.0
        } else if ends {
            softmax(theta.row(next), &mut pi_next);
            q.row(next)[sample(&pi_next, &mut rng)]
        } else {
            q.row(next)[a2]
        };
        let delta = r + gamma * bootstrap - q_sa;
        // Line 5: ∇_θ(s,·) log π_θ(a|s) = e_a − π_θ(·|s).
        let step = config.actor_learning_rate * fall * q_sa;
        for (b, (th, p)) in theta.row_mut(s).iter_mut().zip(&pi).enumerate() {
            *th += step * (if b == a { 1.0 } else { 0.0 } - p);
        }
        // Line 7.
        q.row_mut(s)[a] += config.critic_learning_rate * fall * delta;
        if ends {
            episode_returns.push(ret);
            (ret, elapsed) = (0.0, 0);
        }
        // Line 8.
        (s, a) = (s2, a2);
    }

    let values = (0..mdp.n_states())
        .map(|s| {
            if mdp.is_terminal(s) {
                return 0.0;
            }
            softmax(theta.row(s), &mut pi);
            pi.iter().zip(q.row(s)).map(|(p, v)| p * v).sum()
        })
        .collect();
    let critic_policy = q.greedy_policy();
    let policy = theta.greedy_policy();
    Ok(ActorCriticResult {
        solution: Solution { values, q, policy },
        preferences: theta,
        critic_policy,
        episode_returns,
    })
}

fn validate(mdp: &Mdp, config: &ActorCriticConfig) -> Result<(), MdpError> {
    let positive = |name: &'static str, value: f64, at_most_one: bool| {
        if value.is_finite() && value > 0.0 && (!at_most_one || value <= 1.0) {
            Ok(())
        } else {
            Err(MdpError::InvalidParameter {
                name,
                value,
                expected: if at_most_one {
                    "the critic's step size must be a number in (0, 1] (e.g. 0.1)"
                } else {
                    "the actor's step size must be a positive number (e.g. 0.5)"
                },
            })
        }
    };
    positive("actor_learning_rate", config.actor_learning_rate, false)?;
    positive("critic_learning_rate", config.critic_learning_rate, true)?;
    for (name, n) in [("steps", config.steps), ("max_steps", config.max_steps)] {
        if n == 0 {
            return Err(MdpError::InvalidParameter {
                name,
                value: 0.0,
                expected: "the actor-critic needs at least one step (steps and max_steps ≥ 1)",
            });
        }
    }
    episodes_can_start(mdp, config.exploring_starts)
}
