//! `regulus bench`: the speed of training measured against the machine it runs on. It first
//! measures this core's FP32 FMA peak ([`peak`]), then runs each workload — a whole training
//! run in one thread with no run directory (no logs, no checkpoint, no evaluation, as the
//! anchors RLtools and Stable-Baselines3 are timed), its update calls also timed alone — and
//! puts the time next to the exact number of multiply-adds its matrix products did
//! ([`crate::nn::flops`]), as GFLOP/s and as a share of the peak.
//!
//! The share is over the whole run: acting, the env, the replay buffer and the optimizer take
//! time but count no FLOPs, so it says how much of the run the products' work fills.
//!
//! The peak is measured again after each workload, and the workload's shares are of the
//! higher of the two peaks around it: on a shared host the core's clock and its share of the
//! physical core move from minute to minute (224–287 GFLOP/s on one Zen 5 host in a day), so
//! one peak taken at the start would credit a run in a fast minute against a slow one, and
//! the higher bracket never flatters the run.

pub mod kernels;
pub mod machine;
pub mod peak;
pub mod side_by_side;

use crate::train::overrides::apply_override;
use crate::train::presets;
use crate::train::run::{train_in_memory, InMemoryRun, TrainConfig};
use crate::train::TrainError;
use serde::Serialize;
use std::ops::ControlFlow;
use std::time::Instant;

pub use machine::Machine;
pub use peak::Peak;
pub use side_by_side::{Ceiling, SideBySide};

/// One workload: a training config and how many updates to time alone afterwards.
#[derive(Debug, Clone)]
pub struct Workload {
    /// Its name on the command line (`td3-rltools`).
    pub name: &'static str,
    /// What it is, in a few words.
    pub what: &'static str,
    /// The preset it starts from, or `None` for a config written out here.
    preset: Option<&'static str>,
    /// The config's TOML when there is no preset.
    toml: Option<&'static str>,
    /// Overrides applied to it (`td3.hidden=[64, 64]`).
    overrides: &'static [&'static str],
}

/// TD3 on Pendulum-v1 in RLtools' configuration (its `benchmark.cpp`): 2×64 ReLU, batch 100,
/// 100 random warm-up steps, one update per step, actor and targets every second update.
const RLTOOLS_TD3: &str = r#"
env = "Pendulum-v1"
agent = "td3"
seed = 0

[loop]
total_steps = 10000
learning_starts = 100
train_freq = 1
gradient_steps = 1
buffer_size = 10000

[td3]
hidden = [64, 64]
learning_rate = 1e-3
batch_size = 100
gamma = 0.99
tau = 0.005
policy_delay = 2
target_policy_noise = 0.2
target_noise_clip = 0.5
n_critics = 2
action_noise = { kind = "gaussian", sigma = 0.1 }
"#;

/// Every workload, in the order they run.
pub fn workloads() -> Vec<Workload> {
    vec![
        Workload {
            name: "dqn-zoo",
            what: "DQN CartPole-v1, rl-baselines3-zoo preset ([256, 256], batch 64), 50k steps",
            preset: Some("CartPole-v1.dqn"),
            toml: None,
            overrides: &[],
        },
        Workload {
            name: "td3-rltools",
            what: "TD3 Pendulum-v1, RLtools' configuration ([64, 64], batch 100), 10k steps",
            preset: None,
            toml: Some(RLTOOLS_TD3),
            overrides: &[],
        },
        Workload {
            name: "td3-64",
            what: "TD3 Pendulum-v1, zoo preset with [64, 64] (batch 256), 20k steps",
            preset: Some("Pendulum-v1.td3"),
            toml: None,
            overrides: &["td3.hidden=[64, 64]"],
        },
        Workload {
            name: "td3-400-300",
            what: "TD3 Pendulum-v1, zoo preset ([400, 300], batch 256), 20k steps",
            preset: Some("Pendulum-v1.td3"),
            toml: None,
            overrides: &[],
        },
        Workload {
            name: "sac-256",
            what: "SAC Pendulum-v1, zoo preset ([256, 256], batch 256), 20k steps",
            preset: Some("Pendulum-v1.sac"),
            toml: None,
            overrides: &[],
        },
        Workload {
            name: "ppo",
            what: "PPO Pendulum-v1, zoo preset ([64, 64] tanh, 4 envs × 1024 steps, 10 epochs), 200k steps",
            preset: Some("Pendulum-v1.ppo"),
            toml: None,
            overrides: &[],
        },
    ]
}

/// The names of every workload, for messages.
pub fn workload_names() -> Vec<&'static str> {
    workloads().iter().map(|w| w.name).collect()
}

impl Workload {
    /// Its training config, with evaluation and checkpoints off and the products split over
    /// `threads`; `quick` divides the steps (and the random warm-up) by ten.
    pub fn config(&self, quick: bool, threads: usize) -> Result<TrainConfig, TrainError> {
        let text = match (self.preset, self.toml) {
            (Some(name), _) => presets::built_in(name)
                .ok_or_else(|| TrainError::Config(format!("no built-in preset {name}")))?,
            (None, Some(toml)) => toml,
            (None, None) => unreachable!("a workload has a preset or a config"),
        };
        let mut table: toml::Table = toml::from_str(text).map_err(|e| TrainError::Config(e.to_string()))?;
        for o in self.overrides.iter().chain(&["loop.eval_every=0", "loop.checkpoint_every=0"]) {
            apply_override(&mut table, o)?;
        }
        apply_override(&mut table, &format!("loop.threads={threads}"))?;
        if quick {
            for key in ["total_steps", "learning_starts"] {
                let value = table.get("loop").and_then(|l| l.get(key)).and_then(|v| v.as_integer());
                if let Some(v) = value {
                    apply_override(&mut table, &format!("loop.{key}={}", (v / 10).max(1)))?;
                }
            }
        }
        let text = toml::to_string(&table).map_err(|e| TrainError::Config(e.to_string()))?;
        TrainConfig::from_toml(&text)
    }
}

/// Time and work of one timed piece.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Timing {
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Floating-point operations of the matrix products (2 per multiply-add).
    pub flops: u64,
    /// `flops / seconds`, in units of 10⁹.
    pub gflops: f64,
    /// `gflops` as a share of the peak of the cores it ran on (0–1): one core's measured peak
    /// ([`Measurement::peak_gflops`]) times the threads the products were split over.
    pub share_of_peak: f64,
}

impl Timing {
    fn new(seconds: f64, multiply_adds: u64, peak_gflops: f64, threads: usize) -> Self {
        let flops = 2 * multiply_adds;
        let gflops = flops as f64 / seconds.max(1e-12) * 1e-9;
        Timing { seconds, flops, gflops, share_of_peak: gflops / (peak_gflops * threads as f64) }
    }
}

/// One workload's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Measurement {
    /// The workload's name.
    pub name: &'static str,
    /// What it is.
    pub what: &'static str,
    /// Env steps of the training run.
    pub steps: u64,
    /// Threads its products were split over (`loop.threads`).
    pub threads: usize,
    /// The whole training run (updates, acting, the env, the replay buffer).
    pub training: Timing,
    /// CPU seconds the process's threads ran during the run (Linux only): below `threads` ×
    /// the wall clock when a thread waited, or something else on the machine took a core.
    pub cpu_seconds: Option<f64>,
    /// The agent's update calls in the run (one gradient step off-policy, one rollout's
    /// optimization on-policy).
    pub update_calls: u64,
    /// Those calls alone, timed inside the run.
    pub updates: Timing,
    /// The run's last episode return: a check that it trained.
    pub last_return: Option<f64>,
    /// One core's peak measured just before the run and just after it, GFLOP/s.
    pub peak_before_gflops: f64,
    /// See [`Measurement::peak_before_gflops`].
    pub peak_after_gflops: f64,
    /// The higher of the two: the peak its shares are of.
    pub peak_gflops: f64,
}

impl Measurement {
    /// Whether the two peaks around the run differ by more than a tenth: the host changed
    /// pace during it, and its shares are less certain than usual.
    pub fn unsteady(&self) -> bool {
        (self.peak_before_gflops - self.peak_after_gflops).abs() > 0.1 * self.peak_gflops
    }
}

/// CPU seconds this process's threads have run, summed over `/proc/self/task/*/schedstat`
/// (Linux). The product pool's threads live for the process, so a difference of two readings
/// counts all the work between them.
fn process_cpu_seconds() -> Option<f64> {
    let mut ns = 0.0;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let text = std::fs::read_to_string(task.ok()?.path().join("schedstat")).ok()?;
        ns += text.split_whitespace().next()?.parse::<f64>().ok()?;
    }
    Some(ns * 1e-9)
}

/// Runs `workload` (its products split over `threads`), measures the peak again after it, and
/// measures the run against the higher of `before` and that peak, which is returned for the
/// next workload to start from.
pub fn run(
    workload: &Workload,
    quick: bool,
    threads: usize,
    before: &Peak,
) -> Result<(Measurement, Peak), TrainError> {
    let config = workload.config(quick, threads)?;
    let mut last_return = None;
    let mut progress = |p: &crate::train::Progress| {
        if p.episodes > 0 {
            last_return = Some(p.last_return);
        }
        ControlFlow::Continue(())
    };
    let work = crate::nn::flops::multiply_adds();
    let cpu = process_cpu_seconds();
    let t = Instant::now();
    let InMemoryRun { summary, .. } = train_in_memory(&config, &mut progress)?;
    let seconds = t.elapsed().as_secs_f64();
    let cpu_seconds = process_cpu_seconds().zip(cpu).map(|(b, a)| b - a);
    let work = crate::nn::flops::multiply_adds() - work;
    let after = peak::measure();
    let peak_gflops = before.gflops.max(after.gflops);
    let u = summary.update_time;
    let measurement = Measurement {
        name: workload.name,
        what: workload.what,
        steps: summary.steps,
        threads,
        training: Timing::new(seconds, work, peak_gflops, threads),
        cpu_seconds,
        update_calls: u.calls,
        updates: Timing::new(u.seconds, u.multiply_adds, peak_gflops, threads),
        last_return,
        peak_before_gflops: before.gflops,
        peak_after_gflops: after.gflops,
        peak_gflops,
    };
    Ok((measurement, after))
}
