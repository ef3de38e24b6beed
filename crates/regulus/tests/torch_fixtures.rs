//! The optimizer and the policy head of the policy-gradient agents against PyTorch's own
//! (golden values from tools/make_nn_fixtures.py in tests/fixtures/nn/): RMSprop's updates,
//! and the categorical head's log-probabilities, entropies and gradients.

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use regulus::nn::{
    categorical_backward, categorical_entropy, categorical_log_prob, categorical_log_probs,
    categorical_sample, Rmsprop, RmspropConfig,
};
use serde_json::Value;

fn fixture(name: &str) -> Value {
    let path = format!("{}/../../tests/fixtures/nn/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

fn floats(v: &Value) -> Vec<f32> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect()
}

/// |a − b| ≤ tol · max(1, |b|) element by element.
fn assert_close(got: &[f32], want: &[f32], tol: f32, what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= tol * w.abs().max(1.0), "{what}[{i}]: {g} against PyTorch's {w}");
    }
}

#[test]
fn rmsprop_follows_torch_optim_rmsprop_step_for_step() {
    for case in fixture("rmsprop.json")["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        let config = RmspropConfig {
            lr: case["lr"].as_f64().unwrap() as f32,
            alpha: case["alpha"].as_f64().unwrap() as f32,
            eps: case["eps"].as_f64().unwrap() as f32,
        };
        let mut params = floats(&case["start"]);
        let mut opt = Rmsprop::new(params.len(), config);
        for g in case["grads"].as_array().unwrap() {
            opt.step(&mut params, &floats(g));
        }
        assert_eq!(opt.step_count(), 25);
        assert_close(opt.square_avg(), &floats(&case["square_avg"]), 1e-6, &format!("{name} square_avg"));
        assert_close(&params, &floats(&case["params"]), 1e-6, &format!("{name} params"));
        // The update moved the parameters by far more than the tolerance.
        let start = floats(&case["start"]);
        let moved = params.iter().zip(&start).map(|(p, s)| (p - s).abs()).fold(0.0, f32::max);
        assert!(moved > 1e-3, "{name}: moved {moved}");
    }
}

#[test]
fn the_categorical_head_matches_torch_distributions_categorical() {
    for case in fixture("categorical.json")["cases"].as_array().unwrap() {
        let n = case["n"].as_u64().unwrap() as usize;
        let logits = floats(&case["logits"]);
        let batch = logits.len() / n;
        let actions: Vec<usize> =
            case["actions"].as_array().unwrap().iter().map(|a| a.as_u64().unwrap() as usize).collect();
        let mut log_probs = vec![0.0; logits.len()];
        categorical_log_probs(&logits, n, &mut log_probs);
        assert_close(&log_probs, &floats(&case["log_probs"]), 1e-5, "log_softmax");
        let mut lp = vec![0.0; batch];
        categorical_log_prob(&log_probs, n, &actions, &mut lp);
        assert_close(&lp, &floats(&case["log_prob"]), 1e-5, "log_prob");
        let mut h = vec![0.0; batch];
        categorical_entropy(&log_probs, n, &mut h);
        assert_close(&h, &floats(&case["entropy"]), 1e-5, "entropy");
        let mut grad = vec![0.0; logits.len()];
        categorical_backward(
            &log_probs,
            n,
            &actions,
            &floats(&case["grad_log_prob"]),
            &floats(&case["grad_entropy"]),
            &mut grad,
        );
        assert_close(&grad, &floats(&case["grad_logits"]), 1e-5, &format!("n = {n}: dL/dz"));
    }
}

#[test]
fn categorical_samples_follow_the_softmax() {
    // π = softmax([0, 1, 2, −1]); 200 000 draws, χ² with 3 degrees of freedom below its
    // 99.9 % quantile 16.27.
    let logits = [0.0f32, 1.0, 2.0, -1.0];
    let mut log_probs = [0.0f32; 4];
    categorical_log_probs(&logits, 4, &mut log_probs);
    let mut rng = Pcg64Mcg::seed_from_u64(3);
    let draws = 200_000;
    let mut counts = [0usize; 4];
    let mut out = [0usize; 1];
    for _ in 0..draws {
        categorical_sample(&log_probs, 4, &mut rng, &mut out);
        counts[out[0]] += 1;
    }
    let chi2: f64 = counts
        .iter()
        .zip(&log_probs)
        .map(|(&c, &l)| {
            let e = draws as f64 * (l as f64).exp();
            (c as f64 - e).powi(2) / e
        })
        .sum();
    assert!(chi2 < 16.27, "χ² = {chi2}, counts {counts:?}");
}

#[test]
fn the_categorical_gradient_matches_finite_differences() {
    // L(z) = Σ_i g_i log π(a_i) + h_i H_i in f64 by central differences of the f32 head.
    let (n, batch) = (5, 3);
    let logits: Vec<f32> = (0..n * batch).map(|k| ((k * 37 % 11) as f32 - 5.0) * 0.4).collect();
    let actions = [1usize, 4, 0];
    let (g, h) = ([0.7f32, -1.3, 0.4], [0.2f32, 0.5, -0.9]);
    let loss = |z: &[f32]| -> f64 {
        let mut lp = vec![0.0; z.len()];
        categorical_log_probs(z, n, &mut lp);
        let (mut a, mut e) = (vec![0.0; batch], vec![0.0; batch]);
        categorical_log_prob(&lp, n, &actions, &mut a);
        categorical_entropy(&lp, n, &mut e);
        (0..batch).map(|i| (g[i] * a[i] + h[i] * e[i]) as f64).sum()
    };
    let mut lp = vec![0.0; logits.len()];
    categorical_log_probs(&logits, n, &mut lp);
    let mut grad = vec![0.0; logits.len()];
    categorical_backward(&lp, n, &actions, &g, &h, &mut grad);
    let eps = 1e-2f32;
    for k in 0..logits.len() {
        let (mut up, mut down) = (logits.clone(), logits.clone());
        up[k] += eps;
        down[k] -= eps;
        let numeric = (loss(&up) - loss(&down)) / (2.0 * eps as f64);
        assert!((grad[k] as f64 - numeric).abs() < 2e-3, "dL/dz[{k}]: {} against {numeric}", grad[k]);
    }
}
