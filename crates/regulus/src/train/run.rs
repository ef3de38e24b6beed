//! A training run as a whole: the resolved config, building env and agent from it, the run
//! directory, resuming, and loading a trained policy back.
//!
//! A run directory holds `config.toml` (the full resolved config), `checkpoint.bin`, and the
//! metric logs `episodes.csv`, `updates.csv`, `evaluations.csv` and `warnings.csv`.

use super::checkpoint;
use super::{
    create_run_dir, io_err, train, LoopConfig, LoopState, Progress, RunDir, TrainError, TrainSummary,
};
use crate::agent::ddpg::{Ddpg, DdpgConfig};
use crate::agent::dqn::{Dqn, DqnConfig};
use crate::agent::ppo::{Ppo, PpoConfig};
use crate::agent::sac::{Sac, SacConfig};
use crate::agent::td3::{Td3, Td3Config};
use crate::agent::{Agent, Policy};
use crate::env::wrappers::DiscretizeActions;
use crate::env::VecEnv;
use crate::env::{make_with_config, Env, Space};
use crate::replay::PrioritizedConfig;
use crate::replay::{ReplayBuffer, ReplayConfig};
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
    /// DDPG hyperparameters (with `agent = "ddpg"` or `"ddpg-per"`).
    #[serde(default)]
    pub ddpg: Option<DdpgConfig>,
    /// TD3 hyperparameters (with `agent = "td3"`).
    #[serde(default)]
    pub td3: Option<Td3Config>,
    /// SAC hyperparameters (with `agent = "sac"`).
    #[serde(default)]
    pub sac: Option<SacConfig>,
    /// PPO hyperparameters (with `agent = "ppo"`; trained by the on-policy loop).
    #[serde(default)]
    pub ppo: Option<PpoConfig>,
}

/// The agents `regulus train` knows. `ddpg-per` is DDPG with rank-based prioritized replay
/// (survey §3.2) unless the config names another buffer.
pub const AGENTS: [&str; 6] = ["dqn", "ddpg", "ddpg-per", "td3", "sac", "ppo"];

impl TrainConfig {
    /// Parses TOML text, naming the offending key on error.
    pub fn from_toml(text: &str) -> Result<Self, TrainError> {
        let mut config: Self =
            toml::from_str(text).map_err(|e| TrainError::Config(e.message().to_string()))?;
        if config.agent == "ddpg-per" && config.replay == ReplayConfig::Uniform {
            config.replay = ReplayConfig::Rank(PrioritizedConfig::default());
        }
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
        let sections = [
            ("dqn", self.dqn.is_some()),
            ("ddpg", self.ddpg.is_some()),
            ("td3", self.td3.is_some()),
            ("sac", self.sac.is_some()),
            ("ppo", self.ppo.is_some()),
        ];
        let own = if self.agent == "ddpg-per" { "ddpg" } else { self.agent.as_str() };
        if let Some((other, _)) = sections.iter().find(|(name, set)| *set && *name != own) {
            return Err(TrainError::Config(format!(
                "the config has a [{other}] section but trains agent `{}`; rename the section to [{own}] or set agent = \"{other}\"",
                self.agent
            )));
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
            "ddpg" | "ddpg-per" | "td3" | "sac" => {
                let (low, high) = continuous_bounds(env, &self.agent)?;
                let (steps, seed) = (self.loop_config.total_steps, self.seed ^ 0xA6E7);
                let agent: Box<dyn Agent> = match self.agent.as_str() {
                    "td3" => Box::new(
                        Td3::new(self.td3.clone().unwrap_or_default(), obs_dim, &low, &high, steps, seed)
                            .map_err(TrainError::Config)?,
                    ),
                    "sac" => Box::new(
                        Sac::new(self.sac.clone().unwrap_or_default(), obs_dim, &low, &high, steps, seed)
                            .map_err(TrainError::Config)?,
                    ),
                    _ => Box::new(
                        Ddpg::new(self.ddpg.clone().unwrap_or_default(), obs_dim, &low, &high, steps, seed)
                            .map_err(TrainError::Config)?,
                    ),
                };
                Ok(agent)
            }
            "ppo" => Ok(Box::new(self.make_ppo(env)?)),
            other => Err(TrainError::Config(format!("unknown agent `{other}`"))),
        }
    }

    fn make_ppo(&self, env: &dyn Env) -> Result<Ppo, TrainError> {
        let (low, high) = continuous_bounds(env, "ppo")?;
        Ppo::new(
            self.ppo.clone().unwrap_or_default(),
            env.observation_space().dim(),
            &low,
            &high,
            self.seed ^ 0xA6E7,
        )
        .map_err(TrainError::Config)
    }

    fn make_vec_env(&self) -> Result<VecEnv, TrainError> {
        let n = self.ppo.clone().unwrap_or_default().n_envs;
        let envs = (0..n).map(|_| self.make_env()).collect::<Result<Vec<_>, _>>()?;
        Ok(VecEnv::new(envs)?)
    }
}

fn continuous_bounds(env: &dyn Env, agent: &str) -> Result<(Vec<f64>, Vec<f64>), TrainError> {
    match env.action_space() {
        Space::Box { low, high } => Ok((low.clone(), high.clone())),
        Space::Discrete { .. } => Err(TrainError::Config(format!(
            "{agent} needs continuous actions but {} has a discrete action space; use dqn",
            env.id()
        ))),
    }
}

/// An agent with the loop it trains in: the off-policy loop, or PPO's on-policy one.
enum Learner {
    OffPolicy(Box<dyn Agent>),
    OnPolicy(Box<Ppo>),
}

impl Learner {
    fn new(config: &TrainConfig, env: &dyn Env) -> Result<Self, TrainError> {
        Ok(if config.agent == "ppo" {
            Learner::OnPolicy(Box::new(config.make_ppo(env)?))
        } else {
            Learner::OffPolicy(config.make_agent(env)?)
        })
    }

    fn agent_mut(&mut self) -> &mut dyn Agent {
        match self {
            Learner::OffPolicy(a) => a.as_mut(),
            Learner::OnPolicy(p) => p.as_mut(),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn train(
        &mut self,
        config: &TrainConfig,
        env: &mut dyn Env,
        eval_env: &mut dyn Env,
        replay: &mut dyn ReplayBuffer,
        state: &mut LoopState,
        run: &RunDir,
        progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
    ) -> Result<TrainSummary, TrainError> {
        match self {
            Learner::OnPolicy(ppo) => {
                let mut envs = config.make_vec_env()?;
                let lc = &config.loop_config;
                crate::train::on_policy::train_ppo(lc, &mut envs, eval_env, ppo, state, Some(run), progress)
            }
            Learner::OffPolicy(agent) => {
                train(&config.loop_config, env, eval_env, agent.as_mut(), replay, state, Some(run), progress)
            }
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
    let mut learner = Learner::new(config, env.as_ref())?;
    let act_dim = env.action_space().dim();
    // PPO keeps no replay buffer; a one-slot one stands in so both loops share a signature.
    let capacity = if config.agent == "ppo" { 1 } else { config.loop_config.buffer_size };
    let mut replay = config
        .replay
        .build(capacity, env.observation_space().dim(), act_dim)
        .map_err(|e| TrainError::Config(e.to_string()))?;
    let dir = create_run_dir(out)?;
    checkpoint::write_atomic(&dir.config(), config.to_toml().as_bytes())?;
    let mut state = LoopState::new(config.seed);
    learner.train(config, env.as_mut(), eval_env.as_mut(), replay.as_mut(), &mut state, &dir, progress)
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
    let mut learner = Learner::new(&config, env.as_ref())?;
    let run = RunDir { path: dir.to_path_buf() };
    let restored = checkpoint::load(&run.checkpoint(), learner.agent_mut(), true)?;
    let mut state = restored.state;
    let mut replay = restored.replay.expect("asked for the replay buffer");
    if total_steps.is_some() {
        state.stopped = false;
        checkpoint::write_atomic(&run.config(), config.to_toml().as_bytes())?;
    }
    learner.train(&config, env.as_mut(), eval_env.as_mut(), replay.as_mut(), &mut state, &run, progress)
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
