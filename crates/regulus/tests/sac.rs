//! SAC: the temperature step's direction, actions in the env's units, configs, save → load,
//! and learning Pendulum-v1 with a fixed seed.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use regulus::agent::sac::{EntCoef, Sac, SacConfig};
use regulus::agent::{Agent, AgentError, OffPolicyAgent};
use regulus::env::{make, Space};
use regulus::replay::{ReplayBuffer, UniformReplay};
use regulus::train::off_policy::train;
use regulus::train::{evaluate, mean_std, LoopConfig, LoopState, Progress};
use std::ops::ControlFlow;

fn small(target_entropy: Option<f64>) -> SacConfig {
    SacConfig { hidden: vec![32, 32], batch_size: 32, target_entropy, ..SacConfig::default() }
}

/// A replay buffer with random transitions of a 3-observation, 1-action problem whose
/// actions lie in [−2, 2].
fn random_replay(seed: u64) -> UniformReplay {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let mut replay = UniformReplay::new(1000, 3, 1).unwrap();
    for _ in 0..500 {
        let o: Vec<f32> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
        let o2: Vec<f32> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
        let a = [rng.random_range(-2.0f32..2.0)];
        replay.push(&o, &a, rng.random_range(-1.0..0.0), &o2, rng.random_bool(0.1));
    }
    replay
}

#[test]
fn the_entropy_coefficient_moves_towards_the_target_entropy() {
    // Starting at α = 1 (log σ ≈ 0, so the entropy of the squashed Gaussian is about 0.9 or
    // less): a target far above the policy's entropy raises α, one far below lowers it.
    let mut rng = Pcg64Mcg::seed_from_u64(1);
    for (target, rises) in [(5.0, true), (-50.0, false)] {
        let mut sac = Sac::new(small(Some(target)), 3, &[-2.0], &[2.0], 1000, 7).unwrap();
        let mut replay = random_replay(3);
        assert_eq!(sac.ent_coef(), 1.0);
        let mut last = sac.ent_coef();
        for _ in 0..20 {
            sac.update(&mut replay, &mut rng);
            let now = sac.ent_coef();
            assert!(if rises { now > last } else { now < last }, "target {target}: α went {last} → {now}");
            last = now;
        }
    }
    // The default target is −dim(A); a fixed coefficient never moves.
    let sac = Sac::new(SacConfig::default(), 3, &[-1.0, -1.0], &[1.0, 1.0], 1000, 0).unwrap();
    assert_eq!(sac.target_entropy(), -2.0);
    let mut fixed =
        Sac::new(SacConfig { ent_coef: EntCoef::Fixed(0.2), ..small(None) }, 3, &[-2.0], &[2.0], 1000, 0)
            .unwrap();
    let mut replay = random_replay(4);
    fixed.update(&mut replay, &mut rng);
    assert_eq!(fixed.ent_coef(), 0.2);
}

#[test]
fn actions_are_in_the_env_units() {
    let mut sac = Sac::new(small(None), 3, &[-2.0], &[2.0], 1000, 0).unwrap();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut a = [0.0];
    for k in 0..2000 {
        let o = [(k as f32 * 0.01).sin(), (k as f32 * 0.01).cos(), 0.3];
        sac.act_explore(&o, 0, &mut a);
        lo = lo.min(a[0]);
        hi = hi.max(a[0]);
    }
    // σ ≈ 1 before training: tanh pushes a fair share of the draws beyond ±1.5 (in N·m).
    assert!(lo >= -2.0 && hi <= 2.0 && lo < -1.5 && hi > 1.5, "[{lo}, {hi}]");
    // The deterministic policy of an untrained actor acts near 0, inside the box.
    let mut policy = sac.policy();
    policy.act(&[0.1, 0.9, 0.0], &[], &mut a).unwrap();
    assert!(a[0].abs() < 2.0);
    let err = Sac::new(small(None), 3, &[1.0], &[-1.0], 1000, 0).err().unwrap();
    assert!(matches!(&err, AgentError::Config(m) if m.contains("low < high")), "{err}");
}

#[test]
fn ent_coef_is_written_as_sb3_writes_it() {
    #[derive(serde::Deserialize, serde::Serialize)]
    struct T {
        sac: SacConfig,
    }
    let t: T = toml::from_str("[sac]\nent_coef = \"auto_0.1\"").unwrap();
    assert_eq!(t.sac.ent_coef, EntCoef::Auto { init: 0.1 });
    let t: T = toml::from_str("[sac]\nent_coef = 0.05").unwrap();
    assert_eq!(t.sac.ent_coef, EntCoef::Fixed(0.05));
    let t: T = toml::from_str("[sac]").unwrap();
    assert_eq!(t.sac, SacConfig::default());
    let again: T = toml::from_str(&toml::to_string(&t).unwrap()).unwrap();
    assert_eq!(again.sac, SacConfig::default());
    let err = toml::from_str::<T>("[sac]\nent_coef = \"automatic\"").err().unwrap().to_string();
    assert!(err.contains("auto_"), "{err}");
    let err = toml::from_str::<T>("[sac]\nlearning_rat = 1e-3").err().unwrap().to_string();
    assert!(err.contains("learning_rat"), "{err}");
}

#[test]
fn save_then_load_gives_identical_actions_and_updates() {
    let mut rng = Pcg64Mcg::seed_from_u64(2);
    let mut a = Sac::new(small(None), 3, &[-2.0], &[2.0], 1000, 11).unwrap();
    let mut replay = random_replay(5);
    for _ in 0..30 {
        a.update(&mut replay, &mut rng);
    }
    let mut bytes = Vec::new();
    a.save(&mut bytes).unwrap();
    let mut b = Sac::new(small(None), 3, &[-2.0], &[2.0], 1000, 999).unwrap();
    b.load(&mut &bytes[..]).unwrap();
    let (mut pa, mut pb) = (a.policy(), b.policy());
    let (mut xa, mut xb) = ([0.0], [0.0]);
    for k in 0..20 {
        let o = [k as f64 * 0.1 - 1.0, 0.5, -0.2];
        pa.act(&o, &[], &mut xa).unwrap();
        pb.act(&o, &[], &mut xb).unwrap();
        assert_eq!(xa, xb);
        let of = o.map(|v| v as f32);
        a.act_explore(&of, 0, &mut xa);
        b.act_explore(&of, 0, &mut xb);
        assert_eq!(xa, xb, "the exploring generators differ");
    }
    // The optimizers and α continue identically.
    let (mut ra, mut rb) = (rng.clone(), rng.clone());
    let mut replay_b = random_replay(5);
    let mut replay_a = random_replay(5);
    for _ in 0..5 {
        assert_eq!(a.update(&mut replay_a, &mut ra), b.update(&mut replay_b, &mut rb));
    }
    assert_eq!(a.ent_coef(), b.ent_coef());
    // A config with other widths is refused with a hint.
    let mut c = Sac::new(SacConfig { hidden: vec![16], ..small(None) }, 3, &[-2.0], &[2.0], 1000, 0).unwrap();
    let err = c.load(&mut &bytes[..]).unwrap_err();
    assert!(matches!(&err, AgentError::Load(m) if m.contains("run's own config")), "{err}");
}

#[test]
fn sac_learns_pendulum_v1() {
    // SB3's SAC with the zoo's learning rate and [64, 64] networks, 6000 steps, one fixed seed
    // (measured: about −150 … −200 from 4000 steps on). A random policy scores about
    // −1200 … −1500, and a broken learner stays there.
    let mut env = make("Pendulum-v1").unwrap();
    let mut eval_env = make("Pendulum-v1").unwrap();
    let Space::Box { low, high } = env.action_space().clone() else { unreachable!() };
    let config = SacConfig { hidden: vec![64, 64], learning_rate: 1e-3, ..SacConfig::default() };
    let steps = 6_000;
    let mut sac = Sac::new(config, 3, &low, &high, steps, 0xA6E7).unwrap();
    let lc = LoopConfig {
        total_steps: steps,
        learning_starts: 100,
        buffer_size: 1_000_000,
        eval_every: 0,
        checkpoint_every: 0,
        ..LoopConfig::default()
    };
    let mut replay = UniformReplay::new(lc.buffer_size, 3, 1).unwrap();
    let mut state = LoopState::new(0);
    let mut quiet = |_: &Progress| ControlFlow::Continue(());
    train(&lc, env.as_mut(), eval_env.as_mut(), &mut sac, &mut replay, &mut state, None, &mut quiet).unwrap();
    let (mean, _) = mean_std(&evaluate(eval_env.as_mut(), sac.policy().as_mut(), 10, 123).unwrap());
    assert!(mean > -400.0, "SAC on Pendulum-v1 after {steps} steps: {mean}");
}
