//! Loading a finite MDP by name or file, and solving it by any of regulus's methods: the one
//! entry point that `regulus solve` and the Python `regulus.solve` share, so that both front
//! ends read the same files and offer the same methods.
//!
//! | `mdp` | problem |
//! |---|---|
//! | `gridworld` | the slides' 4×4 gridworld |
//! | `FILE.txt`, `FILE.map` | a gridworld text map (`#` obstacle, `+`/`-` exits, `S` start, `.` free) |
//! | `FILE.toml` with `map` | a gridworld with its settings ([`GridworldConfig`]) |
//! | `FILE.toml` with `matrix`, `FILE.csv` | a graph MDP (thesis §3.1, [`GraphMdp`]) |

use super::actor_critic::{simple_actor_critic, ActorCriticConfig};
use super::graph::GraphMdp;
use super::gridworld::{Gridworld, GridworldConfig};
use super::lp::solve_lp;
use super::policy_iteration::{policy_iteration, PolicyIterationConfig};
use super::tabular::{q_learning, sarsa, Exploration, TabularConfig};
use super::value_iteration::{value_iteration, ValueIterationConfig};
use super::{Mdp, MdpError, Solution};
use std::path::Path;

/// A finite problem: a gridworld (drawn as a grid) or a graph MDP (drawn as a state table).
#[derive(Debug, Clone)]
pub enum Problem {
    /// A gridworld.
    Grid(Gridworld),
    /// A graph MDP.
    Graph(GraphMdp),
}

/// Settings that override a problem's own (`None`: keep the file's, or the default).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ProblemOptions {
    /// The discount γ.
    pub gamma: Option<f64>,
    /// Gridworld slip probability.
    pub noise: Option<f64>,
    /// Gridworld reward of every move.
    pub living_reward: Option<f64>,
}

fn problem(message: String) -> MdpError {
    MdpError::Problem(message)
}

impl Problem {
    /// The problem `spec` names: `gridworld`, or a file (see the module docs).
    pub fn load(spec: &str, options: &ProblemOptions) -> Result<Self, MdpError> {
        let grid_from = |mut config: GridworldConfig| -> Result<Self, MdpError> {
            config.noise = options.noise.unwrap_or(config.noise);
            config.gamma = options.gamma.unwrap_or(config.gamma);
            config.living_reward = options.living_reward.unwrap_or(config.living_reward);
            Ok(Problem::Grid(Gridworld::new(&config)?))
        };
        if spec == "gridworld" {
            return grid_from(GridworldConfig::default());
        }
        let path = Path::new(spec);
        if !path.exists() {
            return Err(problem(format!(
                "{spec}: no such file; give `gridworld` or a .csv/.toml graph MDP or a .toml/.txt gridworld"
            )));
        }
        let text = std::fs::read_to_string(path)
            .map_err(|source| MdpError::Io { path: path.to_path_buf(), source })?;
        let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        let is_grid = match extension {
            "txt" | "map" => true,
            "toml" => {
                let table: toml::Table =
                    text.parse().map_err(|e| problem(format!("{spec} is not valid TOML: {e}")))?;
                match (table.contains_key("map"), table.contains_key("matrix")) {
                    (true, false) => true,
                    (false, true) => false,
                    _ => {
                        return Err(problem(format!(
                            "{spec}: a TOML MDP has either `map` (a gridworld) or `matrix` (a graph MDP)"
                        )))
                    }
                }
            }
            "csv" => false,
            _ => {
                return Err(problem(format!(
                "{spec}: unknown file type; use .csv or .toml for a graph MDP, .toml or .txt for a gridworld"
            )))
            }
        };
        if is_grid {
            let config = if extension == "toml" {
                toml::from_str::<GridworldConfig>(&text)
                    .map_err(|e| problem(format!("reading {spec}: {}", e.message())))?
            } else {
                GridworldConfig { map: text, ..Default::default() }
            };
            return grid_from(config);
        }
        if options.noise.is_some() || options.living_reward.is_some() {
            return Err(problem("noise and living reward apply to gridworlds only: a graph MDP is deterministic and its rewards are the matrix entries".into()));
        }
        let graph = GraphMdp::from_path(path)?;
        Ok(Problem::Graph(match options.gamma {
            Some(gamma) => graph.with_gamma(gamma)?,
            None => graph,
        }))
    }

    /// The MDP to solve.
    pub fn mdp(&self) -> &Mdp {
        match self {
            Problem::Grid(g) => g.mdp(),
            Problem::Graph(g) => g.mdp(),
        }
    }
}

/// The solvers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Value iteration.
    ValueIteration,
    /// Policy iteration (exact evaluation by a linear solve).
    PolicyIteration,
    /// The linear program.
    LinearProgram,
    /// Tabular Q-learning.
    QLearning,
    /// Tabular SARSA.
    Sarsa,
    /// The slides' simple actor-critic (Algorithm 3) with tables.
    ActorCritic,
}

impl Method {
    /// Every method, in the order the docs list them.
    pub const ALL: [Method; 6] = [
        Method::ValueIteration,
        Method::PolicyIteration,
        Method::LinearProgram,
        Method::QLearning,
        Method::Sarsa,
        Method::ActorCritic,
    ];

    /// The short name both front ends take (`vi`, `pi`, `lp`, `q-learning`, `sarsa`, `qac`).
    pub fn name(self) -> &'static str {
        match self {
            Method::ValueIteration => "vi",
            Method::PolicyIteration => "pi",
            Method::LinearProgram => "lp",
            Method::QLearning => "q-learning",
            Method::Sarsa => "sarsa",
            Method::ActorCritic => "qac",
        }
    }

    /// The method's name in a heading.
    pub fn title(self) -> &'static str {
        match self {
            Method::ValueIteration => "Value iteration",
            Method::PolicyIteration => "Policy iteration",
            Method::LinearProgram => "Linear program",
            Method::QLearning => "Q-learning",
            Method::Sarsa => "SARSA",
            Method::ActorCritic => "Simple actor-critic",
        }
    }

    /// Whether the method learns from samples (its iterations count episodes, or for the
    /// actor-critic env steps).
    pub fn is_tabular_learning(self) -> bool {
        matches!(self, Method::QLearning | Method::Sarsa | Method::ActorCritic)
    }
}

impl std::str::FromStr for Method {
    type Err = MdpError;
    fn from_str(s: &str) -> Result<Self, MdpError> {
        Method::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| {
            let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
            problem(format!("unknown method `{s}`; use one of {}", names.join(", ")))
        })
    }
}

/// How the tabular learners explore.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum ExplorationKind {
    /// ε-greedy, ε decaying from 1 to 0.01.
    #[default]
    EpsilonGreedy,
    /// Boltzmann, temperature decaying from 1 to 0.005 over 3000 episodes.
    Boltzmann,
}

/// Settings of [`solve`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveOptions {
    /// Value iteration: exactly this many sweeps from V = 0; policy iteration: at most this
    /// many rounds; Q-learning and SARSA: this many episodes; the actor-critic: this many env
    /// steps. `None`: until converged (the learners: their default episode or step count).
    /// The linear program takes none.
    pub iterations: Option<usize>,
    /// Value iteration stops when successive sweeps differ by less than this.
    pub epsilon: f64,
    /// Exploration of the learners.
    pub exploration: ExplorationKind,
    /// Seed of the learners.
    pub seed: u64,
}

impl Default for SolveOptions {
    fn default() -> Self {
        Self { iterations: None, epsilon: 1e-10, exploration: ExplorationKind::EpsilonGreedy, seed: 0 }
    }
}

/// What a solver produced, whatever the solver.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// V, Q and π.
    pub solution: Solution,
    /// Sweeps, rounds or episodes (none for the linear program).
    pub iterations: Option<usize>,
    /// Whether the method converged (unknown for the learners).
    pub converged: Option<bool>,
    /// Env steps the learners sampled (none for the exact solvers).
    pub steps: Option<usize>,
}

/// Solves `mdp` by `method`.
pub fn solve(mdp: &Mdp, method: Method, options: &SolveOptions) -> Result<Outcome, MdpError> {
    Ok(match method {
        Method::ValueIteration => {
            let config = ValueIterationConfig {
                epsilon: options.epsilon,
                sweeps: options.iterations,
                ..Default::default()
            };
            let r = value_iteration(mdp, &config)?;
            Outcome {
                solution: r.solution,
                iterations: Some(r.iterations),
                converged: Some(r.converged),
                steps: None,
            }
        }
        Method::PolicyIteration => {
            let mut config = PolicyIterationConfig::default();
            if let Some(k) = options.iterations {
                config.max_iterations = k;
            }
            let r = policy_iteration(mdp, &config)?;
            Outcome {
                solution: r.solution,
                iterations: Some(r.iterations),
                converged: Some(r.converged),
                steps: None,
            }
        }
        Method::LinearProgram => {
            if options.iterations.is_some() {
                return Err(problem("iterations do not apply to the linear program (the simplex runs to the optimum); use them with vi, pi, q-learning or sarsa".into()));
            }
            Outcome { solution: solve_lp(mdp)?, iterations: None, converged: Some(true), steps: None }
        }
        Method::QLearning | Method::Sarsa => {
            let mut config = TabularConfig { seed: options.seed, ..Default::default() };
            if let Some(k) = options.iterations {
                config.episodes = k;
            }
            if options.exploration == ExplorationKind::Boltzmann {
                config.exploration = Exploration::Boltzmann {
                    start_temperature: 1.0,
                    end_temperature: 0.005,
                    decay_episodes: 3000,
                };
            }
            let r =
                if method == Method::QLearning { q_learning(mdp, &config)? } else { sarsa(mdp, &config)? };
            Outcome {
                solution: r.solution,
                iterations: Some(config.episodes),
                converged: None,
                steps: Some(r.total_steps),
            }
        }
        Method::ActorCritic => {
            if options.exploration != ExplorationKind::EpsilonGreedy {
                return Err(problem("the actor-critic explores by sampling its own softmax policy; --exploration applies to q-learning and sarsa only".into()));
            }
            let mut config = ActorCriticConfig { seed: options.seed, ..Default::default() };
            if let Some(k) = options.iterations {
                config.steps = k;
            }
            let r = simple_actor_critic(mdp, &config)?;
            Outcome {
                solution: r.solution,
                iterations: Some(config.steps),
                converged: None,
                steps: Some(config.steps),
            }
        }
    })
}
