//! The cost of a safety filter per step, for each plant it works on: the CBF filter on a pole
//! limit and on the LQR's ellipsoid, and the LQR shield's one-step look-ahead, each from a
//! state near upright with a random proposal. BENCHMARKS.md records them with the training
//! slowdown a shield causes (`tools/bench_safety.sh`).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use regulus::control::safety::{Barrier, CbfFilter, LqrShield, SafetyFilter};
use regulus::env::make;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("safety");
    for id in ["pendulum-balance", "cartpole-balance", "furuta-balance"] {
        let env = make(id).expect("a registered env");
        let plant = env.plant().expect("a plant env");
        let limit = plant.action_limits()[0];
        let (shield, level) = LqrShield::for_env(env.as_ref(), None).expect("a shield");
        let quadratic = Barrier::quadratic(plant, shield.lyapunov_matrix().clone(), level.level).unwrap();
        let theta = Barrier::limit(plant, "theta", 0.4).unwrap();
        let mut filters: Vec<(&str, Box<dyn SafetyFilter>)> = vec![
            ("cbf_theta_limit", Box::new(CbfFilter::new(plant, vec![theta], 3.0).unwrap())),
            ("cbf_lqr_ellipsoid", Box::new(CbfFilter::new(plant, vec![quadratic], 3.0).unwrap())),
            ("lqr_shield", Box::new(shield)),
        ];
        let mut x = plant.upright().state;
        x[if plant.state_dim() == 2 { 0 } else { 2 }] += 0.05;
        for (name, filter) in filters.iter_mut() {
            let mut applied = [0.0];
            let mut k = 0u32;
            g.bench_function(format!("{id}/{name}"), |b| {
                b.iter(|| {
                    // A proposal that changes every call, inside the actuator's range.
                    k = k.wrapping_add(1);
                    let proposed = [limit * ((k as f64 * 0.618).fract() * 2.0 - 1.0)];
                    black_box(filter.filter(black_box(&x), &proposed, &mut applied))
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
