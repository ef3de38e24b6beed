//! Thesis §3.1: DQN on the 16-node graph MDP approaches the value-iteration values and its
//! greedy path earns the optimal return.

use regulus::mdp::graph::GraphMdp;
use regulus::study::dp_vs_dqn::{run, DpVsDqnConfig};
use std::path::Path;

#[test]
fn dqn_matches_value_iteration_on_the_layered_graph() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/mdp/layered16.csv");
    let graph = GraphMdp::from_path(&path).unwrap();
    let result = run(graph.mdp(), &DpVsDqnConfig::default()).unwrap();
    let first = result.mean_abs_errors[0];
    let last = *result.mean_abs_errors.last().unwrap();
    assert!(first > 5.0, "an untrained network is far from V*: {first}");
    assert!(last < 1.0, "mean |max Q − V*| after training: {last}");
    assert_eq!(result.greedy_path, result.optimal_path);
    assert!((result.greedy_return - result.optimal_return).abs() < 1e-9);
    // Value iteration's own path is the exhaustive best one of the fixture (38).
    assert_eq!(result.optimal_return, 38.0);
}
