//! What `regulus reproduce` trains: one job per (env, agent, seed), its budget per scale, and
//! the overrides that turn a preset of `configs/` into that budget.
//!
//! `full` trains the presets as they are (the thesis's 2×128 networks, the presets' step
//! budgets) over five seeds for the comparison; `quick` keeps every experiment but shrinks
//! the networks to 2×64, the batch to 128 and the budgets so that the whole reproduction
//! takes about ten minutes on two cores.

use serde::Serialize;

/// The balance envs of the region-of-attraction study (thesis §3.3).
pub const BALANCE_ENVS: [&str; 3] = ["pendulum-balance", "cartpole-balance", "furuta-balance"];
/// The agents compared with the LQR on them (the thesis's DQN, DDPG, TD3, and SAC).
pub const BALANCE_AGENTS: [&str; 4] = ["dqn", "ddpg", "td3", "sac"];
/// The swing-up envs of the hybrid-control study (thesis §3.4).
pub const SWINGUP_ENVS: [&str; 3] = ["pendulum-swingup", "cartpole-swingup", "furuta-swingup"];
/// The tasks of the survey's comparison (survey §5).
pub const COMPARISON_ENVS: [&str; 3] = ["robot-nav", "cartpole-balance", "pendulum-swingup"];
/// The agents of the survey's comparison.
pub const COMPARISON_AGENTS: [&str; 3] = ["ddpg", "ddpg-per", "td3"];

/// How big a reproduction is.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Budget {
    /// Name shown in the report (`quick`, `full`).
    pub name: String,
    /// Hidden layers of every network; `None` keeps the presets' (2×128).
    pub hidden: Option<Vec<usize>>,
    /// Batch size; `None` keeps the presets'.
    pub batch_size: Option<usize>,
    /// Env steps per (env id); `None` for an id keeps the preset's.
    pub steps: Vec<(String, u64)>,
    /// Seeds of the comparison (the other studies use seed 0).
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
}

impl Budget {
    /// About ten minutes on two cores.
    pub fn quick() -> Self {
        let steps = [
            ("pendulum-balance", 15_000),
            ("cartpole-balance", 30_000),
            ("furuta-balance", 30_000),
            ("pendulum-swingup", 30_000),
            ("cartpole-swingup", 60_000),
            ("furuta-swingup", 80_000),
            ("robot-nav", 50_000),
        ];
        Self {
            name: "quick".into(),
            hidden: Some(vec![64, 64]),
            batch_size: Some(128),
            steps: steps.iter().map(|(e, n)| (e.to_string(), *n)).collect(),
            seeds: 3,
            evaluations: 10,
            eval_episodes: 5,
            angle_step_deg: 0.5,
            dp_episodes: 600,
            success_episodes: 50,
        }
    }

    /// The presets as they are, five seeds.
    pub fn full() -> Self {
        Self {
            name: "full".into(),
            hidden: None,
            batch_size: None,
            steps: Vec::new(),
            seeds: 5,
            evaluations: 20,
            eval_episodes: 10,
            angle_step_deg: 0.5,
            dp_episodes: 600,
            success_episodes: 100,
        }
    }

    fn steps_of(&self, env: &str) -> Option<u64> {
        self.steps.iter().find(|(e, _)| e == env).map(|(_, n)| *n)
    }
}

/// Why a job is trained (a job can serve several studies).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Purpose {
    /// Region of attraction and learning stability (thesis §3.2–3.3).
    Balance,
    /// Swing-up and hybrid control (thesis §3.4).
    SwingUp,
    /// The survey's DDPG / DDPG-PER / TD3 comparison.
    Comparison,
}

/// One training run of the reproduction.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Job {
    /// Run directory name under `runs/`: `<env>.<agent>.s<seed>`.
    pub name: String,
    /// Env id.
    pub env: String,
    /// Agent.
    pub agent: String,
    /// Seed.
    pub seed: u64,
    /// `KEY=VALUE` overrides applied to the preset.
    pub overrides: Vec<String>,
    /// The studies that read it.
    pub purposes: Vec<Purpose>,
    /// The env steps it trains for when its preset is kept (for ordering; 0 when unknown).
    pub steps_hint: u64,
}

/// The name of a job's run directory.
pub fn job_name(env: &str, agent: &str, seed: u64) -> String {
    format!("{env}.{agent}.s{seed}")
}

fn section(agent: &str) -> &str {
    if agent == "ddpg-per" {
        "ddpg"
    } else {
        agent
    }
}

/// The overrides that fit a preset to `budget`; `preset_steps` is the preset's own budget.
pub fn overrides(budget: &Budget, env: &str, agent: &str, seed: u64, preset_steps: u64) -> Vec<String> {
    let sec = section(agent);
    let steps = budget.steps_of(env).unwrap_or(preset_steps).max(1);
    let eval_every = (steps / budget.evaluations.max(1)).max(1);
    let mut o = vec![
        format!("seed={seed}"),
        format!("loop.total_steps={steps}"),
        format!("loop.eval_every={eval_every}"),
        format!("loop.eval_episodes={}", budget.eval_episodes),
        // One checkpoint at the end (and at interruption): the runs are short and the
        // checkpoint holds the whole buffer.
        "loop.checkpoint_every=0".to_string(),
        format!("loop.learning_starts={}", (steps / 20).clamp(100, 5_000)),
    ];
    if let Some(h) = &budget.hidden {
        let list = h.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ");
        o.push(format!("{sec}.hidden=[{list}]"));
    }
    if let Some(b) = budget.batch_size {
        o.push(format!("{sec}.batch_size={b}"));
    }
    if agent == "ddpg-per" {
        o.push(format!("replay.beta_steps={steps}"));
    }
    o
}

/// Every job of a reproduction, longest first (so that a pool of workers ends together);
/// `preset_steps(env, agent)` tells a preset's own budget.
pub fn jobs(budget: &Budget, preset_steps: &dyn Fn(&str, &str) -> u64) -> Vec<Job> {
    let mut jobs: Vec<Job> = Vec::new();
    let mut add = |env: &str, agent: &str, seed: u64, purpose: Purpose| {
        let name = job_name(env, agent, seed);
        if let Some(job) = jobs.iter_mut().find(|j| j.name == name) {
            job.purposes.push(purpose);
            return;
        }
        let preset = preset_steps(env, agent);
        jobs.push(Job {
            name,
            env: env.into(),
            agent: agent.into(),
            seed,
            overrides: overrides(budget, env, agent, seed, preset),
            purposes: vec![purpose],
            steps_hint: budget.steps_of(env).unwrap_or(preset),
        });
    };
    for env in BALANCE_ENVS {
        for agent in BALANCE_AGENTS {
            add(env, agent, 0, Purpose::Balance);
        }
    }
    for env in SWINGUP_ENVS {
        add(env, "td3", 0, Purpose::SwingUp);
    }
    for env in COMPARISON_ENVS {
        for agent in COMPARISON_AGENTS {
            for seed in 0..budget.seeds {
                add(env, agent, seed, Purpose::Comparison);
            }
        }
    }
    // Stable: ties keep the listing order above.
    jobs.sort_by_key(|j| std::cmp::Reverse(j.steps_hint));
    jobs
}
