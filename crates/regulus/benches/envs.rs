//! Steps per second of every registered env, one env and a [`VecEnv`] of 8 copies, plus the
//! adaptive RK4 default against fixed-step RK4 (one sub-step) on `cartpole-balance`, since the
//! integrator dominates the thesis envs' step time.
//!
//! Each benchmark steps through a fixed action sequence drawn once, before timing, from a seeded
//! `Pcg64Mcg` (uniform over the action space), and resets an env when its episode ends
//! (`terminated || truncated`; the vector env autoresets). Criterion reports throughput in
//! elements/s, one element = one env-step, so the ×8 vector figure counts all 8 copies.
//!
//! Run: `cargo bench --bench envs` (about a minute). `tools/bench_envs.sh` compares the Gymnasium
//! ports with Gymnasium itself; the figures are in BENCHMARKS.md.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use regulus::env::{make, make_with_config, registered, Action, Env, ResetOptions, Space, VecEnv};

/// Length of the pre-drawn action sequence (cycled).
const ACTIONS: usize = 4096;
/// Copies in the vector env.
const COPIES: usize = 8;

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

fn bench_single(c: &mut Criterion, group: &str, name: &str, mut env: Box<dyn Env>) {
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

fn bench_vec(c: &mut Criterion, id: &str) {
    let envs = (0..COPIES).map(|_| make(id).expect("registered id")).collect();
    let mut venv = VecEnv::new(envs).expect("same spaces");
    let space = venv.action_space().clone();
    let buf = draw_actions(&space, ACTIONS * COPIES, 2);
    let flat = as_actions(&space, &buf);
    venv.reset(Some(0)).expect("reset succeeds");
    let mut k = 0;
    let mut g = c.benchmark_group("vec8");
    g.throughput(Throughput::Elements(COPIES as u64));
    g.bench_function(BenchmarkId::from_parameter(id), |b| {
        b.iter(|| {
            let step = venv.step(&flat[k * COPIES..(k + 1) * COPIES]).expect("the benchmark step succeeds");
            black_box(step.observations);
            black_box(step.rewards);
            k = (k + 1) % ACTIONS;
        })
    });
    g.finish();
}

fn envs(c: &mut Criterion) {
    for spec in registered() {
        bench_single(c, "single", spec.id, make(spec.id).expect("registered id"));
    }
    for spec in registered() {
        bench_vec(c, spec.id);
    }
    let id = "cartpole-balance";
    bench_single(c, "integrator/cartpole-balance", "adaptive_rk4_default", make(id).expect("registered id"));
    let fixed =
        make_with_config(id, r#"integrator = { method = "rk4", substeps = 1 }"#).expect("valid config");
    bench_single(c, "integrator/cartpole-balance", "rk4_substeps1", fixed);
}

fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_millis(1500))
        .sample_size(20)
}

criterion_group! {
    name = benches;
    config = config();
    targets = envs
}
criterion_main!(benches);
