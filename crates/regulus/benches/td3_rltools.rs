//! TD3 on Pendulum-v1 in RLtools' configuration (Eschmann, Albani & Loianno, "RLtools: A
//! Fast, Portable Deep Reinforcement Learning Library for Continuous Control", 2024): 2×64
//! ReLU hidden layers, batch 100, actor and target updates every 2 critic updates, 100
//! random warm-up steps, Adam lr 1e-3, replay capacity 10 000, γ 0.99, τ 0.005, target
//! smoothing N(0, 0.2²) clipped at 0.5, exploration N(0, 0.1²), one update per env step, one
//! thread. The library's loop runs in-process with no run directory (no CSV logs, no
//! checkpoint), as RLtools' timing has none either.
//!
//! Not a criterion bench: one timed training run per invocation, because a run is the unit
//! RLtools reports. `tools/bench_td3_rltools.sh` drives it.
//!
//! ```text
//! cargo bench -p regulus --bench td3_rltools -- [--seed S] [--steps N] [--eval-every K]
//!     [--eval-episodes E] [--hidden H] [--learning-starts N] [--buffer N] [--batch N]
//!     [--gamma G]
//! ```
//!
//! Prints one line of JSON: wall and CPU seconds of `train::off_policy::train`, the heap allocations it
//! made, the evaluations (step, mean return) and a final evaluation of 10 deterministic
//! episodes (outside the timing).

use regulus::train::off_policy::train;
use regulus::train::run::TrainConfig;
use regulus::train::{evaluate, mean_std, LoopState};
use std::alloc::{GlobalAlloc, Layout, System};
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicU64, Ordering};

/// Counts heap allocations, so the run can report how many the loop made (hot paths should
/// make none per step).
struct Counting;

static ALLOCS: AtomicU64 = AtomicU64::new(0);

// SAFETY: forwards to the system allocator unchanged; the counter has no effect on memory.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// CPU seconds of this (single-threaded) process so far: `/proc/self/schedstat` counts the
/// main thread's run time in nanoseconds; `None` off Linux.
fn cpu_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

fn arg(args: &[String], name: &str, default: u64) -> u64 {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map(|v| v.parse().unwrap_or_else(|_| panic!("{name} takes a number, got {v}")))
        .unwrap_or(default)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seed = arg(&args, "--seed", 0);
    let steps = arg(&args, "--steps", 10_000);
    let eval_every = arg(&args, "--eval-every", 0);
    let eval_episodes = arg(&args, "--eval-episodes", 10);
    let hidden = arg(&args, "--hidden", 64);
    // Defaults are RLtools'; the options let the same binary run neighbouring settings.
    let learning_starts = arg(&args, "--learning-starts", 100);
    let buffer = arg(&args, "--buffer", 10_000);
    let batch = arg(&args, "--batch", 100);
    let gamma: f64 = args
        .iter()
        .position(|a| a == "--gamma")
        .and_then(|i| args.get(i + 1))
        .map_or(0.99, |v| v.parse().expect("--gamma takes a number"));
    let toml = format!(
        r#"
env = "Pendulum-v1"
agent = "td3"
seed = {seed}

[loop]
total_steps = {steps}
learning_starts = {learning_starts}
train_freq = 1
gradient_steps = 1
buffer_size = {buffer}
eval_every = {eval_every}
eval_episodes = {eval_episodes}
checkpoint_every = 0

[td3]
hidden = [{hidden}, {hidden}]
learning_rate = 1e-3
batch_size = {batch}
gamma = {gamma}
tau = 0.005
policy_delay = 2
target_policy_noise = 0.2
target_noise_clip = 0.5
n_critics = 2
action_noise = {{ kind = "gaussian", sigma = 0.1 }}
"#
    );
    let config = TrainConfig::from_toml(&toml).expect("the RLtools config is valid");
    let mut env = config.make_env().expect("Pendulum-v1 is registered");
    let mut eval_env = config.make_env().expect("Pendulum-v1 is registered");
    let mut agent = config.make_off_policy_agent(env.as_ref()).expect("TD3 builds");
    let mut replay = config
        .replay
        .build(config.loop_config.buffer_size, env.observation_space().dim(), env.action_space().dim())
        .expect("uniform replay builds");
    let mut state = LoopState::new(config.seed);
    let mut evals: Vec<(u64, f64)> = Vec::with_capacity(64);
    let mut last_seen = None;
    let mut progress = |p: &regulus::train::Progress| {
        // The loop reports after every episode; an evaluation shows as a new `last_eval`.
        if p.last_eval.is_some() && p.last_eval != last_seen {
            last_seen = p.last_eval;
            evals.push((p.step, p.last_eval.unwrap_or(f64::NAN)));
        }
        ControlFlow::Continue(())
    };

    let cpu0 = cpu_seconds();
    let allocs0 = ALLOCS.load(Ordering::Relaxed);
    let t0 = std::time::Instant::now();
    let summary = train(
        &config.loop_config,
        env.as_mut(),
        eval_env.as_mut(),
        agent.as_mut(),
        replay.as_mut(),
        &mut state,
        None,
        &mut progress,
    )
    .expect("training runs");
    let wall = t0.elapsed().as_secs_f64();
    let allocs = ALLOCS.load(Ordering::Relaxed) - allocs0;
    let cpu = cpu_seconds().zip(cpu0).map(|(b, a)| b - a);

    // The final score, untimed: 10 deterministic episodes from seeds the loop's evaluations
    // do not use.
    let mut policy = agent.policy();
    let returns = evaluate(eval_env.as_mut(), policy.as_mut(), 10, 2_000_000).expect("evaluation runs");
    let (mean, std) = mean_std(&returns);
    let evals_json: Vec<String> = evals.iter().map(|(s, r)| format!("[{s},{r:.3}]")).collect();
    println!(
        "{{\"seed\":{seed},\"steps\":{},\"hidden\":{hidden},\"eval_every\":{eval_every},\"wall_s\":{wall:.4},\"cpu_s\":{},\"allocations\":{allocs},\"last_eval\":{},\"final_return\":{mean:.3},\"final_std\":{std:.3},\"q_overestimate\":{},\"evals\":[{}]}}",
        summary.steps,
        cpu.map_or("null".into(), |c| format!("{c:.4}")),
        summary.last_eval.map_or("null".into(), |e| format!("{e:.3}")),
        summary.q_overestimate.map_or("null".into(), |w| format!(
            "{{\"step\":{},\"critic\":{},\"mean_q\":{:.4},\"bound\":{}}}",
            w.step, w.critic, w.mean_q, w.bound
        )),
        evals_json.join(",")
    );
}
