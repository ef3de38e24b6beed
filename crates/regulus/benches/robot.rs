//! Throughput of the robot-navigation envs: one 10-beam scan, single-env steps on the `stage`
//! (4 obstacles), `clutter` (10 obstacles) and procedural (8 obstacles, a new layout every
//! reset) arenas, the discrete id, and a [`VecEnv`] of 8 copies on `clutter`.
//!
//! Actions are drawn once, before timing, from a seeded `Pcg64Mcg` (uniform over the action
//! space) and cycled; an env is reset when its episode ends, so the figures include the resets
//! that collisions of the random policy cause. One element = one env-step (×8 for the vector
//! env). Target: ≥ 500k steps/s per core with 10 beams and 10 obstacles.
//!
//! Run: `cargo bench --bench robot` (about half a minute).

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use regulus::env::robot::{Arena, Lidar, LidarParams};
use regulus::env::{make_with_config, Action, ResetOptions, Space, VecEnv};

const ACTIONS: usize = 4096;
const COPIES: usize = 8;

fn draw_actions(space: &Space, count: usize, seed: u64) -> Vec<f64> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let dim = space.dim();
    let mut buf = vec![0.0; count * dim];
    for chunk in buf.chunks_exact_mut(dim) {
        space.sample(&mut rng, chunk);
    }
    buf
}

fn as_actions<'a>(space: &Space, buf: &'a [f64]) -> Vec<Action<'a>> {
    match space {
        Space::Discrete { .. } => buf.iter().map(|&v| Action::Discrete(v as usize)).collect(),
        Space::Box { .. } => buf.chunks_exact(space.dim()).map(Action::Continuous).collect(),
    }
}

fn bench_single(c: &mut Criterion, name: &str, id: &str, config: &str) {
    let mut env = make_with_config(id, config).expect("valid config");
    let space = env.action_space().clone();
    let buf = draw_actions(&space, ACTIONS, 1);
    let actions = as_actions(&space, &buf);
    env.reset(Some(0), &ResetOptions::default()).expect("reset succeeds");
    let mut k = 0;
    let mut g = c.benchmark_group("robot/single");
    g.throughput(Throughput::Elements(1));
    g.bench_function(name, |b| {
        b.iter(|| {
            let done = {
                let step = env.step(actions[k]).expect("step succeeds");
                black_box(step.obs);
                step.terminated || step.truncated
            };
            if done {
                env.reset(None, &ResetOptions::default()).expect("reset succeeds");
            }
            k = (k + 1) % ACTIONS;
        })
    });
    g.finish();
}

fn bench_vec(c: &mut Criterion, name: &str, config: &str) {
    let envs = (0..COPIES).map(|_| make_with_config("robot-nav", config).expect("valid config")).collect();
    let mut venv = VecEnv::new(envs).expect("same spaces");
    let space = venv.action_space().clone();
    let buf = draw_actions(&space, ACTIONS * COPIES, 2);
    let flat = as_actions(&space, &buf);
    venv.reset(Some(0)).expect("reset succeeds");
    let mut k = 0;
    let mut g = c.benchmark_group("robot/vec8");
    g.throughput(Throughput::Elements(COPIES as u64));
    g.bench_function(name, |b| {
        b.iter(|| {
            let step = venv.step(&flat[k * COPIES..(k + 1) * COPIES]).expect("step succeeds");
            black_box(step.observations);
            k = (k + 1) % ACTIONS;
        })
    });
    g.finish();
}

fn robot(c: &mut Criterion) {
    let arena = Arena::named("clutter").expect("named map");
    let lidar = Lidar::new(LidarParams::default()).expect("default lidar");
    let mut out = [0.0; 10];
    let mut heading = 0.0f64;
    let mut g = c.benchmark_group("robot/scan");
    g.throughput(Throughput::Elements(1));
    g.bench_function("clutter_10_beams", |b| {
        b.iter(|| {
            heading += 0.1;
            lidar.scan(&arena, [0.3, -0.9, heading], &mut out);
            black_box(&out);
        })
    });
    g.finish();
    bench_single(c, "stage", "robot-nav", "");
    bench_single(c, "clutter", "robot-nav", "map = \"clutter\"");
    bench_single(c, "clutter_discrete", "robot-nav-discrete", "map = \"clutter\"");
    bench_single(c, "random_layouts", "robot-nav", "map = \"random\"");
    bench_vec(c, "clutter", "map = \"clutter\"");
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
    targets = robot
}
criterion_main!(benches);
