//! PPO: GAE against a hand computation, the clipped objective's gradient, orthogonal
//! initialization, save → load, bit-exact resume of the on-policy loop, and learning.

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use regulus::agent::ppo::{clipped_surrogate, Ppo, PpoConfig};
use regulus::agent::{Agent, AgentError};
use regulus::control::lqr::{Design, LqrPolicy};
use regulus::env::{make, Env, Space, VecEnv};
use regulus::nn::orthogonal_init;
use regulus::nn::{Activation, Mlp, MlpSpec};
use regulus::policy::{Policy, ZeroPolicy};
use regulus::replay::compute_gae;
use regulus::train::checkpoint;
use regulus::train::on_policy;
use regulus::train::{create_run_dir, evaluate, mean_std, LoopConfig, LoopState, Progress, RunDir};
use std::ops::ControlFlow;
use std::path::PathBuf;

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() < 1e-5
}

#[test]
fn gae_matches_a_hand_computation() {
    // Two copies, three steps, step-major rows (t · 2 + e); γ = 0.9, λ = 0.8.
    // Copy 0: step 0 goes on; step 1 is truncated by a time limit with V(final obs) = 3, so
    // its reward 2 becomes 2 + γ·3 = 4.7 (what the loop adds) and it is `done`; step 2
    // terminates. Copy 1 never ends and bootstraps from last_values[1] = 2.
    let (gamma, lambda) = (0.9f32, 0.8f32);
    let truncated_reward = 2.0 + gamma * 3.0;
    let rewards = [1.0, 0.0, truncated_reward, 0.0, -1.0, 1.0];
    let values = [0.5, 1.0, 1.0, 1.0, 2.0, 1.0];
    let dones = [0.0, 0.0, 1.0, 0.0, 1.0, 0.0];
    let last_values = [10.0, 2.0];
    let (mut adv, mut ret) = ([0.0f32; 6], [0.0f32; 6]);
    compute_gae(&rewards, &values, &dones, &last_values, 2, gamma, lambda, &mut adv, &mut ret);
    // Copy 0, by hand (a done step neither bootstraps nor carries the next advantage):
    //   Â₂ = −1 − 2 = −3                         (terminated: last_values[0] unused)
    //   Â₁ = 4.7 − 1 = 3.7                       (truncated: bootstrap inside the reward)
    //   Â₀ = (1 + 0.9·1 − 0.5) + 0.9·0.8·3.7 = 1.4 + 2.664 = 4.064
    // Copy 1:
    //   Â₂ = 1 + 0.9·2 − 1 = 1.8
    //   Â₁ = (0 + 0.9·1 − 1) + 0.72·1.8 = 1.196
    //   Â₀ = −0.1 + 0.72·1.196 = 0.76112
    let expected = [4.064, 0.76112, 3.7, 1.196, -3.0, 1.8];
    for k in 0..6 {
        assert!(close(adv[k], expected[k]), "Â[{k}] = {}, expected {}", adv[k], expected[k]);
        assert!(close(ret[k], expected[k] + values[k]), "R̂[{k}] = {}", ret[k]);
    }
}

#[test]
fn the_clipped_objective_has_no_gradient_beyond_the_clip_range() {
    let eps = 0.2;
    // Beyond the range on the side the advantage favours: the clipped term is the minimum
    // and the gradient is zero.
    assert_eq!(clipped_surrogate(1.5, 2.0, eps), (-1.2 * 2.0, 0.0));
    assert_eq!(clipped_surrogate(0.5, -1.0, eps).1, 0.0);
    assert!(close(clipped_surrogate(0.5, -1.0, eps).0, 0.8));
    // On the other side the unclipped term is the minimum: the gradient pulls back.
    assert_eq!(clipped_surrogate(1.5, -2.0, eps), (3.0, 3.0));
    assert_eq!(clipped_surrogate(0.5, 1.0, eps), (-0.5, -0.5));
    // Inside the range, d(−r Â)/d log π = −Â r, checked by finite differences in log π.
    for (ratio, adv) in [(1.1f64, 0.7f64), (0.9, -1.3), (1.5, -2.0), (0.5, 1.0), (1.3, 1.0), (0.7, -1.0)] {
        let loss = |lp: f64| clipped_surrogate(lp.exp() as f32, adv as f32, eps).0 as f64;
        let (lp, h) = (ratio.ln(), 1e-3);
        let numeric = (loss(lp + h) - loss(lp - h)) / (2.0 * h);
        let analytic = clipped_surrogate(ratio as f32, adv as f32, eps).1 as f64;
        assert!((numeric - analytic).abs() < 1e-3, "r {ratio}, Â {adv}: {numeric} vs {analytic}");
    }
}

#[test]
fn orthogonal_init_gives_orthonormal_rows_or_columns() {
    let spec = MlpSpec {
        input: 3,
        hidden: vec![8],
        output: 2,
        activation: Activation::Tanh,
        output_activation: Activation::Identity,
        layer_norm: false,
    };
    let mut rng = Pcg64Mcg::seed_from_u64(0);
    let mut net = Mlp::new(spec, &mut rng);
    orthogonal_init(&mut net, 2.0, 0.5, &mut rng);
    let layers = net.layers().to_vec();
    for (l, gain) in layers.iter().zip([2.0f64, 0.5]) {
        let w = &net.params()[l.weight_offset..l.bias_offset];
        let (r, c) = (l.output, l.input);
        // WᵀW = g² I for a tall matrix (8 × 3), WWᵀ = g² I for a wide one (2 × 8).
        let (n, dot): (usize, Box<dyn Fn(usize, usize) -> f64>) = if r >= c {
            (c, Box::new(|i, j| (0..r).map(|k| w[k * c + i] as f64 * w[k * c + j] as f64).sum()))
        } else {
            (r, Box::new(|i, j| (0..c).map(|k| w[i * c + k] as f64 * w[j * c + k] as f64).sum()))
        };
        for i in 0..n {
            for j in 0..n {
                let want = if i == j { gain * gain } else { 0.0 };
                assert!((dot(i, j) - want).abs() < 1e-5, "layer {l:?}: ({i}, {j}) = {}", dot(i, j));
            }
        }
        assert!(net.params()[l.bias_offset..l.bias_offset + l.output].iter().all(|&b| b == 0.0));
    }
}

fn pendulum_balance_config() -> PpoConfig {
    PpoConfig { n_envs: 4, n_steps: 256, gamma: 0.98, learning_rate: 1e-3, ..PpoConfig::default() }
}

#[test]
fn save_then_load_gives_identical_actions() {
    let config = PpoConfig { normalize_observations: true, ..pendulum_balance_config() };
    let mut a = Ppo::new(config.clone(), 3, &[-1.0], &[1.0], 5).unwrap();
    // Move the networks, log σ, optimizers and statistics away from their initial values.
    let mut envs = VecEnv::new((0..4).map(|_| make("pendulum-balance").unwrap()).collect()).unwrap();
    let mut eval_env = make("pendulum-balance").unwrap();
    let lc = LoopConfig { total_steps: 2048, eval_every: 0, checkpoint_every: 0, ..LoopConfig::default() };
    let mut state = LoopState::new(1);
    let mut quiet = |_: &Progress| ControlFlow::Continue(());
    on_policy::train(&lc, &mut envs, eval_env.as_mut(), &mut a, &mut state, None, &mut quiet).unwrap();
    let mut bytes = Vec::new();
    a.save(&mut bytes).unwrap();
    let mut b = Ppo::new(config.clone(), 3, &[-1.0], &[1.0], 77).unwrap();
    b.load(&mut &bytes[..]).unwrap();
    assert_eq!(a.log_std(), b.log_std());
    assert_eq!(a.obs_rms(), b.obs_rms());
    let (mut pa, mut pb) = (a.policy(), b.policy());
    let (mut xa, mut xb) = ([0.0], [0.0]);
    for k in 0..20 {
        let o = [(k as f64 * 0.3).cos(), (k as f64 * 0.3).sin(), k as f64 * 0.1 - 1.0];
        pa.act(&o, &[], &mut xa).unwrap();
        pb.act(&o, &[], &mut xb).unwrap();
        assert_eq!(xa, xb);
        assert!(xa[0].abs() <= 1.0);
        let of = o.map(|v| v as f32);
        a.explore(&of, &mut xa);
        b.explore(&of, &mut xb);
        assert_eq!(xa, xb, "the sampling generators differ");
    }
    // Without normalization in the config, the saved statistics are refused.
    let mut c = Ppo::new(pendulum_balance_config(), 3, &[-1.0], &[1.0], 0).unwrap();
    let err = c.load(&mut &bytes[..]).unwrap_err();
    assert!(matches!(&err, AgentError::Load(m) if m.contains("normalize_observations")), "{err}");
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("regulus-ppo-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Runs PPO on pendulum-balance into `dir`, from its checkpoint when `resume`.
fn run_ppo(
    dir: &std::path::Path,
    resume: bool,
    total_steps: u64,
    progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
) -> regulus::train::TrainSummary {
    let config = PpoConfig { n_steps: 128, n_epochs: 2, ..pendulum_balance_config() };
    let lc = LoopConfig {
        total_steps,
        eval_every: 1024,
        eval_episodes: 3,
        checkpoint_every: 1024,
        ..LoopConfig::default()
    };
    let mut envs = VecEnv::new((0..4).map(|_| make("pendulum-balance").unwrap()).collect()).unwrap();
    let mut eval_env = make("pendulum-balance").unwrap();
    let mut agent = Ppo::new(config, 3, &[-1.0], &[1.0], 9).unwrap();
    let (run, mut state) = if resume {
        let run = RunDir { path: dir.to_path_buf() };
        let state = checkpoint::load(&run.checkpoint(), &mut agent, false).unwrap().state;
        (run, state)
    } else {
        (create_run_dir(dir).unwrap(), LoopState::new(3))
    };
    on_policy::train(&lc, &mut envs, eval_env.as_mut(), &mut agent, &mut state, Some(&run), progress).unwrap()
}

#[test]
fn resume_after_an_interruption_is_bit_exact() {
    let mut quiet = |_: &Progress| ControlFlow::Continue(());
    let straight = temp_dir("straight");
    let s = run_ppo(&straight, false, 4096, &mut quiet);
    assert_eq!(s.steps, 4096);
    let interrupted = temp_dir("interrupted");
    let s = run_ppo(&interrupted, false, 4096, &mut |p: &Progress| {
        if p.step >= 2560 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    assert!(s.interrupted && s.steps == 2560, "{s:?}");
    let s = run_ppo(&interrupted, true, 4096, &mut quiet);
    assert_eq!(s.steps, 4096);
    let a = std::fs::read(straight.join("checkpoint.bin")).unwrap();
    let b = std::fs::read(interrupted.join("checkpoint.bin")).unwrap();
    assert!(a == b, "checkpoints differ after resume");
    for log in ["episodes.csv", "updates.csv", "evaluations.csv"] {
        let a = std::fs::read_to_string(straight.join(log)).unwrap();
        let b = std::fs::read_to_string(interrupted.join(log)).unwrap();
        assert!(a.lines().count() > 2, "{log} is nearly empty");
        assert_eq!(a, b, "{log}");
    }
    std::fs::remove_dir_all(&straight).unwrap();
    std::fs::remove_dir_all(&interrupted).unwrap();
}

#[test]
fn a_wrong_vector_env_is_refused() {
    let mut agent = Ppo::new(pendulum_balance_config(), 3, &[-1.0], &[1.0], 0).unwrap();
    let mut envs = VecEnv::new((0..2).map(|_| make("pendulum-balance").unwrap()).collect()).unwrap();
    let mut eval_env = make("pendulum-balance").unwrap();
    let mut state = LoopState::new(0);
    let err = on_policy::train(
        &LoopConfig::default(),
        &mut envs,
        eval_env.as_mut(),
        &mut agent,
        &mut state,
        None,
        &mut |_: &Progress| ControlFlow::Continue(()),
    )
    .unwrap_err();
    assert!(err.to_string().contains("n_envs"), "{err}");
    let err = PpoConfig { clip_range: 0.0, ..PpoConfig::default() }.validate().unwrap_err();
    assert!(matches!(&err, AgentError::Config(m) if m.contains("clip_range")), "{err}");
}

fn mean_return(env: &mut dyn Env, policy: &mut dyn Policy) -> f64 {
    mean_std(&evaluate(env, policy, 10, 4242).unwrap()).0
}

#[test]
fn ppo_learns_to_balance_the_pendulum() {
    // pendulum-balance starts within 45° of upright; the LQR sets the scale of a good return,
    // the zero action that of doing nothing.
    let mut eval_env = make("pendulum-balance").unwrap();
    let Space::Box { low, high } = eval_env.action_space().clone() else { unreachable!() };
    let mut lqr_policy = LqrPolicy::for_env(eval_env.as_ref(), None, None, Design::Continuous).unwrap();
    let lqr = mean_return(eval_env.as_mut(), &mut lqr_policy);
    let zero = mean_return(eval_env.as_mut(), &mut ZeroPolicy);
    let config = pendulum_balance_config();
    let mut agent = Ppo::new(config.clone(), 3, &low, &high, 0x9907).unwrap();
    let mut envs =
        VecEnv::new((0..config.n_envs).map(|_| make("pendulum-balance").unwrap()).collect()).unwrap();
    let lc = LoopConfig { total_steps: 81_920, eval_every: 0, checkpoint_every: 0, ..LoopConfig::default() };
    let mut state = LoopState::new(0);
    on_policy::train(&lc, &mut envs, eval_env.as_mut(), &mut agent, &mut state, None, &mut |_: &Progress| {
        ControlFlow::Continue(())
    })
    .unwrap();
    let ppo = mean_return(eval_env.as_mut(), agent.policy().as_mut());
    assert!(
        ppo > zero + 0.8 * (lqr - zero),
        "PPO {ppo:.2}, LQR {lqr:.2}, zero action {zero:.2}: PPO should close most of the gap"
    );
}
