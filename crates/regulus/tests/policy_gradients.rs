//! The on-policy policy-gradient family beside PPO — A2C and REINFORCE (and PPO's categorical
//! policy): learning CartPole-v1 through the discrete-action seam, bit-exact resume for both
//! action kinds, save → load, and config errors.

use regulus::agent::a2c::A2cConfig;
use regulus::agent::AgentError;
mod common;

use common::interrupted::assert_interrupted_run_resumes_exactly;
use regulus::train::run::{self, TrainConfig};
use regulus::train::{evaluate, mean_std, Progress};
use std::ops::ControlFlow;
use std::path::PathBuf;

fn quiet(_: &Progress) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("regulus-a2c-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn config(env: &str, agent: &str, steps: u64, section: &str) -> TrainConfig {
    let text = format!(
        "env = \"{env}\"\nagent = \"{agent}\"\nseed = 1\n[loop]\ntotal_steps = {steps}\neval_every = 0\n\
         checkpoint_every = 0\n{section}"
    );
    TrainConfig::from_toml(&text).unwrap()
}

/// Trains `config` into a scratch directory and returns the trained policy's mean return over
/// 10 evaluation episodes.
fn train_and_evaluate(name: &str, config: &TrainConfig) -> f64 {
    let dir = scratch(name);
    run::start(config, &dir, &mut quiet).unwrap();
    let mut trained = run::load_policy(&dir).unwrap();
    let returns = evaluate(trained.env.as_mut(), trained.policy.as_mut(), 10, 777).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    mean_std(&returns).0
}

#[test]
fn a2c_learns_cartpole_v1() {
    // SB3's A2C defaults on 8 copies (the zoo's setting) with [32, 32] networks, 100 000 steps:
    // measured 432.6 for this seed. A random policy holds CartPole for about 22 steps, and a
    // policy gradient of the wrong sign drives it below that.
    let c = config("CartPole-v1", "a2c", 100_000, "[a2c]\nn_envs = 8\nhidden = [32, 32]\n");
    let mean = train_and_evaluate("cartpole", &c);
    assert!(mean >= 300.0, "A2C on CartPole-v1 after 100 000 steps: {mean}");
}

#[test]
fn ppo_learns_cartpole_v1_with_a_categorical_policy() {
    // SB3's PPO defaults (n_steps 2048, 10 epochs of 64) on one copy, 50 000 steps.
    let c = config("CartPole-v1", "ppo", 50_000, "[ppo]\nn_envs = 1\n");
    let mean = train_and_evaluate("ppo-cartpole", &c);
    assert!(mean >= 300.0, "PPO on CartPole-v1 after 50 000 steps: {mean}");
}

/// A2C's config of `total` steps on `env` with its `section`, checkpoints every 480 steps.
fn a2c_resume_config(env: &str, section: &str, total: u64) -> String {
    format!(
        "env = \"{env}\"\nagent = \"a2c\"\nseed = 4\n[loop]\ntotal_steps = {total}\neval_every = 400\n\
         eval_episodes = 1\ncheckpoint_every = 480\n{section}"
    )
}

#[test]
fn resume_is_bit_exact_for_discrete_and_continuous_actions() {
    let cartpole = a2c_resume_config("CartPole-v1", "[a2c]\nn_envs = 4\nn_steps = 6\nhidden = [8]\n", 2400);
    assert_interrupted_run_resumes_exactly("a2c-cartpole", &cartpole, 1300);
    let pendulum = "[a2c]\nn_envs = 2\nn_steps = 8\nhidden = [8]\nnormalize_observations = true\n\
                    normalize_rewards = true\nlearning_rate_schedule = \"linear\"\n";
    let plain = assert_interrupted_run_resumes_exactly(
        "a2c-pendulum",
        &a2c_resume_config("Pendulum-v1", pendulum, 2400),
        1300,
    );
    // With gSDE the generator also draws the exploration matrices, at the first action of every
    // rollout (the matrices themselves through a save mid-rollout: sde.rs).
    let sde = assert_interrupted_run_resumes_exactly(
        "a2c-pendulum-gsde",
        &a2c_resume_config("Pendulum-v1", &format!("{pendulum}use_sde = true\nlog_std_init = -2.0\n"), 2400),
        1300,
    );
    assert_ne!(plain, sde, "use_sde changes the run");
}

#[test]
fn a_saved_agent_loads_only_into_its_own_config() {
    let dir = scratch("load");
    let c =
        config("Pendulum-v1", "a2c", 256, "[a2c]\nn_envs = 2\nhidden = [8]\nnormalize_observations = true\n");
    run::start(&c, &dir, &mut quiet).unwrap();
    let mut text = std::fs::read_to_string(dir.join("config.toml")).unwrap();
    text = text.replace("normalize_observations = true", "normalize_observations = false");
    std::fs::write(dir.join("config.toml"), text).unwrap();
    let err = run::load_policy(&dir).err().expect("the statistics do not fit the config");
    assert!(err.to_string().contains("normalize_observations"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_settings_are_named() {
    for (config, setting) in [
        (A2cConfig { n_steps: 0, ..A2cConfig::default() }, "a2c.n_envs and a2c.n_steps"),
        (A2cConfig { rms_prop_alpha: 1.0, ..A2cConfig::default() }, "a2c.rms_prop_alpha"),
        (A2cConfig { rms_prop_eps: 0.0, ..A2cConfig::default() }, "a2c.rms_prop_eps"),
        (A2cConfig { gae_lambda: 1.5, ..A2cConfig::default() }, "a2c.gae_lambda"),
        (A2cConfig { max_grad_norm: 0.0, ..A2cConfig::default() }, "a2c.max_grad_norm"),
    ] {
        let err = config.validate().unwrap_err();
        assert!(matches!(&err, AgentError::Config(m) if m.starts_with(setting)), "{err}");
    }
    let err =
        TrainConfig::from_toml("env = \"CartPole-v1\"\nagent = \"a2c\"\n[ppo]\nn_steps = 8\n").unwrap_err();
    assert!(err.to_string().contains("[ppo] section"), "{err}");
}

#[test]
fn reinforce_learns_cartpole_v1_with_and_without_a_baseline() {
    // Eight whole episodes per update, Adam 1e-3, [64, 64]; measured over the first 40 000
    // steps: both reach 400–500 (seed 1). A random policy scores about 22, and a gradient of
    // the wrong sign drives the return below that.
    for baseline in ["none", "value"] {
        let c =
            config("CartPole-v1", "reinforce", 40_000, &format!("[reinforce]\nbaseline = \"{baseline}\"\n"));
        let mean = train_and_evaluate(&format!("reinforce-{baseline}"), &c);
        assert!(mean >= 300.0, "REINFORCE (baseline {baseline}) on CartPole-v1 after 40 000 steps: {mean}");
    }
}

#[test]
fn reinforce_resumes_bit_exactly() {
    let text = "env = \"Pendulum-v1\"\nagent = \"reinforce\"\nseed = 2\n[loop]\ntotal_steps = 3000\neval_every = 800\n\
                eval_episodes = 1\ncheckpoint_every = 800\n[reinforce]\nhidden = [8]\nepisodes_per_update = 2\n\
                baseline = \"value\"\nreward_to_go = false\nnormalize_returns = true\n";
    assert_interrupted_run_resumes_exactly("reinforce", text, 1700);
}
