//! The exported controller's description evaluates to what the Rust policies do, for every
//! kind of head, the LQR and the hybrid; and what export cannot carry is refused by name.

use rand::{Rng, SeedableRng};
use regulus::control::{Design, HybridPolicy, LinearityFactor, LqrPolicy};
use regulus::env::{make, make_with_config, Env, ResetOptions, Space};
use regulus::export::{self, Controller, Head, Law, ObsPart};
use regulus::policy::Policy;
use regulus::train::run::{self, TrainConfig};
use regulus::train::Progress;
use std::ops::ControlFlow;
use std::path::PathBuf;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("regulus-export-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// A briefly trained run (the networks are trained past their initialization).
fn trained(env: &str, agent: &str, extra: &str) -> PathBuf {
    let section = match agent {
        "ppo" => {
            "[ppo]\nhidden = [16, 16]\nn_envs = 2\nn_steps = 64\nbatch_size = 32\nn_epochs = 1\n".to_string()
        }
        "dqn" => "[dqn]\nhidden = [16, 16]\nbatch_size = 32\ndueling = true\n".to_string(),
        other => format!("[{other}]\nhidden = [16, 16]\nbatch_size = 32\n"),
    };
    let text = format!(
        "env = \"{env}\"\nagent = \"{agent}\"\nseed = 2\n[loop]\ntotal_steps = 600\nlearning_starts = 200\n\
         buffer_size = 2000\neval_every = 0\ncheckpoint_every = 0\n{extra}\n{section}"
    );
    // Tests run in parallel: each run gets a directory of its own.
    static RUNS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = temp_dir(&format!("{env}-{agent}-{k}"));
    run::start(&TrainConfig::from_toml(&text).unwrap(), &dir, &mut |_: &Progress| ControlFlow::Continue(()))
        .unwrap();
    dir
}

/// Random observations near the env's own: states drawn wide, through the env's transform.
fn observations(env: &mut dyn Env, n: usize) -> Vec<(Vec<f64>, Vec<f64>)> {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(17);
    let dim = env.state().len();
    (0..n)
        .map(|_| {
            let x: Vec<f64> = (0..dim).map(|_| rng.random_range(-3.5..3.5)).collect();
            let (obs, _) = env.reset(Some(0), &ResetOptions { state: Some(x) }).unwrap();
            (obs.to_vec(), env.state().to_vec())
        })
        .collect()
}

fn physical(env: &dyn Env, action: &[f64]) -> Vec<f64> {
    match env.plant() {
        Some(p) => action.iter().zip(p.action_limits()).map(|(a, l)| a.clamp(-1.0, 1.0) * l).collect(),
        None => action.to_vec(),
    }
}

fn assert_agrees(c: &Controller, policy: &mut dyn Policy, env: &mut dyn Env, what: &str) {
    let mut action = vec![0.0; env.action_space().dim()];
    let mut worst = 0.0f64;
    for (obs, state) in observations(env, 300) {
        policy.act(&obs, &state, &mut action).unwrap();
        let want = if c.action_map.discrete.is_some() { action.clone() } else { physical(env, &action) };
        let got = c.act(&obs);
        let via_state = c.act_state(&state).expect("plant envs observe their state");
        for ((w, g), s) in want.iter().zip(&got).zip(&via_state) {
            worst = worst.max((w - g).abs()).max((w - s).abs());
        }
    }
    assert!(worst <= 1e-5, "{what}: the export's reference differs from the policy by {worst}");
}

#[test]
fn every_head_evaluates_as_the_trained_policy_does() {
    for (env_id, agent, head) in [
        ("pendulum-swingup", "td3", Head::Direct),
        ("pendulum-swingup", "sac", Head::TanhMean),
        ("cartpole-balance", "ppo", Head::ClippedMean),
        ("Pendulum-v1", "ddpg", Head::Direct),
        ("CartPole-v1", "dqn", Head::Argmax { n: 2, dueling: true }),
    ] {
        let dir = trained(env_id, agent, "");
        let run::TrainedRun { mut policy, mut env, .. } = run::load_policy(&dir).unwrap();
        let c = export::for_policy(env.as_mut(), policy.as_ref()).unwrap();
        let Law::Network(net) = &c.law else { panic!("{agent}: a policy exports as a network") };
        assert_eq!(net.head, head, "{agent}");
        assert_eq!(c.env_id, env_id);
        assert!(c.observation.is_some(), "{env_id}: the observation is a function of the state");
        assert_agrees(&c, policy.as_mut(), env.as_mut(), &format!("{agent} on {env_id}"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn the_observation_transform_is_read_off_the_env() {
    let mut env = make("cartpole-balance").unwrap();
    let c = export::lqr_for_env(env.as_mut(), false).unwrap();
    // x, ẋ, (sin θ, cos θ), θ̇: the plant env's layout.
    let parts = c.observation.clone().unwrap();
    assert_eq!(
        parts,
        [ObsPart::State(0), ObsPart::State(1), ObsPart::Sin(2), ObsPart::Cos(2), ObsPart::State(3)]
    );
    assert_eq!(c.obs_names[2], "sin(theta)");
    assert_eq!(c.action_names, ["force [N]"]);
    // Gymnasium's pendulum observes (cos θ, sin θ, θ̇).
    let mut gym = make("Pendulum-v1").unwrap();
    let run = trained("Pendulum-v1", "td3", "");
    let policy = run::load_policy(&run).unwrap().policy;
    let c = export::for_policy(gym.as_mut(), policy.as_ref()).unwrap();
    assert_eq!(c.observation.unwrap(), [ObsPart::Cos(0), ObsPart::Sin(0), ObsPart::State(1)]);
    assert_eq!(c.action_map.scale, [1.0]);
    std::fs::remove_dir_all(&run).unwrap();
}

#[test]
fn the_lqr_and_the_hybrid_evaluate_as_the_rust_controllers() {
    let dir = trained("pendulum-swingup", "td3", "");
    for discrete in [false, true] {
        let run::TrainedRun { policy, mut env, .. } = run::load_policy(&dir).unwrap();
        let design = Design::choose(discrete, None, env.dt());
        let lqr = LqrPolicy::for_env(env.as_ref(), None, None, design).unwrap();
        let c = export::lqr_for_env(env.as_mut(), discrete).unwrap();
        assert_agrees(&c, &mut lqr.clone(), env.as_mut(), "LQR");

        let factor = LinearityFactor::for_plant(env.plant().unwrap());
        let c = export::from_run(&dir, true, discrete).unwrap();
        let mut hybrid = HybridPolicy::new(Box::new(lqr), policy, factor);
        assert_agrees(&c, &mut hybrid, env.as_mut(), "hybrid");
        assert!(c.metadata.iter().any(|(k, v)| k == "regulus.controller" && v.contains("exp(−2.6")));
    }
    // The cart-pole's LQR has a nonzero-free equilibrium at θ = 0 and an actuator of 70 N.
    let mut env = make("cartpole-swingup").unwrap();
    let lqr = LqrPolicy::for_env(env.as_ref(), None, None, Design::Continuous).unwrap();
    let c = export::lqr_for_env(env.as_mut(), false).unwrap();
    assert_agrees(&c, &mut lqr.clone(), env.as_mut(), "cart-pole LQR");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn what_export_cannot_carry_is_refused_with_the_reason() {
    // A sensor model: the network exports, its observation is no function of the state, and
    // the hybrid (which needs the state) is refused.
    let config = "[measurement]\nmeasure = [\"theta\"]\nnoise_std = [0.01]\n";
    let extra = format!("[env_config.measurement]\nmeasure = [\"theta\"]\nnoise_std = [0.01]\n{}", "");
    let dir = trained("pendulum-balance", "td3", &extra);
    let c = export::from_run(&dir, false, false).unwrap();
    assert!(c.observation.is_none() && c.state_from_obs.is_none());
    let err = export::from_run(&dir, true, false).unwrap_err().to_string();
    assert!(err.contains("does not determine the plant state"), "{err}");
    let mut env = make_with_config("pendulum-balance", config).unwrap();
    assert!(export::lqr_for_env(env.as_mut(), false).is_err());
    std::fs::remove_dir_all(&dir).unwrap();

    // A shield changes actions on their way to the plant.
    let shielded = make_with_config("cartpole-balance", "shield = { kind = \"lqr\" }\n");
    let mut shielded = shielded.unwrap();
    let err = export::lqr_for_env(shielded.as_mut(), false).unwrap_err().to_string();
    assert!(err.contains("shield"), "{err}");

    // --discrete without the hybrid, and the hybrid of a discrete run.
    let dqn = trained("CartPole-v1", "dqn", "");
    let err = export::from_run(&dqn, false, true).unwrap_err().to_string();
    assert!(err.contains("--hybrid"), "{err}");
    let err = export::from_run(&dqn, true, false).unwrap_err().to_string();
    assert!(err.contains("discrete"), "{err}");
    std::fs::remove_dir_all(&dqn).unwrap();
    assert!(matches!(make("CartPole-v1").unwrap().action_space(), Space::Discrete { .. }));
}
