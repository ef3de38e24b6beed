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

mod common;

use common::{bench_single, bench_vec, quick, COPIES};
use criterion::{criterion_group, criterion_main, Criterion};
use regulus::env::{make, make_with_config, registered};

fn envs(c: &mut Criterion) {
    for spec in registered() {
        bench_single(c, "single", spec.id, make(spec.id).expect("registered id"));
    }
    for spec in registered() {
        let envs = (0..COPIES).map(|_| make(spec.id).expect("registered id")).collect();
        bench_vec(c, "vec8", spec.id, envs);
    }
    let id = "cartpole-balance";
    bench_single(c, "integrator/cartpole-balance", "adaptive_rk4_default", make(id).expect("registered id"));
    let fixed =
        make_with_config(id, r#"integrator = { method = "rk4", substeps = 1 }"#).expect("valid config");
    bench_single(c, "integrator/cartpole-balance", "rk4_substeps1", fixed);
}

criterion_group! {
    name = benches;
    config = quick();
    targets = envs
}
criterion_main!(benches);
