//! Value-iteration sweeps per second on the 100×100 gridworld of
//! `tests/fixtures/mdp/grid100.txt` (noise 0.2, γ = 0.9, two pairs of exits, three walls).
//!
//! Prints one plain line first, `rust_vi_sweeps_per_s <N> checksum_100 <Σ V after 100 sweeps>`,
//! which `tools/bench_value_iteration.sh` reads and sets beside the NumPy version
//! (`tools/bench_value_iteration_numpy.py`, same map, same checksum); then runs the criterion
//! benchmark, whose throughput line is also sweeps/s (one element = one sweep).

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput};
use regulus::mdp::gridworld::{Gridworld, GridworldConfig};
use regulus::mdp::value_iteration::bellman_sweep;

fn grid() -> Gridworld {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/fixtures/mdp/grid100.txt");
    let map = std::fs::read_to_string(path).expect("tests/fixtures/mdp/grid100.txt");
    Gridworld::new(&GridworldConfig { map, ..Default::default() }).expect("the benchmark map is valid")
}

fn main() {
    let grid = grid();
    let mdp = grid.mdp();
    let n = mdp.n_states();
    let mut v = vec![0.0; n];
    let mut w = vec![0.0; n];

    // Checksum: Σ V after exactly 100 sweeps from V = 0, to compare with NumPy's.
    for _ in 0..100 {
        bellman_sweep(mdp, &v, &mut w);
        std::mem::swap(&mut v, &mut w);
    }
    let checksum: f64 = v.iter().sum();

    // Plain timing: best of 5 bursts of ~0.4 s, each of whole sweeps.
    let mut best = 0.0f64;
    for _ in 0..5 {
        let start = Instant::now();
        let mut sweeps = 0u64;
        while start.elapsed() < Duration::from_millis(400) {
            for _ in 0..10 {
                black_box(bellman_sweep(mdp, black_box(&v), &mut w));
            }
            sweeps += 10;
        }
        best = best.max(sweeps as f64 / start.elapsed().as_secs_f64());
    }
    println!(
        "rust_vi_sweeps_per_s {best:.1} checksum_100 {checksum:.10} states {n} state_actions {}",
        mdp.n_state_actions()
    );

    let mut c = Criterion::default().configure_from_args();
    let mut group = c.benchmark_group("value_iteration");
    group.throughput(Throughput::Elements(1));
    group.bench_function("sweep_gridworld_100x100", |b| b.iter(|| bellman_sweep(mdp, black_box(&v), &mut w)));
    group.finish();
    c.final_summary();
}
