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

mod common;

use std::hint::black_box;

use common::{bench_single, bench_vec, quick, COPIES};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use regulus::env::make_with_config;
use regulus::env::robot::{Arena, Lidar, LidarParams};

/// A single-env benchmark of `id` with the TOML `config`.
fn single(c: &mut Criterion, name: &str, id: &str, config: &str) {
    bench_single(c, "robot/single", name, make_with_config(id, config).expect("valid config"));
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
    single(c, "stage", "robot-nav", "");
    single(c, "clutter", "robot-nav", "map = \"clutter\"");
    single(c, "clutter_discrete", "robot-nav-discrete", "map = \"clutter\"");
    single(c, "random_layouts", "robot-nav", "map = \"random\"");
    let envs = (0..COPIES).map(|_| make_with_config("robot-nav", "map = \"clutter\"").expect("valid config"));
    bench_vec(c, "robot/vec8", "clutter", envs.collect());
}

criterion_group! {
    name = benches;
    config = quick();
    targets = robot
}
criterion_main!(benches);
