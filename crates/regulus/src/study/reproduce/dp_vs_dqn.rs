//! The DP-vs-DQN study of a reproduction (thesis §3.1, Figs. 9–10): value iteration against a
//! DQN on the shipped 16-node graph, one DQN per seed.

use super::finding::Finding;
use super::plan::Budget;
use crate::mdp::graph::GraphMdp;
use crate::study::dp_vs_dqn::{self as study, per_episode, DpVsDqn, DpVsDqnConfig};
use crate::study::figure::{Curve, Figure};
use crate::study::verdict::{Claim, Side};
use crate::study::StudyError;
use rayon::prelude::*;
use std::fmt::Write as _;

/// One DQN per seed on the same graph.
#[derive(Debug, Clone, PartialEq)]
pub struct DpSeeds {
    /// The seeds.
    pub seeds: Vec<u64>,
    /// Each seed's study.
    pub runs: Vec<DpVsDqn>,
}

/// Runs the study once per seed (in parallel on the current rayon pool).
pub fn run(budget: &Budget, seeds: &[u64]) -> Result<DpSeeds, StudyError> {
    let graph = GraphMdp::from_csv_str(study::LAYERED16_CSV)?;
    let runs = seeds
        .par_iter()
        .map(|&seed| {
            let config = DpVsDqnConfig { episodes: budget.dp_episodes, seed, ..DpVsDqnConfig::default() };
            study::run(graph.mdp(), &config)
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(DpSeeds { seeds: seeds.to_vec(), runs })
}

/// `dp_vs_dqn.csv`: every seed's return and error per episode.
pub fn tables(dp: &DpSeeds) -> Vec<(String, String)> {
    let mut s = String::from("seed,episode,return,mean_abs_error\n");
    for (seed, run) in dp.seeds.iter().zip(&dp.runs) {
        for (k, (r, e)) in run.episode_returns.iter().zip(&run.mean_abs_errors).enumerate() {
            let _ = writeln!(s, "{seed},{},{r},{e}", k + 1);
        }
    }
    vec![("dp_vs_dqn.csv".into(), s)]
}

/// Figs. 9–10: the mean return per episode against the optimal one, and the mean error to V*,
/// each with its 95 % band over seeds.
pub fn figures(dp: &DpSeeds) -> Vec<Figure> {
    let band = |curves: Vec<Vec<(f64, f64)>>| Curve::banded("DQN", &curves);
    let returns = band(dp.runs.iter().map(|r| per_episode(&r.episode_returns)).collect());
    let errors = band(dp.runs.iter().map(|r| per_episode(&r.mean_abs_errors)).collect());
    let optimal = dp.runs.first().map_or(0.0, |r| r.optimal_return);
    let episodes = dp.runs.first().map_or(0, |r| r.episode_returns.len());
    vec![study::figure_of("figures/dp_vs_dqn.png", returns, errors, optimal, episodes)]
}

/// The DQN's greedy path is the optimal one (on more than half the seeds), and its error to V*
/// falls over training.
pub fn findings(dp: &DpSeeds) -> Vec<Finding> {
    let optimal: Vec<f64> = dp
        .runs
        .iter()
        .map(|r| if (r.greedy_return - r.optimal_return).abs() < 1e-9 { 1.0 } else { 0.0 })
        .collect();
    let falls: Vec<f64> = dp
        .runs
        .iter()
        .map(|r| {
            let first = r.mean_abs_errors.first().copied().unwrap_or(f64::NAN);
            let last = r.mean_abs_errors.last().copied().unwrap_or(f64::NAN);
            (last.max(1e-12) / first.max(1e-12)).log10()
        })
        .collect();
    let greedy: Vec<String> = dp.runs.iter().map(|r| format!("{}", r.greedy_return)).collect();
    vec![Finding::all(
        "dp-vs-dqn",
        "the DQN's greedy path is the optimal path and its error to V* falls over training (Figs. 9–10)",
        vec![
            Claim::new("share of seeds whose greedy path is optimal", optimal, Side::Above, 0.5)
                .within(0.0, 1.0),
            Claim::new("log₁₀(last / first mean |max Q − V*|)", falls, Side::Below, 0.0),
        ],
        format!(
            "greedy return per seed {} against the optimal {}",
            greedy.join(", "),
            dp.runs.first().map_or(f64::NAN, |r| r.optimal_return)
        ),
    )]
}

/// The report's section 4.
pub fn section(s: &mut String, budget: &Budget, findings: &[Finding]) {
    let _ = writeln!(s, "## 4. Dynamic programming against DQN (thesis §3.1, Figs. 9–10)\n");
    let _ = writeln!(
        s,
        "Value iteration and a DQN (2×32, one-hot states) on the shipped 16-node layered graph, {} episodes, {} seeds.\n\n\
         ![Figs. 9–10](figures/dp_vs_dqn.png)\n",
        budget.dp_episodes, budget.seeds
    );
    super::report::finding_rows(s, findings, "dp-vs-dqn", &budget.name);
}
