//! Steps per second of one env, as one line of JSON (read by `tools/bench_envs.sh`).
//!
//! ```sh
//! cargo run --release -p regulus --example env_throughput -- CartPole-v1 [--bursts 5] [--burst-s 0.5]
//! ```
//!
//! The env is made with [`make`] (so with its time limit), reset with seed 0, and stepped
//! through a fixed sequence of 4096 actions drawn once, before timing, from a seeded `Pcg64Mcg`;
//! it is reset whenever an episode ends. Each burst runs whole chunks of 1024 steps for at least
//! `--burst-s` seconds (timed with `std::time::Instant`); the best burst is reported.

use std::hint::black_box;
use std::time::Instant;

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use regulus::env::{make, Action, ResetOptions, Space};

const ACTIONS: usize = 4096;
const CHUNK: u64 = 1024;

fn usage() -> ! {
    eprintln!("usage: env_throughput ENV_ID [--bursts N] [--burst-s SECONDS]");
    std::process::exit(2)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mut id = None;
    let mut bursts = 5usize;
    let mut burst_s = 0.5f64;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--bursts" => bursts = args.next().and_then(|v| v.parse().ok()).unwrap_or_else(|| usage()),
            "--burst-s" => burst_s = args.next().and_then(|v| v.parse().ok()).unwrap_or_else(|| usage()),
            _ if id.is_none() && !a.starts_with('-') => id = Some(a),
            _ => usage(),
        }
    }
    let id = id.unwrap_or_else(|| usage());
    let mut env = make(&id).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });

    let space = env.action_space().clone();
    let dim = space.dim();
    let mut rng = Pcg64Mcg::seed_from_u64(1);
    let mut buf = vec![0.0; ACTIONS * dim];
    for chunk in buf.chunks_exact_mut(dim) {
        space.sample(&mut rng, chunk);
    }
    let actions: Vec<Action<'_>> = match space {
        Space::Discrete { .. } => buf.iter().map(|&v| Action::Discrete(v as usize)).collect(),
        Space::Box { .. } => buf.chunks_exact(dim).map(Action::Continuous).collect(),
    };

    env.reset(Some(0), &ResetOptions::default()).expect("reset succeeds");
    let mut k = 0;
    let mut episodes = 0u64;
    let mut best = 0.0f64;
    for _ in 0..bursts.max(1) {
        let start = Instant::now();
        let mut steps = 0u64;
        loop {
            for _ in 0..CHUNK {
                let done = {
                    let step = env.step(actions[k]).expect("step succeeds");
                    black_box(step.obs);
                    black_box(step.reward);
                    step.terminated || step.truncated
                };
                if done {
                    env.reset(None, &ResetOptions::default()).expect("reset succeeds");
                    episodes += 1;
                }
                k = (k + 1) % ACTIONS;
            }
            steps += CHUNK;
            if start.elapsed().as_secs_f64() >= burst_s {
                break;
            }
        }
        best = best.max(steps as f64 / start.elapsed().as_secs_f64());
    }
    println!(
        "{}",
        serde_json::json!({
            "env": id,
            "steps_per_s": best,
            "ns_per_step": 1e9 / best,
            "bursts": bursts,
            "burst_s": burst_s,
            "episodes": episodes,
        })
    );
}
