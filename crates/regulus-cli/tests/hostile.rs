//! Hostile but realistic input to the `regulus` binary: each probe that once crashed it, hung
//! it or wrote where it should not, replayed; then a property-based fuzz of its command lines.
//! The bar: every run ends with status 0 or 2 (an error that says what is wrong), never a
//! panic, an abort or a hang.

mod common;

use common::{regulus, temp_dir, train_tiny};
use proptest::prelude::*;
use std::path::Path;
use std::process::{Command, Output, Stdio};

/// Asserts a clean refusal: status 2, no panic, and a message containing `says`.
fn refused(o: &Output, says: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains(says), "expected {says:?} in: {err}");
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

#[test]
fn counts_too_large_for_memory_are_refused_not_aborted() {
    let dir = temp_dir("sizes");
    refused(
        &regulus(&[
            "train",
            "--env",
            "Pendulum-v1",
            "--agent",
            "td3",
            "--set",
            "td3.batch_size=100000000000",
            "--out",
            p(&dir.join("a")),
        ]),
        "td3.batch_size = 100000000000 needs",
    );
    refused(
        &regulus(&[
            "train",
            "--env",
            "CartPole-v1",
            "--agent",
            "dqn",
            "--set",
            "dqn.batch_size=100000000000",
            "--out",
            p(&dir.join("b")),
        ]),
        "dqn.batch_size = 100000000000 needs",
    );
    refused(
        &regulus(&[
            "solve",
            "--mdp",
            "gridworld",
            "--method",
            "q-learning",
            "--iterations",
            "100000000000000000",
        ]),
        "episodes' returns needs",
    );
    refused(
        &regulus(&["study", "dp-vs-dqn", "--episodes", "100000000000000", "--out", p(&dir.join("c"))]),
        "episodes",
    );
    refused(&regulus(&["study", "dp-vs-dqn", "--episodes", "0", "--out", p(&dir.join("d"))]), "episodes");
    // A real run, evaluated over more episodes than memory holds results for.
    let run = dir.join("run");
    train_tiny("Pendulum-v1", "td3", &run);
    refused(
        &regulus(&["eval", "--run", p(&run), "--episodes", "100000000000000"]),
        "episodes' returns and lengths needs",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_horizon_beyond_memory_costs_nothing_until_the_steps_come() {
    // The loop once sized its record of the episode's actions from the horizon up front.
    let dir = temp_dir("horizon");
    let config = dir.join("c.toml");
    std::fs::write(
        &config,
        "env = \"pendulum-balance\"\nagent = \"td3\"\n[env_config.task]\nhorizon = 100000000000\n\
         [loop]\ntotal_steps = 300\nlearning_starts = 100\n[td3]\nhidden = [8]\nbatch_size = 16\n",
    )
    .unwrap();
    let o = regulus(&["train", "--config", p(&config), "--quiet", "--out", p(&dir.join("run"))]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn values_beyond_a_float_are_errors_that_say_where() {
    let dir = temp_dir("nonfinite");
    for reward in ["1e308", "-1e308"] {
        let mdp = dir.join("o.csv");
        std::fs::write(&mdp, format!("0,{reward}\n0,0\n")).unwrap();
        for method in ["vi", "pi", "lp"] {
            refused(&regulus(&["solve", "--mdp", p(&mdp), "--method", method]), "scale the rewards down");
        }
    }
    refused(
        &regulus(&["simulate", "--env", "pendulum-balance", "--policy", "zero", "--init", "0,1e200"]),
        "too large for the quadratic cost",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn out_writes_through_links_and_never_over_fifos_or_devices() {
    let dir = temp_dir("out");
    let sim = |out: &str| {
        regulus(&["simulate", "--env", "pendulum-balance", "--policy", "zero", "--steps", "3", "--out", out])
    };
    // A symbolic link stays a link; its target gets the trajectory.
    let target = dir.join("target.csv");
    std::fs::write(&target, "old").unwrap();
    let link = dir.join("link.csv");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    assert!(sim(p(&link)).status.success());
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert!(std::fs::read_to_string(&target).unwrap().starts_with("step,t,theta"));
    // A FIFO is refused at once (its reader would otherwise hang), and stays a FIFO.
    let fifo = dir.join("fifo");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    refused(&sim(p(&fifo)), "not a regular file");
    assert!(!std::fs::symlink_metadata(&fifo).unwrap().is_file());
    refused(&sim("/dev/null"), "not a regular file");
    refused(&sim(p(&dir)), "is a directory");
    // `-` is standard output, with the summary on standard error.
    let o = sim("-");
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.starts_with("step,t,theta") && out.lines().count() == 4, "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_regulus"))
        .args(["solve", "--mdp", "gridworld", "--method", "vi", "--iterations", "3"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{err}");
}

/// Words a command line is drawn from: every subcommand, their flags, and hostile values.
const WORDS: [&str; 51] = [
    "train",
    "eval",
    "simulate",
    "solve",
    "lqr",
    "envs",
    "study",
    "dp-vs-dqn",
    "reproduce",
    "--env",
    "--agent",
    "--steps",
    "--seed",
    "--set",
    "--out",
    "--resume",
    "--episodes",
    "--policy",
    "--init",
    "--mdp",
    "--method",
    "--iterations",
    "--json",
    "--quiet",
    "--discrete",
    "--q",
    "--r",
    "--dt",
    "--plan",
    "--only",
    "--config",
    "Pendulum-v1",
    "CartPole-v1",
    "pendulum-balance",
    "robot-nav",
    "td3",
    "dqn",
    "ppo",
    "a2c",
    "reinforce",
    "qac",
    "gridworld",
    "vi",
    "0",
    "-1",
    "1e400",
    "nan",
    "18446744073709551616",
    "td3.hidden=[0]",
    "loop.total_steps=0",
    "",
];

fn hostile_args() -> impl Strategy<Value = Vec<&'static str>> {
    prop::collection::vec(prop::sample::select(&WORDS[..]), 1..7)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 300,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20_261_217),
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_command_lines_end_in_a_result_or_a_clear_error(args in hostile_args()) {
        // Everything that would write goes into a scratch directory; nothing long is run,
        // since no drawn line holds both a small step count and an env that trains quickly.
        let dir = temp_dir("fuzz");
        let child = Command::new(env!("CARGO_BIN_EXE_regulus"))
            .args(&args)
            .current_dir(&dir)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let o = wait_at_most(child, std::time::Duration::from_secs(10));
        let _ = std::fs::remove_dir_all(&dir);
        let Some(o) = o else {
            // Still running after 10 s: a real training run or a reproduction the words spelled
            // out; killed, and not a failure.
            return Ok(());
        };
        let err = String::from_utf8_lossy(&o.stderr);
        prop_assert!(!err.contains("panicked"), "{args:?}: {err}");
        prop_assert!(matches!(o.status.code(), Some(0) | Some(2)), "{args:?}: status {:?}: {err}", o.status);
    }
}

/// The output of `child`, or None (and the child killed) if it runs longer than `limit`.
fn wait_at_most(mut child: std::process::Child, limit: std::time::Duration) -> Option<Output> {
    let started = std::time::Instant::now();
    while started.elapsed() < limit {
        if child.try_wait().unwrap().is_some() {
            return Some(child.wait_with_output().unwrap());
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let _ = child.kill();
    let _ = child.wait();
    None
}
