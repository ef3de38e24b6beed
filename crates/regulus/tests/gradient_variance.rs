//! The gradient-variance measurement of the policy-gradient study on cases worked out by hand:
//! a two-action bandit with a linear softmax policy, whose ∇ log π, mean gradient and tr Cov
//! with and without a baseline have closed forms; Ψ of a three-step episode; Q̂'s fit; and the
//! whole measurement on CartPole-v1 (shape, determinism, refusals).

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use regulus::agent::reinforce::Reinforce;
use regulus::env::make;
use regulus::nn::{Activation, Mlp, MlpSpec};
use regulus::study::gradient_variance::{
    batch_gradients, cosine, fit_q, measure, psi_values, Episode, EpisodeValues, GradientVarianceConfig,
    Moments, Psi,
};
use regulus::study::reproduce::policy_gradients::partly_trained_actor;
use regulus::train::checkpoint;
use regulus::train::overrides::resolve_config;
use regulus::train::run::{self, AgentConfig};
use std::ops::ControlFlow;

/// A linear softmax policy over two actions of a one-value observation: logits
/// z = W x + b, parameters [W₀, W₁, b₀, b₁] (weights, then biases).
fn linear_policy(w: [f32; 2], b: [f32; 2]) -> Mlp {
    let spec = MlpSpec {
        input: 1,
        hidden: vec![],
        output: 2,
        activation: Activation::Tanh,
        output_activation: Activation::Identity,
        layer_norm: false,
    };
    Mlp::from_params(spec, vec![w[0], w[1], b[0], b[1]]).unwrap()
}

/// A one-step episode of the bandit.
fn pull(x: f32, action: usize, reward: f64) -> Episode {
    Episode {
        obs: vec![x],
        actions: vec![action],
        rewards: vec![reward],
        final_obs: vec![x],
        terminated: true,
    }
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

#[test]
fn the_gradient_of_one_pull_is_psi_times_the_score() {
    // π = softmax(0, 0) = (½, ½): ∂log π(0)/∂z = e₀ − π = (½, −½), times x for W and 1 for b.
    let actor = linear_policy([0.0, 0.0], [0.0, 0.0]);
    let ep = pull(1.0, 0, 1.0);
    let g = batch_gradients(&actor, &[&ep], &[vec![1.0], vec![-2.0]]);
    assert!(close(&g[0], &[0.5, -0.5, 0.5, -0.5], 1e-6), "{:?}", g[0]);
    assert!(close(&g[1], &[-1.0, 1.0, -1.0, 1.0], 1e-6), "Ψ scales it: {:?}", g[1]);
    // π = softmax(ln 3, 0) = (¾, ¼), x = 2, action 1: e₁ − π = (−¾, ¾); W's gradient is twice it.
    let actor = linear_policy([0.0, 0.0], [3f32.ln(), 0.0]);
    let g = batch_gradients(&actor, &[&pull(2.0, 1, 0.0)], &[vec![1.0]]);
    assert!(close(&g[0], &[-1.5, 1.5, -0.75, 0.75], 1e-6), "{:?}", g[0]);
    // A batch of M episodes averages their sums: ĝ = (1/M) Σ_episodes Σ_t Ψ_t ∇ log π.
    let actor = linear_policy([0.0, 0.0], [0.0, 0.0]);
    let (a, b) = (pull(1.0, 0, 1.0), pull(1.0, 1, 3.0));
    let g = batch_gradients(&actor, &[&a, &b], &[vec![1.0, 3.0]]);
    assert!(close(&g[0], &[-0.5, 0.5, -0.5, 0.5], 1e-6), "(ĝ_a + ĝ_b) / 2: {:?}", g[0]);
}

#[test]
fn a_baseline_removes_the_variance_of_two_equally_likely_pulls() {
    // π = (½, ½), rewards 1 (action 0) and 3 (action 1); batch A pulls 0, batch B pulls 1.
    // Ψ = r: ĝ_A = 1 · (½, −½, ½, −½), ĝ_B = 3 · (−½, ½, −½, ½); their mean is (−½, ½, −½, ½)
    // (‖·‖² = 1), and each coordinate's sample variance is ((1)² + (−1)²) / 1 = 2: tr Cov = 8.
    // Ψ = r − V with V = ½ · 1 + ½ · 3 = 2: ĝ_A = −1 · (½, −½, ½, −½) = ĝ_B, tr Cov = 0, and the
    // mean is the same.
    let actor = linear_policy([0.0, 0.0], [0.0, 0.0]);
    let (a, b) = (pull(1.0, 0, 1.0), pull(1.0, 1, 3.0));
    let mut plain = Moments::new(actor.num_params());
    let mut baselined = Moments::new(actor.num_params());
    for (ep, r) in [(&a, 1.0), (&b, 3.0)] {
        let g = batch_gradients(&actor, &[ep], &[vec![r], vec![r - 2.0]]);
        plain.push(&g[0]);
        baselined.push(&g[1]);
    }
    assert!((plain.trace_cov() - 8.0).abs() < 1e-9, "{}", plain.trace_cov());
    assert!(baselined.trace_cov().abs() < 1e-9, "{}", baselined.trace_cov());
    assert!(close(plain.mean(), &[-0.5, 0.5, -0.5, 0.5], 1e-9), "{:?}", plain.mean());
    assert!(close(baselined.mean(), plain.mean(), 1e-9));
    assert!((cosine(baselined.mean(), plain.mean()) - 1.0).abs() < 1e-12);
}

#[test]
fn sampled_batches_match_the_closed_form_variance_with_and_without_a_baseline() {
    // One pull from π = (p, 1 − p), x = 1: ĝ = c_a v with v = (1, −1, 1, −1), c₀ = (r₀ − b)(1 − p),
    // c₁ = −(r₁ − b) p. So E ĝ = p(1 − p)(r₀ − r₁) v whatever b is, and
    // tr Cov(one pull) = ‖v‖² p(1 − p)(c₀ − c₁)² = 4 p(1 − p)(r₀(1 − p) + r₁ p − b)²;
    // a batch of M pulls has 1/M of it. p = ¾, r = (1, 3): 4.6875 without a baseline, 0.75 with
    // b = V = 1.5.
    let (p, r0, r1, m, batches) = (0.75f64, 1.0, 3.0, 4usize, 4000usize);
    let actor = linear_policy([0.0, 0.0], [3f32.ln(), 0.0]);
    let v = p * r0 + (1.0 - p) * r1;
    let mut rng = Pcg64Mcg::seed_from_u64(7);
    let mut plain = Moments::new(4);
    let mut baselined = Moments::new(4);
    for _ in 0..batches {
        let eps: Vec<Episode> = (0..m)
            .map(|_| if rng.random::<f64>() < p { pull(1.0, 0, r0) } else { pull(1.0, 1, r1) })
            .collect();
        let refs: Vec<&Episode> = eps.iter().collect();
        let psi: Vec<f64> = eps.iter().map(|e| e.rewards[0]).collect();
        let psi_b: Vec<f64> = psi.iter().map(|r| r - v).collect();
        let g = batch_gradients(&actor, &refs, &[psi, psi_b]);
        plain.push(&g[0]);
        baselined.push(&g[1]);
    }
    let trace = |b: f64| 4.0 * p * (1.0 - p) * (r0 * (1.0 - p) + r1 * p - b).powi(2) / m as f64;
    let (want_plain, want_base) = (trace(0.0), trace(v));
    assert!((plain.trace_cov() / want_plain - 1.0).abs() < 0.1, "{} vs {want_plain}", plain.trace_cov());
    assert!(
        (baselined.trace_cov() / want_base - 1.0).abs() < 0.1,
        "{} vs {want_base}",
        baselined.trace_cov()
    );
    let mean = p * (1.0 - p) * (r0 - r1);
    for got in [plain.mean(), baselined.mean()] {
        assert!(close(got, &[mean, -mean, mean, -mean], 0.03), "{got:?} vs ±{mean}");
    }
}

#[test]
fn psi_of_a_three_step_episode() {
    let ep = |terminated| Episode {
        obs: vec![0.0; 3],
        actions: vec![0, 1, 0],
        rewards: vec![1.0, 2.0, 3.0],
        final_obs: vec![0.0],
        terminated,
    };
    let values = EpisodeValues { q_taken: vec![11.0, 19.0, 33.0], v: vec![10.0, 20.0, 30.0], v_final: 7.0 };
    let gamma = 0.5;
    // G₂ = 3, G₁ = 2 + ½ · 3 = 3.5, G₀ = 1 + ½ · 3.5 = 2.75.
    let want: [(Psi, Vec<f64>); 6] = [
        (Psi::TotalReward, vec![2.75, 2.75, 2.75]),
        (Psi::RewardToGo, vec![2.75, 3.5, 3.0]),
        (Psi::Baselined, vec![-7.25, -16.5, -27.0]),
        (Psi::StateActionValue, vec![11.0, 19.0, 33.0]),
        (Psi::Advantage, vec![1.0, -1.0, 3.0]),
        // r_t + ½ V(s_{t+1}) − V(s_t), with V = 0 after the terminal step.
        (Psi::TdResidual, vec![1.0, -3.0, -27.0]),
    ];
    for (psi, w) in &want {
        assert_eq!(&psi_values(*psi, &ep(true), gamma, &values), w, "Ψ {}", psi.number());
    }
    // Cut by a time limit, the last TD residual bootstraps from V of the last observation.
    assert_eq!(psi_values(Psi::TdResidual, &ep(false), gamma, &values), vec![1.0, -3.0, 3.0 + 3.5 - 30.0]);
    assert_eq!(Psi::ALL.map(Psi::number), [1, 2, 3, 4, 5, 6]);
}

#[test]
fn moments_are_the_sample_mean_and_variance() {
    let xs = [[1.0, 10.0], [2.0, 10.0], [6.0, 13.0]];
    let mut m = Moments::new(2);
    for x in &xs {
        m.push(x);
    }
    assert_eq!(m.count(), 3);
    assert!(close(m.mean(), &[3.0, 11.0], 1e-12));
    // Sample variances (n − 1): (4 + 1 + 9) / 2 = 7 and (1 + 1 + 4) / 2 = 3.
    assert!((m.trace_cov() - 10.0).abs() < 1e-12, "{}", m.trace_cov());
    let mut one = Moments::new(2);
    one.push(&[1.0, 2.0]);
    assert!(one.trace_cov().is_nan(), "no variance from one vector");
}

#[test]
fn q_hat_learns_the_value_of_each_action() {
    // One-step episodes whose return depends on the action only: a fit on the taken action's
    // output learns both values; one that fitted every output to every return would learn the
    // mean (R² about 0).
    let mut rng = Pcg64Mcg::seed_from_u64(3);
    let episodes: Vec<Episode> = (0..100)
        .map(|_| {
            let x: f32 = rng.random_range(-1.0..1.0);
            let a = usize::from(rng.random::<bool>());
            pull(x, a, if a == 0 { 1.0 } else { 3.0 })
        })
        .collect();
    let config =
        GradientVarianceConfig { fit_steps: 400, fit_batch: 32, q_hidden: vec![16], ..Default::default() };
    let q = fit_q(&episodes, 1, 2, &config, &mut Pcg64Mcg::seed_from_u64(4)).unwrap();
    assert_eq!((q.quality.fit_samples, q.quality.heldout_samples), (80, 20));
    assert!(q.quality.heldout_r2 > 0.95, "{:?}", q.quality);
    let values = q.q_values(&[0.5]);
    assert!((values[0] - 1.0).abs() < 0.2 && (values[1] - 3.0).abs() < 0.2, "{values:?}");
}

fn tiny() -> GradientVarianceConfig {
    GradientVarianceConfig {
        fit_episodes: 10,
        fit_steps: 50,
        batches: 5,
        episodes_per_batch: 2,
        seed: 11,
        ..GradientVarianceConfig::default()
    }
}

#[test]
fn the_measurement_on_cartpole_is_complete_and_deterministic() {
    let actor = partly_trained_actor(0, 1_000).unwrap();
    assert_eq!(
        actor.params(),
        partly_trained_actor(0, 1_000).unwrap().params(),
        "the same seed, the same policy"
    );
    assert_ne!(actor.params(), partly_trained_actor(1, 1_000).unwrap().params());
    let mut env = make("CartPole-v1").unwrap();
    let a = measure(env.as_mut(), &actor, &tiny()).unwrap();
    let b = measure(env.as_mut(), &actor, &tiny()).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.psi.iter().map(|s| s.psi).collect::<Vec<_>>(), Psi::ALL.to_vec());
    assert_eq!(a.parameters, actor.num_params());
    for s in &a.psi {
        assert!(s.trace_cov > 0.0 && s.mean_sq_norm > 0.0, "{s:?}");
        assert!(s.cosine_to_reward_to_go.abs() <= 1.0 + 1e-9, "{s:?}");
    }
    let rtg = a.of(Psi::RewardToGo).unwrap();
    assert!((rtg.cosine_to_reward_to_go - 1.0).abs() < 1e-9);
    assert!((rtg.relative_variance - rtg.trace_cov / rtg.mean_sq_norm).abs() < 1e-9 * rtg.relative_variance);
    assert!(a.mean_return >= 8.0 && a.fit.heldout_samples > 0, "{a:?}");
    let other = measure(env.as_mut(), &actor, &GradientVarianceConfig { seed: 12, ..tiny() }).unwrap();
    assert_ne!(a.psi, other.psi, "another seed draws other batches");
}

#[test]
fn the_measured_policy_is_the_one_regulus_train_makes() {
    // `regulus train --env CartPole-v1 --agent reinforce --seed 3 --steps 2000` (the preset),
    // its checkpoint loaded into a fresh agent: the same actor, bit for bit.
    let preset = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/CartPole-v1.reinforce.toml"
    ))
    .unwrap();
    let overrides = ["seed=3".to_string(), "loop.total_steps=2000".to_string()];
    let config = resolve_config(Some(&preset), "CartPole-v1", "reinforce", &overrides).unwrap();
    let dir = std::env::temp_dir().join(format!("regulus-gradient-variance-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    run::start(&config, &dir, &mut |_| ControlFlow::Continue(())).unwrap();
    let AgentConfig::Reinforce(reinforce) = &config.agent else { panic!("not REINFORCE") };
    let env = make("CartPole-v1").unwrap();
    let mut agent = Reinforce::new(reinforce.clone(), 4, env.action_space(), config.agent_seed()).unwrap();
    checkpoint::load(&dir.join("checkpoint.bin"), &mut agent, false).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(agent.actor().params(), partly_trained_actor(3, 2_000).unwrap().params());
}

#[test]
fn the_measurement_refuses_what_it_cannot_measure() {
    let actor = partly_trained_actor(0, 500).unwrap();
    // A continuous action space has no categorical policy.
    let mut pendulum = make("Pendulum-v1").unwrap();
    let err = measure(pendulum.as_mut(), &actor, &tiny()).unwrap_err().to_string();
    assert!(err.contains("discrete action space"), "{err}");
    let mut env = make("CartPole-v1").unwrap();
    for bad in [
        GradientVarianceConfig { batches: 1, ..tiny() },
        GradientVarianceConfig { gamma: 0.0, ..tiny() },
        GradientVarianceConfig { fit_episodes: 1, ..tiny() },
        GradientVarianceConfig { q_hidden: vec![0], ..tiny() },
    ] {
        assert!(measure(env.as_mut(), &actor, &bad).is_err(), "{bad:?}");
    }
}
