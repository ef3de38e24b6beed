//! Tabular Q-learning (thesis §2.6.1, eq. 2.8; slides "Q-Learning (Watkins)") and SARSA.
//!
//! Both learn from sampled transitions only ([`Mdp::sample`]): the model's probabilities are
//! never read. Per episode:
//!
//! ```text
//! Q-learning                                   SARSA
//! s ← start                                    s ← start;  a ← explore(Q(s,·))
//! repeat (at most max_steps)                   repeat (at most max_steps)
//!   a ← explore(Q(s,·))                          s′, r ← sample(s, a)
//!   s′, r ← sample(s, a)                         a′ ← explore(Q(s′,·))
//!   y ← r + γ max_a′ Q(s′,a′)                    y ← r + γ Q(s′,a′)
//!   Q(s,a) ← Q(s,a) + α (y − Q(s,a))   (2.8)     Q(s,a) ← Q(s,a) + α (y − Q(s,a))
//!   s ← s′                                       s, a ← s′, a′
//! until s is terminal                          until s is terminal
//! ```
//!
//! with y = r at a terminal s′. Hitting `max_steps` truncates the episode: the last update
//! has already bootstrapped, as it must on truncation. Exploration is a decaying ε-greedy or
//! a Boltzmann distribution P[a|s] ∝ exp(Q(s,a)/k) with a decaying temperature k (slides
//! "Exploration vs. Exploitation II").

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use super::{Mdp, MdpError, QTable, Solution};

/// How actions are chosen while learning.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Exploration {
    /// With probability ε a uniformly random action, else a greedy one (ties broken at
    /// random); ε falls linearly from `start` to `end` over `decay_episodes`, then stays.
    EpsilonGreedy {
        /// ε of the first episode, in [0, 1].
        start: f64,
        /// ε from episode `decay_episodes` on, in [0, 1].
        end: f64,
        /// Episodes over which ε decays.
        decay_episodes: usize,
    },
    /// P[a|s] ∝ exp(Q(s,a)/k); k falls geometrically from `start_temperature` to
    /// `end_temperature` over `decay_episodes`, then stays.
    Boltzmann {
        /// k of the first episode (> 0); large k explores uniformly.
        start_temperature: f64,
        /// k from episode `decay_episodes` on (> 0); small k is nearly greedy.
        end_temperature: f64,
        /// Episodes over which k decays.
        decay_episodes: usize,
    },
}

/// The learning rate α of eq. (2.8).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum LearningRate {
    /// α fixed, in (0, 1].
    Constant {
        /// α.
        alpha: f64,
    },
    /// α = `alpha` / (1 + n(s,a))^`power`, n(s,a) the earlier updates of the pair. For
    /// `power` in (0.5, 1] this meets the Robbins–Monro conditions under which Q-learning
    /// converges (thesis: "as long as α decays appropriately").
    Visits {
        /// α of a pair's first update, in (0, 1].
        alpha: f64,
        /// Decay exponent, in (0, 1].
        power: f64,
    },
    /// α falls linearly per episode from `start` to `end` over `decay_episodes`, then stays.
    Linear {
        /// α of the first episode, in (0, 1].
        start: f64,
        /// α from episode `decay_episodes` on, in (0, 1].
        end: f64,
        /// Episodes over which α decays.
        decay_episodes: usize,
    },
}

/// Settings shared by Q-learning and SARSA; the defaults learn the slides' gridworld.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TabularConfig {
    /// Episodes to run. Default 40 000 (under 0.1 s on the slides' gridworld).
    pub episodes: usize,
    /// Steps after which an episode is truncated. Default 200.
    pub max_steps: usize,
    /// Default: ε-greedy, ε from 1 to 0.01 over 3 000 episodes.
    pub exploration: Exploration,
    /// Default: `Visits { alpha: 1, power: 0.7 }`.
    ///
    /// (The defaults learn π* of the slides' gridworld for each of 30 seeds tried, with both
    /// learners, |V − V*| ≤ 0.03; the gridworld's smallest gap between the best and second
    /// action is 0.0105, at the bottom row's second cell.)
    pub learning_rate: LearningRate,
    /// Start each episode with a uniformly drawn non-terminal state and a uniformly drawn
    /// first action (so that every pair is learned), instead of the MDP's start state and an
    /// exploring first action. Default true.
    pub exploring_starts: bool,
    /// Q of every pair before learning. Default 0.
    pub initial_q: f64,
    /// Seed of the `Pcg64Mcg` generator. Default 0.
    pub seed: u64,
}

impl Default for TabularConfig {
    fn default() -> Self {
        Self {
            episodes: 40_000,
            max_steps: 200,
            exploration: Exploration::EpsilonGreedy { start: 1.0, end: 0.01, decay_episodes: 3_000 },
            learning_rate: LearningRate::Visits { alpha: 1.0, power: 0.7 },
            exploring_starts: true,
            initial_q: 0.0,
            seed: 0,
        }
    }
}

/// What a tabular learner returns.
#[derive(Clone, Debug, PartialEq)]
pub struct TabularResult {
    /// The learned Q, V = max_a Q and the greedy policy of Q.
    pub solution: Solution,
    /// The undiscounted sum of rewards of every episode.
    pub episode_returns: Vec<f64>,
    /// Environment steps taken over all episodes.
    pub total_steps: usize,
}

/// Which target the shared episode loop uses.
#[derive(Clone, Copy, PartialEq)]
enum Target {
    /// Off-policy: r + γ max_a′ Q(s′,a′).
    QLearning,
    /// On-policy: r + γ Q(s′,a′) with a′ the action taken next.
    Sarsa,
}

/// Watkins' Q-learning (thesis eq. 2.8).
pub fn q_learning(mdp: &Mdp, config: &TabularConfig) -> Result<TabularResult, MdpError> {
    learn(mdp, config, Target::QLearning)
}

/// SARSA: the on-policy twin of Q-learning, bootstrapping on the action actually taken next.
pub fn sarsa(mdp: &Mdp, config: &TabularConfig) -> Result<TabularResult, MdpError> {
    learn(mdp, config, Target::Sarsa)
}

fn learn(mdp: &Mdp, config: &TabularConfig, target: Target) -> Result<TabularResult, MdpError> {
    validate(mdp, config)?;
    let gamma = mdp.gamma();
    let mut rng = Pcg64Mcg::seed_from_u64(config.seed);
    let mut q = QTable::filled(mdp, config.initial_q);
    let mut visits = vec![0u32; mdp.n_state_actions()];
    let non_terminal: Vec<usize> = (0..mdp.n_states()).filter(|&s| !mdp.is_terminal(s)).collect();
    let mut episode_returns = Vec::with_capacity(config.episodes);
    let mut total_steps = 0;

    for episode in 0..config.episodes {
        let explore = ExploreNow::at(&config.exploration, episode);
        // Exploring starts draw the first pair (s, a) uniformly, so that every pair keeps
        // being tried after ε has decayed; without them SARSA's rarely taken actions keep the
        // stale values of the early, random policy.
        let (mut s, mut a) = match (config.exploring_starts, mdp.start()) {
            (false, Some(start)) => (start, explore.choose(q.row(start), &mut rng)),
            _ => {
                let s = non_terminal[rng.random_range(0..non_terminal.len())];
                (s, rng.random_range(0..mdp.n_actions(s)))
            }
        };
        let mut ret = 0.0;
        for _ in 0..config.max_steps {
            let (next, r) = mdp.sample(s, a, &mut rng);
            ret += r;
            total_steps += 1;
            // y: a terminal next state is worth nothing more; otherwise bootstrap.
            let (y, next_a) = if mdp.is_terminal(next) {
                (r, None)
            } else {
                let row = q.row(next);
                match target {
                    Target::QLearning => {
                        let max = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                        (r + gamma * max, None)
                    }
                    Target::Sarsa => {
                        let a2 = explore.choose(row, &mut rng);
                        (r + gamma * row[a2], Some(a2))
                    }
                }
            };
            let g = mdp.action_ids(s).start + a;
            let alpha = learning_rate(&config.learning_rate, episode, visits[g]);
            visits[g] = visits[g].saturating_add(1);
            // Eq. (2.8): move Q(s,a) by α times the temporal-difference error.
            let qa = &mut q.row_mut(s)[a];
            *qa += alpha * (y - *qa);
            if mdp.is_terminal(next) {
                break;
            }
            s = next;
            // Q-learning picks its next action afresh from the updated Q; SARSA has already
            // committed to the a′ its target used.
            a = match next_a {
                Some(a2) => a2,
                None => explore.choose(q.row(s), &mut rng),
            };
        }
        episode_returns.push(ret);
    }

    Ok(TabularResult { solution: Solution::from_q(q), episode_returns, total_steps })
}

/// The exploration rule with this episode's ε or temperature.
enum ExploreNow {
    Epsilon(f64),
    Temperature(f64),
}

impl ExploreNow {
    fn at(exploration: &Exploration, episode: usize) -> Self {
        match *exploration {
            Exploration::EpsilonGreedy { start, end, decay_episodes } => {
                ExploreNow::Epsilon(start + (end - start) * progress(episode, decay_episodes))
            }
            Exploration::Boltzmann { start_temperature, end_temperature, decay_episodes } => {
                ExploreNow::Temperature(
                    start_temperature
                        * (end_temperature / start_temperature).powf(progress(episode, decay_episodes)),
                )
            }
        }
    }

    fn choose<R: Rng>(&self, q: &[f64], rng: &mut R) -> usize {
        match *self {
            ExploreNow::Epsilon(eps) => {
                if rng.random::<f64>() < eps {
                    rng.random_range(0..q.len())
                } else {
                    greedy_random_ties(q, rng)
                }
            }
            ExploreNow::Temperature(k) => {
                // Subtracting max Q keeps exp() finite at small temperatures.
                let max = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let total: f64 = q.iter().map(|&x| ((x - max) / k).exp()).sum();
                let mut u = rng.random::<f64>() * total;
                for (a, &x) in q.iter().enumerate() {
                    u -= ((x - max) / k).exp();
                    if u < 0.0 {
                        return a;
                    }
                }
                q.len() - 1
            }
        }
    }
}

/// An argmax with exact ties broken uniformly: with a table of equal initial values a fixed
/// tie-break would always try the same action first.
fn greedy_random_ties<R: Rng>(q: &[f64], rng: &mut R) -> usize {
    let max = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let ties = q.iter().filter(|&&x| x == max).count();
    let pick = if ties > 1 { rng.random_range(0..ties) } else { 0 };
    q.iter().enumerate().filter(|(_, &x)| x == max).nth(pick).map_or(0, |(a, _)| a)
}

/// Fraction of a decay done at `episode`, in [0, 1].
fn progress(episode: usize, decay_episodes: usize) -> f64 {
    if decay_episodes == 0 {
        1.0
    } else {
        (episode as f64 / decay_episodes as f64).min(1.0)
    }
}

fn learning_rate(rate: &LearningRate, episode: usize, visits: u32) -> f64 {
    match *rate {
        LearningRate::Constant { alpha } => alpha,
        LearningRate::Visits { alpha, power } => alpha / (1.0 + visits as f64).powf(power),
        LearningRate::Linear { start, end, decay_episodes } => {
            start + (end - start) * progress(episode, decay_episodes)
        }
    }
}

fn validate(mdp: &Mdp, config: &TabularConfig) -> Result<(), MdpError> {
    // Each episode's return is kept.
    crate::memory::check(config.episodes as u64, 8, || format!("{} episodes' returns", config.episodes))
        .map_err(|e| MdpError::Problem(e.to_string()))?;
    let unit = |name: &'static str, value: f64, open_at_zero: bool| {
        let ok = value.is_finite() && value <= 1.0 && if open_at_zero { value > 0.0 } else { value >= 0.0 };
        if ok {
            Ok(())
        } else {
            Err(MdpError::InvalidParameter {
                name,
                value,
                expected: if open_at_zero {
                    "must be a number in (0, 1]"
                } else {
                    "must be a probability in [0, 1]"
                },
            })
        }
    };
    match config.exploration {
        Exploration::EpsilonGreedy { start, end, .. } => {
            unit("exploration.start", start, false)?;
            unit("exploration.end", end, false)?;
        }
        Exploration::Boltzmann { start_temperature, end_temperature, .. } => {
            for (name, k) in [
                ("exploration.start_temperature", start_temperature),
                ("exploration.end_temperature", end_temperature),
            ] {
                if !(k.is_finite() && k > 0.0) {
                    return Err(MdpError::InvalidParameter {
                        name,
                        value: k,
                        expected:
                            "a Boltzmann temperature must be a positive number (e.g. 1.0 decaying to 0.01)",
                    });
                }
            }
        }
    }
    match config.learning_rate {
        LearningRate::Constant { alpha } => unit("learning_rate.alpha", alpha, true)?,
        LearningRate::Visits { alpha, power } => {
            unit("learning_rate.alpha", alpha, true)?;
            unit("learning_rate.power", power, true)?;
        }
        LearningRate::Linear { start, end, .. } => {
            unit("learning_rate.start", start, true)?;
            unit("learning_rate.end", end, true)?;
        }
    }
    if !config.initial_q.is_finite() {
        return Err(MdpError::InvalidParameter {
            name: "initial_q",
            value: config.initial_q,
            expected: "the initial Q value must be a finite number",
        });
    }
    if config.max_steps == 0 {
        return Err(MdpError::InvalidParameter {
            name: "max_steps",
            value: 0.0,
            expected: "an episode needs at least one step",
        });
    }
    episodes_can_start(mdp, config.exploring_starts)
}

/// What every sampling learner needs of `mdp`: a start state unless episodes start anywhere
/// (`exploring_starts`), and a state that is not terminal.
pub(super) fn episodes_can_start(mdp: &Mdp, exploring_starts: bool) -> Result<(), MdpError> {
    if !exploring_starts && mdp.start().is_none() {
        return Err(MdpError::NoStart);
    }
    if (0..mdp.n_states()).all(|s| mdp.is_terminal(s)) {
        return Err(MdpError::NoActions {
            state: "(every state is terminal; there is nothing to learn)".into(),
        });
    }
    Ok(())
}
