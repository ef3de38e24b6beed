//! The slides' simple actor-critic (Algorithm 3) with tables: it learns a two-armed choice
//! and the best path of a deterministic graph MDP exactly, all but the closest calls of the
//! slides' gridworld at the 20k-step budget, repeats itself per seed, and refuses bad settings.

use std::path::PathBuf;

use regulus::mdp::actor_critic::{simple_actor_critic, ActorCriticConfig, RateSchedule};
use regulus::mdp::graph::GraphMdp;
use regulus::mdp::gridworld::Gridworld;
use regulus::mdp::value_iteration::{value_iteration, ValueIterationConfig};
use regulus::mdp::{ActionSpec, Mdp, MdpError, Solution, StateSpec, Transition};

fn exact_vi(mdp: &Mdp) -> Solution {
    value_iteration(mdp, &ValueIterationConfig { epsilon: 1e-12, ..Default::default() }).unwrap().solution
}

/// One state, two actions ending the episode with rewards 1 and 0.2.
fn two_arms() -> Mdp {
    let arm =
        |name: &str, r: f64| ActionSpec { name: name.into(), transitions: vec![Transition::new(1, 1.0, r)] };
    Mdp::new(
        vec![
            StateSpec {
                name: "choose".into(),
                terminal: false,
                actions: vec![arm("poor", 0.2), arm("good", 1.0)],
            },
            StateSpec { name: "end".into(), terminal: true, actions: vec![] },
        ],
        0.9,
    )
    .unwrap()
}

#[test]
fn it_prefers_the_better_arm_and_its_critic_learns_both() {
    // Line 5 moves θ towards the sampled arm in proportion to its Q: the better arm wins, and
    // a flipped sign, a missing critic or a critic step on the wrong pair would not give this.
    let config = ActorCriticConfig { steps: 3000, schedule: RateSchedule::Constant, ..Default::default() };
    let r = simple_actor_critic(&two_arms(), &config).unwrap();
    assert_eq!(r.solution.policy[0], Some(1));
    assert_eq!(r.critic_policy[0], Some(1));
    let theta = r.preferences.row(0);
    let p_good = 1.0 / (1.0 + (theta[0] - theta[1]).exp());
    assert!(p_good > 0.95, "π(good) = {p_good}");
    let q = r.solution.q.row(0);
    assert!((q[1] - 1.0).abs() < 1e-3, "Q(good) = {}", q[1]);
    assert!((q[0] - 0.2).abs() < 0.05, "Q(poor) = {}", q[0]);
    assert_eq!(r.episode_returns.len(), 3000);
}

#[test]
fn it_finds_the_best_path_of_a_deterministic_graph() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/mdp/layered16.csv");
    let g = GraphMdp::from_path(&path).unwrap();
    let star = exact_vi(g.mdp());
    // The actor's step is α_θ·Q (no baseline), so α_θ scales with the rewards: Q ≈ 34 here
    // against ≈ 0.5 on the gridworld.
    for seed in 0..3 {
        let config = ActorCriticConfig { seed, actor_learning_rate: 0.003, ..Default::default() };
        let r = simple_actor_critic(g.mdp(), &config).unwrap();
        assert_eq!(g.greedy_path(&r.solution), g.greedy_path(&star), "seed {seed}");
    }
}

#[test]
fn on_the_slides_gridworld_only_the_closest_calls_can_be_missed_at_20k_steps() {
    // The smallest gaps between the best and the second action of Q* are 0.0105 (bottom row,
    // second cell), 0.043 and 0.050; a uniform policy's argmax agrees with π* on about a
    // quarter of the 12 cells with a choice, the learned one on at least 10 (BENCHMARKS.md
    // has the per-seed counts).
    let grid = Gridworld::slides();
    let mdp = grid.mdp();
    let star = exact_vi(mdp);
    let choices: Vec<usize> = (0..mdp.n_states()).filter(|&s| mdp.n_actions(s) > 1).collect();
    assert_eq!(choices.len(), 12);
    for seed in 0..5 {
        let r = simple_actor_critic(mdp, &ActorCriticConfig { seed, ..Default::default() }).unwrap();
        let agree = choices.iter().filter(|&&s| r.solution.policy[s] == star.policy[s]).count();
        assert!(agree >= 10, "seed {seed}: {agree} of 12 cells agree with value iteration");
        // V is the critic's value of the actor's own policy: near V* where the policy is.
        let start = mdp.start().unwrap();
        assert!((r.solution.values[start] - star.values[start]).abs() < 0.1);
    }
}

#[test]
fn it_is_deterministic_per_seed() {
    let mdp = Gridworld::slides().into_mdp();
    let config = ActorCriticConfig { steps: 5000, seed: 3, ..Default::default() };
    let a = simple_actor_critic(&mdp, &config).unwrap();
    assert_eq!(a, simple_actor_critic(&mdp, &config).unwrap());
    let b = simple_actor_critic(&mdp, &ActorCriticConfig { seed: 4, ..config }).unwrap();
    assert_ne!(a.preferences, b.preferences);
}

#[test]
fn bad_settings_are_refused_with_the_reason() {
    let mdp = two_arms();
    let d = ActorCriticConfig::default;
    for (config, name) in [
        (ActorCriticConfig { actor_learning_rate: 0.0, ..d() }, "actor_learning_rate"),
        (ActorCriticConfig { actor_learning_rate: f64::NAN, ..d() }, "actor_learning_rate"),
        (ActorCriticConfig { critic_learning_rate: 1.5, ..d() }, "critic_learning_rate"),
        (ActorCriticConfig { steps: 0, ..d() }, "steps"),
        (ActorCriticConfig { max_steps: 0, ..d() }, "max_steps"),
    ] {
        let err = simple_actor_critic(&mdp, &config).unwrap_err().to_string();
        assert!(err.contains(name), "{name}: {err}");
    }
    let no_start = ActorCriticConfig { exploring_starts: false, ..d() };
    assert!(matches!(simple_actor_critic(&mdp, &no_start), Err(MdpError::NoStart)));
}
