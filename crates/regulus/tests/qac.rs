//! The slides' simple actor-critic (Algorithm 3, `qac`): learning CartPole-v1, bit-exact
//! resume (the open window of update rows included), and its refusal of continuous actions.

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
    let dir = std::env::temp_dir().join(format!("regulus-qac-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn qac_learns_cartpole_v1() {
    // The preset's settings (Adam, α_θ 1e-5, α_w 1e-3, [64, 64]) for 150 000 steps: measured
    // 484 for this seed. A random policy holds CartPole for about 22 steps; a policy that has
    // collapsed onto one action (what plain SGD steps do) scores 9.
    let text =
        "env = \"CartPole-v1\"\nagent = \"qac\"\nseed = 0\n[loop]\ntotal_steps = 150000\neval_every = 0\n\
                checkpoint_every = 0\n[qac]\nactor_learning_rate = 1e-5\ncritic_learning_rate = 1e-3\n\
                optimizer = \"adam\"\n";
    let dir = scratch("cartpole");
    run::start(&TrainConfig::from_toml(text).unwrap(), &dir, &mut quiet).unwrap();
    let mut trained = run::load_policy(&dir).unwrap();
    let mean = mean_std(&evaluate(trained.env.as_mut(), trained.policy.as_mut(), 10, 777).unwrap()).0;
    let _ = std::fs::remove_dir_all(&dir);
    assert!(mean >= 200.0, "QAC on CartPole-v1 after 150 000 steps: {mean}");
}

#[test]
fn qac_resumes_bit_exactly() {
    let text =
        "env = \"CartPole-v1\"\nagent = \"qac\"\nseed = 3\n[loop]\ntotal_steps = 3000\neval_every = 700\n\
                eval_episodes = 1\ncheckpoint_every = 700\n[qac]\nhidden = [8]\ncritic_hidden = []\n\
                optimizer = \"adam\"\nsteps_per_row = 300\n";
    let updates = assert_interrupted_run_resumes_exactly("qac", text, 1800);
    assert_eq!(updates.lines().count(), 1 + 10, "3000 steps in rows of 300 make 10 rows after the header");
}

#[test]
fn continuous_actions_are_refused_with_the_reason() {
    let text = "env = \"Pendulum-v1\"\nagent = \"qac\"\n";
    let err =
        run::start(&TrainConfig::from_toml(text).unwrap(), &scratch("pendulum"), &mut quiet).unwrap_err();
    assert!(err.to_string().contains("discrete actions"), "{err}");
}
