//! The progress callback as a sweep driver uses it (Ray Tune, Optuna): every evaluation is
//! reported, with `loop.checkpoint_at_eval` the run directory then holds a checkpoint of that
//! very step, and a copy of the directory taken at the report resumes bit-exactly.

use regulus::train::run::{self, TrainConfig};
use regulus::train::{Progress, ProgressEvent};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

fn quiet(_: &Progress) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("regulus-progress-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &to.join(entry.file_name()));
        } else {
            std::fs::copy(entry.path(), to.join(entry.file_name())).unwrap();
        }
    }
}

const FILES: [&str; 4] = ["checkpoint.bin", "episodes.csv", "updates.csv", "evaluations.csv"];

fn config(agent: &str, env: &str, section: &str, at_eval: bool) -> TrainConfig {
    // Evaluations fall mid-episode (Pendulum's episodes are 200 steps), and the periodic
    // checkpoints are rarer than the evaluations.
    let text = format!(
        "env = \"{env}\"\nagent = \"{agent}\"\nseed = 3\n[loop]\ntotal_steps = 900\nlearning_starts = 150\n\
         eval_every = 250\neval_episodes = 1\ncheckpoint_every = 400\nlog_updates_every = 7\n\
         checkpoint_at_eval = {at_eval}\n{section}"
    );
    TrainConfig::from_toml(&text).unwrap()
}

/// Trains `config` into a new directory, copying the directory at every evaluation report,
/// and returns the evaluation reports and the copies.
fn train_with_snapshots(config: &TrainConfig, name: &str) -> (PathBuf, Vec<Progress>, Vec<PathBuf>) {
    let dir = scratch(name);
    let (mut reports, mut copies) = (Vec::new(), Vec::new());
    run::start(config, &dir, &mut |p: &Progress| {
        if p.event == ProgressEvent::Evaluation {
            let copy = scratch(&format!("{name}-at-{}", p.step));
            copy_dir(&dir, &copy);
            reports.push(*p);
            copies.push(copy);
        }
        ControlFlow::Continue(())
    })
    .unwrap();
    (dir, reports, copies)
}

fn assert_same_files(a: &Path, b: &Path, what: &str) {
    for f in FILES {
        let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap());
        assert!(x == y, "{what}: {f} differs");
    }
}

#[test]
fn every_evaluation_is_reported_with_a_checkpoint_of_its_step_that_resumes_exactly() {
    let cases = [
        ("td3", "Pendulum-v1", "[td3]\nhidden = [8]\nbatch_size = 16\n"),
        ("sac", "Pendulum-v1", "[sac]\nhidden = [8]\nbatch_size = 16\n"),
        ("dqn", "CartPole-v1", "[dqn]\nhidden = [8]\nbatch_size = 16\n"),
        (
            "ppo",
            "Pendulum-v1",
            "[ppo]\nhidden = [8]\nn_envs = 2\nn_steps = 64\nbatch_size = 32\nn_epochs = 2\n",
        ),
    ];
    for (agent, env, section) in cases {
        let c = config(agent, env, section, true);
        let (dir, reports, copies) = train_with_snapshots(&c, agent);
        let evaluations = std::fs::read_to_string(dir.join("evaluations.csv")).unwrap();
        assert_eq!(reports.len(), evaluations.lines().count() - 1, "{agent}: one report per evaluation");
        assert!(reports.len() >= 3, "{agent}: {} evaluations", reports.len());
        for (p, copy) in reports.iter().zip(&copies) {
            let e = p.evaluation.expect("an evaluation report carries its result");
            assert_eq!(e.step, p.step, "{agent}");
            assert_eq!(p.last_eval, Some(e.mean_return), "{agent}");
            assert!(e.mean_length >= 1.0, "{agent}: mean length {}", e.mean_length);
            assert_eq!(p.checkpoint_step, Some(p.step), "{agent}: no checkpoint of the evaluation's step");
            // The copy is what a sweep keeps; continuing it must give the straight run.
            run::resume(copy, None, &mut quiet).unwrap();
            assert_same_files(&dir, copy, &format!("{agent} resumed from its evaluation at step {}", p.step));
            let _ = std::fs::remove_dir_all(copy);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn off_policy_checkpoints_after_evaluations_change_nothing_in_the_run() {
    let section = "[td3]\nhidden = [8]\nbatch_size = 16\n";
    let (with, without) = (scratch("with-eval-checkpoints"), scratch("without-eval-checkpoints"));
    run::start(&config("td3", "Pendulum-v1", section, true), &with, &mut quiet).unwrap();
    run::start(&config("td3", "Pendulum-v1", section, false), &without, &mut quiet).unwrap();
    assert_same_files(&with, &without, "td3 with and without checkpoint_at_eval");
    let _ = std::fs::remove_dir_all(&with);
    let _ = std::fs::remove_dir_all(&without);
}

#[test]
fn a_stop_at_an_evaluation_resumes_exactly() {
    // A sweep's scheduler (ASHA, median stopping) answers Break at an evaluation.
    let c = config("td3", "Pendulum-v1", "[td3]\nhidden = [8]\nbatch_size = 16\n", false);
    let (straight, split) = (scratch("straight"), scratch("stopped-at-eval"));
    run::start(&c, &straight, &mut quiet).unwrap();
    let mut stopped_at = None;
    let summary = run::start(&c, &split, &mut |p: &Progress| {
        if p.event == ProgressEvent::Evaluation && p.step >= 500 {
            stopped_at = Some(p.step);
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    })
    .unwrap();
    assert!(summary.interrupted);
    assert_eq!(Some(summary.steps), stopped_at, "the run stops at the evaluation that answered Break");
    run::resume(&split, None, &mut quiet).unwrap();
    assert_same_files(&straight, &split, "td3 stopped at an evaluation and resumed");
    let _ = std::fs::remove_dir_all(&straight);
    let _ = std::fs::remove_dir_all(&split);
}

#[test]
fn updates_and_periodic_checkpoints_are_reported() {
    let c = config("td3", "Pendulum-v1", "[td3]\nhidden = [8]\nbatch_size = 16\n", false);
    let dir = scratch("events");
    let mut events = Vec::new();
    run::start(&c, &dir, &mut |p: &Progress| {
        events.push(*p);
        ControlFlow::Continue(())
    })
    .unwrap();
    let checkpoints: Vec<u64> =
        events.iter().filter(|p| p.event == ProgressEvent::Checkpoint).map(|p| p.step).collect();
    // Episodes of 200 steps: the first episode ends at or after 400 steps are at 400, 800.
    assert_eq!(checkpoints, vec![400, 800]);
    for p in events.iter().filter(|p| p.event == ProgressEvent::Checkpoint) {
        assert_eq!(p.checkpoint_step, Some(p.step));
    }
    let last = events.last().unwrap();
    let update = last.update.expect("update rows were logged");
    assert!(update.step > 150 && update.step <= 900 && update.mean_q.is_finite(), "{update:?}");
    assert!(events.iter().filter(|p| p.event == ProgressEvent::Episode).count() >= 4);
    let _ = std::fs::remove_dir_all(&dir);
}
