//! The finite-MDP solvers.

use crate::value_error;
use pyo3::prelude::*;

/// Solves a finite MDP: the slides' gridworld (`mdp = "gridworld"`) or a file (a gridworld
/// `.txt`/`.toml` map, a graph MDP `.csv`/`.toml`), by `method` ("vi", "pi", "lp",
/// "q-learning", "sarsa", "qac"), as `regulus solve` does; returns (values, policy) with one entry
/// per state (policy: action name or None at terminal states).
#[pyfunction]
#[pyo3(signature = (mdp = "gridworld", method = "vi", gamma = None, noise = None, living_reward = None, iterations = None, seed = 0))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve(
    mdp: &str,
    method: &str,
    gamma: Option<f64>,
    noise: Option<f64>,
    living_reward: Option<f64>,
    iterations: Option<usize>,
    seed: u64,
) -> PyResult<(Vec<f64>, Vec<Option<String>>)> {
    use regulus::mdp::problem::{self, Problem, ProblemOptions, SolveOptions};
    let method: problem::Method = method.parse().map_err(value_error)?;
    let problem = Problem::load(mdp, &ProblemOptions { gamma, noise, living_reward }).map_err(value_error)?;
    let options = SolveOptions { iterations, seed, ..SolveOptions::default() };
    let solution = problem::solve(problem.mdp(), method, &options).map_err(value_error)?.solution;
    let model = problem.mdp();
    let policy = (0..model.n_states())
        .map(|s| solution.policy[s].map(|a| model.action_name(s, a).to_string()))
        .collect();
    Ok((solution.values, policy))
}
