//! TD3 and DDPG (with uniform and rank-prioritized replay): learning Pendulum-v1 within a CI
//! budget, TD targets on hand-made batches, action scaling, the direction of the actor step,
//! bit-exact save/load, allocation-free updates, and refused configs.

mod common;
use common::counting_alloc::allocations;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use regulus::agent::actor_critic::ActionNoise;
use regulus::agent::ddpg::{Ddpg, DdpgConfig};
use regulus::agent::dqn::QLoss;
use regulus::agent::td3::{ActorBatch, CriticBatch, Td3, Td3Config};
use regulus::agent::{Agent, AgentError, OffPolicyAgent, UpdateStats};
use regulus::env::{Env, Space};
use regulus::nn::Mlp;
use regulus::replay::{Batch, PrioritizedConfig, ReplayBuffer, ReplayConfig};
use regulus::train::off_policy::train;
use regulus::train::{evaluate, mean_std, LoopConfig, LoopState, Progress};
use std::ops::ControlFlow;

/// The message of a load error (any other outcome fails the test).
fn load_error(result: Result<(), AgentError>) -> String {
    match result {
        Err(AgentError::Load(message)) => message,
        other => panic!("expected a load error, got {other:?}"),
    }
}

fn action_box(env: &dyn Env) -> (Vec<f64>, Vec<f64>) {
    match env.action_space() {
        Space::Box { low, high } => (low.clone(), high.clone()),
        Space::Discrete { .. } => panic!("continuous env expected"),
    }
}

fn quiet(_: &Progress) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

/// The CI-sized Pendulum-v1 setting: [64, 64] networks, batch 100, γ = 0.98 (the zoo's),
/// 1 000 random steps, then one update per step.
fn ci_loop(steps: u64) -> LoopConfig {
    LoopConfig {
        total_steps: steps,
        learning_starts: 1_000,
        train_freq: 1,
        gradient_steps: 1,
        buffer_size: 200_000,
        eval_every: 0,
        eval_episodes: 10,
        stop_return: None,
        checkpoint_every: 0,
        log_updates_every: 100,
        ..LoopConfig::default()
    }
}

/// Trains `agent` on Pendulum-v1 and returns the mean return of 10 deterministic episodes.
fn train_pendulum(agent: &mut dyn OffPolicyAgent, replay: ReplayConfig, steps: u64, seed: u64) -> f64 {
    let mut env = regulus::env::make("Pendulum-v1").unwrap();
    let mut eval_env = regulus::env::make("Pendulum-v1").unwrap();
    let config = ci_loop(steps);
    let mut replay = replay.build(config.buffer_size, 3, 1).unwrap();
    let mut state = LoopState::new(seed);
    let summary =
        train(&config, env.as_mut(), eval_env.as_mut(), agent, replay.as_mut(), &mut state, None, &mut quiet)
            .unwrap();
    assert_eq!(summary.steps, steps);
    assert_eq!(state.updates, steps - 1_000);
    let mut policy = agent.policy();
    let (mean, _) = mean_std(&evaluate(eval_env.as_mut(), policy.as_mut(), 10, 4_242).unwrap());
    mean
}

#[test]
fn td3_learns_pendulum_within_a_ci_budget() {
    // Measured: −145 ± 1 for seeds 0, 1, 2 after 10 000 steps; a learner that does not learn
    // scores −1 200 to −1 500. At 8 000 steps seed 0 still fails to swing up from 4 of the 10
    // start states (−443), so 8 000 is the edge of the learning curve, not a margin.
    let env = regulus::env::make("Pendulum-v1").unwrap();
    let (low, high) = action_box(env.as_ref());
    let config = Td3Config { hidden: vec![64, 64], batch_size: 100, gamma: 0.98, ..Td3Config::default() };
    let mut agent = Td3::new(config, 3, &low, &high, 10_000, 0).unwrap();
    let mean = train_pendulum(&mut agent, ReplayConfig::Uniform, 10_000, 0);
    assert!(mean >= -400.0, "TD3 scored {mean:.1} on Pendulum-v1 after 10 000 steps");
}

#[test]
fn ddpg_with_rank_prioritized_replay_learns_pendulum_within_a_ci_budget() {
    // Measured: −135 (seed 0), −133 (seed 1) after 8 000 steps; uniform DDPG −142, −142.
    let env = regulus::env::make("Pendulum-v1").unwrap();
    let (low, high) = action_box(env.as_ref());
    let config = DdpgConfig { hidden: vec![64, 64], batch_size: 100, gamma: 0.98, ..DdpgConfig::default() };
    let mut agent = Ddpg::new(config, 3, &low, &high, 8_000, 0).unwrap();
    let per = PrioritizedConfig { alpha: 0.7, beta_steps: 7_000, ..PrioritizedConfig::default() };
    let mean = train_pendulum(&mut agent, ReplayConfig::Rank(per), 8_000, 0);
    assert!(mean >= -400.0, "DDPG with rank-based replay scored {mean:.1} on Pendulum-v1 after 8 000 steps");
}

#[test]
fn ddpg_with_layer_norm_learns_pendulum_within_a_ci_budget() {
    // Measured: −154 (seed 0), −148 (seed 1), −223 (seed 2) after 8 000 steps; without
    // normalization −144, −143, −146.
    let toml = "hidden = [64, 64]\nbatch_size = 100\ngamma = 0.98\nlayer_norm = true";
    let config: DdpgConfig = toml::from_str(toml).unwrap();
    assert!(config.layer_norm);
    let env = regulus::env::make("Pendulum-v1").unwrap();
    let (low, high) = action_box(env.as_ref());
    let mut agent = Ddpg::new(config, 3, &low, &high, 8_000, 0).unwrap();
    // Both networks are normalized.
    assert!(agent.inner().actor().spec().layer_norm && agent.inner().critic(0).spec().layer_norm);
    let mean = train_pendulum(&mut agent, ReplayConfig::Uniform, 8_000, 0);
    assert!(
        mean >= -400.0,
        "DDPG with layer normalization scored {mean:.1} on Pendulum-v1 after 8 000 steps"
    );
}

/// A batch of `n` rows for 3 observation values and 1 action, with varied contents.
fn hand_batch(n: usize) -> Batch {
    let mut b = Batch::new(n, 3, 1);
    for i in 0..n {
        let x = i as f32;
        b.obs[i * 3..(i + 1) * 3].copy_from_slice(&[0.1 * x, -0.2, 0.3]);
        b.next_obs[i * 3..(i + 1) * 3].copy_from_slice(&[0.5, 0.05 * x, -1.0]);
        b.actions[i] = 1.5 - 0.5 * (i % 7) as f32;
        b.rewards[i] = -3.0 + 0.25 * x;
        b.terminated[i] = if i % 3 == 1 { 1.0 } else { 0.0 };
    }
    b
}

/// Sets every parameter of `net` to zero and its output bias to `c`: Q ≡ c.
fn make_constant(net: &mut Mlp, c: f32) {
    let last = *net.layers().last().unwrap();
    net.params_mut().fill(0.0);
    net.params_mut()[last.bias_offset] = c;
}

/// A ReLU critic with one hidden layer of width 1 whose output is its action input (a ∈
/// [−1, 1]): h = relu(a + 1), Q = h − 1.
fn make_action_critic(net: &mut Mlp, obs_dim: usize) {
    assert_eq!(net.spec().hidden, vec![1]);
    let [l0, l1] = [net.layers()[0], net.layers()[1]];
    let p = net.params_mut();
    p.fill(0.0);
    p[l0.weight_offset + obs_dim] = 1.0;
    p[l0.bias_offset] = 1.0;
    p[l1.weight_offset] = 1.0;
    p[l1.bias_offset] = -1.0;
}

#[test]
fn td_target_is_reward_plus_discounted_min_of_the_target_critics() {
    let config = Td3Config { hidden: vec![8], batch_size: 12, gamma: 0.9, ..Td3Config::default() };
    let mut agent = Td3::new(config, 3, &[-2.0], &[2.0], 0, 7).unwrap();
    make_constant(agent.target_critic_mut(0), 1.5);
    make_constant(agent.target_critic_mut(1), -0.5);
    let batch = hand_batch(12);
    let y = agent.td_targets(&batch).to_vec();
    for (i, &yi) in y.iter().enumerate() {
        let expected = batch.rewards[i] + 0.9f32 * (1.0 - batch.terminated[i]) * -0.5;
        assert_eq!(yi, expected, "row {i}");
    }
    // The other order of the twins gives the same minimum.
    make_constant(agent.target_critic_mut(0), -0.5);
    make_constant(agent.target_critic_mut(1), 1.5);
    assert_eq!(agent.td_targets(&batch), &y[..]);

    // DDPG: one target critic, y = r + γ (1 − d) Q′.
    let config = DdpgConfig { hidden: vec![8], batch_size: 12, gamma: 0.9, ..DdpgConfig::default() };
    let mut ddpg = Ddpg::new(config, 3, &[-2.0], &[2.0], 0, 7).unwrap();
    make_constant(ddpg.inner_mut().target_critic_mut(0), 2.0);
    let y = ddpg.inner_mut().td_targets(&batch);
    for (i, &yi) in y.iter().enumerate() {
        assert_eq!(yi, batch.rewards[i] + 0.9f32 * (1.0 - batch.terminated[i]) * 2.0, "row {i}");
    }
}

#[test]
fn target_policy_smoothing_clips_the_noise_and_the_action() {
    let (n, gamma) = (256, 0.5f32);
    let base = Td3Config {
        hidden: vec![1],
        batch_size: n,
        gamma: gamma as f64,
        n_critics: 1,
        target_policy_noise: 10.0,
        target_noise_clip: 0.5,
        ..Td3Config::default()
    };
    let mut batch = hand_batch(n);
    batch.terminated.fill(0.0);
    batch.rewards.fill(0.0);
    // μ′ ≡ 0 and Q′(s′, ã) = ã, so y − r = γ ã with ã = clip(ε′, −c, c).
    let mut agent = Td3::new(base.clone(), 3, &[-2.0], &[2.0], 0, 1).unwrap();
    agent.target_actor_mut().params_mut().fill(0.0);
    make_action_critic(agent.target_critic_mut(0), 3);
    let a: Vec<f32> =
        agent.td_targets(&batch).iter().zip(&batch.rewards).map(|(y, r)| (y - r) / gamma).collect();
    assert!(a.iter().all(|v| v.abs() <= 0.5 + 1e-6), "{a:?}");
    // σ′ = 10 ≫ c: nearly every draw is clipped, to both sides.
    assert!(a.iter().filter(|v| (**v - 0.5).abs() < 1e-6).count() > n / 3);
    assert!(a.iter().filter(|v| (**v + 0.5).abs() < 1e-6).count() > n / 3);
    // μ′ ≡ tanh(large) = 1: ã = clip(1 + clip(ε′, −c, c), −1, 1) ∈ [0.5, 1].
    let last = *agent.target_actor().layers().last().unwrap();
    agent.target_actor_mut().params_mut()[last.bias_offset] = 20.0;
    let a: Vec<f32> =
        agent.td_targets(&batch).iter().zip(&batch.rewards).map(|(y, r)| (y - r) / gamma).collect();
    assert!(a.iter().all(|v| (0.5 - 1e-6..=1.0 + 1e-6).contains(v)), "{a:?}");
    assert!(a.iter().filter(|v| (**v - 1.0).abs() < 1e-6).count() > n / 3);
    // Without smoothing ã = μ′(s′) exactly.
    let mut plain =
        Td3::new(Td3Config { target_policy_noise: 0.0, ..base }, 3, &[-2.0], &[2.0], 0, 1).unwrap();
    plain.target_actor_mut().params_mut().fill(0.0);
    make_action_critic(plain.target_critic_mut(0), 3);
    assert_eq!(plain.td_targets(&batch), &batch.rewards[..]);
}

/// Pendulum-v1 transitions from uniformly random actions.
fn random_replay(kind: &ReplayConfig, n: usize, seed: u64) -> Box<dyn ReplayBuffer> {
    let mut env = regulus::env::make("Pendulum-v1").unwrap();
    let mut replay = kind.build(10_000, 3, 1).unwrap();
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let (obs, _) = env.reset(Some(seed), &Default::default()).unwrap();
    let mut obs: Vec<f32> = obs.iter().map(|&v| v as f32).collect();
    for _ in 0..n {
        let a = rng.random_range(-2.0..2.0);
        let step = env.step(regulus::env::Action::Continuous(&[a])).unwrap();
        let next: Vec<f32> = step.obs.iter().map(|&v| v as f32).collect();
        let (reward, terminated, truncated) = (step.reward, step.terminated, step.truncated);
        replay.push(&obs, &[a as f32], reward as f32, &next, terminated);
        obs = if truncated || terminated {
            env.reset(Some(rng.random()), &Default::default()).unwrap().0.iter().map(|&v| v as f32).collect()
        } else {
            next
        };
    }
    replay
}

#[test]
fn critics_see_actions_scaled_to_the_unit_box_and_exploration_stays_in_the_env_box() {
    // Every stored action is 1.5 N·m in the box [−2, 2]: the critic sees 0.75.
    let config = Td3Config { hidden: vec![1], batch_size: 16, n_critics: 1, ..Td3Config::default() };
    let mut agent = Td3::new(config, 3, &[-2.0], &[2.0], 0, 3).unwrap();
    make_action_critic(agent.critic_mut(0), 3);
    let mut replay = ReplayConfig::Uniform.build(100, 3, 1).unwrap();
    for i in 0..20 {
        replay.push(&[i as f32, 0.0, 1.0], &[1.5], -1.0, &[0.0, 1.0, 0.0], false);
    }
    let stats = agent.update(replay.as_mut(), &mut Pcg64Mcg::seed_from_u64(0));
    assert!((stats.mean_q - 0.75).abs() < 1e-6, "{stats:?}");

    // An asymmetric box: exploring actions stay inside; without noise they are the policy's.
    let (low, high) = ([-1.0, 0.0], [3.0, 10.0]);
    let quiet = Td3Config {
        hidden: vec![16],
        action_noise: ActionNoise::None,
        batch_size: 8,
        ..Td3Config::default()
    };
    let mut agent = Td3::new(quiet, 3, &low, &high, 0, 4).unwrap();
    let mut policy = agent.policy();
    let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
    let obs = [0.3f32, -0.7, 2.0];
    agent.act_explore(&obs, 0, &mut a);
    policy.act(&obs.map(|v| v as f64), &[], &mut b).unwrap();
    assert_eq!(a, b);
    let loud = Td3Config {
        hidden: vec![16],
        action_noise: ActionNoise::Gaussian { sigma: 10.0 },
        batch_size: 8,
        ..Td3Config::default()
    };
    let mut agent = Td3::new(loud, 3, &low, &high, 0, 4).unwrap();
    let mut at_bounds = 0;
    for _ in 0..200 {
        agent.act_explore(&obs, 0, &mut a);
        for k in 0..2 {
            assert!((low[k]..=high[k]).contains(&a[k]), "{a:?}");
            at_bounds += (a[k] == low[k] || a[k] == high[k]) as usize;
        }
    }
    assert!(at_bounds > 300, "σ = 10 should saturate most coordinates, got {at_bounds} of 400");
}

/// J(μ) = mean over the stored observations of Q(s, μ(s)), with `critic`.
fn actor_objective(actor: &Mlp, critic: &Mlp, obs: &[f32]) -> f64 {
    let n = obs.len() / 3;
    let mut mu = vec![0.0; n];
    actor.predict(obs, n, &mut mu);
    let sa: Vec<f32> = (0..n).flat_map(|i| [obs[3 * i], obs[3 * i + 1], obs[3 * i + 2], mu[i]]).collect();
    let mut q = vec![0.0; n];
    critic.predict(&sa, n, &mut q);
    q.iter().map(|&v| v as f64).sum::<f64>() / n as f64
}

#[test]
fn the_actor_step_ascends_the_critic() {
    // A small learning rate keeps the step first-order: with the right gradient direction
    // Adam's first step changes J by about +lr·Σ|∂J/∂θ|.
    let replay_kind = ReplayConfig::Uniform;
    let mut replay = random_replay(&replay_kind, 64, 9);
    let mut probe = Batch::new(64, 3, 1);
    replay.sample(&mut Pcg64Mcg::seed_from_u64(1), &mut probe);
    for seed in 0..3 {
        let config = Td3Config {
            hidden: vec![32, 32],
            batch_size: 256,
            learning_rate: 1e-5,
            policy_delay: 1,
            ..Td3Config::default()
        };
        let mut agent = Td3::new(config, 3, &[-2.0], &[2.0], 0, seed).unwrap();
        let before = agent.actor().clone();
        agent.update(replay.as_mut(), &mut Pcg64Mcg::seed_from_u64(seed));
        let critic = agent.critic(0);
        let (j0, j1) = (
            actor_objective(&before, critic, &probe.obs),
            actor_objective(agent.actor(), critic, &probe.obs),
        );
        assert!(j1 > j0, "seed {seed}: J went from {j0} to {j1}");
    }
}

/// A buffer that hands out fixed rows: `sample` the critic's, `sample_uniform` the actor's,
/// counting the calls of each.
struct TwoBatches {
    critic_rows: Batch,
    actor_rows: Batch,
    samples: usize,
    uniform_samples: usize,
    /// The TD errors of the last `update_priorities`.
    priorities: Vec<f32>,
}

impl ReplayBuffer for TwoBatches {
    fn push(&mut self, _: &[f32], _: &[f32], _: f32, _: &[f32], _: bool) {
        unimplemented!("the rows are fixed")
    }
    fn len(&self) -> usize {
        self.critic_rows.batch_size()
    }
    fn capacity(&self) -> usize {
        self.len()
    }
    fn obs_dim(&self) -> usize {
        3
    }
    fn act_dim(&self) -> usize {
        1
    }
    fn sample(&mut self, _: &mut Pcg64Mcg, batch: &mut Batch) {
        self.samples += 1;
        batch.clone_from(&self.critic_rows);
    }
    fn sample_uniform(&mut self, _: &mut Pcg64Mcg, batch: &mut Batch) {
        self.uniform_samples += 1;
        batch.clone_from(&self.actor_rows);
    }
    fn update_priorities(&mut self, _: &[usize], td_errors: &[f32]) {
        self.priorities = td_errors.to_vec();
    }
    fn save(&self, _: &mut dyn std::io::Write) -> std::io::Result<()> {
        unimplemented!("not saved")
    }
    fn load(&mut self, _: &mut dyn std::io::Read) -> Result<(), regulus::replay::ReplayError> {
        unimplemented!("not loaded")
    }
}

#[test]
fn a_uniform_actor_batch_trains_the_actor_on_its_own_draw_and_the_critics_on_the_shared_one() {
    // The critics' rows and other rows for the actor, with other observations.
    let critic_rows = hand_batch(16);
    let mut other = hand_batch(16);
    for (i, o) in other.obs.iter_mut().enumerate() {
        *o = 0.7 - 0.09 * i as f32;
    }
    let run = |actor_batch, actor_rows: &Batch, policy_delay| {
        let config =
            Td3Config { hidden: vec![8], batch_size: 16, policy_delay, actor_batch, ..Td3Config::default() };
        let mut agent = Td3::new(config, 3, &[-2.0], &[2.0], 0, 3).unwrap();
        let mut replay = TwoBatches {
            critic_rows: critic_rows.clone(),
            actor_rows: actor_rows.clone(),
            samples: 0,
            uniform_samples: 0,
            priorities: Vec::new(),
        };
        let mut rng = Pcg64Mcg::seed_from_u64(4);
        agent.update(&mut replay, &mut rng);
        let critic_after_one = agent.critic(0).params().to_vec();
        for _ in 0..3 {
            agent.update(&mut replay, &mut rng);
        }
        (agent.actor().params().to_vec(), critic_after_one, replay.samples, replay.uniform_samples)
    };
    // One draw per critic update, and one more per (delayed) actor update when asked.
    let (shared, critic_shared, n, u) = run(ActorBatch::Shared, &other, 2);
    assert_eq!((n, u), (4, 0));
    let (own, critic_own, n, u) = run(ActorBatch::Uniform, &other, 2);
    assert_eq!((n, u), (4, 2));
    // The first critic step is the same either way; the actor learns from other states.
    assert_eq!(critic_shared, critic_own);
    assert_ne!(shared, own);
    // Given the critics' own rows, the actor's draw reproduces the shared update bit for bit:
    // the option changes which states the actor sees and nothing else.
    let (same_rows, _, _, _) = run(ActorBatch::Uniform, &critic_rows, 2);
    assert_eq!(shared, same_rows);
    // DDPG passes the option on.
    let ddpg: DdpgConfig = toml::from_str("actor_batch = \"uniform\"").unwrap();
    assert_eq!(ddpg.to_td3().actor_batch, ActorBatch::Uniform);
    assert_eq!(DdpgConfig::default().to_td3().actor_batch, ActorBatch::Shared);
}

#[test]
fn lap_options_set_the_critic_loss_its_weights_and_the_priority_floor() {
    // Rows with importance weights other than 1, and the same rows with weights 1.
    let mut weighted = hand_batch(16);
    for (i, w) in weighted.weights.iter_mut().enumerate() {
        *w = 0.1 + 0.05 * i as f32;
    }
    let unweighted = hand_batch(16);
    // One critic update of a one-critic TD3 (no smoothing noise, so the targets are fixed):
    // the critic's parameters, the reported loss and the TD errors handed back.
    let run = |config: Td3Config, rows: &Batch| {
        let config =
            Td3Config { hidden: vec![8], batch_size: 16, n_critics: 1, target_policy_noise: 0.0, ..config };
        let mut agent = Td3::new(config, 3, &[-2.0], &[2.0], 0, 3).unwrap();
        let mut replay = TwoBatches {
            critic_rows: rows.clone(),
            actor_rows: rows.clone(),
            samples: 0,
            uniform_samples: 0,
            priorities: Vec::new(),
        };
        let stats = agent.update(&mut replay, &mut Pcg64Mcg::seed_from_u64(4));
        (agent.critic(0).params().to_vec(), stats.loss, replay.priorities)
    };
    let d = Td3Config::default;
    let (mse_weighted, mse_loss, td) = run(d(), &weighted);
    let (mse_unweighted, _, _) = run(d(), &unweighted);
    assert_ne!(mse_weighted, mse_unweighted, "the weights must matter by default");
    // importance_weights = false: the weighted rows train as if every weight were 1.
    let (ignored, _, _) = run(Td3Config { importance_weights: false, ..d() }, &weighted);
    assert_eq!(ignored, mse_unweighted);
    // critic_loss = "huber": (1/N) Σ w·huber(δ), δ the same TD errors (the first step of the
    // same critic); the default is (1/N) Σ w·δ².
    let mean = |f: &dyn Fn(f64) -> f64| {
        td.iter().zip(&weighted.weights).map(|(&e, &w)| w as f64 * f(e as f64)).sum::<f64>() / 16.0
    };
    let huber = |e: f64| if e < 1.0 { 0.5 * e * e } else { e - 0.5 };
    assert!((mse_loss - mean(&|e| e * e)).abs() < 1e-4 * mse_loss.max(1.0), "{mse_loss}");
    assert!(td.iter().any(|&e| e > 1.0) && td.iter().any(|&e| e < 1.0), "both branches: {td:?}");
    let (huber_params, huber_loss, huber_td) = run(Td3Config { critic_loss: QLoss::Huber, ..d() }, &weighted);
    assert!((huber_loss - mean(&huber)).abs() < 1e-4 * huber_loss.max(1.0), "{huber_loss}");
    assert_ne!(huber_params, mse_weighted);
    assert_eq!(huber_td, td, "the loss does not change the TD errors handed back");
    // priority_floor: the TD errors handed back are at least the floor, the rest unchanged.
    let (_, _, floored) = run(Td3Config { priority_floor: 1.0, ..d() }, &weighted);
    for (&f, &e) in floored.iter().zip(&td) {
        assert_eq!(f, e.max(1.0));
    }
    // DDPG passes the options on, TOML names them, and the defaults are not written.
    let ddpg: DdpgConfig =
        toml::from_str("critic_loss = \"huber\"\nimportance_weights = false\npriority_floor = 1.0").unwrap();
    let t = ddpg.to_td3();
    assert_eq!((t.critic_loss, t.importance_weights, t.priority_floor), (QLoss::Huber, false, 1.0));
    let t = DdpgConfig::default().to_td3();
    assert_eq!((t.critic_loss, t.importance_weights, t.priority_floor), (QLoss::Mse, true, 0.0));
    let text = toml::to_string(&DdpgConfig::default()).unwrap();
    for key in ["critic_loss", "importance_weights", "priority_floor"] {
        assert!(!text.contains(key), "{text}");
    }
    let err = toml::from_str::<Td3Config>("critic_loss = \"l1\"").unwrap_err().to_string();
    assert!(err.contains("l1") && err.contains("huber") && err.contains("mse"), "{err}");
}

#[test]
fn a_half_uniform_critic_batch_trains_on_one_prioritized_and_one_uniform_half() {
    // Eight rows from `sample`, eight others from `sample_uniform`.
    let prioritized = hand_batch(8);
    let mut uniform = hand_batch(8);
    for (i, o) in uniform.obs.iter_mut().enumerate() {
        *o = 0.7 - 0.09 * i as f32;
    }
    uniform.weights.fill(1.0);
    for (k, i) in uniform.indices.iter_mut().enumerate() {
        *i = 8 + k;
    }
    let mut joined = Batch::new(16, 3, 1);
    for (to, (a, b)) in [
        (&mut joined.obs, (&prioritized.obs, &uniform.obs)),
        (&mut joined.next_obs, (&prioritized.next_obs, &uniform.next_obs)),
        (&mut joined.actions, (&prioritized.actions, &uniform.actions)),
        (&mut joined.rewards, (&prioritized.rewards, &uniform.rewards)),
        (&mut joined.terminated, (&prioritized.terminated, &uniform.terminated)),
        (&mut joined.weights, (&prioritized.weights, &uniform.weights)),
    ] {
        *to = [a.as_slice(), b.as_slice()].concat();
    }
    joined.indices = [prioritized.indices.as_slice(), uniform.indices.as_slice()].concat();
    let run = |critic_batch, critic_rows: &Batch, actor_rows: &Batch| {
        let config = Td3Config {
            hidden: vec![8],
            batch_size: 16,
            policy_delay: 1,
            critic_batch,
            ..Td3Config::default()
        };
        let mut agent = Td3::new(config, 3, &[-2.0], &[2.0], 0, 3).unwrap();
        let mut replay = TwoBatches {
            critic_rows: critic_rows.clone(),
            actor_rows: actor_rows.clone(),
            samples: 0,
            uniform_samples: 0,
            priorities: Vec::new(),
        };
        agent.update(&mut replay, &mut Pcg64Mcg::seed_from_u64(4));
        let params = (agent.critic(0).params().to_vec(), agent.actor().params().to_vec());
        (params, replay.samples, replay.uniform_samples, replay.priorities)
    };
    // One draw of each kind; the update is that of the two halves drawn as one batch, and
    // every row's priority goes back.
    let (half, n, u, td) = run(CriticBatch::HalfUniform, &prioritized, &uniform);
    assert_eq!((n, u, td.len()), (1, 1, 16));
    let (whole, n, u, td_whole) = run(CriticBatch::Replay, &joined, &joined);
    assert_eq!((n, u), (1, 0));
    assert_eq!(half, whole);
    assert_eq!(td, td_whole);
    // DDPG passes it on; batch size 1 cannot be halved; the default is not written.
    let ddpg: DdpgConfig = toml::from_str("critic_batch = \"half_uniform\"").unwrap();
    assert_eq!(ddpg.to_td3().critic_batch, CriticBatch::HalfUniform);
    let one = Td3Config { batch_size: 1, critic_batch: CriticBatch::HalfUniform, ..Td3Config::default() };
    let err = one.validate().unwrap_err().to_string();
    assert!(err.contains("critic_batch") && err.contains("batch_size"), "{err}");
    assert!(!toml::to_string(&DdpgConfig::default()).unwrap().contains("critic_batch"));
}

/// The largest change of any parameter between `before` and `after`.
fn largest_change(before: &[f32], after: &[f32]) -> f32 {
    before.iter().zip(after).map(|(b, a)| (a - b).abs()).fold(0.0, f32::max)
}

/// The agent of the one-update tests: one hidden layer of 16, batches of 32 from a replay of
/// 64, an actor update at every critic update, on a 3-observation, 1-action (±2) task.
fn small_config() -> Td3Config {
    Td3Config { hidden: vec![16], batch_size: 32, policy_delay: 1, ..Td3Config::default() }
}

fn small_agent(config: Td3Config) -> Td3 {
    Td3::new(config, 3, &[-2.0], &[2.0], 0, 5).unwrap()
}

#[test]
fn the_actor_steps_at_its_own_learning_rate() {
    // Adam's first step moves a parameter by about its learning rate (g/√g² = ±1), so the
    // largest change of the actor tells the rate; the critics, updated before the actor from
    // the same batch, do not depend on it.
    let mut replay = random_replay(&ReplayConfig::Uniform, 64, 9);
    let mut first_step = |actor_learning_rate| {
        let mut agent = small_agent(Td3Config { actor_learning_rate, ..small_config() });
        let before = agent.actor().params().to_vec();
        agent.update(replay.as_mut(), &mut Pcg64Mcg::seed_from_u64(5));
        (largest_change(&before, agent.actor().params()), agent.critic(0).params().to_vec())
    };
    let (shared, critic_shared) = first_step(None);
    let (slow, critic_slow) = first_step(Some(1e-4));
    assert!((shared - 1e-3).abs() < 1e-5, "{shared}");
    assert!((slow - 1e-4).abs() < 1e-6, "{slow}");
    assert_eq!(critic_shared, critic_slow);
    let ddpg = DdpgConfig { actor_learning_rate: Some(1e-4), ..DdpgConfig::default() };
    assert_eq!(ddpg.to_td3().actor_learning_rate, Some(1e-4));
}

#[test]
fn only_the_preactivation_penalty_reaches_a_saturated_actor() {
    // The actor's output is z = 20 for every state (last layer: weights 0, bias 20), where
    // tanh′ rounds to 0: the critic's gradient and an action penalty, both through tanh, leave
    // the actor as it is; the pre-activation penalty's 2λ·z/(N·d) moves the bias down by
    // Adam's first step, the learning rate.
    let mut replay = random_replay(&ReplayConfig::Uniform, 64, 9);
    let mut after_one_update = |action_l2, preactivation_l2| {
        let mut agent = small_agent(Td3Config { action_l2, preactivation_l2, ..small_config() });
        let last = *agent.actor().layers().last().unwrap();
        let p = agent.actor_mut().params_mut();
        p[last.weight_offset..last.bias_offset].fill(0.0);
        p[last.bias_offset] = 20.0;
        let before = agent.actor().params().to_vec();
        let stats = agent.update(replay.as_mut(), &mut Pcg64Mcg::seed_from_u64(5));
        (before, agent.actor().params().to_vec(), last.bias_offset, stats.actor_loss)
    };
    for action_l2 in [0.0, 1.0] {
        let (before, after, _, _) = after_one_update(action_l2, 0.0);
        assert_eq!(before, after, "action_l2 = {action_l2}");
    }
    let (before, after, bias, loss) = after_one_update(0.0, 1e-2);
    assert!((before[bias] - after[bias] - 1e-3).abs() < 1e-5, "{} → {}", before[bias], after[bias]);
    let (_, _, _, loss_without) = after_one_update(0.0, 0.0);
    // The reported actor loss includes λ_z·mean(z²) = 1e-2 · 400.
    assert!((loss - loss_without - 4.0).abs() < 1e-3, "{loss} against {loss_without}");
}

#[test]
fn inverting_gradients_move_a_saturated_actor_back_inside_its_bounds() {
    // The actor's output is z = ±20 for every state (tanh′ rounds to 0). With inverting
    // gradients each row's ∇_a Q reaches z scaled by the distance to the bound it points at:
    // 0 towards the bound the actor sits on, 1 towards the other. So the output bias can
    // only move inwards, and Adam's first step moves it by the learning rate (the critic
    // is random: its ∇_a Q points inwards on some rows of the batch).
    let mut replay = random_replay(&ReplayConfig::Uniform, 64, 9);
    for (z, inwards) in [(20.0f32, -1.0f32), (-20.0, 1.0)] {
        let mut agent = small_agent(Td3Config { inverting_gradients: true, ..small_config() });
        let last = *agent.actor().layers().last().unwrap();
        let p = agent.actor_mut().params_mut();
        p[last.weight_offset..last.bias_offset].fill(0.0);
        p[last.bias_offset] = z;
        let before = agent.actor().params()[last.bias_offset];
        agent.update(replay.as_mut(), &mut Pcg64Mcg::seed_from_u64(5));
        let after = agent.actor().params()[last.bias_offset];
        assert!(((after - before) * inwards - 1e-3).abs() < 1e-5, "z = {z}: bias {before} → {after}");
    }
    // An actor inside the box is moved either way, and DDPG passes the switch on.
    let mut replay_inside = random_replay(&ReplayConfig::Uniform, 64, 9);
    let mut agent = small_agent(Td3Config { inverting_gradients: true, ..small_config() });
    let before = agent.actor().params().to_vec();
    agent.update(replay_inside.as_mut(), &mut Pcg64Mcg::seed_from_u64(5));
    assert!(largest_change(&before, agent.actor().params()) > 5e-4);
    let ddpg = DdpgConfig { inverting_gradients: true, ..DdpgConfig::default() };
    assert!(ddpg.to_td3().inverting_gradients);
}

#[test]
fn the_action_penalty_and_critic_weight_decay_shrink_what_they_act_on() {
    // λ_a = 100 outweighs the critic's gradient: the actor's actions move towards 0. λ_w = 1
    // shrinks the critic's weights against no decay over the same 50 updates.
    let replay_kind = ReplayConfig::Uniform;
    let mut replay = random_replay(&replay_kind, 64, 9);
    let mut probe = Batch::new(64, 3, 1);
    replay.sample(&mut Pcg64Mcg::seed_from_u64(1), &mut probe);
    let mut train = |action_l2, critic_weight_decay| {
        let mut agent = small_agent(Td3Config { action_l2, critic_weight_decay, ..small_config() });
        let mut rng = Pcg64Mcg::seed_from_u64(5);
        for _ in 0..50 {
            agent.update(replay.as_mut(), &mut rng);
        }
        let mut mu = vec![0.0; 64];
        agent.actor().predict(&probe.obs, 64, &mut mu);
        let mean_abs = mu.iter().map(|v| v.abs() as f64).sum::<f64>() / 64.0;
        let norm = agent.critic(0).params().iter().map(|&v| (v as f64).powi(2)).sum::<f64>().sqrt();
        (mean_abs, norm)
    };
    let (plain_actions, plain_norm) = train(0.0, 0.0);
    let (penalized_actions, _) = train(100.0, 0.0);
    let (_, decayed_norm) = train(0.0, 1.0);
    assert!(penalized_actions < 0.5 * plain_actions, "{penalized_actions} against {plain_actions}");
    assert!(decayed_norm < plain_norm, "{decayed_norm} against {plain_norm}");
}

/// Builds an agent from a seed.
type MakeAgent = Box<dyn Fn(u64) -> Box<dyn OffPolicyAgent>>;

fn saved(agent: &dyn OffPolicyAgent) -> Vec<u8> {
    let mut bytes = Vec::new();
    agent.save(&mut bytes).unwrap();
    bytes
}

fn saved_replay(replay: &dyn ReplayBuffer) -> Vec<u8> {
    let mut bytes = Vec::new();
    replay.save(&mut bytes).unwrap();
    bytes
}

/// Runs `k` rounds of (explore, update) and returns everything observable.
fn rounds(
    agent: &mut dyn OffPolicyAgent,
    replay: &mut dyn ReplayBuffer,
    rng: &mut Pcg64Mcg,
    k: usize,
) -> Vec<(UpdateStats, f64)> {
    let mut out = Vec::new();
    let mut a = [0.0];
    for i in 0..k {
        agent.act_explore(&[0.2, -0.4, i as f32 * 0.1], i as u64, &mut a);
        out.push((agent.update(replay, rng), a[0]));
    }
    out
}

#[test]
fn save_then_load_continues_bit_exactly() {
    let td3 = Td3Config {
        hidden: vec![32, 32],
        batch_size: 32,
        action_noise: ActionNoise::OrnsteinUhlenbeck { sigma: 0.3, theta: 0.15, dt: 0.01 },
        ..Td3Config::default()
    };
    let ddpg = DdpgConfig { hidden: vec![32, 32], batch_size: 32, ..DdpgConfig::default() };
    let ddpg_ln = DdpgConfig { layer_norm: true, ..ddpg.clone() };
    let rank = ReplayConfig::Rank(PrioritizedConfig::default());
    let cases: Vec<(MakeAgent, ReplayConfig)> = vec![
        (
            Box::new(move |s| -> Box<dyn OffPolicyAgent> {
                Box::new(Td3::new(td3.clone(), 3, &[-2.0], &[2.0], 0, s).unwrap())
            }),
            ReplayConfig::Uniform,
        ),
        (
            Box::new(move |s| -> Box<dyn OffPolicyAgent> {
                Box::new(Ddpg::new(ddpg.clone(), 3, &[-2.0], &[2.0], 0, s).unwrap())
            }),
            rank,
        ),
        (
            Box::new(move |s| -> Box<dyn OffPolicyAgent> {
                Box::new(Ddpg::new(ddpg_ln.clone(), 3, &[-2.0], &[2.0], 0, s).unwrap())
            }),
            ReplayConfig::Uniform,
        ),
    ];
    for (make, kind) in cases {
        let mut agent = make(5);
        let mut replay = random_replay(&kind, 600, 2);
        let mut rng = Pcg64Mcg::seed_from_u64(11);
        rounds(agent.as_mut(), replay.as_mut(), &mut rng, 7);
        let (bytes, replay_bytes, rng_at_save) =
            (saved(agent.as_ref()), saved_replay(replay.as_ref()), rng.clone());
        let straight = rounds(agent.as_mut(), replay.as_mut(), &mut rng, 9);

        let mut restored = make(99); // another seed: everything must come from the file
        restored.load(&mut &bytes[..]).unwrap();
        assert_eq!(saved(restored.as_ref()), bytes, "{}: load then save changes the bytes", agent.name());
        let mut replay2 = regulus::replay::load_replay(&mut &replay_bytes[..]).unwrap();
        let mut rng2 = rng_at_save;
        let resumed = rounds(restored.as_mut(), replay2.as_mut(), &mut rng2, 9);
        assert_eq!(straight, resumed, "{}", agent.name());
        assert_eq!(saved(agent.as_ref()), saved(restored.as_ref()), "{}", agent.name());
    }
    // A checkpoint of another shape is refused with a hint.
    let small =
        Td3::new(Td3Config { hidden: vec![8], ..Td3Config::default() }, 3, &[-2.0], &[2.0], 0, 0).unwrap();
    let mut big =
        Td3::new(Td3Config { hidden: vec![16], ..Td3Config::default() }, 3, &[-2.0], &[2.0], 0, 0).unwrap();
    let err = load_error(big.load(&mut &saved(&small)[..]));
    assert!(err.contains("own config"), "{err}");
    // So is one without layer normalization for a config with it.
    let normed = |layer_norm| DdpgConfig { hidden: vec![8], layer_norm, ..DdpgConfig::default() };
    let plain = Ddpg::new(normed(false), 3, &[-2.0], &[2.0], 0, 0).unwrap();
    let err =
        load_error(Ddpg::new(normed(true), 3, &[-2.0], &[2.0], 0, 0).unwrap().load(&mut &saved(&plain)[..]));
    assert!(err.contains("layer_norm: false") && err.contains("own config"), "{err}");
    let bytes = saved(&small);
    let err = load_error(
        Td3::new(Td3Config { hidden: vec![8], ..Td3Config::default() }, 3, &[-2.0], &[2.0], 0, 0)
            .unwrap()
            .load(&mut &bytes[..bytes.len() - 3]),
    );
    assert!(err.contains("agent state"), "{err}");
}

#[test]
fn updates_and_exploring_actions_allocate_nothing() {
    // Batch 100 runs the engine's batched kernel (batch 4 its per-row loops, below the kernel's
    // threshold only at batch 1): neither allocates; everything the agent needs is allocated
    // in `new`.
    for (n_critics, batch_size) in [(1, 100), (2, 100), (2, 4)] {
        let config = Td3Config { hidden: vec![64, 64], batch_size, n_critics, ..Td3Config::default() };
        let mut agent = Td3::new(config, 3, &[-2.0], &[2.0], 0, 0).unwrap();
        let mut replay = random_replay(&ReplayConfig::Uniform, 500, 3);
        let mut rng = Pcg64Mcg::seed_from_u64(0);
        let obs = [0.1f32, 0.2, 0.3];
        let mut a = [0.0];
        // Warm-up: the first predict sizes the engine's per-thread scratch.
        for _ in 0..3 {
            agent.update(replay.as_mut(), &mut rng);
            agent.act_explore(&obs, 0, &mut a);
        }
        let before = allocations();
        for _ in 0..20 {
            agent.update(replay.as_mut(), &mut rng);
            agent.act_explore(&obs, 0, &mut a);
        }
        assert_eq!(
            allocations() - before,
            0,
            "TD3 ({n_critics} critics, batch {batch_size}) allocated while learning or acting"
        );
    }
}

#[test]
fn the_training_loop_allocates_nothing_per_step() {
    // RLtools' TD3 setting on Pendulum-v1 without evaluations or a run directory: whatever the
    // loop allocates (buffers, the update-log window) it allocates once, so twice the steps
    // make exactly as many allocations.
    let count = |steps: u64| {
        let config = LoopConfig {
            total_steps: steps,
            learning_starts: 100,
            buffer_size: 10_000,
            eval_every: 0,
            checkpoint_every: 0,
            ..LoopConfig::default()
        };
        let mut env = regulus::env::make("Pendulum-v1").unwrap();
        let mut eval_env = regulus::env::make("Pendulum-v1").unwrap();
        let (low, high) = action_box(env.as_ref());
        let td3 = Td3Config { hidden: vec![64, 64], batch_size: 100, gamma: 0.99, ..Td3Config::default() };
        let mut agent = Td3::new(td3, 3, &low, &high, steps, 0).unwrap();
        let mut replay = ReplayConfig::Uniform.build(10_000, 3, 1).unwrap();
        let mut state = LoopState::new(0);
        let before = allocations();
        train(
            &config,
            env.as_mut(),
            eval_env.as_mut(),
            &mut agent,
            replay.as_mut(),
            &mut state,
            None,
            &mut quiet,
        )
        .unwrap();
        allocations() - before
    };
    // The first run also sizes the engine's per-thread scratch for acting and targets.
    count(200);
    let (short, long) = (count(600), count(1_200));
    assert_eq!(short, long, "600 steps made {short} allocations, 1200 steps {long}");
}

#[test]
fn bad_configs_are_refused_with_the_offending_setting() {
    let new = |c: Td3Config| Td3::new(c, 3, &[-2.0], &[2.0], 0, 0).err().unwrap().to_string();
    let d = Td3Config::default;
    for (config, needle) in [
        (Td3Config { policy_delay: 0, ..d() }, "policy_delay"),
        (Td3Config { tau: 0.0, ..d() }, "tau"),
        (Td3Config { gamma: 1.5, ..d() }, "gamma"),
        (Td3Config { n_critics: 0, ..d() }, "n_critics"),
        (Td3Config { batch_size: 0, ..d() }, "batch_size"),
        (Td3Config { learning_rate: -1.0, ..d() }, "learning_rate"),
        (Td3Config { hidden: vec![64, 0], ..d() }, "hidden"),
        (Td3Config { target_policy_noise: -0.1, ..d() }, "target_policy_noise"),
        (Td3Config { target_noise_clip: f64::NAN, ..d() }, "target_noise_clip"),
        (Td3Config { max_grad_norm: Some(0.0), ..d() }, "max_grad_norm"),
        (Td3Config { action_noise: ActionNoise::Gaussian { sigma: -1.0 }, ..d() }, "sigma"),
        (Td3Config { actor_learning_rate: Some(0.0), ..d() }, "actor_learning_rate"),
        (Td3Config { critic_weight_decay: -1.0, ..d() }, "critic_weight_decay"),
        (Td3Config { action_l2: f64::NAN, ..d() }, "action_l2"),
        (Td3Config { preactivation_l2: f64::INFINITY, ..d() }, "preactivation_l2"),
        (Td3Config { priority_floor: -1.0, ..d() }, "priority_floor"),
        (Td3Config { priority_floor: f64::NAN, ..d() }, "priority_floor"),
        (
            Td3Config {
                action_noise: ActionNoise::OrnsteinUhlenbeck { sigma: 0.2, theta: 0.0, dt: 0.01 },
                ..d()
            },
            "theta",
        ),
    ] {
        let err = new(config);
        assert!(err.contains(needle) && err.starts_with("td3."), "{needle}: {err}");
    }
    let err = Ddpg::new(DdpgConfig { tau: 2.0, ..DdpgConfig::default() }, 3, &[-2.0], &[2.0], 0, 0)
        .err()
        .unwrap()
        .to_string();
    assert!(err.starts_with("ddpg.tau"), "{err}");
    // Action boxes.
    for (low, high, needle) in [
        (&[-1.0][..], &[1.0, 1.0][..], "as many"),
        (&[][..], &[][..], "at least one"),
        (&[1.0][..], &[1.0][..], "low < high"),
        (&[f64::NEG_INFINITY][..], &[1.0][..], "finite"),
    ] {
        let err = Td3::new(d(), 3, low, high, 0, 0).err().unwrap().to_string();
        assert!(err.contains(needle), "{needle}: {err}");
    }
    // TOML: a typo and an unknown noise kind are named.
    let err = toml::from_str::<Td3Config>("policy_dely = 2").unwrap_err().to_string();
    assert!(err.contains("policy_dely"), "{err}");
    let err = toml::from_str::<Td3Config>("action_noise = { kind = \"pink\" }").unwrap_err().to_string();
    assert!(err.contains("pink"), "{err}");
    let ok: Td3Config =
        toml::from_str("action_noise = { kind = \"ornstein_uhlenbeck\", sigma = 0.2 }\nmax_grad_norm = 10.0")
            .unwrap();
    assert_eq!(ok.action_noise, ActionNoise::OrnsteinUhlenbeck { sigma: 0.2, theta: 0.15, dt: 0.01 });
    assert_eq!(ok.max_grad_norm, Some(10.0));
    let err = toml::from_str::<Td3Config>("actor_batch = \"low\"").unwrap_err().to_string();
    assert!(err.contains("low") && err.contains("shared") && err.contains("uniform"), "{err}");
    // Defaults round-trip through TOML, and the default actor batch is not written, so the
    // configs of existing runs read the same.
    let text = toml::to_string(&Td3Config::default()).unwrap();
    assert!(!text.contains("actor_batch"), "{text}");
    assert_eq!(toml::from_str::<Td3Config>(&text).unwrap(), Td3Config::default());
}

/// Wraps a TD3 agent and records, at every episode start the loop announces, the env step it
/// came at and the Ornstein-Uhlenbeck state before the reset, and the state after the
/// episode's first exploring action.
struct EpisodeSpy {
    inner: Td3,
    step: u64,
    resets: Vec<(u64, f64)>,
    first_after_reset: Vec<f64>,
    just_reset: bool,
}

impl Agent for EpisodeSpy {
    fn name(&self) -> &'static str {
        self.inner.name()
    }
    fn on_episode_start(&mut self) {
        self.resets.push((self.step, self.inner.noise_state()[0]));
        self.inner.on_episode_start();
        assert!(self.inner.noise_state().iter().all(|&x| x == 0.0), "the OU state was not reset");
        self.just_reset = true;
    }
    fn policy(&self) -> Box<dyn regulus::policy::Policy> {
        self.inner.policy()
    }
    fn save(&self, w: &mut dyn std::io::Write) -> std::io::Result<()> {
        self.inner.save(w)
    }
    fn load(&mut self, r: &mut dyn std::io::Read) -> Result<(), AgentError> {
        self.inner.load(r)
    }
}

impl OffPolicyAgent for EpisodeSpy {
    fn act_explore(&mut self, obs: &[f32], step: u64, action: &mut [f64]) {
        self.inner.act_explore(obs, step, action);
        if std::mem::take(&mut self.just_reset) {
            self.first_after_reset.push(self.inner.noise_state()[0]);
        }
    }
    fn on_step(&mut self, step: u64) {
        self.step = step;
        self.inner.on_step(step);
    }
    fn update(&mut self, replay: &mut dyn ReplayBuffer, rng: &mut Pcg64Mcg) -> UpdateStats {
        self.inner.update(replay, rng)
    }
}

#[test]
fn ornstein_uhlenbeck_noise_restarts_at_every_episode() {
    // θ = 0.01 makes the process nearly a random walk: after a 200-step episode |x| is of
    // order σ·√(200·dt) = 1.4, one step after a restart of order σ·√dt = 0.1.
    let (sigma, dt) = (1.0, 0.01);
    let config = Td3Config {
        hidden: vec![8],
        batch_size: 16,
        action_noise: ActionNoise::OrnsteinUhlenbeck { sigma, theta: 0.01, dt },
        ..Td3Config::default()
    };
    let mut env = regulus::env::make("Pendulum-v1").unwrap();
    let mut eval_env = regulus::env::make("Pendulum-v1").unwrap();
    let (low, high) = action_box(env.as_ref());
    let inner = Td3::new(config, 3, &low, &high, 0, 3).unwrap();
    let mut spy = EpisodeSpy { inner, step: 0, resets: vec![], first_after_reset: vec![], just_reset: false };
    let lc = LoopConfig {
        total_steps: 1_000,
        learning_starts: 50,
        buffer_size: 1_000,
        eval_every: 0,
        checkpoint_every: 0,
        ..LoopConfig::default()
    };
    let mut replay = ReplayConfig::Uniform.build(1_000, 3, 1).unwrap();
    let mut state = LoopState::new(3);
    train(&lc, env.as_mut(), eval_env.as_mut(), &mut spy, replay.as_mut(), &mut state, None, &mut quiet)
        .unwrap();
    // Once before the first episode, then after each of the first four 200-step episodes; the
    // fifth ends the run, which leaves the next episode (and its reset seed) to a resume.
    let steps: Vec<u64> = spy.resets.iter().map(|r| r.0).collect();
    assert_eq!(steps, [0, 200, 400, 600, 800]);
    // Episodes 2–4 explored for all their 200 steps: the state had wandered off 0 ...
    let before: Vec<f64> = spy.resets[2..].iter().map(|r| r.1.abs()).collect();
    assert!(before.iter().sum::<f64>() / before.len() as f64 > 0.5, "OU state before the resets: {before:?}");
    // ... and each episode's first action drew one increment from 0 (4σ√dt bounds it here).
    assert_eq!(spy.first_after_reset.len(), 5);
    for x in &spy.first_after_reset {
        assert!(x.abs() <= 4.0 * sigma * dt.sqrt(), "first OU value after a reset: {x}");
    }
}
