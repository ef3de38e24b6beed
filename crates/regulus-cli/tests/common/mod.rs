//! What the `regulus` binary's test files share: running it, reading its output, a scratch
//! directory, and a tiny trained run. Each test binary uses only part of it.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `regulus` with `args` and waits for it.
pub fn regulus(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_regulus")).args(args).output().expect("run regulus")
}

/// Its standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Its standard output as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// An empty scratch directory of this test process.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("regulus-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Trains `agent` on `env` for 300 steps with 8-unit hidden layers into `out`: a run directory
/// to exercise the commands that read one.
pub fn train_tiny(env: &str, agent: &str, out: &Path) {
    let hidden = format!("{agent}.hidden=[8, 8]");
    let o = regulus(&[
        "train",
        "--env",
        env,
        "--agent",
        agent,
        "--steps",
        "300",
        "--set",
        "loop.learning_starts=100",
        "--set",
        "loop.eval_every=0",
        "--set",
        &hidden,
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}
