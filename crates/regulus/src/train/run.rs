//! A training run as a whole: the resolved config, building env and agent from it, the run
//! directory, resuming, and loading a trained policy back.
//!
//! A run directory holds `config.toml` (the full resolved config), `checkpoint.bin`, and the
//! metric logs `episodes.csv`, `updates.csv`, `evaluations.csv`.

use super::checkpoint;
use super::{
    create_run_dir, io_err, train, LoopConfig, LoopState, Progress, RunDir, TrainError, TrainSummary,
};
use crate::agent::dqn::{Dqn, DqnConfig};
use crate::agent::{Agent, Policy};
use crate::env::wrappers::DiscretizeActions;
use crate::env::{make_with_config, Env, Space};
use crate::replay::ReplayConfig;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;
use std::path::Path;

/// Everything that defines a training run; a TOML preset in `configs/` maps onto it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Env id.
    pub env: String,
    /// Agent: `dqn`.
    pub agent: String,
    /// Seed of everything random in the run.
    #[serde(default)]
    pub seed: u64,
    /// Number of evenly spaced actions per action coordinate when a discrete-action agent
    /// trains on a continuous env (the thesis used 21 for the pendulum).
    #[serde(default)]
    pub discretize: Option<usize>,
    /// Env overrides, as accepted by [`make_with_config`] (`dt`, `integrator`, `[plant]`,
    /// `[task]`).
    #[serde(default)]
    pub env_config: Option<toml::Table>,
    /// The loop's settings.
    #[serde(default, rename = "loop")]
    pub loop_config: LoopConfig,
    /// The replay buffer.
    #[serde(default)]
    pub replay: ReplayConfig,
    /// DQN hyperparameters (with `agent = "dqn"`).
    #[serde(default)]
    pub dqn: Option<DqnConfig>,
}

/// The agents `regulus train` knows.
pub const AGENTS: [&str; 1] = ["dqn"];

impl TrainConfig {
    /// Parses TOML text, naming the offending key on error.
    pub fn from_toml(text: &str) -> Result<Self, TrainError> {
        let config: Self = toml::from_str(text).map_err(|e| TrainError::Config(e.message().to_string()))?;
        config.validate()?;
        Ok(config)
    }

    /// The config as TOML (what `config.toml` in a run directory holds).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a TrainConfig always serializes")
    }

    /// Checks the agent name and the settings.
    pub fn validate(&self) -> Result<(), TrainError> {
        if !AGENTS.contains(&self.agent.as_str()) {
            return Err(TrainError::Config(format!(
                "unknown agent `{}`; known agents: {}",
                self.agent,
                AGENTS.join(", ")
            )));
        }
        self.loop_config.validate()?;
        if let Some(d) = &self.dqn {
            d.validate().map_err(TrainError::Config)?;
        }
        Ok(())
    }

    /// Builds the env the config trains on (with the action discretization if set).
    pub fn make_env(&self) -> Result<Box<dyn Env>, TrainError> {
        let text = self
            .env_config
            .as_ref()
            .map(|t| toml::to_string(t).expect("a table serializes"))
            .unwrap_or_default();
        let env = make_with_config(&self.env, &text)?;
        let needs_discrete = self.agent == "dqn";
        match (env.action_space(), needs_discrete) {
            (Space::Box { .. }, true) => {
                let k = self.discretize.ok_or_else(|| {
                    TrainError::Config(format!(
                        "{} has continuous actions; DQN needs `discretize = K` (e.g. 21) to act on K evenly spaced values",
                        self.env
                    ))
                })?;
                Ok(Box::new(DiscretizeActions::new(env, k)?))
            }
            _ => Ok(env),
        }
    }

    /// Builds a fresh agent for `env`.
    pub fn make_agent(&self, env: &dyn Env) -> Result<Box<dyn Agent>, TrainError> {
        let obs_dim = env.observation_space().dim();
        match self.agent.as_str() {
            "dqn" => {
                let Space::Discrete { n } = env.action_space() else {
                    return Err(TrainError::Config("DQN needs a discrete action space".into()));
                };
                let cfg = self.dqn.clone().unwrap_or_default();
                let agent = Dqn::new(cfg, obs_dim, *n, self.loop_config.total_steps, self.seed ^ 0xA6E7)
                    .map_err(TrainError::Config)?;
                Ok(Box::new(agent))
            }
            other => Err(TrainError::Config(format!("unknown agent `{other}`"))),
        }
    }
}

/// Starts a new run in `out` (which must not hold an earlier run) and trains it.
pub fn start(
    config: &TrainConfig,
    out: &Path,
    progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
) -> Result<TrainSummary, TrainError> {
    config.validate()?;
    let mut env = config.make_env()?;
    let mut eval_env = config.make_env()?;
    let mut agent = config.make_agent(env.as_ref())?;
    let act_dim = env.action_space().dim();
    let mut replay = config
        .replay
        .build(config.loop_config.buffer_size, env.observation_space().dim(), act_dim)
        .map_err(|e| TrainError::Config(e.to_string()))?;
    let dir = create_run_dir(out)?;
    checkpoint::write_atomic(&dir.config(), config.to_toml().as_bytes())?;
    let mut state = LoopState::new(config.seed);
    train(
        &config.loop_config,
        env.as_mut(),
        eval_env.as_mut(),
        agent.as_mut(),
        replay.as_mut(),
        &mut state,
        Some(&dir),
        progress,
    )
}

/// Reads the resolved config of a run directory.
pub fn read_config(dir: &Path) -> Result<TrainConfig, TrainError> {
    let path = dir.join("config.toml");
    let text = std::fs::read_to_string(&path).map_err(io_err(format!(
        "reading {} (is {} a run directory made by `regulus train`?)",
        path.display(),
        dir.display()
    )))?;
    TrainConfig::from_toml(&text)
}

/// Continues the run in `dir` from its checkpoint, up to `total_steps` if given (else the
/// config's); the continuation is bit-identical to a run that never stopped.
pub fn resume(
    dir: &Path,
    total_steps: Option<u64>,
    progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
) -> Result<TrainSummary, TrainError> {
    let mut config = read_config(dir)?;
    if let Some(steps) = total_steps {
        config.loop_config.total_steps = steps;
    }
    let mut env = config.make_env()?;
    let mut eval_env = config.make_env()?;
    let mut agent = config.make_agent(env.as_ref())?;
    let run = RunDir { path: dir.to_path_buf() };
    let restored = checkpoint::load(&run.checkpoint(), agent.as_mut(), true)?;
    let mut state = restored.state;
    let mut replay = restored.replay.expect("asked for the replay buffer");
    if total_steps.is_some() {
        state.stopped = false;
        checkpoint::write_atomic(&run.config(), config.to_toml().as_bytes())?;
    }
    train(
        &config.loop_config,
        env.as_mut(),
        eval_env.as_mut(),
        agent.as_mut(),
        replay.as_mut(),
        &mut state,
        Some(&run),
        progress,
    )
}

/// A trained run loaded back: its deterministic policy, an env like the one it trained on,
/// and its config.
pub struct TrainedRun {
    /// The deterministic policy.
    pub policy: Box<dyn Policy>,
    /// A fresh env built from the run's config.
    pub env: Box<dyn Env>,
    /// The run's resolved config.
    pub config: TrainConfig,
}

/// The trained policy of a run directory and an env to run it in.
pub fn load_policy(dir: &Path) -> Result<TrainedRun, TrainError> {
    let config = read_config(dir)?;
    let env = config.make_env()?;
    let mut agent = config.make_agent(env.as_ref())?;
    checkpoint::load(&dir.join("checkpoint.bin"), agent.as_mut(), false)?;
    Ok(TrainedRun { policy: agent.policy(), env, config })
}
