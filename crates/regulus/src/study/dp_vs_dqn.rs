//! Dynamic programming against deep Q-learning on a small graph MDP (thesis §3.1, Figs. 9–10).
//!
//! Value iteration gives V*; a DQN with two hidden layers of 32 units and a one-hot state
//! input learns the same MDP from samples. After every episode the study records the episode's
//! return (Fig. 9) and the mean error (1/N) Σ_s |max_a Q_θ(s, a) − V*(s)| over the N
//! non-terminal states (Fig. 10; terminal states have no actions, so their Q outputs are never
//! trained and do not count). At the end the greedy path of the network is compared with the
//! optimal one.

use super::figure::{Curve, Figure, Panel};
use super::StudyError;
use crate::agent::dqn::{Dqn, DqnConfig};
use crate::agent::OffPolicyAgent;
use crate::env::{Action, Env, ResetOptions};
use crate::mdp::env::MdpEnv;
use crate::mdp::value_iteration::{value_iteration, ValueIterationConfig};
use crate::mdp::Mdp;
use crate::replay::{ReplayBuffer, UniformReplay};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// The 16-node layered graph MDP the study ships (in the spirit of thesis Fig. 8), as CSV.
pub const LAYERED16_CSV: &str = include_str!("../../../../tests/fixtures/mdp/layered16.csv");

/// The most training episodes [`run`] takes.
pub const MAX_EPISODES: usize = 10_000_000;

/// Settings of the study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DpVsDqnConfig {
    /// Training episodes.
    pub episodes: usize,
    /// Steps of random actions before learning.
    pub learning_starts: u64,
    /// Replay capacity.
    pub buffer_size: usize,
    /// The DQN (its γ is replaced by the MDP's).
    pub dqn: DqnConfig,
    /// Seed.
    pub seed: u64,
}

impl Default for DpVsDqnConfig {
    fn default() -> Self {
        Self {
            episodes: 600,
            learning_starts: 200,
            buffer_size: 10_000,
            dqn: DqnConfig {
                hidden: vec![32, 32],
                learning_rate: 1e-3,
                batch_size: 32,
                target_update_interval: 1,
                tau: 0.01,
                exploration_fraction: 0.5,
                exploration_final_eps: 0.05,
                ..DqnConfig::default()
            },
            seed: 0,
        }
    }
}

/// What the study measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DpVsDqn {
    /// V* from value iteration.
    pub optimal_values: Vec<f64>,
    /// Undiscounted return of the optimal (value-iteration) path from the start.
    pub optimal_return: f64,
    /// The states of that path.
    pub optimal_path: Vec<usize>,
    /// Return of every training episode (Fig. 9).
    pub episode_returns: Vec<f64>,
    /// (1/N) Σ_s |max_a Q(s, a) − V*(s)| after every episode (Fig. 10).
    pub mean_abs_errors: Vec<f64>,
    /// max_a Q(s, a) of the trained network per state.
    pub learned_values: Vec<f64>,
    /// The trained network's greedy path from the start.
    pub greedy_path: Vec<usize>,
    /// Its undiscounted return.
    pub greedy_return: f64,
}

impl DpVsDqn {
    /// Figs. 9–10 as one figure of two panels: the return of every training episode next to the
    /// optimal return, and the mean |max Q − V*| per episode.
    pub fn figure(&self, file: &str) -> Figure {
        let returns = Curve::new("DQN", per_episode(&self.episode_returns));
        let errors = Curve::new("DQN", per_episode(&self.mean_abs_errors));
        figure_of(file, returns, errors, self.optimal_return, self.episode_returns.len())
    }

    /// `episode,return,mean_abs_error`, one row per training episode.
    pub fn episodes_csv(&self) -> String {
        let mut s = String::from("episode,return,mean_abs_error\n");
        for (k, (r, e)) in self.episode_returns.iter().zip(&self.mean_abs_errors).enumerate() {
            let _ = writeln!(s, "{},{r},{e}", k + 1);
        }
        s
    }
}

/// (episode number from 1, value) of a per-episode series.
pub fn per_episode(ys: &[f64]) -> Vec<(f64, f64)> {
    ys.iter().enumerate().map(|(k, y)| ((k + 1) as f64, *y)).collect()
}

/// Figs. 9–10 from their curves: the returns per episode with the optimal return drawn across
/// the `episodes`, over the mean errors to V*.
pub fn figure_of(file: &str, returns: Curve, errors: Curve, optimal_return: f64, episodes: usize) -> Figure {
    let optimal = vec![(1.0, optimal_return), (episodes.max(1) as f64, optimal_return)];
    Figure {
        file: file.into(),
        title: "graph MDP: DQN return per episode and mean |max Q − V*| (thesis Figs. 9–10)".into(),
        x_label: "episode".into(),
        panels: vec![
            Panel {
                y_label: "return".into(),
                log_y: false,
                curves: vec![returns, Curve::new("optimal (value iteration)", optimal)],
            },
            Panel { y_label: "mean abs error".into(), log_y: false, curves: vec![errors] },
        ],
    }
}

fn walk(mdp: &Mdp, env: &mut MdpEnv, mut choose: impl FnMut(usize) -> usize) -> (Vec<usize>, f64) {
    let (obs, _) = env.reset(None, &ResetOptions::default()).expect("an MDP env resets");
    let mut s = obs.iter().position(|v| *v == 1.0).unwrap_or(0);
    let mut path = vec![s];
    let mut total = 0.0;
    for _ in 0..mdp.n_states() * 4 {
        if mdp.is_terminal(s) {
            break;
        }
        let step = env.step(Action::Discrete(choose(s))).expect("valid action");
        let (reward, terminated) = (step.reward, step.terminated);
        total += reward;
        s = env.state()[0] as usize;
        path.push(s);
        if terminated {
            break;
        }
    }
    (path, total)
}

/// Runs the study on `mdp` (deterministic transitions, like a graph MDP, for the path check).
pub fn run(mdp: &Mdp, config: &DpVsDqnConfig) -> Result<DpVsDqn, StudyError> {
    // Each episode keeps a row of the learning curves, so the count bounds the memory too.
    if !(1..=MAX_EPISODES).contains(&config.episodes) {
        return Err(StudyError::Config(format!(
            "episodes = {} is out of range: give 1 to {MAX_EPISODES} (each keeps a row of the learning curves)",
            config.episodes
        )));
    }
    let vi = value_iteration(mdp, &ValueIterationConfig::default())?;
    let v_star = vi.solution.values.clone();
    let n = mdp.n_states();
    let n_actions = mdp.max_actions();
    let max_steps = 4 * n;
    let mut env = MdpEnv::new(mdp.clone(), max_steps);
    let policy = vi.solution.policy.clone();
    let (optimal_path, optimal_return) = walk(mdp, &mut env, |s| policy[s].unwrap_or(0));

    let dqn_config = DqnConfig { gamma: mdp.gamma(), ..config.dqn.clone() };
    // The ε schedule runs over an estimate of the run's steps: episodes × the optimal length.
    let total_steps = (config.episodes * optimal_path.len().max(2)) as u64;
    let mut agent = Dqn::new(dqn_config.clone(), n, n_actions, total_steps, config.seed)
        .map_err(|e| StudyError::Config(e.to_string()))?;
    let mut replay =
        UniformReplay::new(config.buffer_size.max(1), n, 1).map_err(|e| StudyError::Config(e.to_string()))?;
    let mut rng = Pcg64Mcg::seed_from_u64(config.seed);
    let one_hot: Vec<Vec<f32>> =
        (0..n).map(|s| (0..n).map(|k| if k == s { 1.0 } else { 0.0 }).collect()).collect();
    let live: Vec<usize> = (0..n).filter(|&s| !mdp.is_terminal(s)).collect();
    let mut episode_returns = Vec::with_capacity(config.episodes);
    let mut mean_abs_errors = Vec::with_capacity(config.episodes);
    let mut step = 0u64;
    let mut action = [0.0f64];
    for episode in 0..config.episodes {
        let (obs, _) = env.reset(Some(config.seed.wrapping_add(episode as u64)), &ResetOptions::default())?;
        let mut obs: Vec<f32> = obs.iter().map(|&v| v as f32).collect();
        let mut total = 0.0;
        loop {
            if step < config.learning_starts {
                action[0] = rand::Rng::random_range(&mut rng, 0..n_actions) as f64;
            } else {
                agent.act_explore(&obs, step, &mut action);
            }
            let s = env.step(Action::Discrete(action[0] as usize))?;
            let next: Vec<f32> = s.obs.iter().map(|&v| v as f32).collect();
            let (reward, terminated, truncated) = (s.reward, s.terminated, s.truncated);
            replay.push(&obs, &[action[0] as f32], reward as f32, &next, terminated);
            total += reward;
            step += 1;
            agent.on_step(step);
            if step > config.learning_starts {
                agent.update(&mut replay, &mut rng);
            }
            obs = next;
            if terminated || truncated {
                break;
            }
        }
        episode_returns.push(total);
        let error: f64 = live
            .iter()
            .map(|&s| {
                let q = agent.q_values(&one_hot[s]);
                let best = q[..mdp.n_actions(s).max(1)].iter().copied().fold(f32::NEG_INFINITY, f32::max);
                (best as f64 - v_star[s]).abs()
            })
            .sum::<f64>()
            / live.len().max(1) as f64;
        mean_abs_errors.push(error);
    }
    let learned_values: Vec<f64> = (0..n)
        .map(|s| {
            if mdp.is_terminal(s) {
                return 0.0;
            }
            let q = agent.q_values(&one_hot[s]);
            q[..mdp.n_actions(s).max(1)].iter().copied().fold(f32::NEG_INFINITY, f32::max) as f64
        })
        .collect();
    let (greedy_path, greedy_return) = walk(mdp, &mut env, |s| {
        let q = agent.q_values(&one_hot[s]);
        let k = mdp.n_actions(s).max(1);
        (0..k).fold(0, |best, a| if q[a] > q[best] { a } else { best })
    });
    Ok(DpVsDqn {
        optimal_values: v_star,
        optimal_return,
        optimal_path,
        episode_returns,
        mean_abs_errors,
        learned_values,
        greedy_path,
        greedy_return,
    })
}
