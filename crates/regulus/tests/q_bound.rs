//! The over-estimation diagnostic of thesis Fig. 11: every env's reward bound holds on random
//! rollouts, wrappers transform or drop it, agents turn it into a bound on Q, and the training
//! loop flags a critic whose mean Q exceeds it — once per run, in `warnings.csv`, in
//! `Progress` and in the summary — while a sane critic raises nothing.

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use regulus::agent::dqn::{Dqn, DqnConfig};
use regulus::agent::sac::{Sac, SacConfig};
use regulus::agent::td3::{Td3, Td3Config};
use regulus::agent::{discounted_return_bound, OffPolicyAgent};
use regulus::env::wrappers::{DiscretizeActions, PotentialShaping, RewardTransform};
use regulus::env::{make, registered, Env, ResetOptions, Space};
use regulus::nn::Mlp;
use regulus::policy::to_env_action;
use regulus::replay::ReplayConfig;
use regulus::train::off_policy::train;
use regulus::train::{create_run_dir, LoopConfig, LoopState, Progress, QOverestimate, RunDir};
use std::ops::ControlFlow;
use std::path::PathBuf;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("regulus-qbound-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The largest reward of `steps` uniformly random actions, across resets.
fn largest_random_reward(env: &mut dyn Env, steps: usize, seed: u64) -> f64 {
    let space = env.action_space().clone();
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let mut action = vec![0.0; space.dim()];
    env.reset(Some(seed), &ResetOptions::default()).unwrap();
    let mut largest = f64::NEG_INFINITY;
    for k in 0..steps {
        space.sample(&mut rng, &mut action);
        let step = env.step(to_env_action(&space, &action)).unwrap();
        largest = largest.max(step.reward);
        if step.terminated || step.truncated {
            env.reset(Some(seed + k as u64 + 1), &ResetOptions::default()).unwrap();
        }
    }
    largest
}

#[test]
fn every_known_reward_bound_holds_on_random_rollouts() {
    let mut known = 0;
    for spec in registered() {
        let mut env = make(spec.id).unwrap();
        let Some(bound) = env.reward_bound() else { continue };
        known += 1;
        let largest = largest_random_reward(env.as_mut(), 3_000, 7);
        assert!(largest <= bound + 1e-9, "{}: reward {largest} above its bound {bound}", spec.id);
        if let Some(task) = env.task() {
            assert_eq!(bound, task.offset, "{}: a quadratic-cost task is bounded by its offset", spec.id);
        }
    }
    // Every registered env knows its bound (plant tasks, the Gymnasium ports, the robot).
    assert_eq!(known, registered().len());
    assert_eq!(make("Pendulum-v1").unwrap().reward_bound(), Some(0.0));
    assert_eq!(make("CartPole-v1").unwrap().reward_bound(), Some(1.0));
}

#[test]
fn wrappers_transform_or_drop_the_bound() {
    let scaled = RewardTransform::new(make("CartPole-v1").unwrap(), 1.0, 2.0).unwrap();
    assert_eq!(scaled.reward_bound(), Some(4.0), "2 · (1 + 1)");
    // A negative scale turns the upper bound into a lower one.
    let flipped = RewardTransform::new(make("CartPole-v1").unwrap(), 0.0, -1.0).unwrap();
    assert_eq!(flipped.reward_bound(), None);
    let shaped =
        PotentialShaping::new(make("Pendulum-v1").unwrap(), Box::new(|x: &[f64]| x[0]), 0.99).unwrap();
    assert_eq!(shaped.reward_bound(), None, "an arbitrary potential bounds nothing");
    let discrete = DiscretizeActions::new(make("Pendulum-v1").unwrap(), 5).unwrap();
    assert_eq!(discrete.reward_bound(), Some(0.0));
}

#[test]
fn agents_turn_the_reward_bound_into_a_q_bound() {
    assert_eq!(discounted_return_bound(1.0, 0.99).map(|b| (b * 1e9).round()), Some(100.0e9));
    // Rewards stop at a terminal state: a negative r_max bounds returns by 0 only.
    assert_eq!(discounted_return_bound(-3.0, 0.9), Some(0.0));
    assert_eq!(discounted_return_bound(1.0, 1.0), None);

    let td3 = Td3::new(Td3Config { gamma: 0.9, ..Td3Config::default() }, 3, &[-2.0], &[2.0], 0, 0).unwrap();
    assert!((td3.q_bound(2.0).unwrap() - 20.0).abs() < 1e-9);
    let dqn = Dqn::new(DqnConfig { gamma: 0.5, ..DqnConfig::default() }, 4, 2, 1_000, 0).unwrap();
    assert!((dqn.q_bound(1.0).unwrap() - 2.0).abs() < 1e-9);
    // SAC's soft Q adds the entropy bonus: at most α·d·ln 2 per step on [−1, 1]ᵈ.
    let sac = Sac::new(SacConfig { gamma: 0.9, ..SacConfig::default() }, 3, &[-1.0, -1.0], &[1.0, 1.0], 0, 0)
        .unwrap();
    let alpha = sac.ent_coef();
    let want = (0.5 + 0.9 * alpha * 2.0 * std::f64::consts::LN_2) / 0.1;
    assert!((sac.q_bound(0.5).unwrap() - want).abs() < 1e-9, "{:?} vs {want}", sac.q_bound(0.5));
}

/// Sets every parameter of `net` to zero and its output bias to `c`: Q ≡ c (only that bias
/// then receives a gradient, so Q stays near c for a few hundred Adam steps).
fn make_constant(net: &mut Mlp, c: f32) {
    let last = *net.layers().last().unwrap();
    net.params_mut().fill(0.0);
    net.params_mut()[last.bias_offset] = c;
}

/// TD3 on Pendulum-v1 (r_max = 0, so Q ≤ 0) with critic 1 ≡ `q1` and critic 2 ≡ `q2`, trained
/// for `steps` in `dir`; returns the summary's warning and every warning `Progress` carried.
fn run_with_critics(
    dir: &RunDir,
    q1: f32,
    q2: f32,
    steps: u64,
) -> (Option<QOverestimate>, Vec<QOverestimate>) {
    let mut env = make("Pendulum-v1").unwrap();
    let mut eval_env = make("Pendulum-v1").unwrap();
    let config = Td3Config { hidden: vec![16], batch_size: 32, ..Td3Config::default() };
    let mut agent = Td3::new(config, 3, &[-2.0], &[2.0], 0, 1).unwrap();
    make_constant(agent.critic_mut(0), q1);
    make_constant(agent.critic_mut(1), q2);
    let lc = LoopConfig {
        total_steps: steps,
        learning_starts: 100,
        buffer_size: 10_000,
        eval_every: 0,
        checkpoint_every: 0,
        log_updates_every: 50,
        ..LoopConfig::default()
    };
    let mut replay = ReplayConfig::Uniform.build(10_000, 3, 1).unwrap();
    let mut state = LoopState::new(1);
    let mut seen = Vec::new();
    let mut progress = |p: &Progress| {
        seen.extend(p.q_overestimate);
        ControlFlow::Continue(())
    };
    let summary = train(
        &lc,
        env.as_mut(),
        eval_env.as_mut(),
        &mut agent,
        replay.as_mut(),
        &mut state,
        Some(dir),
        &mut progress,
    )
    .unwrap();
    assert_eq!(summary.q_overestimate, state.q_overestimate);
    // Continuing the run (as a resume does) with the warning in its state repeats nothing.
    let more = LoopConfig { total_steps: steps + 200, ..lc };
    let again = train(
        &more,
        env.as_mut(),
        eval_env.as_mut(),
        &mut agent,
        replay.as_mut(),
        &mut state,
        Some(dir),
        &mut progress,
    )
    .unwrap();
    assert_eq!(again.q_overestimate, summary.q_overestimate);
    (summary.q_overestimate, seen)
}

fn data_rows(path: &std::path::Path) -> Vec<String> {
    std::fs::read_to_string(path).unwrap().lines().skip(1).map(str::to_string).collect()
}

#[test]
fn an_overestimating_critic_is_flagged_once() {
    let path = temp_dir("over");
    let dir = create_run_dir(&path).unwrap();
    // Critic 1 is pessimistic; critic 2 claims 1000 where no return exceeds 0.
    let (warning, seen) = run_with_critics(&dir, -1_000.0, 1_000.0, 600);
    let w = warning.expect("critic 2's mean Q of ~1000 exceeds the bound 0");
    assert_eq!((w.critic, w.bound), (2, 0.0));
    assert!(w.mean_q > 900.0, "{w:?}");
    // The first window after warm-up (updates 1–50) raised it.
    assert_eq!((w.step, w.updates), (150, 50), "{w:?}");
    assert!(!seen.is_empty() && seen.iter().all(|s| *s == w), "Progress carries the same warning");
    let rows = data_rows(&dir.path.join("warnings.csv"));
    assert_eq!(rows.len(), 1, "recorded once per run: {rows:?}");
    assert_eq!(rows[0], format!("150,50,mean_q_above_bound,2,{},0", w.mean_q));
    // updates.csv carries both critics' mean Q.
    let updates = std::fs::read_to_string(dir.path.join("updates.csv")).unwrap();
    assert!(updates.starts_with("step,updates,loss,actor_loss,mean_q,grad_norm,mean_q2\n"));
    let last: Vec<f64> = updates.lines().last().unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    assert!(last[4] < -900.0 && last[6] > 900.0, "mean_q {} and mean_q2 {}", last[4], last[6]);
    std::fs::remove_dir_all(&path).unwrap();
}

#[test]
fn a_critic_below_the_bound_raises_nothing() {
    let path = temp_dir("sane");
    let dir = create_run_dir(&path).unwrap();
    let (warning, seen) = run_with_critics(&dir, -1_000.0, -1_000.0, 600);
    assert_eq!(warning, None);
    assert!(seen.is_empty());
    assert!(data_rows(&dir.path.join("warnings.csv")).is_empty());
    std::fs::remove_dir_all(&path).unwrap();
}

#[test]
fn dqn_reports_one_q_function() {
    // DQN logs one Q function: no mean_q2 cell.
    let env = make("CartPole-v1").unwrap();
    let Space::Discrete { n } = *env.action_space() else { panic!("CartPole-v1 is discrete") };
    let mut dqn = Dqn::new(DqnConfig { batch_size: 8, ..DqnConfig::default() }, 4, n, 1_000, 0).unwrap();
    let mut replay = ReplayConfig::Uniform.build(100, 4, 1).unwrap();
    for i in 0..50 {
        let o = [i as f32 * 0.01; 4];
        replay.push(&o, &[(i % 2) as f32], 1.0, &o, false);
    }
    let stats = dqn.update(replay.as_mut(), &mut Pcg64Mcg::seed_from_u64(0));
    assert_eq!(stats.mean_q2, None);
    assert!(stats.mean_q.is_finite());
}

#[test]
fn resuming_a_run_logged_before_mean_q2_pads_its_rows() {
    // A run directory from before the mean_q2 column: on resume its kept rows gain a NaN cell,
    // so every cell of updates.csv still parses as a number, and warnings.csv starts empty.
    let path = temp_dir("old-log");
    std::fs::create_dir_all(&path).unwrap();
    let old = "step,updates,loss,actor_loss,mean_q,grad_norm\n100,50,1.5,-2,-3.25,0.5\n300,250,1,-2,-3,0.5\n";
    std::fs::write(path.join("updates.csv"), old).unwrap();
    let mut log = regulus::train::metrics::MetricsLog::open(&path, 200, 50, None).unwrap();
    log.flush().unwrap();
    let text = std::fs::read_to_string(path.join("updates.csv")).unwrap();
    assert_eq!(text, "step,updates,loss,actor_loss,mean_q,grad_norm,mean_q2\n100,50,1.5,-2,-3.25,0.5,NaN\n");
    assert!(text.lines().skip(1).all(|l| l.split(',').all(|c| c.parse::<f64>().is_ok())));
    assert_eq!(
        std::fs::read_to_string(path.join("warnings.csv")).unwrap(),
        "step,updates,warning,critic,mean_q,bound\n"
    );
    std::fs::remove_dir_all(&path).unwrap();
}
