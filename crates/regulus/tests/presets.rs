//! The presets of `configs/`: every one is a valid run config that builds its env and its
//! agent, `ddpg-per` presets replay with priorities, and the library carries an exact copy of
//! each (what an installed `regulus` falls back to).

use regulus::replay::ReplayConfig;
use regulus::train::presets;
use regulus::train::run::{AgentConfig, TrainConfig};

#[test]
fn every_preset_builds_its_run_and_is_built_in() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs");
    let mut names = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let name = path.file_stem().unwrap().to_str().unwrap().to_string();
        let text = std::fs::read_to_string(&path).unwrap();
        let config = TrainConfig::from_toml(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(format!("{}.{}", config.env, config.agent.name()), name, "the file is named ENV.AGENT");
        let env = config.make_env().unwrap_or_else(|e| panic!("{name}: {e}"));
        config.make_learner(env.as_ref()).unwrap_or_else(|e| panic!("{name}: {e}"));
        let prioritized = matches!(config.replay, ReplayConfig::Rank(_) | ReplayConfig::Proportional(_));
        assert_eq!(matches!(config.agent, AgentConfig::DdpgPer(_)), prioritized, "{name}");
        assert_eq!(presets::built_in(&name), Some(text.as_str()), "{name}: the built-in copy is stale");
        names.push(name);
    }
    names.sort();
    assert!(names.len() >= 40, "{} presets", names.len());
    assert_eq!(presets::built_in_names().collect::<Vec<_>>(), names);
}

#[test]
fn a_preset_is_found_without_a_configs_directory() {
    // Tests run in the crate's directory, which has no configs/: the built-in copy answers.
    assert!(!std::path::Path::new("configs").exists());
    let preset = presets::find("CartPole-v1", "dqn").expect("the DQN CartPole preset exists");
    assert_eq!(preset.origin, presets::PresetOrigin::BuiltIn);
    assert!(TrainConfig::from_toml(&preset.text).is_ok());
    assert!(presets::find("CartPole-v1", "no-such-agent").is_none());
}
