//! Ctrl-C and SIGTERM as a user sends them: `regulus train` finishes its step, writes its
//! checkpoint and logs, says how to continue and exits with 130, and the resumed run is the
//! run that never stopped, file for file. `reproduce` stops every running job the same way.
#![cfg(unix)]

mod common;

use common::temp_dir;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// A small TD3 run on the swing-up, whose episodes (500 steps) a signal usually lands inside.
const RUN: [&str; 16] = [
    "train",
    "--env",
    "pendulum-swingup",
    "--agent",
    "td3",
    "--seed",
    "4",
    "--quiet",
    "--set",
    "td3.hidden=[32,32]",
    "--set",
    "td3.batch_size=32",
    "--set",
    "loop.learning_starts=300",
    "--set",
    "loop.eval_every=2000",
];

fn train(out: &Path, steps: &str) -> Child {
    Command::new(env!("CARGO_BIN_EXE_regulus"))
        .args(RUN)
        .args(["--set", "loop.eval_episodes=1", "--set", "loop.checkpoint_every=1500"])
        .args(["--steps", steps, "--out", out.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run regulus")
}

/// Waits until the run in `out` has written its first checkpoint, so that a signal sent now
/// finds it training, a little past step 1 500, on a machine of any speed.
fn wait_for_training(out: &Path) {
    for _ in 0..6000 {
        if out.join("checkpoint.bin").exists() {
            return;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    panic!("{} has no checkpoint after 30 s", out.display());
}

fn signal(child: &Child, name: &str) {
    let status = Command::new("kill").args([format!("-{name}"), child.id().to_string()]).status().unwrap();
    assert!(status.success());
}

const FILES: [&str; 6] =
    ["checkpoint.bin", "config.toml", "episodes.csv", "updates.csv", "evaluations.csv", "warnings.csv"];

#[test]
fn an_interrupted_run_checkpoints_exits_130_and_resumes_into_the_straight_run() {
    let dir = temp_dir("train");
    let straight = dir.join("straight");
    let o = train(&straight, "20000").wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for (k, name) in ["INT", "TERM"].into_iter().enumerate() {
        // A run far longer than the straight one, stopped early, then continued to its length.
        let out = dir.join(format!("stopped{k}"));
        let child = train(&out, "1000000");
        wait_for_training(&out);
        signal(&child, name);
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(130), "SIG{name}: {err}");
        assert!(err.contains("regulus train --resume"), "SIG{name}: {err}");
        let resumed = Command::new(env!("CARGO_BIN_EXE_regulus"))
            .args(["train", "--quiet", "--steps", "20000", "--resume", out.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(resumed.status.success(), "SIG{name}: {}", String::from_utf8_lossy(&resumed.stderr));
        for f in FILES {
            let (a, b) = (std::fs::read(straight.join(f)).unwrap(), std::fs::read(out.join(f)).unwrap());
            assert!(a == b, "SIG{name}: {f} differs from the run that never stopped");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_second_ctrl_c_aborts_at_once() {
    let dir = temp_dir("twice");
    let child = train(&dir.join("run"), "1000000");
    wait_for_training(&dir.join("run"));
    signal(&child, "INT");
    signal(&child, "INT");
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", String::from_utf8_lossy(&o.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_interrupted_reproduction_leaves_each_running_job_a_checkpoint() {
    let dir = temp_dir("reproduce");
    let out = dir.join("r");
    let child = Command::new(env!("CARGO_BIN_EXE_regulus"))
        .args(["reproduce", "--only", "roa", "--jobs", "2", "--out", out.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    signal(&child, "INT");
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("--resume"), "{err}");
    let runs: Vec<PathBuf> =
        std::fs::read_dir(out.join("runs")).unwrap().map(|e| e.unwrap().path()).collect();
    assert!(!runs.is_empty(), "no job had started");
    for run in &runs {
        assert!(run.join("checkpoint.bin").exists(), "{} has no checkpoint", run.display());
    }
    assert!(!out.join("REPORT.md").exists(), "an interrupted reproduction wrote its report");
    let _ = std::fs::remove_dir_all(&dir);
}
