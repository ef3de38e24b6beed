//! Integration tests of the finite-MDP module: the slides' gridworld and value-iteration tables,
//! graph MDPs from adjacency matrices, agreement of the three exact solvers, the value-iteration
//! bound, the tabular learners, and the errors on bad input.

use std::path::PathBuf;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use regulus::mdp::graph::GraphMdp;
use regulus::mdp::gridworld::{Cell, Gridworld, GridworldConfig};
use regulus::mdp::lp::solve_lp;
use regulus::mdp::policy_iteration::{evaluate_policy, policy_iteration, PolicyIterationConfig};
use regulus::mdp::tabular::{q_learning, sarsa, Exploration, TabularConfig, TabularResult};
use regulus::mdp::value_iteration::{value_iteration, ValueIterationConfig};
use regulus::mdp::{ActionSpec, Mdp, MdpError, Solution, StateSpec, Transition};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/mdp").join(name)
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn exact_vi(mdp: &Mdp) -> Solution {
    let r = value_iteration(mdp, &ValueIterationConfig { epsilon: 1e-12, ..Default::default() }).unwrap();
    assert!(r.converged);
    r.solution
}

/// The grid of a value function with two decimals, `None` for obstacles, as the slides print.
fn two_decimals(grid: &Gridworld, values: &[f64]) -> Vec<Vec<Option<String>>> {
    grid.value_grid(values)
        .into_iter()
        .map(|row| row.into_iter().map(|v| v.map(|v| format!("{v:.2}"))).collect())
        .collect()
}

fn table(rows: [[&str; 4]; 4]) -> Vec<Vec<Option<String>>> {
    rows.iter().map(|row| row.iter().map(|&c| (c != "#").then(|| c.to_string())).collect()).collect()
}

// ---------------------------------------------------------------------------------------------
// The slides' gridworld
// ---------------------------------------------------------------------------------------------

#[test]
fn slides_gridworld_layout() {
    let g = Gridworld::slides();
    assert_eq!((g.rows(), g.cols()), (4, 4));
    // Rows from the top; the slides' row 3 is our row 0.
    assert_eq!(g.cell(0, 3), Cell::Exit(1.0));
    assert_eq!(g.cell(1, 3), Cell::Exit(-1.0));
    assert_eq!(g.cell(1, 1), Cell::Obstacle);
    assert_eq!(g.cell(2, 1), Cell::Obstacle);
    let obstacles = (0..4)
        .flat_map(|r| (0..4).map(move |c| (r, c)))
        .filter(|&(r, c)| g.cell(r, c) == Cell::Obstacle)
        .count();
    assert_eq!(obstacles, 2);
    let mdp = g.mdp();
    // 14 cells + "done".
    assert_eq!(mdp.n_states(), 15);
    assert_eq!(mdp.gamma(), 0.9);
    assert_eq!(mdp.start(), g.state_at(3, 0));

    // Slides' (3, 2), moving right: 0.8 into the +1 exit, 0.1 up bumps the edge (stay),
    // 0.1 down to (2, 2).
    let s = g.state_at(0, 2).unwrap();
    let right = (0..mdp.n_actions(s)).find(|&a| mdp.action_name(s, a) == "right").unwrap();
    let mut t: Vec<(usize, f64)> = mdp.transitions(s, right).map(|t| (t.next, t.prob)).collect();
    t.sort_by_key(|x| x.0);
    let mut want = vec![(g.state_at(0, 3).unwrap(), 0.8), (s, 0.1), (g.state_at(1, 2).unwrap(), 0.1)];
    want.sort_by_key(|x| x.0);
    assert_eq!(t.len(), 3);
    for ((n1, p1), (n2, p2)) in t.iter().zip(&want) {
        assert_eq!(n1, n2);
        assert!((p1 - p2).abs() < 1e-12);
    }
    // Slides' (2, 2) moving left bumps the obstacle: stays with 0.8.
    let s = g.state_at(1, 2).unwrap();
    let stay: f64 = mdp.transitions(s, 2).filter(|t| t.next == s).map(|t| t.prob).sum();
    assert_eq!(mdp.action_name(s, 2), "left");
    assert!((stay - 0.8).abs() < 1e-12);
    // An exit cell has the single action "exit" paying its reward into the terminal state.
    let e = g.state_at(1, 3).unwrap();
    assert_eq!(mdp.n_actions(e), 1);
    assert_eq!(mdp.action_name(e, 0), "exit");
    assert_eq!(mdp.expected_reward(e, 0), -1.0);
    assert!(mdp.is_terminal(g.done_state()));
}

/// The slides' "Value Iteration in Gridworld" tables after 1, 2, 3 and 4 iterations
/// (noise 0.2, γ = 0.9), to their two decimals.
#[test]
fn slides_value_iteration_tables() {
    let g = Gridworld::slides();
    let expected = [
        table([
            ["0.00", "0.00", "0.00", "1.00"],
            ["0.00", "#", "0.00", "-1.00"],
            ["0.00", "#", "0.00", "0.00"],
            ["0.00", "0.00", "0.00", "0.00"],
        ]),
        table([
            ["0.00", "0.00", "0.72", "1.00"],
            ["0.00", "#", "0.00", "-1.00"],
            ["0.00", "#", "0.00", "0.00"],
            ["0.00", "0.00", "0.00", "0.00"],
        ]),
        table([
            ["0.00", "0.52", "0.78", "1.00"],
            ["0.00", "#", "0.43", "-1.00"],
            ["0.00", "#", "0.00", "0.00"],
            ["0.00", "0.00", "0.00", "0.00"],
        ]),
        table([
            ["0.37", "0.66", "0.83", "1.00"],
            ["0.00", "#", "0.51", "-1.00"],
            ["0.00", "#", "0.31", "0.00"],
            ["0.00", "0.00", "0.00", "0.00"],
        ]),
    ];
    // Exactly K sweeps from V = 0, one run per K ...
    for (k, want) in expected.iter().enumerate() {
        let r = value_iteration(g.mdp(), &ValueIterationConfig { sweeps: Some(k + 1), ..Default::default() })
            .unwrap();
        assert_eq!(r.iterations, k + 1);
        assert_eq!(&two_decimals(&g, &r.solution.values), want, "after {} iterations", k + 1);
    }
    // ... and the same tables from one run's history.
    let r = value_iteration(
        g.mdp(),
        &ValueIterationConfig { sweeps: Some(4), keep_history: true, ..Default::default() },
    )
    .unwrap();
    assert_eq!(r.history.len(), 4);
    for (k, want) in expected.iter().enumerate() {
        assert_eq!(&two_decimals(&g, &r.history[k]), want);
    }
    // The raw numbers behind the rounding (e.g. 0.8·0.9·0.72 = 0.5184 after 3 sweeps).
    let v3 = &r.history[2];
    assert!((v3[g.state_at(0, 1).unwrap()] - 0.5184).abs() < 1e-12);
    assert!((v3[g.state_at(1, 2).unwrap()] - 0.4284).abs() < 1e-12);
}

#[test]
fn gridworld_converged_policy_is_the_known_optimum() {
    let g = Gridworld::slides();
    let sol = exact_vi(g.mdp());
    let policy = g.policy_grid(&sol);
    let want = [
        ["right", "right", "right", "exit"],
        ["up", "#", "up", "exit"],
        ["up", "#", "up", "down"],
        ["up", "left", "up", "left"],
    ];
    for (r, row) in want.iter().enumerate() {
        for (c, &a) in row.iter().enumerate() {
            assert_eq!(policy[r][c].as_deref(), (a != "#").then_some(a), "cell ({r}, {c})");
        }
    }
    // V* of the slides' start (bottom-left) and next to the +1 exit.
    assert!((sol.values[g.state_at(3, 0).unwrap()] - 0.4308).abs() < 1e-4);
    assert!((sol.values[g.state_at(0, 2).unwrap()] - 0.8478).abs() < 1e-4);
}

/// "Policy under deterministic MDP (P(success) = 1)": every arrow the slides draw is an optimal
/// action (several cells have two equally short routes, so ties are checked, not one arrow).
#[test]
fn slides_deterministic_policy_is_optimal() {
    let g = Gridworld::new(&GridworldConfig { noise: 0.0, ..Default::default() }).unwrap();
    let sol = exact_vi(g.mdp());
    let slides = [
        ["right", "right", "right", "exit"],
        ["up", "#", "up", "exit"],
        ["up", "#", "up", "left"],
        ["up", "right", "up", "left"],
    ];
    for (r, row) in slides.iter().enumerate() {
        for (c, &name) in row.iter().enumerate() {
            let Some(s) = g.state_at(r, c) else {
                assert_eq!(name, "#");
                continue;
            };
            let a = (0..g.mdp().n_actions(s)).find(|&a| g.mdp().action_name(s, a) == name).unwrap();
            assert!(sol.q.get(s, a) >= sol.values[s] - 1e-12, "slides' {name} at ({r}, {c}) is not optimal");
        }
    }
    // Deterministic: V* = γ^(moves) · 1, e.g. 6 moves and then the exit from the start.
    let start = g.state_at(3, 0).unwrap();
    assert!((sol.values[start] - 0.9f64.powi(6)).abs() < 1e-12);
}

#[test]
fn gridworld_text_map_with_token_rewards_and_living_reward() {
    let config = GridworldConfig {
        map: "S . +10\n. # -5\n".into(),
        noise: 0.0,
        gamma: 0.5,
        living_reward: -1.0,
        ..Default::default()
    };
    let g = Gridworld::new(&config).unwrap();
    assert_eq!((g.rows(), g.cols()), (2, 3));
    assert_eq!(g.cell(0, 2), Cell::Exit(10.0));
    assert_eq!(g.cell(1, 2), Cell::Exit(-5.0));
    let sol = exact_vi(g.mdp());
    // From S: right (−1), right (−1), exit (+10): −1 − 0.5 + 0.25·10.
    let s = g.state_at(0, 0).unwrap();
    assert!((sol.values[s] - (-1.0 - 0.5 + 2.5)).abs() < 1e-12);
    assert_eq!(sol.action_name(g.mdp(), s), Some("right"));

    let from_toml = Gridworld::from_toml_str(
        "noise = 0.0\ngamma = 0.5\nliving_reward = -1.0\nmap = \"\"\"\nS . +10\n. # -5\n\"\"\"\n",
    )
    .unwrap();
    assert_eq!(from_toml.config(), &config.clone());
}

// ---------------------------------------------------------------------------------------------
// Graph MDPs
// ---------------------------------------------------------------------------------------------

/// max over all paths from `node` of Σ γ^t r_t, by exhaustive search (the graph is acyclic).
fn brute_force_best(graph: &GraphMdp, node: usize, gamma: f64) -> (f64, Vec<usize>) {
    if graph.is_terminal(node) {
        return (0.0, vec![node]);
    }
    graph
        .successors(node)
        .iter()
        .map(|&j| {
            let (v, mut path) = brute_force_best(graph, j, gamma);
            path.insert(0, node);
            (graph.matrix()[node][j] + gamma * v, path)
        })
        .max_by(|a, b| a.0.partial_cmp(&b.0).unwrap())
        .unwrap()
}

#[test]
fn graph_csv_and_toml_fixtures_agree_and_match_brute_force() {
    let csv = GraphMdp::from_path(&fixture("layered16.csv")).unwrap();
    let toml = GraphMdp::from_path(&fixture("layered16.toml")).unwrap();
    assert_eq!(csv.n_nodes(), 16);
    assert_eq!(csv.matrix(), toml.matrix());
    assert_eq!(csv.start(), 0);
    assert!(csv.is_terminal(15) && toml.is_terminal(15));
    assert_eq!(csv.mdp().gamma(), 0.95);
    // Node 0's actions are its two edges in column order.
    assert_eq!(csv.successors(0), &[1, 2]);
    assert_eq!(csv.mdp().action_name(0, 1), "to 2");
    assert_eq!(toml.mdp().action_name(14, 0), "to b");

    let sol = exact_vi(csv.mdp());
    let (best, path) = brute_force_best(&csv, 0, 0.95);
    assert!((sol.values[0] - best).abs() < 1e-9);
    assert_eq!(csv.greedy_path(&sol), path);
    // Undiscounted, the header's best path 0-2-4-8-11-13-15 pays 38; check it is optimal at
    // γ close to 1 too.
    let near_undiscounted = csv.clone().with_gamma(0.999_999).unwrap();
    let sol = exact_vi(near_undiscounted.mdp());
    assert_eq!(near_undiscounted.greedy_path(&sol), vec![0, 2, 4, 8, 11, 13, 15]);
    assert!((sol.values[0] - 38.0).abs() < 1e-3);
}

#[test]
fn graph_defaults_terminal_to_sinks() {
    let g = GraphMdp::from_csv_str("0,2,5\n0,0,1\n0,0,0\n").unwrap();
    assert!(g.is_terminal(2) && !g.is_terminal(0));
    let sol = exact_vi(g.mdp());
    // 0 → 1 → 2 pays 2 + 0.9·1 = 2.9 < 5 directly.
    assert!((sol.values[0] - 5.0).abs() < 1e-9);
    assert_eq!(sol.action_name(g.mdp(), 0), Some("to 2"));
}

// ---------------------------------------------------------------------------------------------
// The three exact solvers agree
// ---------------------------------------------------------------------------------------------

/// A random MDP: 1–4 actions per state, 1–4 successors each, random probabilities and rewards,
/// a few terminal states.
fn random_mdp(seed: u64, n: usize, gamma: f64) -> Mdp {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let states = (0..n)
        .map(|s| {
            let terminal = s % 7 == 6;
            let actions = if terminal {
                Vec::new()
            } else {
                (0..rng.random_range(1..=4))
                    .map(|a| {
                        let k = rng.random_range(1..=4);
                        let w: Vec<f64> = (0..k).map(|_| rng.random_range(0.05..1.0)).collect();
                        let total: f64 = w.iter().sum();
                        ActionSpec {
                            name: format!("a{a}"),
                            transitions: w
                                .iter()
                                .map(|&p| {
                                    Transition::new(
                                        rng.random_range(0..n),
                                        p / total,
                                        rng.random_range(-2.0..3.0),
                                    )
                                })
                                .collect(),
                        }
                    })
                    .collect()
            };
            StateSpec { name: format!("s{s}"), terminal, actions }
        })
        .collect();
    Mdp::new(states, gamma).unwrap()
}

fn assert_solvers_agree(mdp: &Mdp, what: &str) {
    let vi = exact_vi(mdp);
    let pi = policy_iteration(mdp, &PolicyIterationConfig::default()).unwrap();
    assert!(pi.converged, "{what}: policy iteration did not converge");
    let lp = solve_lp(mdp).unwrap();
    for (name, sol) in [("pi", &pi.solution), ("lp", &lp)] {
        let dv = max_abs_diff(&vi.values, &sol.values);
        let dq = max_abs_diff(vi.q.as_slice(), sol.q.as_slice());
        assert!(dv < 1e-8, "{what}: vi and {name} values differ by {dv:e}");
        assert!(dq < 1e-8, "{what}: vi and {name} Q differ by {dq:e}");
    }
    for sol in [&vi, &pi.solution, &lp] {
        // V* is a fixed point of the Bellman optimality operator ...
        for s in 0..mdp.n_states() {
            let best = (0..mdp.n_actions(s))
                .map(|a| mdp.backup(s, a, &sol.values))
                .fold(f64::NEG_INFINITY, f64::max);
            let best = if mdp.n_actions(s) == 0 { 0.0 } else { best };
            assert!((best - sol.values[s]).abs() < 1e-8, "{what}: Bellman residual at {s}");
        }
        // ... and the greedy policy attains it.
        let v_pi = evaluate_policy(mdp, &sol.policy).unwrap();
        assert!(max_abs_diff(&v_pi, &vi.values) < 1e-8, "{what}: π is not optimal");
    }
}

#[test]
fn solvers_agree_on_gridworlds() {
    for (noise, gamma, living) in [
        (0.2, 0.9, 0.0),
        (0.0, 0.9, 0.0),
        (0.5, 0.99, 0.0),
        (0.2, 0.9, -0.04),
        (0.2, 0.5, 0.1),
        (1.0, 0.0, 0.0),
    ] {
        let g =
            Gridworld::new(&GridworldConfig { noise, gamma, living_reward: living, ..Default::default() })
                .unwrap();
        assert_solvers_agree(g.mdp(), &format!("gridworld noise {noise} γ {gamma} living {living}"));
    }
    let big = Gridworld::new(&GridworldConfig {
        map: std::fs::read_to_string(fixture("grid100.txt"))
            .unwrap()
            .lines()
            .take(12)
            .map(|l| &l[60..])
            .collect::<Vec<_>>()
            .join("\n"),
        ..Default::default()
    })
    .unwrap();
    assert_solvers_agree(big.mdp(), "12×40 corner of the benchmark grid");
}

#[test]
fn solvers_agree_on_graphs_and_random_mdps() {
    let g = GraphMdp::from_path(&fixture("layered16.csv")).unwrap();
    assert_solvers_agree(g.mdp(), "layered16");
    for seed in 0..8 {
        assert_solvers_agree(&random_mdp(seed, 40, 0.95), &format!("random MDP seed {seed}"));
    }
}

#[test]
fn policy_iteration_takes_few_rounds() {
    let g = Gridworld::slides();
    let pi = policy_iteration(g.mdp(), &PolicyIterationConfig::default()).unwrap();
    assert!(pi.converged);
    assert!(pi.iterations <= 10, "{} rounds", pi.iterations);
}

/// Thesis §2.5.1: once successive sweeps differ by < ε, V is within εγ/(1 − γ) of V* and the
/// greedy policy loses at most 2εγ/(1 − γ).
#[test]
fn value_iteration_stopping_bound_holds() {
    for mdp in [Gridworld::slides().into_mdp(), random_mdp(3, 40, 0.9)] {
        let star = policy_iteration(&mdp, &PolicyIterationConfig::default()).unwrap().solution;
        for epsilon in [1e-1, 1e-2, 1e-4] {
            let r = value_iteration(&mdp, &ValueIterationConfig { epsilon, ..Default::default() }).unwrap();
            assert!(r.converged && r.delta < epsilon);
            let g = mdp.gamma();
            assert!((r.policy_loss_bound - 2.0 * r.delta * g / (1.0 - g)).abs() < 1e-15);
            let err = max_abs_diff(&r.solution.values, &star.values);
            assert!(err <= r.value_error_bound + 1e-12, "{err} > {}", r.value_error_bound);
            let v_greedy = evaluate_policy(&mdp, &r.solution.policy).unwrap();
            let loss = max_abs_diff(&v_greedy, &star.values);
            assert!(loss <= r.policy_loss_bound + 1e-12);
        }
        // A coarse ε stops much earlier than a fine one.
        let coarse =
            value_iteration(&mdp, &ValueIterationConfig { epsilon: 1e-1, ..Default::default() }).unwrap();
        let fine = value_iteration(&mdp, &ValueIterationConfig::default()).unwrap();
        assert!(coarse.iterations < fine.iterations);
    }
}

#[test]
fn value_iteration_reports_non_convergence() {
    let r = value_iteration(
        Gridworld::slides().mdp(),
        &ValueIterationConfig { max_iterations: 5, ..Default::default() },
    )
    .unwrap();
    assert_eq!(r.iterations, 5);
    assert!(!r.converged);
}

// ---------------------------------------------------------------------------------------------
// Tabular learners
// ---------------------------------------------------------------------------------------------

/// The learned greedy policy must be π* in every state and V within 0.05 of V*. (The
/// gridworld's smallest gap between the best and the second action is 0.0105, so a learner
/// that is biased or has not converged gets some state wrong.)
fn check_learned(result: &TabularResult, star: &Solution, mdp: &Mdp) -> Result<(), String> {
    for s in 0..mdp.n_states() {
        if result.solution.policy[s] != star.policy[s] {
            return Err(format!(
                "state {}: learned {:?}, optimal {:?}",
                mdp.state_name(s),
                result.solution.action_name(mdp, s),
                star.action_name(mdp, s)
            ));
        }
    }
    let err = max_abs_diff(&result.solution.values, &star.values);
    if err > 0.05 {
        return Err(format!("|V − V*| = {err}"));
    }
    Ok(())
}

fn boltzmann() -> Exploration {
    Exploration::Boltzmann { start_temperature: 1.0, end_temperature: 0.005, decay_episodes: 3000 }
}

#[test]
fn q_learning_and_sarsa_learn_the_gridworld_policy() {
    let g = Gridworld::slides();
    let mdp = g.mdp();
    let star = exact_vi(mdp);
    for (name, learner) in [("q-learning", q_learning as fn(&Mdp, &TabularConfig) -> _), ("sarsa", sarsa)] {
        for seed in [1, 2] {
            for exploration in [TabularConfig::default().exploration, boltzmann()] {
                let config = TabularConfig { seed, exploration: exploration.clone(), ..Default::default() };
                let result = learner(mdp, &config).unwrap();
                if let Err(e) = check_learned(&result, &star, mdp) {
                    panic!("{name}, seed {seed}, {exploration:?}: {e}");
                }
                assert_eq!(result.episode_returns.len(), config.episodes);
            }
        }
    }
}

#[test]
fn the_learning_check_rejects_broken_learners() {
    let g = Gridworld::slides();
    let mdp = g.mdp();
    let star = exact_vi(mdp);
    // Untrained: Q = 0.
    let untrained = q_learning(mdp, &TabularConfig { episodes: 0, ..Default::default() }).unwrap();
    assert!(check_learned(&untrained, &star, mdp).is_err());
    // Too short to converge.
    let short = sarsa(mdp, &TabularConfig { episodes: 200, ..Default::default() }).unwrap();
    assert!(check_learned(&short, &star, mdp).is_err());
    // Learning the wrong problem (γ = 0.5 instead of 0.9) gives other values.
    let myopic = q_learning(&mdp.clone().with_gamma(0.5).unwrap(), &TabularConfig::default()).unwrap();
    assert!(check_learned(&myopic, &star, mdp).is_err());
}

#[test]
fn learners_are_deterministic_per_seed() {
    let mdp = Gridworld::slides().into_mdp();
    let config = TabularConfig { episodes: 2000, seed: 7, ..Default::default() };
    let a = q_learning(&mdp, &config).unwrap();
    let b = q_learning(&mdp, &config).unwrap();
    assert_eq!(a, b);
    let c = q_learning(&mdp, &TabularConfig { seed: 8, ..config.clone() }).unwrap();
    assert_ne!(a.solution.q, c.solution.q);
    let s1 = sarsa(&mdp, &config).unwrap();
    let s2 = sarsa(&mdp, &config).unwrap();
    assert_eq!(s1, s2);
}

#[test]
fn q_learning_finds_the_best_path_of_the_graph() {
    let g = GraphMdp::from_path(&fixture("layered16.csv")).unwrap();
    let star = exact_vi(g.mdp());
    let result = q_learning(g.mdp(), &TabularConfig { episodes: 5000, ..Default::default() }).unwrap();
    assert_eq!(g.greedy_path(&result.solution), g.greedy_path(&star));
    // Deterministic rewards: Q-learning with enough visits gets V* nearly exactly.
    assert!(max_abs_diff(&result.solution.values, &star.values) < 1e-3);
}

#[test]
fn learners_without_exploring_starts_need_a_start() {
    let mdp = Mdp::new(
        vec![
            StateSpec {
                name: "x".into(),
                terminal: false,
                actions: vec![ActionSpec {
                    name: "go".into(),
                    transitions: vec![Transition::new(1, 1.0, 1.0)],
                }],
            },
            StateSpec { name: "end".into(), terminal: true, actions: vec![] },
        ],
        0.9,
    )
    .unwrap();
    let config = TabularConfig { exploring_starts: false, episodes: 10, ..Default::default() };
    assert!(matches!(q_learning(&mdp, &config), Err(MdpError::NoStart)));
    let with_start = mdp.with_start(0).unwrap();
    let r = sarsa(&with_start, &config).unwrap();
    assert!(r.episode_returns.iter().all(|&x| x == 1.0));
}

// ---------------------------------------------------------------------------------------------
// Errors on bad input
// ---------------------------------------------------------------------------------------------

fn err_text<T: std::fmt::Debug>(r: Result<T, MdpError>) -> String {
    r.unwrap_err().to_string()
}

#[test]
fn bad_gridworlds_are_refused_with_clear_errors() {
    let with = |f: &dyn Fn(&mut GridworldConfig)| {
        let mut c = GridworldConfig::default();
        f(&mut c);
        err_text(Gridworld::new(&c))
    };
    assert!(with(&|c| c.noise = -0.1).contains("noise"));
    assert!(with(&|c| c.noise = 1.5).contains("[0, 1]"));
    assert!(with(&|c| c.noise = f64::NAN).contains("noise"));
    assert!(with(&|c| c.gamma = 1.0).contains("[0, 1)"));
    assert!(with(&|c| c.gamma = -0.5).contains("γ"));
    assert!(with(&|c| c.living_reward = f64::INFINITY).contains("living_reward"));
    let ragged = with(&|c| c.map = "...+\n.#\n....".into());
    assert!(ragged.contains("row 2") && ragged.contains("same number of cells"), "{ragged}");
    let unknown = with(&|c| c.map = "..x+".into());
    assert!(
        unknown.contains("column 3") && unknown.contains("'x'") || unknown.contains("\"x\""),
        "{unknown}"
    );
    assert!(with(&|c| c.map = "S..\n..S\n+..".into()).contains("second start"));
    assert!(with(&|c| c.map = "\n  \n".into()).contains("empty"));
    assert!(with(&|c| c.map = "##\n##".into()).contains("no free cell"));
    let bad_toml = err_text(Gridworld::from_toml_str("noise = \"high\""));
    assert!(bad_toml.contains("TOML") && bad_toml.contains("noise"), "{bad_toml}");
    assert!(err_text(Gridworld::from_toml_str("nosie = 0.1")).contains("nosie"));
}

#[test]
fn bad_graphs_are_refused_with_clear_errors() {
    let ragged = err_text(GraphMdp::from_csv_str("0,1,0\n0,0\n0,0,0\n"));
    assert!(ragged.contains("row 1") && ragged.contains("square"), "{ragged}");
    let bad_cell = err_text(GraphMdp::from_csv_str("0,1\n0,x\n"));
    assert!(bad_cell.contains("line 2") && bad_cell.contains("column 2"), "{bad_cell}");
    let sink = err_text(GraphMdp::from_csv_str("# terminal = 2\n0,1,0\n0,0,0\n1,0,0\n"));
    assert!(sink.contains("node 1") && sink.contains("no outgoing edge"), "{sink}");
    assert!(err_text(GraphMdp::from_csv_str("# terminal = 9\n0,1\n0,0\n")).contains("terminal node 9"));
    assert!(err_text(GraphMdp::from_csv_str("# start = 1\n0,1\n0,0\n")).contains("terminal"));
    assert!(err_text(GraphMdp::from_csv_str("# gamma = 1\n0,1\n0,0\n")).contains("γ"));
    assert!(err_text(GraphMdp::from_csv_str("0,1\n1,0\n")).contains("no terminal"));
    assert!(err_text(GraphMdp::from_csv_str("")).contains("empty"));
    assert!(err_text(GraphMdp::from_toml_str("matrix = [[0, 1], [0]]")).contains("square"));
    assert!(err_text(GraphMdp::from_toml_str("matrix = 3")).contains("TOML"));
    assert!(err_text(GraphMdp::from_toml_str("matrix = [[0,1],[0,0]]\nnames = [\"a\"]")).contains("names"));
    let missing = err_text(GraphMdp::from_path(&fixture("does-not-exist.csv")));
    assert!(missing.contains("cannot read") && missing.contains("does-not-exist.csv"));
}

#[test]
fn bad_models_are_refused_with_clear_errors() {
    let one = |transitions: Vec<Transition>, gamma: f64| {
        Mdp::new(
            vec![
                StateSpec {
                    name: "s".into(),
                    terminal: false,
                    actions: vec![ActionSpec { name: "a".into(), transitions }],
                },
                StateSpec { name: "t".into(), terminal: true, actions: vec![] },
            ],
            gamma,
        )
    };
    let sum = err_text(one(vec![Transition::new(1, 0.5, 0.0), Transition::new(0, 0.4, 0.0)], 0.9));
    assert!(sum.contains("sum to 0.9") && sum.contains("action a of state s"), "{sum}");
    assert!(err_text(one(vec![Transition::new(5, 1.0, 0.0)], 0.9)).contains("index 5"));
    assert!(err_text(one(vec![Transition::new(1, 1.5, 0.0), Transition::new(0, -0.5, 0.0)], 0.9))
        .contains("probability"));
    assert!(err_text(one(vec![Transition::new(1, 1.0, f64::NAN)], 0.9)).contains("finite"));
    assert!(err_text(one(vec![], 0.9)).contains("no transitions"));
    assert!(matches!(one(vec![Transition::new(1, 1.0, 0.0)], 1.0), Err(MdpError::InvalidGamma { .. })));
    assert!(matches!(Mdp::new(vec![], 0.9), Err(MdpError::NoStates)));
    let no_actions =
        Mdp::new(vec![StateSpec { name: "lonely".into(), terminal: false, actions: vec![] }], 0.9);
    assert!(err_text(no_actions).contains("lonely"));
    let mdp = one(vec![Transition::new(1, 1.0, 0.0)], 0.9).unwrap();
    assert!(err_text(mdp.clone().with_start(1)).contains("terminal"));
    assert!(err_text(mdp.clone().with_start(7)).contains("only 2 states"));
    let bad_eps = value_iteration(&mdp, &ValueIterationConfig { epsilon: 0.0, ..Default::default() });
    assert!(err_text(bad_eps).contains("epsilon"));
    let bad_alpha = q_learning(
        &mdp,
        &TabularConfig {
            learning_rate: regulus::mdp::tabular::LearningRate::Constant { alpha: 0.0 },
            ..Default::default()
        },
    );
    assert!(err_text(bad_alpha).contains("learning_rate.alpha"));
    let bad_temp = q_learning(
        &mdp,
        &TabularConfig {
            exploration: Exploration::Boltzmann {
                start_temperature: 0.0,
                end_temperature: 0.1,
                decay_episodes: 10,
            },
            ..Default::default()
        },
    );
    assert!(err_text(bad_temp).contains("temperature"));
}
