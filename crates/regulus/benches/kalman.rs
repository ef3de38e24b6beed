//! `dlqe` times for n = 4 (the cart-pole measured at x and θ) and n = 8 (a random system with
//! three outputs), the matrices of tests/fixtures/kalman/kalman.json, so that
//! tools/bench_kalman_control.py times python-control on the very same problems. Run both side
//! by side with tools/bench_kalman.sh.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::DMatrix;
use regulus::control::dlqe;
use serde_json::Value;

/// The fixture cases timed, under the names both sides report.
const CASES: [(&str, &str); 2] =
    [("dlqe_cartpole_n4", "cartpole_balance_discrete"), ("dlqe_random_n8", "discrete_n8_p3_k2_stable")];

fn mat(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).expect("matrix as list of rows");
    let ncols = rows.first().map_or(0, Vec::len);
    DMatrix::from_fn(rows.len(), ncols, |i, j| rows[i][j])
}

fn bench(c: &mut Criterion) {
    let path = format!("{}/../../tests/fixtures/kalman/kalman.json", env!("CARGO_MANIFEST_DIR"));
    let f: Value = serde_json::from_str(&std::fs::read_to_string(&path).expect("fixture")).expect("JSON");
    let all: Vec<&Value> =
        f["random"].as_array().unwrap().iter().chain(f["plants"].as_array().unwrap()).collect();
    let mut g = c.benchmark_group("kalman");
    for (bench_name, case) in CASES {
        let x = all.iter().find(|x| x["name"] == case).expect("case in the fixture");
        let [a, gm, cm, qn, rn] = ["a", "g", "c", "qn", "rn"].map(|k| mat(&x[k]));
        g.bench_function(bench_name, |b| {
            b.iter(|| {
                dlqe(black_box(&a), black_box(&gm), black_box(&cm), black_box(&qn), black_box(&rn)).unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
