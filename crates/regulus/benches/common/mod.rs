//! What the env-stepping benchmarks share: a seeded action sequence drawn once before timing
//! and cycled, single-env and vector-env stepping groups, and Criterion's short settings.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use regulus::env::{Action, Env, ResetOptions, Space, VecEnv};

/// Length of the pre-drawn action sequence (cycled).
pub const ACTIONS: usize = 4096;
/// Copies in the vector env.
pub const COPIES: usize = 8;

/// Draws `count` actions of `space` from a seeded generator, flat (`count × dim`).
fn draw_actions(space: &Space, count: usize, seed: u64) -> Vec<f64> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let dim = space.dim();
    let mut buf = vec![0.0; count * dim];
    for chunk in buf.chunks_exact_mut(dim) {
        space.sample(&mut rng, chunk);
    }
    buf
}

/// The actions stored flat in `buf` by [`draw_actions`].
fn as_actions<'a>(space: &Space, buf: &'a [f64]) -> Vec<Action<'a>> {
    match space {
        Space::Discrete { .. } => buf.iter().map(|&v| Action::Discrete(v as usize)).collect(),
        Space::Box { .. } => buf.chunks_exact(space.dim()).map(Action::Continuous).collect(),
    }
}

/// One step of `env` with `action`, resetting when the episode ends.
#[inline]
fn step_once(env: &mut dyn Env, action: Action<'_>) {
    let done = {
        let step = env.step(action).expect("the benchmark step succeeds");
        black_box(step.obs);
        black_box(step.reward);
        step.terminated || step.truncated
    };
    if done {
        env.reset(None, &ResetOptions::default()).expect("reset succeeds");
    }
}

/// Steps per second of one env, benchmark `group/name`; one element = one step.
pub fn bench_single(c: &mut Criterion, group: &str, name: &str, mut env: Box<dyn Env>) {
    let space = env.action_space().clone();
    let buf = draw_actions(&space, ACTIONS, 1);
    let actions = as_actions(&space, &buf);
    env.reset(Some(0), &ResetOptions::default()).expect("reset succeeds");
    let mut k = 0;
    let mut g = c.benchmark_group(group);
    g.throughput(Throughput::Elements(1));
    g.bench_function(name, |b| {
        b.iter(|| {
            step_once(env.as_mut(), actions[k]);
            k = (k + 1) % ACTIONS;
        })
    });
    g.finish();
}

/// Steps per second of a [`VecEnv`] of `envs` (it autoresets); one element = one env-step,
/// so a step of all copies counts `envs.len()`.
pub fn bench_vec(c: &mut Criterion, group: &str, name: &str, envs: Vec<Box<dyn Env>>) {
    let copies = envs.len();
    let mut venv = VecEnv::new(envs).expect("same spaces");
    let space = venv.action_space().clone();
    let buf = draw_actions(&space, ACTIONS * copies, 2);
    let flat = as_actions(&space, &buf);
    venv.reset(Some(0)).expect("reset succeeds");
    let mut k = 0;
    let mut g = c.benchmark_group(group);
    g.throughput(Throughput::Elements(copies as u64));
    g.bench_function(BenchmarkId::from_parameter(name), |b| {
        b.iter(|| {
            let step = venv.step(&flat[k * copies..(k + 1) * copies]).expect("the benchmark step succeeds");
            black_box(step.observations);
            black_box(step.rewards);
            k = (k + 1) % ACTIONS;
        })
    });
    g.finish();
}

/// Short warm-up and measurement: the env benchmarks are many and each is stable quickly.
pub fn quick() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_millis(1500))
        .sample_size(20)
}
