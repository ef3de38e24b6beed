//! A training run as a whole: the resolved config, building env and agent from it, the run
//! directory, resuming, and loading a trained policy back.
//!
//! A run directory holds `config.toml` (the full resolved config), `checkpoint.bin`, the
//! metric logs `episodes.csv`, `updates.csv`, `evaluations.csv` and `warnings.csv`, and
//! TensorBoard's event files in `tb/` (unless `loop.tensorboard = false`).
//!
//! **Seeds.** A run's `seed` seeds the loop's generator (warm-up actions, episode resets,
//! replay sampling); the agent's own generator (network initialization, exploration noise,
//! minibatch order) is seeded with [`TrainConfig::agent_seed`]. Nothing else draws.

use super::checkpoint;
use super::{
    create_run_dir, io_err, off_policy, on_policy, write_file, LoopConfig, LoopState, Progress, RunDir,
};
use super::{TrainError, TrainSummary};
use crate::agent::a2c::{A2c, A2cConfig};
use crate::agent::ddpg::{Ddpg, DdpgConfig};
use crate::agent::dqn::{Dqn, DqnConfig};
use crate::agent::ppo::{Ppo, PpoConfig};
use crate::agent::qac::{Qac, QacConfig};
use crate::agent::reinforce::{Reinforce, ReinforceConfig};
use crate::agent::sac::{Sac, SacConfig};
use crate::agent::td3::{Td3, Td3Config};
use crate::agent::{Agent, OffPolicyAgent, OnPolicyAgent};
use crate::env::wrappers::DiscretizeActions;
use crate::env::VecEnv;
use crate::env::{make_with_config, Env, Space};
use crate::files::{self, DirLock};
use crate::policy::Policy;
use crate::replay::PrioritizedConfig;
use crate::replay::ReplayConfig;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;
use std::path::Path;

/// The agent a run trains, with its hyperparameters: in a TOML file, `agent = "NAME"` and
/// the section `[NAME]` (`[ddpg]` for `ddpg-per`), which may be left out for the defaults.
#[derive(Debug, Clone, PartialEq)]
pub enum AgentConfig {
    /// DQN and its variants (double, dueling, n-step), for discrete actions.
    Dqn(DqnConfig),
    /// DDPG.
    Ddpg(DdpgConfig),
    /// DDPG with prioritized replay (rank-based unless `[replay]` names another buffer).
    DdpgPer(DdpgConfig),
    /// TD3.
    Td3(Td3Config),
    /// SAC.
    Sac(SacConfig),
    /// PPO, trained by the on-policy loop.
    Ppo(PpoConfig),
    /// A2C, trained by the on-policy loop.
    A2c(A2cConfig),
    /// REINFORCE, trained by the on-policy loop on whole episodes.
    Reinforce(ReinforceConfig),
    /// The slides' simple actor-critic (Algorithm 3), online, for discrete actions.
    Qac(QacConfig),
}

/// The agents `regulus train` knows. `ddpg-per` is DDPG with rank-based prioritized replay
/// (survey §3.2) unless the config names another buffer.
pub const AGENTS: [&str; 9] = ["dqn", "ddpg", "ddpg-per", "td3", "sac", "ppo", "a2c", "reinforce", "qac"];

impl AgentConfig {
    /// The agent `name` with its default hyperparameters.
    pub fn defaults(name: &str) -> Result<Self, TrainError> {
        Ok(match name {
            "dqn" => Self::Dqn(DqnConfig::default()),
            "ddpg" => Self::Ddpg(DdpgConfig::default()),
            "ddpg-per" => Self::DdpgPer(DdpgConfig::default()),
            "td3" => Self::Td3(Td3Config::default()),
            "sac" => Self::Sac(SacConfig::default()),
            "ppo" => Self::Ppo(PpoConfig::default()),
            "a2c" => Self::A2c(A2cConfig::default()),
            "reinforce" => Self::Reinforce(ReinforceConfig::default()),
            "qac" => Self::Qac(QacConfig::default()),
            other => {
                return Err(TrainError::Config(format!(
                    "unknown agent `{other}`; known agents: {}",
                    AGENTS.join(", ")
                )))
            }
        })
    }

    /// The agent's name, as `agent = "…"` spells it.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Dqn(_) => "dqn",
            Self::Ddpg(_) => "ddpg",
            Self::DdpgPer(_) => "ddpg-per",
            Self::Td3(_) => "td3",
            Self::Sac(_) => "sac",
            Self::Ppo(_) => "ppo",
            Self::A2c(_) => "a2c",
            Self::Reinforce(_) => "reinforce",
            Self::Qac(_) => "qac",
        }
    }

    /// The name of the config's TOML section.
    pub fn section(&self) -> &'static str {
        match self {
            Self::DdpgPer(_) => "ddpg",
            other => other.name(),
        }
    }

    /// Checks the hyperparameters.
    pub fn validate(&self) -> Result<(), TrainError> {
        match self {
            Self::Dqn(c) => c.validate(),
            Self::Ddpg(c) | Self::DdpgPer(c) => c.validate(),
            Self::Td3(c) => c.validate(),
            Self::Sac(c) => c.validate(),
            Self::Ppo(c) => c.validate(),
            Self::A2c(c) => c.validate(),
            Self::Reinforce(c) => c.validate(),
            Self::Qac(c) => c.validate(),
        }
        .map_err(TrainError::from)
    }

    /// The discount γ of the agent's returns.
    pub fn gamma(&self) -> f64 {
        match self {
            Self::Dqn(c) => c.gamma,
            Self::Ddpg(c) | Self::DdpgPer(c) => c.gamma,
            Self::Td3(c) => c.gamma,
            Self::Sac(c) => c.gamma,
            Self::Ppo(c) => c.gamma,
            Self::A2c(c) => c.gamma,
            Self::Reinforce(c) => c.gamma,
            Self::Qac(c) => c.gamma,
        }
    }

    /// Whether the agent acts on a discrete action space.
    pub fn is_discrete(&self) -> bool {
        matches!(self, Self::Dqn(_))
    }
}

/// Everything that defines a training run; a TOML preset in `configs/` maps onto it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "TrainConfigFile", into = "TrainConfigFile")]
pub struct TrainConfig {
    /// Env id.
    pub env: String,
    /// The agent and its hyperparameters.
    pub agent: AgentConfig,
    /// Seed of everything random in the run.
    pub seed: u64,
    /// Number of evenly spaced actions per action coordinate when a discrete-action agent
    /// trains on a continuous env (the thesis used 21 for the pendulum).
    pub discretize: Option<usize>,
    /// Env overrides, as accepted by [`make_with_config`] (`dt`, `integrator`, `[plant]`,
    /// `[task]`).
    pub env_config: Option<toml::Table>,
    /// The loop's settings.
    pub loop_config: LoopConfig,
    /// The replay buffer (off-policy agents).
    pub replay: ReplayConfig,
}

/// The file layout of a [`TrainConfig`]: one optional section per agent, of which only the
/// named agent's may be present.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrainConfigFile {
    env: String,
    agent: String,
    #[serde(default)]
    seed: u64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    discretize: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    env_config: Option<toml::Table>,
    #[serde(default, rename = "loop")]
    loop_config: LoopConfig,
    #[serde(default)]
    replay: ReplayConfig,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    dqn: Option<DqnConfig>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    ddpg: Option<DdpgConfig>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    td3: Option<Td3Config>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    sac: Option<SacConfig>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    ppo: Option<PpoConfig>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    a2c: Option<A2cConfig>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    reinforce: Option<ReinforceConfig>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    qac: Option<QacConfig>,
}

impl TryFrom<TrainConfigFile> for TrainConfig {
    type Error = String;

    fn try_from(f: TrainConfigFile) -> Result<Self, String> {
        let agent = AgentConfig::defaults(&f.agent).map_err(|e| match e {
            TrainError::Config(m) => m,
            other => other.to_string(),
        })?;
        let sections = [
            ("dqn", f.dqn.is_some()),
            ("ddpg", f.ddpg.is_some()),
            ("td3", f.td3.is_some()),
            ("sac", f.sac.is_some()),
            ("ppo", f.ppo.is_some()),
            ("a2c", f.a2c.is_some()),
            ("reinforce", f.reinforce.is_some()),
            ("qac", f.qac.is_some()),
        ];
        let own = agent.section();
        if let Some((other, _)) = sections.iter().find(|(name, set)| *set && *name != own) {
            return Err(format!(
                "the config has a [{other}] section but trains agent `{}`; rename the section to [{own}] or set agent = \"{other}\"",
                f.agent
            ));
        }
        let agent = match agent {
            AgentConfig::Dqn(d) => AgentConfig::Dqn(f.dqn.unwrap_or(d)),
            AgentConfig::Ddpg(d) => AgentConfig::Ddpg(f.ddpg.unwrap_or(d)),
            AgentConfig::DdpgPer(d) => AgentConfig::DdpgPer(f.ddpg.unwrap_or(d)),
            AgentConfig::Td3(d) => AgentConfig::Td3(f.td3.unwrap_or(d)),
            AgentConfig::Sac(d) => AgentConfig::Sac(f.sac.unwrap_or(d)),
            AgentConfig::Ppo(d) => AgentConfig::Ppo(f.ppo.unwrap_or(d)),
            AgentConfig::A2c(d) => AgentConfig::A2c(f.a2c.unwrap_or(d)),
            AgentConfig::Reinforce(d) => AgentConfig::Reinforce(f.reinforce.unwrap_or(d)),
            AgentConfig::Qac(d) => AgentConfig::Qac(f.qac.unwrap_or(d)),
        };
        let mut replay = f.replay;
        if matches!(agent, AgentConfig::DdpgPer(_)) && replay == ReplayConfig::Uniform {
            replay = ReplayConfig::Rank(PrioritizedConfig::default());
        }
        Ok(TrainConfig {
            env: f.env,
            agent,
            seed: f.seed,
            discretize: f.discretize,
            env_config: f.env_config,
            loop_config: f.loop_config,
            replay,
        })
    }
}

impl From<TrainConfig> for TrainConfigFile {
    fn from(c: TrainConfig) -> Self {
        let mut f = TrainConfigFile {
            env: c.env,
            agent: c.agent.name().to_string(),
            seed: c.seed,
            discretize: c.discretize,
            env_config: c.env_config,
            loop_config: c.loop_config,
            replay: c.replay,
            dqn: None,
            ddpg: None,
            td3: None,
            sac: None,
            ppo: None,
            a2c: None,
            reinforce: None,
            qac: None,
        };
        match c.agent {
            AgentConfig::Dqn(d) => f.dqn = Some(d),
            AgentConfig::Ddpg(d) | AgentConfig::DdpgPer(d) => f.ddpg = Some(d),
            AgentConfig::Td3(d) => f.td3 = Some(d),
            AgentConfig::Sac(d) => f.sac = Some(d),
            AgentConfig::Ppo(d) => f.ppo = Some(d),
            AgentConfig::A2c(d) => f.a2c = Some(d),
            AgentConfig::Reinforce(d) => f.reinforce = Some(d),
            AgentConfig::Qac(d) => f.qac = Some(d),
        }
        f
    }
}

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

    /// Checks the loop's and the agent's settings, and that an off-policy agent's batch can
    /// be drawn from the replay buffer.
    pub fn validate(&self) -> Result<(), TrainError> {
        self.loop_config.validate()?;
        self.agent.validate()?;
        let batch = match &self.agent {
            AgentConfig::Dqn(c) => Some(c.batch_size),
            AgentConfig::Ddpg(c) | AgentConfig::DdpgPer(c) => Some(c.batch_size),
            AgentConfig::Td3(c) => Some(c.batch_size),
            AgentConfig::Sac(c) => Some(c.batch_size),
            AgentConfig::Ppo(_) | AgentConfig::A2c(_) | AgentConfig::Reinforce(_) | AgentConfig::Qac(_) => {
                None
            }
        };
        match batch {
            Some(batch) if batch > self.loop_config.buffer_size => Err(TrainError::Config(format!(
                "{}.batch_size = {batch} exceeds loop.buffer_size = {}: a batch is drawn from the \
                 replay buffer, so make the batch smaller or the buffer larger",
                self.agent.section(),
                self.loop_config.buffer_size
            ))),
            _ => Ok(()),
        }
    }

    /// The seed of the agent's own generator, derived from the run's seed (the loop's
    /// generator takes the seed itself).
    pub fn agent_seed(&self) -> u64 {
        self.seed ^ 0xA6E7
    }

    /// Builds the env the config trains on (with the action discretization if set).
    pub fn make_env(&self) -> Result<Box<dyn Env>, TrainError> {
        let text = self
            .env_config
            .as_ref()
            .map(|t| toml::to_string(t).expect("a table serializes"))
            .unwrap_or_default();
        let env = make_with_config(&self.env, &text)?;
        match (env.action_space(), self.agent.is_discrete()) {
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

    /// Builds a fresh learner for `env`.
    pub fn make_learner(&self, env: &dyn Env) -> Result<Learner, TrainError> {
        let obs_dim = env.observation_space().dim();
        let (steps, seed) = (self.loop_config.total_steps, self.agent_seed());
        let off = |a: Box<dyn OffPolicyAgent>| Ok(Learner::OffPolicy(a));
        let name = self.agent.name();
        match &self.agent {
            AgentConfig::Dqn(cfg) => {
                let Space::Discrete { n } = env.action_space() else {
                    return Err(TrainError::Config("DQN needs a discrete action space".into()));
                };
                off(Box::new(Dqn::new(cfg.clone(), obs_dim, *n, steps, seed)?))
            }
            AgentConfig::Ddpg(cfg) | AgentConfig::DdpgPer(cfg) => {
                let (low, high) = continuous_bounds(env, name)?;
                off(Box::new(Ddpg::new(cfg.clone(), obs_dim, &low, &high, steps, seed)?))
            }
            AgentConfig::Td3(cfg) => {
                let (low, high) = continuous_bounds(env, name)?;
                off(Box::new(Td3::new(cfg.clone(), obs_dim, &low, &high, steps, seed)?))
            }
            AgentConfig::Sac(cfg) => {
                let (low, high) = continuous_bounds(env, name)?;
                off(Box::new(Sac::new(cfg.clone(), obs_dim, &low, &high, steps, seed)?))
            }
            AgentConfig::Ppo(cfg) => {
                let ppo = Ppo::for_space(cfg.clone(), obs_dim, env.action_space(), seed)?;
                Ok(Learner::OnPolicy(Box::new(ppo)))
            }
            AgentConfig::A2c(cfg) => {
                let a2c = A2c::new(cfg.clone(), obs_dim, env.action_space(), steps, seed)?;
                Ok(Learner::OnPolicy(Box::new(a2c)))
            }
            AgentConfig::Reinforce(cfg) => {
                let agent = Reinforce::new(cfg.clone(), obs_dim, env.action_space(), seed)?;
                Ok(Learner::OnPolicy(Box::new(agent)))
            }
            AgentConfig::Qac(cfg) => {
                let agent = Qac::new(cfg.clone(), obs_dim, env.action_space(), seed)?;
                Ok(Learner::OnPolicy(Box::new(agent)))
            }
        }
    }

    /// Builds a fresh off-policy agent (an error for an on-policy one), for code that drives
    /// [`off_policy::train`] itself.
    pub fn make_off_policy_agent(&self, env: &dyn Env) -> Result<Box<dyn OffPolicyAgent>, TrainError> {
        match self.make_learner(env)? {
            Learner::OffPolicy(agent) => Ok(agent),
            Learner::OnPolicy(_) => Err(TrainError::Config(format!(
                "{} is on-policy: it trains with train::on_policy::train, not from a replay buffer",
                self.agent.name()
            ))),
        }
    }

    /// The copies of the env an on-policy agent collects from.
    fn make_vec_env(&self, n_envs: usize) -> Result<VecEnv, TrainError> {
        let envs = (0..n_envs).map(|_| self.make_env()).collect::<Result<Vec<_>, _>>()?;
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

/// A learner with the loop that trains it.
pub enum Learner {
    /// Trained by [`off_policy::train`] from a replay buffer.
    OffPolicy(Box<dyn OffPolicyAgent>),
    /// Trained by [`on_policy::train`] from its own rollouts.
    OnPolicy(Box<dyn OnPolicyAgent>),
}

impl Learner {
    /// What both kinds share.
    pub fn agent(&self) -> &dyn Agent {
        match self {
            Learner::OffPolicy(a) => a.as_ref(),
            Learner::OnPolicy(a) => a.as_ref(),
        }
    }

    /// What both kinds share, writable.
    pub fn agent_mut(&mut self) -> &mut dyn Agent {
        match self {
            Learner::OffPolicy(a) => a.as_mut(),
            Learner::OnPolicy(a) => a.as_mut(),
        }
    }
}

/// A run ready to train: its config, learner, replay buffer (off-policy) and loop state.
struct Run {
    config: TrainConfig,
    learner: Learner,
    replay: Option<Box<dyn crate::replay::ReplayBuffer>>,
    state: LoopState,
    dir: RunDir,
    /// Held while the run trains, so that a second process cannot write the same directory.
    _lock: DirLock,
}

impl Run {
    fn train(
        mut self,
        progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
    ) -> Result<TrainSummary, TrainError> {
        let replay = self.replay.as_mut().map(|r| r.as_mut() as &mut dyn crate::replay::ReplayBuffer);
        drive(&self.config, &mut self.learner, replay, &mut self.state, Some(&self.dir), progress)
    }
}

/// Trains `learner` with the loop of its kind, from `state`, logging into `dir` when given.
fn drive(
    config: &TrainConfig,
    learner: &mut Learner,
    replay: Option<&mut dyn crate::replay::ReplayBuffer>,
    state: &mut LoopState,
    dir: Option<&RunDir>,
    progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
) -> Result<TrainSummary, TrainError> {
    let lc = &config.loop_config;
    let mut eval_env = config.make_env()?;
    crate::nn::parallel::with_threads(lc.threads, || match learner {
        Learner::OffPolicy(agent) => {
            let mut env = config.make_env()?;
            let replay = replay.expect("an off-policy run has a replay buffer");
            off_policy::train(
                lc,
                env.as_mut(),
                eval_env.as_mut(),
                agent.as_mut(),
                replay,
                state,
                dir,
                progress,
            )
        }
        Learner::OnPolicy(agent) => {
            let mut envs = config.make_vec_env(agent.rollout_spec().n_envs)?;
            on_policy::train(lc, &mut envs, eval_env.as_mut(), agent.as_mut(), state, dir, progress)
        }
    })
}

/// Builds a fresh learner for `config`, with its replay buffer when it is off-policy.
fn fresh_learner(
    config: &TrainConfig,
) -> Result<(Learner, Option<Box<dyn crate::replay::ReplayBuffer>>), TrainError> {
    config.validate()?;
    let env = config.make_env()?;
    let learner = config.make_learner(env.as_ref())?;
    let replay = match &learner {
        Learner::OffPolicy(_) => Some(
            config
                .replay
                .build(
                    config.loop_config.buffer_size,
                    env.observation_space().dim(),
                    env.action_space().dim(),
                )
                .map_err(|e| TrainError::Config(e.to_string()))?,
        ),
        Learner::OnPolicy(_) => None,
    };
    Ok((learner, replay))
}

/// A training run kept in memory: what [`train_in_memory`] returns.
pub struct InMemoryRun {
    /// The loop's summary.
    pub summary: TrainSummary,
    /// The trained learner.
    pub learner: Learner,
}

/// Trains a fresh learner for `config` with no run directory (no logs, no checkpoint), as a
/// benchmark times training.
pub fn train_in_memory(
    config: &TrainConfig,
    progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
) -> Result<InMemoryRun, TrainError> {
    let (mut learner, mut replay) = fresh_learner(config)?;
    let mut state = LoopState::new(config.seed);
    let replay_ref = replay.as_mut().map(|r| r.as_mut() as &mut dyn crate::replay::ReplayBuffer);
    let summary = drive(config, &mut learner, replay_ref, &mut state, None, progress)?;
    Ok(InMemoryRun { summary, learner })
}

/// Starts a new run in `out` (which must not hold an earlier run) and trains it.
pub fn start(
    config: &TrainConfig,
    out: &Path,
    progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
) -> Result<TrainSummary, TrainError> {
    let (learner, replay) = fresh_learner(config)?;
    let dir = create_run_dir(out)?;
    let lock = DirLock::acquire(&dir.path)?;
    // Another process may have started a run here between the emptiness check and the lock.
    if dir.config().exists() {
        return Err(TrainError::Config(format!(
            "the run directory {} already holds a run; choose a new --out, or continue it with --resume",
            dir.path.display()
        )));
    }
    write_file(&dir.config(), config.to_toml().as_bytes())?;
    let state = LoopState::new(config.seed);
    Run { config: config.clone(), learner, replay, state, dir, _lock: lock }.train(progress)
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
    let lock = DirLock::acquire(dir)?;
    // The event files' rewrites (tb/, tb/q_bound/) are atomic too, and may leave temps.
    for d in [dir.to_path_buf(), dir.join("tb"), dir.join("tb").join("q_bound")] {
        if d.is_dir() {
            files::remove_stale_temps(&d).map_err(io_err(format!("cleaning up {}", d.display())))?;
        }
    }
    if let Some(steps) = total_steps {
        config.loop_config.total_steps = steps;
        // Checked before anything is written, so a bad request leaves the run as it was.
        config.validate()?;
    }
    let env = config.make_env()?;
    let mut learner = config.make_learner(env.as_ref())?;
    let dir = RunDir { path: dir.to_path_buf() };
    let off_policy = matches!(learner, Learner::OffPolicy(_));
    let restored = checkpoint::load(&dir.checkpoint(), learner.agent_mut(), off_policy)?;
    let mut state = restored.state;
    if let Some(steps) = total_steps {
        if steps < state.step {
            return Err(TrainError::Config(format!(
                "the run in {} has already taken {} steps, more than --steps {steps}; give at least {} to continue it",
                dir.path.display(),
                state.step,
                state.step
            )));
        }
        state.stopped = false;
        write_file(&dir.config(), config.to_toml().as_bytes())?;
    }
    Run { config, learner, replay: restored.replay, state, dir, _lock: lock }.train(progress)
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
    let mut learner = config.make_learner(env.as_ref())?;
    let restored = checkpoint::load(&dir.join("checkpoint.bin"), learner.agent_mut(), false)?;
    let policy = super::shared::policy_of(learner.agent(), &restored.state);
    Ok(TrainedRun { policy, env, config })
}
