//! CARE and DARE solve times for the cart-pole balance problem (n = 4, m = 1), the matrices of
//! tests/fixtures/riccati/balance.json, so that tools/bench_riccati_scipy.py times SciPy on the
//! very same problem. Run both side by side with tools/bench_riccati.sh.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::DMatrix;
use regulus::control::riccati::{care, dare};
use serde_json::Value;

fn mat(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).expect("matrix as list of rows");
    let ncols = rows.first().map_or(0, Vec::len);
    DMatrix::from_fn(rows.len(), ncols, |i, j| rows[i][j])
}

fn problem(kind: &str) -> [DMatrix<f64>; 4] {
    let path = format!("{}/../../tests/fixtures/riccati/balance.json", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let f: Value = serde_json::from_str(&text).expect("JSON");
    let c = &f["cartpole_balance"][kind];
    [mat(&c["a"]), mat(&c["b"]), mat(&c["q"]), mat(&c["r"])]
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("riccati");
    let [a, b, q, r] = problem("continuous");
    g.bench_function("care_cartpole_n4", |bch| {
        bch.iter(|| care(black_box(&a), black_box(&b), black_box(&q), black_box(&r)).expect("solvable"))
    });
    let [a, b, q, r] = problem("discrete");
    g.bench_function("dare_cartpole_n4", |bch| {
        bch.iter(|| dare(black_box(&a), black_box(&b), black_box(&q), black_box(&r)).expect("solvable"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
