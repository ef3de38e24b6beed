//! Generalized state-dependent exploration (gSDE) for A2C: the head against Stable-Baselines3's
//! `StateDependentNoiseDistribution` (golden values from tools/make_sde_fixtures.py in
//! tests/fixtures/sde/), the exploration noise over a rollout (z(s) · E with one matrix per
//! env copy, held for the rollout and redrawn after the update), and the config error for
//! discrete actions. Bit-exact resume with gSDE is in policy_gradients.rs.

use regulus::agent::a2c::{A2c, A2cConfig};
use regulus::agent::{Agent, OnPolicyAgent};
use regulus::env::Space;
use regulus::nn::{
    sde_entropy, sde_log_prob, sde_log_prob_backward, sde_sample, sde_variance, sde_variance_backward, Cache,
    SDE_EPSILON,
};
use regulus::train::run::{self, TrainConfig};
use regulus::train::Progress;
use serde_json::Value;
use std::ops::ControlFlow;

fn fixture(name: &str) -> Value {
    let path = format!("{}/../../tests/fixtures/sde/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))).unwrap()
}

fn floats(v: &Value) -> Vec<f32> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect()
}

/// |a − b| ≤ tol · max(1, |b|) element by element.
fn assert_close(got: &[f32], want: &[f32], tol: f32, what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= tol * w.abs().max(1.0), "{what}[{i}]: {g} against SB3's {w}");
    }
}

#[test]
fn the_head_matches_sb3_state_dependent_noise_distribution() {
    let f = fixture("state_dependent_noise.json");
    assert_eq!(f["epsilon"].as_f64().unwrap() as f32, SDE_EPSILON);
    for (c, case) in f["cases"].as_array().unwrap().iter().enumerate() {
        let d = case["action_dim"].as_u64().unwrap() as usize;
        let (latent, mean, log_std, actions) = (
            floats(&case["latent"]),
            floats(&case["mean"]),
            floats(&case["log_std"]),
            floats(&case["actions"]),
        );
        let batch = mean.len() / d;
        let what = |s: &str| format!("case {c} (d = {d}): {s}");

        let mut variance = vec![0.0; batch * d];
        sde_variance(&latent, &log_std, d, &mut variance);
        let std: Vec<f32> = variance.iter().map(|v| v.sqrt()).collect();
        assert_close(&std, &floats(&case["std"]), 1e-5, &what("σ(s)"));

        let mut log_prob = vec![0.0; batch];
        sde_log_prob(&mean, &variance, &actions, &mut log_prob);
        assert_close(&log_prob, &floats(&case["log_prob"]), 1e-5, &what("log_prob"));
        let mut entropy = vec![0.0; batch];
        sde_entropy(&variance, d, &mut entropy);
        assert_close(&entropy, &floats(&case["entropy"]), 1e-5, &what("entropy"));

        // d/d(μ, log σ) of Σ w log π + Σ h H, by autograd on SB3's side.
        let (mut grad_mean, mut grad_variance) = (vec![0.0; batch * d], vec![0.0; batch * d]);
        sde_log_prob_backward(
            &mean,
            &variance,
            &actions,
            &floats(&case["grad_log_prob"]),
            &floats(&case["grad_entropy"]),
            &mut grad_mean,
            &mut grad_variance,
        );
        assert_close(&grad_mean, &floats(&case["grad_mean"]), 1e-5, &what("dL/dμ"));
        let mut grad_log_std = vec![0.0; log_std.len()];
        sde_variance_backward(&latent, &log_std, d, &grad_variance, &mut grad_log_std);
        assert_close(&grad_log_std, &floats(&case["grad_log_std"]), 1e-5, &what("dL/dlog σ"));

        // sample() with one exploration matrix per row.
        let mut samples = vec![0.0; batch * d];
        sde_sample(&mean, &latent, &floats(&case["exploration_matrices"]), d, &mut samples);
        assert_close(&samples, &floats(&case["samples"]), 1e-5, &what("samples"));
    }
}

const OBS: usize = 3;

fn sde_agent(seed: u64) -> A2c {
    let config = A2cConfig {
        use_sde: true,
        n_envs: 2,
        n_steps: 4,
        hidden: vec![8, 5],
        log_std_init: -1.0,
        // Updates that move log σ visibly.
        learning_rate: 1e-2,
        ..A2cConfig::default()
    };
    A2c::new(config, OBS, &Space::Box { low: vec![-2.0, -1.0], high: vec![2.0, 3.0] }, 10_000, seed).unwrap()
}

/// The mean μ(s) and features z(s) of the agent's actor for `obs` (one row per copy).
fn mean_and_features(a2c: &A2c, obs: &[f32]) -> (Vec<f32>, Vec<f32>) {
    let rows = obs.len() / OBS;
    let mut cache = Cache::new(a2c.actor().spec(), rows);
    let mean = a2c.actor().forward(obs, rows, &mut cache).to_vec();
    (mean, cache.last_hidden().to_vec())
}

/// Acts on `obs`, checks that every copy's action is μ(s) + z(s) · E of its own matrix and its
/// log-probability N(μ, σ(s)² + ε)'s (both computed here in f64), and returns the actions.
fn act_and_check(a2c: &mut A2c, obs: &[f32]) -> Vec<f32> {
    let (mut actions, mut log_probs, mut values) = ([0.0f32; 4], [0.0f32; 2], [0.0f32; 2]);
    a2c.act(obs, &mut actions, &mut log_probs, &mut values);
    let (mean, z) = mean_and_features(a2c, obs);
    let (p, d) = (5, 2);
    let e = a2c.exploration_matrices().unwrap();
    let log_std = a2c.log_std();
    for copy in 0..2 {
        let mut log_prob = 0.0f64;
        for k in 0..d {
            let (mut noise, mut var) = (0.0f64, SDE_EPSILON as f64);
            for j in 0..p {
                let zj = z[copy * p + j] as f64;
                noise += zj * e[copy * p * d + j * d + k] as f64;
                var += zj * zj * (2.0 * log_std[j * d + k] as f64).exp();
            }
            let a = actions[copy * d + k] as f64;
            let want = mean[copy * d + k] as f64 + noise;
            assert!((a - want).abs() < 1e-6, "copy {copy}, coordinate {k}: action {a}, μ + z·E = {want}");
            let u = a - mean[copy * d + k] as f64;
            log_prob += -u * u / (2.0 * var) - 0.5 * (2.0 * std::f64::consts::PI * var).ln();
        }
        let lp = log_probs[copy] as f64;
        assert!(
            (lp - log_prob).abs() < 1e-4 * log_prob.abs().max(1.0),
            "copy {copy}: log π {lp} vs {log_prob}"
        );
    }
    actions.to_vec()
}

/// Stores a step of `obs` and `actions`, rewarded by −|a|² (values 0: the rewards are the
/// advantages' whole signal).
fn push(a2c: &mut A2c, obs: &[f32], actions: &[f32]) {
    let rewards: Vec<f32> = actions.chunks(2).map(|a| -(a[0] * a[0] + a[1] * a[1])).collect();
    a2c.rollout_mut().push(obs, actions, &[0.0; 2], &[0.0; 2], &rewards, &[false; 2]);
}

fn learn(a2c: &mut A2c, last_obs: &[f32]) {
    let rollout = a2c.rollout_mut();
    rollout.set_next_obs(last_obs);
    rollout.compute_returns_and_advantages(&[0.0; 2], 0.99, 1.0);
    a2c.train_on_rollout();
}

#[test]
fn the_noise_is_z_times_e_held_over_a_rollout_and_redrawn_after_the_update() {
    let mut a2c = sde_agent(7);
    // Both copies see the same state: only their matrices tell them apart.
    let same = [0.3f32, -0.8, 0.5, 0.3, -0.8, 0.5];
    let other = [-1.2f32, 0.4, 0.9, 0.7, 0.1, -0.6];

    let first = act_and_check(&mut a2c, &same);
    let matrices = a2c.exploration_matrices().unwrap().to_vec();
    assert!(matrices.iter().all(|&x| x != 0.0), "the first action draws the matrices");
    assert_ne!(first[..2], first[2..], "each copy has its own matrix");
    push(&mut a2c, &same, &first);
    for step in 1..4 {
        let obs = if step == 2 { &same } else { &other };
        let actions = act_and_check(&mut a2c, obs);
        assert_eq!(a2c.exploration_matrices().unwrap(), &matrices[..], "step {step} redrew the matrices");
        if step == 2 {
            // The state comes back within the rollout: so does its action, bit for bit.
            assert_eq!(actions, first, "the same state within a rollout gets the same noise");
        }
        push(&mut a2c, obs, &actions);
    }
    let log_std_before = a2c.log_std().to_vec();
    learn(&mut a2c, &other);
    assert_ne!(a2c.log_std(), &log_std_before[..], "the update trains log σ");
    assert_eq!(a2c.exploration_matrices().unwrap(), &matrices[..], "the redraw waits for the next rollout");
    let next = act_and_check(&mut a2c, &same);
    let redrawn = a2c.exploration_matrices().unwrap().to_vec();
    assert!(redrawn.iter().zip(&matrices).all(|(a, b)| a != b), "the next rollout draws new matrices");
    assert_ne!(next, first);

    // Over many rollouts the entries, divided by exp(log σ) as the update left it, are
    // standard normal: E_jk ~ N(0, σ_jk²), drawn once per rollout.
    let mut standardized = Vec::new();
    for _ in 0..300 {
        let log_std = a2c.log_std().to_vec();
        let actions = act_and_check(&mut a2c, &same);
        let e = a2c.exploration_matrices().unwrap();
        for (i, x) in e.iter().enumerate() {
            standardized.push(*x as f64 / (log_std[i % log_std.len()] as f64).exp());
        }
        push(&mut a2c, &same, &actions);
        for _ in 1..4 {
            let actions = act_and_check(&mut a2c, &other);
            push(&mut a2c, &other, &actions);
        }
        learn(&mut a2c, &other);
    }
    let n = standardized.len() as f64;
    let mean = standardized.iter().sum::<f64>() / n;
    let var = standardized.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    // 6000 draws: standard errors 0.013 (mean) and 0.018 (variance).
    assert!(mean.abs() < 0.06, "mean of the standardized entries {mean}");
    assert!((var - 1.0).abs() < 0.08, "variance of the standardized entries {var}");
}

#[test]
fn a_saved_agent_keeps_its_exploration_matrices_and_when_to_redraw_them() {
    let (obs, other) = ([0.3f32, -0.8, 0.5, -0.1, 0.2, 0.9], [-1.2f32, 0.4, 0.9, 0.7, 0.1, -0.6]);
    let mut a = sde_agent(3);
    let first = act_and_check(&mut a, &obs);
    let drawn = a.exploration_matrices().unwrap().to_vec();
    let mut bytes = Vec::new();
    a.save(&mut bytes).unwrap();
    // Another seed: its generator and weights differ until the load.
    let mut b = sde_agent(4);
    b.load(&mut bytes.as_slice()).unwrap();
    assert_eq!(a.exploration_matrices(), b.exploration_matrices());
    // Mid-rollout: the loaded agent acts with the saved matrices, no redraw.
    let (x, y) = (act_and_check(&mut a, &other), act_and_check(&mut b, &other));
    assert_eq!(x, y);
    for agent in [&mut a, &mut b] {
        push(agent, &obs, &first);
        for _ in 1..4 {
            push(agent, &other, &x);
        }
        learn(agent, &other);
    }
    // The next rollout's draw comes from the restored generator.
    assert_eq!(act_and_check(&mut a, &obs), act_and_check(&mut b, &obs));
    assert_eq!(a.exploration_matrices(), b.exploration_matrices());
    assert_ne!(a.exploration_matrices().unwrap(), &drawn[..]);

    // A checkpoint without gSDE's state does not load into an agent that explores with it.
    let mut plain = A2c::new(
        A2cConfig { n_envs: 2, n_steps: 4, hidden: vec![8, 5], ..A2cConfig::default() },
        OBS,
        &Space::Box { low: vec![-2.0, -1.0], high: vec![2.0, 3.0] },
        10_000,
        0,
    )
    .unwrap();
    let mut plain_bytes = Vec::new();
    plain.save(&mut plain_bytes).unwrap();
    assert!(b.load(&mut plain_bytes.as_slice()).is_err());
    assert!(plain.load(&mut bytes.as_slice()).is_err());
}

#[test]
fn gsde_needs_an_action_box() {
    let config = A2cConfig { use_sde: true, ..A2cConfig::default() };
    let err =
        A2c::new(config, 4, &Space::Discrete { n: 2 }, 1000, 0).err().expect("discrete actions refuse gSDE");
    let message = err.to_string();
    assert!(
        message.contains("a2c.use_sde = true") && message.contains("set a2c.use_sde = false"),
        "{message}"
    );

    // The same through a run config, as `regulus train --set a2c.use_sde=true` gets it.
    let text = "env = \"CartPole-v1\"\nagent = \"a2c\"\n[loop]\ntotal_steps = 100\n[a2c]\nuse_sde = true\n";
    let config = TrainConfig::from_toml(text).unwrap();
    let dir = std::env::temp_dir().join(format!("regulus-sde-discrete-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let err = run::start(&config, &dir, &mut |_: &Progress| ControlFlow::Continue(())).err().unwrap();
    assert!(err.to_string().contains("set a2c.use_sde = false"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
