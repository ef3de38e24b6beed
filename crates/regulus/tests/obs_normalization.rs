//! `loop.normalize_observations` for the off-policy agents: the statistics follow the
//! observations, the policy applies them, resume is bit-exact, and the export carries them.

use regulus::train::run::{self, TrainConfig};
use regulus::train::Progress;
use std::ops::ControlFlow;
use std::path::PathBuf;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("regulus-obsnorm-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn quiet(_: &Progress) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

/// TD3 on cart-pole's positions with stacked frames (the sensor-noise study's setting), small.
fn config(agent: &str, normalize: bool, steps: u64) -> TrainConfig {
    let section = match agent {
        "dqn" => "[dqn]\nhidden = [16]\nbatch_size = 32\n",
        "sac" => "[sac]\nhidden = [16, 16]\nbatch_size = 32\n",
        _ => "[td3]\nhidden = [16, 16]\nbatch_size = 32\n",
    };
    let env = if agent == "dqn" {
        "env = \"CartPole-v1\"\n".to_string()
    } else {
        "env = \"cartpole-balance\"\n[env_config]\nframe_stack = 2\n[env_config.measurement]\nmeasure = [\"x\", \"theta\"]\nnoise_std = [0.01]\n"
            .to_string()
    };
    let text = format!(
        "agent = \"{agent}\"\nseed = 4\n{env}[loop]\ntotal_steps = {steps}\nlearning_starts = 200\nbuffer_size = 5000\n\
         eval_every = 500\neval_episodes = 2\ncheckpoint_every = 400\nnormalize_observations = {normalize}\n{section}"
    );
    TrainConfig::from_toml(&text).unwrap()
}

#[test]
fn the_policy_of_a_normalized_run_normalizes_and_the_statistics_follow_the_data() {
    let dir = temp_dir("stats");
    run::start(&config("td3", true, 1_200), &dir, &mut quiet).unwrap();
    let run::TrainedRun { mut policy, mut env, .. } = run::load_policy(&dir).unwrap();
    let net = policy.network().expect("a TD3 policy has a network");
    let norm = net.obs_norm.clone().expect("the statistics travel with the policy");
    // Frames of (x, θ) from starts near upright: the statistics have moved from their prior
    // (mean 0, variance 1), the two frames of one reading agree, and the means stay inside the
    // cart's track and the pole's termination angle.
    assert_eq!(norm.mean.len(), 4);
    assert!(norm.std.iter().all(|s| *s > 1e-3 && (s - 1.0).abs() > 1e-2), "{:?}", norm.std);
    assert!(norm.mean[0].abs() < 4.8 && norm.mean[1].abs() < 0.21, "{:?}", norm.mean);
    for k in 0..2 {
        assert!((norm.std[k] - norm.std[k + 2]).abs() < 0.2 * norm.std[k], "{:?}", norm.std);
    }
    // The exported description and the policy agree on observations the run saw.
    let controller = regulus::export::for_policy(env.as_mut(), policy.as_ref()).unwrap();
    let (obs, _) = env.reset(Some(9), &Default::default()).unwrap();
    let obs = obs.to_vec();
    let mut action = vec![0.0];
    policy.act(&obs, env.state(), &mut action).unwrap();
    let exported = controller.act(&obs);
    let limit = env.plant().unwrap().action_limits()[0];
    assert!(
        (exported[0] - action[0] * limit).abs() < 1e-4 * limit,
        "{exported:?} against {action:?}·{limit}"
    );
    // Without the statistics the same network acts differently: they are really applied.
    let mut raw = net.clone();
    raw.obs_norm = None;
    assert!((raw.act(&obs, 1)[0] - action[0]).abs() > 1e-6);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn resume_with_normalized_observations_is_bit_exact() {
    for agent in ["td3", "sac", "dqn"] {
        let config = config(agent, true, 1_600);
        let straight = temp_dir(&format!("straight-{agent}"));
        run::start(&config, &straight, &mut quiet).unwrap();
        let interrupted = temp_dir(&format!("interrupted-{agent}"));
        let summary = run::start(&config, &interrupted, &mut |p: &Progress| {
            if p.step >= 700 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .unwrap();
        assert!(summary.interrupted && summary.steps < 1_600, "{agent}");
        run::resume(&interrupted, None, &mut quiet).unwrap();
        let a = std::fs::read(straight.join("checkpoint.bin")).unwrap();
        let b = std::fs::read(interrupted.join("checkpoint.bin")).unwrap();
        assert!(a == b, "{agent}: checkpoints differ after resume");
        for log in ["episodes.csv", "evaluations.csv"] {
            let a = std::fs::read_to_string(straight.join(log)).unwrap();
            let b = std::fs::read_to_string(interrupted.join(log)).unwrap();
            assert_eq!(a, b, "{agent}: {log}");
        }
        std::fs::remove_dir_all(&straight).unwrap();
        std::fs::remove_dir_all(&interrupted).unwrap();
    }
}

#[test]
fn normalization_changes_what_the_agent_learns_from() {
    let (plain, normed) = (temp_dir("plain"), temp_dir("normed"));
    run::start(&config("td3", false, 900), &plain, &mut quiet).unwrap();
    run::start(&config("td3", true, 900), &normed, &mut quiet).unwrap();
    let a = std::fs::read(plain.join("checkpoint.bin")).unwrap();
    let b = std::fs::read(normed.join("checkpoint.bin")).unwrap();
    assert!(a != b);
    assert!(run::load_policy(&plain).unwrap().policy.network().unwrap().obs_norm.is_none());
    std::fs::remove_dir_all(&plain).unwrap();
    std::fs::remove_dir_all(&normed).unwrap();
}

#[test]
fn on_policy_agents_and_changed_configs_are_refused_with_the_fix() {
    let text =
        "env = \"CartPole-v1\"\nagent = \"ppo\"\n[loop]\ntotal_steps = 256\nnormalize_observations = true\n\
                [ppo]\nhidden = [8]\nn_steps = 128\nbatch_size = 64\n";
    let dir = temp_dir("ppo");
    let err = run::start(&TrainConfig::from_toml(text).unwrap(), &dir, &mut quiet).unwrap_err().to_string();
    assert!(err.contains("[ppo] normalize_observations"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);

    // A checkpoint with statistics resumed under a config without them.
    let dir = temp_dir("changed");
    run::start(&config("td3", true, 600), &dir, &mut quiet).unwrap();
    let text = std::fs::read_to_string(dir.join("config.toml")).unwrap();
    std::fs::write(
        dir.join("config.toml"),
        text.replace("normalize_observations = true", "normalize_observations = false"),
    )
    .unwrap();
    let err = run::resume(&dir, Some(900), &mut quiet).unwrap_err().to_string();
    assert!(err.contains("normalize_observations is off"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
