//! What `regulus reproduce` trains: the studies, one job per (env, agent, seed) that they
//! read (per (env, agent, variant, seed) where a study trains a [`Variant`] of a preset: a
//! name suffix and overrides, such as REINFORCE without its baseline), each job's budget per
//! scale, and the overrides that turn a preset of `configs/` into that budget.
//!
//! Every study that trains uses [`Budget::seeds`] seeds, `first_seed, first_seed + 1, …`, each
//! its own run, so every finding is decided over seeds. `full` trains the presets as they are
//! (the thesis's 2×128 networks, the presets' step budgets) over five seeds; `quick` spends
//! about fifteen minutes of two cores where the findings need it (see [`Budget::quick`]).

use serde::Serialize;
use std::fmt;
use std::str::FromStr;

/// The balance envs of the region-of-attraction study (thesis §3.3).
pub const BALANCE_ENVS: [&str; 3] = ["pendulum-balance", "cartpole-balance", "furuta-balance"];
/// The agents compared with the LQR on them (the thesis's DQN, DDPG, TD3, and SAC).
pub const BALANCE_AGENTS: [&str; 4] = ["dqn", "ddpg", "td3", "sac"];
/// The (env, agent) pairs of the learning-stability study (thesis Figs. 11–13).
pub const STABILITY_RUNS: [(&str, &str); 3] =
    [("cartpole-balance", "ddpg"), ("cartpole-balance", "td3"), ("furuta-balance", "dqn")];
/// The swing-up envs of the hybrid-control study (thesis §3.4).
pub const SWINGUP_ENVS: [&str; 3] = ["pendulum-swingup", "cartpole-swingup", "furuta-swingup"];
/// The tasks of the survey's comparison (survey §5).
pub const COMPARISON_ENVS: [&str; 3] = ["robot-nav", "cartpole-balance", "pendulum-swingup"];
/// The agents of the survey's comparison.
pub const COMPARISON_AGENTS: [&str; 3] = ["ddpg", "ddpg-per", "td3"];
/// The env of the policy-gradient study (the slides' CartPole).
pub const PG_ENV: &str = "CartPole-v1";
/// The slides' plain REINFORCE: the REINFORCE preset (which has a value baseline) without it.
pub const NO_BASELINE: Variant = Variant { name: "nobaseline", overrides: &["reinforce.baseline=\"none\""] };
/// The learners of the policy-gradient study on [`PG_ENV`], in the report's order.
pub const PG_RUNS: [StudyRun; 5] = [
    StudyRun::preset(PG_ENV, "reinforce"),
    StudyRun::variant(PG_ENV, "reinforce", NO_BASELINE),
    StudyRun::preset(PG_ENV, "qac"),
    StudyRun::preset(PG_ENV, "a2c"),
    StudyRun::preset(PG_ENV, "ppo"),
];

/// The plants of the sensor-noise study (thesis §2.1) and the states their sensor reads: the
/// positions only (the cart and the pole; the arm and the pole).
pub const SENSOR_ENVS: [(&str, &[&str]); 2] =
    [("cartpole-balance", &["x", "theta"]), ("furuta-balance", &["phi", "theta"])];
/// The sensor noise levels of the sensor-noise study, in the measured states' units.
pub const SENSOR_NOISE: [f64; 4] = [0.0, 0.01, 0.05, 0.1];
/// Frames the sensor-noise study's TD3 sees at once.
pub const SENSOR_FRAMES: usize = 4;

/// The TD3 preset on `$env`, trained on the sensor's readings of `$measure` at noise `$sigma`
/// with [`SENSOR_FRAMES`] frames and normalized observations: the run
/// `<env>.td3-sensor-<σ>.s<seed>`. Literals keep the overrides `'static`; `tests/reproduce.rs`
/// checks them against [`SENSOR_ENVS`].
///
/// The normalization is there because a velocity must be read off differences of raw
/// positions a few hundredths apart: on cart-pole at σ = 0 (60k steps, seed 0) the last
/// evaluation rose from 296 to 462 with it (the best from 296 to 877), where at σ = 0.05 it
/// stayed near 60 either way.
macro_rules! sensor_run {
    ($env:literal, $measure:literal, $sigma:literal) => {
        StudyRun::variant(
            $env,
            "td3",
            Variant {
                name: concat!("sensor-", $sigma),
                overrides: &[
                    concat!("env_config.measurement.measure=", $measure),
                    concat!("env_config.measurement.noise_std=[", $sigma, "]"),
                    "env_config.frame_stack=4",
                    "loop.normalize_observations=true",
                ],
            },
        )
    };
}

/// The TD3 runs of the sensor-noise study: per plant of [`SENSOR_ENVS`], one per
/// [`SENSOR_NOISE`] level, in that order.
pub const SENSOR_RUNS: [StudyRun; 8] = [
    sensor_run!("cartpole-balance", r#"["x", "theta"]"#, "0.0"),
    sensor_run!("cartpole-balance", r#"["x", "theta"]"#, "0.01"),
    sensor_run!("cartpole-balance", r#"["x", "theta"]"#, "0.05"),
    sensor_run!("cartpole-balance", r#"["x", "theta"]"#, "0.1"),
    sensor_run!("furuta-balance", r#"["phi", "theta"]"#, "0.0"),
    sensor_run!("furuta-balance", r#"["phi", "theta"]"#, "0.01"),
    sensor_run!("furuta-balance", r#"["phi", "theta"]"#, "0.05"),
    sensor_run!("furuta-balance", r#"["phi", "theta"]"#, "0.1"),
];

/// The plants of the safe-exploration study (the slides' "Safety").
pub const SAFETY_ENVS: [&str; 2] = ["cartpole-balance", "furuta-balance"];
/// The agents it can train; [`Budget::safety_agents`] picks those a scale trains.
pub const SAFETY_AGENTS: [&str; 2] = ["td3", "sac"];
/// The CBF filter on the cart-pole's constraints: the track (|x| ≤ 4.5 m, inside its 5 m end)
/// and the pole (|θ| ≤ 1.2 rad, 69°, above the ±45° starts and below the fall at 90°).
pub const CARTPOLE_CBF: Variant = Variant {
    name: "cbf",
    overrides: &[
        "env_config.shield.kind=\"cbf\"",
        "env_config.shield.limits.x=4.5",
        "env_config.shield.limits.theta=1.2",
    ],
};
/// The CBF filter on the Furuta pendulum's one constraint, the pole (|θ| ≤ 1.2 rad).
pub const FURUTA_CBF: Variant = Variant {
    name: "cbf",
    overrides: &["env_config.shield.kind=\"cbf\"", "env_config.shield.limits.theta=1.2"],
};
/// The LQR fallback shield on its verified set.
pub const LQR_SHIELD: Variant =
    Variant { name: "lqr-shield", overrides: &["env_config.shield.kind=\"lqr\""] };

/// The runs of the safe-exploration study for `agent` on `env`: without a shield (the
/// preset, which the region-of-attraction study trains too), with the CBF filter and with the
/// LQR shield.
pub fn safety_runs(env: &'static str, agent: &'static str) -> [StudyRun; 3] {
    let cbf = if env == "furuta-balance" { FURUTA_CBF } else { CARTPOLE_CBF };
    [
        StudyRun::preset(env, agent),
        StudyRun::variant(env, agent, cbf),
        StudyRun::variant(env, agent, LQR_SHIELD),
    ]
}

/// One study of a reproduction (`--only` names them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Study {
    /// Region of attraction of the LQR and the agents (thesis §3.3, Figs. 14, 15, 17).
    Roa,
    /// Learning stability: mean Q against its bound (thesis §3.2, Figs. 11–13).
    Stability,
    /// Swing-up by TD3 alone and by the hybrid (thesis §3.4, Figs. 18–20, Table 2).
    Swingup,
    /// Value iteration against a DQN on a graph MDP (thesis §3.1, Figs. 9–10).
    DpVsDqn,
    /// The slides' "Value Iteration: Effect of noise and γ", swept over noise and γ.
    NoiseGamma,
    /// DDPG, DDPG-PER and TD3 on the same tasks (survey §5).
    Comparison,
    /// The slides' policy gradients: REINFORCE with and without a baseline, the simple
    /// actor-critic, A2C and PPO on CartPole-v1, and the variance of the gradient estimate for
    /// the six choices of Ψ.
    #[serde(rename = "pg")]
    PolicyGradients,
    /// Control under sensor noise (thesis §2.1): the LQR on the true state, the LQR on raw
    /// readings, the LQG and TD3 on frame-stacked readings, on the cart-pole and the Furuta
    /// pendulum.
    SensorNoise,
    /// Safe exploration (the slides' "Safety"): TD3 (and SAC at full scale) trained without a
    /// shield, with the CBF filter and with the LQR shield.
    Safety,
}

impl Study {
    /// Every study, in the report's order.
    pub const ALL: [Study; 9] = [
        Study::Roa,
        Study::Stability,
        Study::Swingup,
        Study::DpVsDqn,
        Study::NoiseGamma,
        Study::Comparison,
        Study::PolicyGradients,
        Study::SensorNoise,
        Study::Safety,
    ];

    /// The name `--only` takes.
    pub fn name(self) -> &'static str {
        match self {
            Study::Roa => "roa",
            Study::Stability => "stability",
            Study::Swingup => "swingup",
            Study::DpVsDqn => "dp-vs-dqn",
            Study::NoiseGamma => "noise-gamma",
            Study::Comparison => "comparison",
            Study::PolicyGradients => "pg",
            Study::SensorNoise => "sensor-noise",
            Study::Safety => "safety",
        }
    }

    /// Parses a comma-separated list such as `roa,swingup` (duplicates are ignored).
    pub fn parse_list(list: &str) -> Result<Vec<Study>, String> {
        let mut out = Vec::new();
        for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let study = item.parse::<Study>()?;
            if !out.contains(&study) {
                out.push(study);
            }
        }
        if out.is_empty() {
            return Err(format!("no study named; choose from {}", Self::names()));
        }
        out.sort();
        Ok(out)
    }

    fn names() -> String {
        Self::ALL.iter().map(|s| s.name()).collect::<Vec<_>>().join(", ")
    }
}

impl fmt::Display for Study {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Study {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .iter()
            .copied()
            .find(|st| st.name() == s)
            .ok_or_else(|| format!("unknown study `{s}`; choose from {}", Self::names()))
    }
}

/// The training budget of one env's runs (every agent on it); `None` keeps the preset's.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnvBudget {
    /// Env id.
    pub env: String,
    /// Env steps.
    pub steps: Option<u64>,
    /// Hidden layers of every network.
    pub hidden: Option<Vec<usize>>,
    /// Batch size.
    pub batch_size: Option<usize>,
    /// Evaluations per run, where they differ from [`Budget::evaluations`].
    pub evaluations: Option<u64>,
}

impl EnvBudget {
    /// A budget that changes the steps and the networks of `env`'s runs.
    pub fn new(env: &str, steps: u64, hidden: Option<&[usize]>, batch_size: Option<usize>) -> Self {
        Self {
            env: env.into(),
            steps: Some(steps),
            hidden: hidden.map(<[usize]>::to_vec),
            batch_size,
            evaluations: None,
        }
    }

    /// A budget that trains `env`'s presets as they are, with `n` evaluations per run.
    pub fn evaluations_only(env: &str, n: u64) -> Self {
        Self { env: env.into(), steps: None, hidden: None, batch_size: None, evaluations: Some(n) }
    }

    /// The same budget with `n` evaluations per run.
    pub fn with_evaluations(mut self, n: u64) -> Self {
        self.evaluations = Some(n);
        self
    }
}

/// The size of the policy-gradient study's measurement of the gradient's variance (see
/// [`crate::study::gradient_variance`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GradientBudget {
    /// Env steps of REINFORCE that make each seed's partly trained policy.
    pub policy_steps: u64,
    /// Episodes of that policy for fitting Q̂ (a fifth of them held out).
    pub fit_episodes: usize,
    /// Adam steps of the Q̂ fit.
    pub fit_steps: usize,
    /// Batches B of the gradient estimate.
    pub batches: usize,
    /// Episodes M per batch.
    pub episodes_per_batch: usize,
}

/// How big a reproduction is.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Budget {
    /// Name shown in the report (`quick`, `full`).
    pub name: String,
    /// Per-env changes to the presets; an env not listed trains its presets as they are.
    pub envs: Vec<EnvBudget>,
    /// Seeds of every study that trains (and of the DP-vs-DQN study's DQN).
    pub seeds: u64,
    /// Evaluations per run (spread evenly over the budget).
    pub evaluations: u64,
    /// Deterministic episodes per evaluation.
    pub eval_episodes: usize,
    /// Angle step of the region-of-attraction sweep, degrees (the thesis: 0.5).
    pub angle_step_deg: f64,
    /// Training episodes of the DP-vs-DQN study.
    pub dp_episodes: usize,
    /// Episodes for the navigation success rate of each trained robot policy.
    pub success_episodes: usize,
    /// Episodes from the task's random start per seed, for the swing-up's "held" rate and J.
    pub swingup_episodes: usize,
    /// The policy-gradient study's measurement of the gradient's variance.
    pub gradient: GradientBudget,
    /// The agents the safe-exploration study trains.
    pub safety_agents: Vec<String>,
    /// The noise levels (of [`SENSOR_NOISE`]) at which the sensor-noise study trains TD3; the
    /// controllers that do not learn are scored at every level.
    pub sensor_rl_noise: Vec<f64>,
}

impl Budget {
    /// At most fifteen minutes on two cores, three seeds: 2×64 networks, batch 128 and shortened
    /// budgets on the balance envs and the Furuta swing-up; 2×128 (batch 128) at the presets'
    /// steps for the pendulum and cart-pole swing-ups, which TD3 needs there to swing up and hold
    /// the pole (at 2×64 it swings but does not catch); the robot's presets as they are (2×64,
    /// 100k steps: a run takes about 20 s); the five CartPole-v1 learners of the policy-gradient
    /// study at 100k steps with 20 evaluations (their presets: 500k, PPO's 100k), where every one
    /// of them has learned or stalled on the presets' own curves (the rest of a 500k run stays
    /// at 500), about 9 s of one core per seed for all five; the sensor-noise study's TD3 at
    /// σ = 0 and 0.05 only; the safe-exploration study with TD3 only (SAC's shielded runs at
    /// `--full`). Findings about what training achieves that
    /// these budgets do not show come out "inconclusive at quick scale" ([`Budget::shortens`]),
    /// not "disagrees".
    pub fn quick() -> Self {
        let small: &[usize] = &[64, 64];
        let wide: &[usize] = &[128, 128];
        let envs = vec![
            EnvBudget::new("pendulum-balance", 15_000, Some(small), Some(128)),
            EnvBudget::new("cartpole-balance", 30_000, Some(small), Some(128)),
            EnvBudget::new("furuta-balance", 30_000, Some(small), Some(128)),
            EnvBudget::new("pendulum-swingup", 50_000, Some(wide), Some(128)),
            EnvBudget::new("cartpole-swingup", 100_000, Some(wide), Some(128)),
            EnvBudget::new("furuta-swingup", 80_000, Some(small), Some(128)),
            // The presets' networks (2×64 already); A2C, REINFORCE and QAC have no batch size.
            EnvBudget::new(PG_ENV, 100_000, None, None).with_evaluations(20),
        ];
        Self {
            name: "quick".into(),
            envs,
            seeds: 3,
            evaluations: 10,
            eval_episodes: 5,
            angle_step_deg: 0.5,
            dp_episodes: 600,
            success_episodes: 50,
            swingup_episodes: 5,
            gradient: GradientBudget::standard(100),
            safety_agents: vec!["td3".into()],
            sensor_rl_noise: vec![0.0, 0.05],
        }
    }

    /// The presets as they are, five seeds; CartPole-v1's runs are evaluated 50 times (every
    /// 10 000 steps of its 500 000-step presets, as the presets themselves do), so that the
    /// policy-gradient study's curves resolve the first 100 000 steps, where they learn.
    pub fn full() -> Self {
        Self {
            name: "full".into(),
            envs: vec![EnvBudget::evaluations_only(PG_ENV, 50)],
            seeds: 5,
            evaluations: 20,
            eval_episodes: 10,
            angle_step_deg: 0.5,
            dp_episodes: 600,
            success_episodes: 100,
            swingup_episodes: 10,
            gradient: GradientBudget::standard(200),
            safety_agents: SAFETY_AGENTS.iter().map(|a| a.to_string()).collect(),
            sensor_rl_noise: SENSOR_NOISE.to_vec(),
        }
    }

    /// A few hundred steps per run on 2×8 networks, two seeds, one evaluation episode: the
    /// whole pipeline (every study, the report, the figures) in about a minute, to check a
    /// setup end to end (a cluster, a scheduler of one's own). Its findings mean nothing.
    pub fn smoke() -> Self {
        let envs = [
            "pendulum-balance",
            "cartpole-balance",
            "furuta-balance",
            "pendulum-swingup",
            "cartpole-swingup",
            "furuta-swingup",
            "robot-nav",
        ];
        let mut envs: Vec<EnvBudget> =
            envs.iter().map(|e| EnvBudget::new(e, 300, Some(&[8, 8]), Some(16))).collect();
        // A2C, REINFORCE and QAC have no batch size.
        envs.push(EnvBudget::new(PG_ENV, 300, Some(&[8, 8]), None).with_evaluations(3));
        Self {
            name: "smoke".into(),
            envs,
            seeds: 2,
            evaluations: 2,
            eval_episodes: 1,
            angle_step_deg: 15.0,
            dp_episodes: 20,
            success_episodes: 2,
            swingup_episodes: 2,
            gradient: GradientBudget {
                policy_steps: 1_000,
                fit_episodes: 10,
                fit_steps: 50,
                batches: 4,
                episodes_per_batch: 2,
            },
            safety_agents: vec!["td3".into()],
            sensor_rl_noise: SENSOR_NOISE.to_vec(),
        }
    }

    /// The budget of `env`'s runs, if it changes the preset's.
    pub fn env(&self, env: &str) -> Option<&EnvBudget> {
        self.envs.iter().find(|e| e.env == env)
    }

    /// Evaluations per run on `env`.
    pub fn evaluations_on(&self, env: &str) -> u64 {
        self.env(env).and_then(|b| b.evaluations).unwrap_or(self.evaluations)
    }

    /// Why this budget cannot refute a finding about what training achieves on `env`: it trains
    /// `env` below its presets (`None` where it trains the presets as they are).
    pub fn shortens(&self, env: &str) -> Option<String> {
        let b = self.env(env)?;
        let mut what = Vec::new();
        if let Some(n) = b.steps {
            what.push(format!("{n} steps"));
        }
        if let Some(h) = &b.hidden {
            what.push(format!("{} networks", h.iter().map(|n| n.to_string()).collect::<Vec<_>>().join("×")));
        }
        if let Some(n) = b.batch_size {
            what.push(format!("batch {n}"));
        }
        if what.is_empty() {
            // Only the evaluations differ: the training is the preset's.
            return None;
        }
        Some(format!("--{} trains {env} with {} instead of its preset (--full)", self.name, what.join(", ")))
    }

    /// Whether this budget trains `run` for `study`: every run, except the safe-exploration
    /// study's agents and the sensor-noise study's noise levels that it leaves out.
    pub fn trains(&self, study: Study, run: &StudyRun) -> bool {
        match study {
            Study::Safety => self.safety_agents.iter().any(|a| a == run.agent),
            Study::SensorNoise => SENSOR_RUNS
                .iter()
                .position(|r| r == run)
                .is_none_or(|i| self.sensor_rl_noise.contains(&SENSOR_NOISE[i % SENSOR_NOISE.len()])),
            _ => true,
        }
    }

    /// The seeds of a reproduction that starts at `first`.
    pub fn seed_range(&self, first: u64) -> std::ops::Range<u64> {
        first..first + self.seeds
    }
}

impl GradientBudget {
    /// The same policy (REINFORCE after 20 000 steps: returns of about 90–140 while it
    /// samples) at every scale, Q̂ fitted to 200 episodes, `batches` batches of 8 episodes.
    pub fn standard(batches: usize) -> Self {
        Self { policy_steps: 20_000, fit_episodes: 200, fit_steps: 3_000, batches, episodes_per_batch: 8 }
    }
}

/// A variant of an agent's preset that a study trains besides (or instead of) the preset: a
/// name, appended to the agent's in the run's name, and the overrides that make it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Variant {
    /// `nobaseline` makes `CartPole-v1.reinforce-nobaseline.s0`.
    pub name: &'static str,
    /// `KEY=VALUE` overrides applied after the budget's.
    pub overrides: &'static [&'static str],
}

/// One (env, agent) a study trains: the agent's preset, or a variant of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct StudyRun {
    /// Env id.
    pub env: &'static str,
    /// The agent, whose preset the run starts from.
    pub agent: &'static str,
    /// The variant of the preset, if any.
    pub variant: Option<Variant>,
}

impl StudyRun {
    /// The agent's preset on `env`.
    pub const fn preset(env: &'static str, agent: &'static str) -> Self {
        Self { env, agent, variant: None }
    }

    /// A variant of the agent's preset on `env`.
    pub const fn variant(env: &'static str, agent: &'static str, variant: Variant) -> Self {
        Self { env, agent, variant: Some(variant) }
    }

    /// The learner's part of a run name: `<agent>` or `<agent>-<variant>`.
    pub fn learner(&self) -> String {
        learner_name(self.agent, self.variant.map(|v| v.name))
    }

    /// The run directory of `seed`.
    pub fn job_name(&self, seed: u64) -> String {
        job_name(self.env, &self.learner(), seed)
    }
}

/// `<agent>`, or `<agent>-<variant>` for a variant of its preset.
pub fn learner_name(agent: &str, variant: Option<&str>) -> String {
    match variant {
        Some(v) => format!("{agent}-{v}"),
        None => agent.to_string(),
    }
}

/// One training run of the reproduction.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Job {
    /// Run directory name under `runs/`: `<env>.<agent>.s<seed>`, or
    /// `<env>.<agent>-<variant>.s<seed>`.
    pub name: String,
    /// Env id.
    pub env: String,
    /// Agent (whose preset the run starts from).
    pub agent: String,
    /// The variant of the preset, if any (its overrides are in `overrides`).
    pub variant: Option<String>,
    /// Seed.
    pub seed: u64,
    /// `KEY=VALUE` overrides applied to the preset.
    pub overrides: Vec<String>,
    /// The studies that read it.
    pub studies: Vec<Study>,
    /// The env steps it trains for.
    pub steps: u64,
}

/// What a preset sets that a budget adapts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PresetLoop {
    /// `loop.total_steps` (0 when unknown).
    pub total_steps: u64,
    /// `loop.learning_starts` (0 when unknown).
    pub learning_starts: u64,
}

/// The name of a job's run directory; `learner` is the agent, or [`learner_name`] of a
/// variant.
pub fn job_name(env: &str, learner: &str, seed: u64) -> String {
    format!("{env}.{learner}.s{seed}")
}

fn section(agent: &str) -> &str {
    if agent == "ddpg-per" {
        "ddpg"
    } else {
        agent
    }
}

/// The overrides that fit a preset (whose own loop settings are `preset`) to `budget`.
pub fn overrides(budget: &Budget, env: &str, agent: &str, seed: u64, preset: PresetLoop) -> Vec<String> {
    let sec = section(agent);
    let changed = budget.env(env);
    let steps = changed.and_then(|b| b.steps).unwrap_or(preset.total_steps).max(1);
    let eval_every = (steps / budget.evaluations_on(env).max(1)).max(1);
    let mut o = vec![
        format!("seed={seed}"),
        format!("loop.total_steps={steps}"),
        format!("loop.eval_every={eval_every}"),
        format!("loop.eval_episodes={}", budget.eval_episodes),
        // Short runs checkpoint once, at the end (and at an interruption), since a checkpoint
        // holds the whole buffer; long ones also every 25k steps, so that a killed
        // reproduction loses at most that much of each run.
        format!("loop.checkpoint_every={}", if steps > 50_000 { 25_000 } else { 0 }),
    ];
    // A shortened run keeps its preset's warm-up unless that would be more than a tenth of it.
    if steps < preset.total_steps || preset.total_steps == 0 {
        let starts =
            if preset.learning_starts == 0 { steps / 20 } else { preset.learning_starts.min(steps / 10) };
        o.push(format!("loop.learning_starts={}", starts.max(1)));
    }
    if let Some(h) = changed.and_then(|b| b.hidden.as_ref()) {
        let list = h.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ");
        o.push(format!("{sec}.hidden=[{list}]"));
    }
    if let Some(b) = changed.and_then(|b| b.batch_size) {
        o.push(format!("{sec}.batch_size={b}"));
    }
    if agent == "ddpg-per" {
        o.push(format!("replay.beta_steps={steps}"));
    }
    o
}

/// The (env, agent) pairs, and variants, a study trains.
pub fn study_runs(study: Study) -> Vec<StudyRun> {
    let mut runs = Vec::new();
    match study {
        Study::Roa => {
            for env in BALANCE_ENVS {
                runs.extend(BALANCE_AGENTS.iter().map(|a| StudyRun::preset(env, a)));
            }
        }
        Study::Stability => runs.extend(STABILITY_RUNS.iter().map(|(e, a)| StudyRun::preset(e, a))),
        Study::Swingup => runs.extend(SWINGUP_ENVS.iter().map(|e| StudyRun::preset(e, "td3"))),
        Study::DpVsDqn | Study::NoiseGamma => {}
        Study::Comparison => {
            for env in COMPARISON_ENVS {
                runs.extend(COMPARISON_AGENTS.iter().map(|a| StudyRun::preset(env, a)));
            }
        }
        Study::PolicyGradients => runs.extend(PG_RUNS),
        Study::SensorNoise => runs.extend(SENSOR_RUNS),
        Study::Safety => {
            for env in SAFETY_ENVS {
                for agent in SAFETY_AGENTS {
                    runs.extend(safety_runs(env, agent));
                }
            }
        }
    }
    runs
}

/// Every job of the `studies` over the budget's seeds from `first_seed`, longest first (so
/// that a pool of workers ends together); `preset(env, agent)` tells a preset's own loop.
pub fn jobs(
    budget: &Budget,
    studies: &[Study],
    first_seed: u64,
    preset: &dyn Fn(&str, &str) -> PresetLoop,
) -> Vec<Job> {
    let mut jobs: Vec<Job> = Vec::new();
    for &study in studies {
        for run in study_runs(study) {
            let (env, agent) = (run.env, run.agent);
            if !budget.trains(study, &run) {
                continue;
            }
            for seed in budget.seed_range(first_seed) {
                let name = run.job_name(seed);
                if let Some(job) = jobs.iter_mut().find(|j| j.name == name) {
                    if !job.studies.contains(&study) {
                        job.studies.push(study);
                    }
                    continue;
                }
                let p = preset(env, agent);
                let steps = budget.env(env).and_then(|b| b.steps).unwrap_or(p.total_steps);
                let mut overrides = overrides(budget, env, agent, seed, p);
                let variant = run.variant.map(|v| {
                    overrides.extend(v.overrides.iter().map(|o| o.to_string()));
                    v.name.to_string()
                });
                jobs.push(Job {
                    name,
                    env: env.into(),
                    agent: agent.into(),
                    variant,
                    seed,
                    overrides,
                    studies: vec![study],
                    steps,
                });
            }
        }
    }
    // Stable: ties keep the listing order above.
    jobs.sort_by_key(|j| std::cmp::Reverse(j.steps));
    jobs
}
