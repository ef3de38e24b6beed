//! Resuming runs: a finished run resumed without more steps stays as it is (its checkpoint's
//! generator included), and a bad `--steps` is refused before anything is written.

use regulus::train::run::{self, TrainConfig};
use regulus::train::Progress;
use std::ops::ControlFlow;
use std::path::PathBuf;

fn quiet(_: &Progress) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("regulus-resume-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn tiny(agent: &str) -> TrainConfig {
    let section = match agent {
        "ppo" => "[ppo]\nhidden = [8]\nn_envs = 2\nn_steps = 64\nbatch_size = 32\nn_epochs = 2\n",
        _ => "[td3]\nhidden = [8]\nbatch_size = 16\n",
    };
    let text = format!(
        "env = \"Pendulum-v1\"\nagent = \"{agent}\"\nseed = 5\n[loop]\ntotal_steps = 512\nlearning_starts = 100\n\
         eval_every = 256\neval_episodes = 1\ncheckpoint_every = 200\n{section}"
    );
    TrainConfig::from_toml(&text).unwrap()
}

#[test]
fn a_finished_run_resumed_without_more_steps_is_left_as_it_is() {
    for agent in ["td3", "ppo"] {
        let dir = scratch(agent);
        run::start(&tiny(agent), &dir, &mut quiet).unwrap();
        let files = ["checkpoint.bin", "config.toml", "episodes.csv", "updates.csv", "evaluations.csv"];
        let before: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(dir.join(f)).unwrap()).collect();
        let summary = run::resume(&dir, None, &mut quiet).unwrap();
        assert_eq!(summary.steps, 512, "{agent}");
        let steps = run::resume(&dir, Some(512), &mut quiet).unwrap().steps;
        assert_eq!(steps, 512, "{agent}");
        for (f, b) in files.iter().zip(&before) {
            assert_eq!(&std::fs::read(dir.join(f)).unwrap(), b, "{agent}: {f} changed");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn a_bad_step_count_is_refused_before_anything_is_written() {
    let dir = scratch("bad-steps");
    run::start(&tiny("td3"), &dir, &mut quiet).unwrap();
    let config = std::fs::read(dir.join("config.toml")).unwrap();
    let err = run::resume(&dir, Some(0), &mut quiet).unwrap_err().to_string();
    assert!(err.contains("total_steps must be at least 1"), "{err}");
    let err = run::resume(&dir, Some(300), &mut quiet).unwrap_err().to_string();
    assert!(err.contains("already taken 512 steps") && err.contains("at least 512"), "{err}");
    assert_eq!(std::fs::read(dir.join("config.toml")).unwrap(), config, "config.toml was rewritten");
    // The run still continues as asked.
    assert_eq!(run::resume(&dir, Some(700), &mut quiet).unwrap().steps, 700);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run of `total` steps straight, and the same run stopped at `split` and resumed to
/// `total`, must leave the same files.
fn straight_and_split(agent: &str, env: &str, section: &str, split: u64, total: u64) {
    let text = format!(
        "env = \"{env}\"\nagent = \"{agent}\"\nseed = 11\n[loop]\ntotal_steps = {total}\nlearning_starts = 150\n\
         eval_every = 250\neval_episodes = 1\ncheckpoint_every = 100\nlog_updates_every = 7\n{section}"
    );
    let config = TrainConfig::from_toml(&text).unwrap();
    let (a, b) = (scratch(&format!("{agent}-straight-{split}")), scratch(&format!("{agent}-split-{split}")));
    run::start(&config, &a, &mut quiet).unwrap();
    let mut short = config.clone();
    short.loop_config.total_steps = split;
    run::start(&short, &b, &mut quiet).unwrap();
    run::resume(&b, Some(total), &mut quiet).unwrap();
    for f in ["checkpoint.bin", "episodes.csv", "updates.csv", "evaluations.csv", "warnings.csv"] {
        let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap());
        assert!(x == y, "{agent} on {env}, split at {split}: {f} differs");
    }
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn a_split_run_resumes_to_the_same_files_at_episode_ends_and_mid_episode() {
    // Pendulum-v1's episodes are 200 steps: 400 ends one, 300 and 450 fall inside one.
    let td3 = "[td3]\nhidden = [16]\nbatch_size = 16\naction_noise = { kind = \"ornstein_uhlenbeck\", sigma = 0.3 }\n";
    for split in [400, 300, 450] {
        straight_and_split("td3", "Pendulum-v1", td3, split, 700);
    }
    // CartPole-v1's episodes end where the pole falls, so these splits land at random points.
    let dqn = "[dqn]\nhidden = [16]\nbatch_size = 16\n";
    for split in [333, 517] {
        straight_and_split("dqn", "CartPole-v1", dqn, split, 800);
    }
    // Every other off-policy agent, at an episode end and inside an episode.
    for (agent, section) in [
        ("sac", "[sac]\nhidden = [16]\nbatch_size = 16\n"),
        ("ddpg", "[ddpg]\nhidden = [16]\nbatch_size = 16\n"),
        ("ddpg-per", "[ddpg]\nhidden = [16]\nbatch_size = 16\n[replay]\nkind = \"rank\"\n"),
    ] {
        for split in [400, 333] {
            straight_and_split(agent, "Pendulum-v1", section, split, 600);
        }
    }
}

#[test]
fn a_run_directory_in_use_is_refused_naming_its_holder_and_leftover_temp_files_go() {
    let dir = scratch("locked");
    run::start(&tiny("td3"), &dir, &mut quiet).unwrap();
    let before = std::fs::read(dir.join("checkpoint.bin")).unwrap();
    {
        let _held = regulus::files::DirLock::acquire(&dir).unwrap();
        let err = run::resume(&dir, Some(700), &mut quiet).unwrap_err().to_string();
        let pid = std::process::id().to_string();
        assert!(err.contains("in use by process") && err.contains(&pid), "{err}");
        assert_eq!(
            std::fs::read(dir.join("checkpoint.bin")).unwrap(),
            before,
            "the holder's run was written"
        );
    }
    // An interrupted write's temporary file is removed once the lock is held again; other
    // files stay.
    let leftover = dir.join(".checkpoint.bin.4242.tmp");
    std::fs::write(&leftover, b"half a checkpoint").unwrap();
    std::fs::write(dir.join("notes.txt"), b"mine").unwrap();
    assert_eq!(run::resume(&dir, Some(700), &mut quiet).unwrap().steps, 700);
    assert!(!leftover.exists());
    assert!(dir.join("notes.txt").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_batch_larger_than_the_buffer_or_the_machine_is_refused() {
    let mut config = tiny("td3");
    config.loop_config.buffer_size = 10;
    let err = run::start(&config, &scratch("big-batch"), &mut quiet).unwrap_err().to_string();
    assert!(err.contains("td3.batch_size = 16 exceeds loop.buffer_size = 10"), "{err}");
    let text = "env = \"Pendulum-v1\"\nagent = \"td3\"\n[loop]\nbuffer_size = 1000000\n[td3]\nbatch_size = 100000000000\n";
    let err = TrainConfig::from_toml(text).unwrap_err().to_string();
    assert!(
        err.contains("td3.batch_size = 100000000000 needs") && err.contains("more than this machine"),
        "{err}"
    );
    let text = "env = \"Pendulum-v1\"\nagent = \"td3\"\n[loop]\nbuffer_size = 4000000000\n";
    let config = TrainConfig::from_toml(text).unwrap();
    let err = run::start(&config, &scratch("big-buffer"), &mut quiet).unwrap_err().to_string();
    assert!(err.contains("replay capacity 4000000000 is too large"), "{err}");
}
