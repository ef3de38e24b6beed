//! The network engine against independent references: every backward pass and loss gradient
//! against central finite differences of an f64 re-implementation of the forward computation
//! (which in turn is checked against the engine's f32 forward), Adam against PyTorch's formula
//! stepped by hand, the file format against truncation and corruption, and a small regression
//! as a learning sanity check.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use regulus::nn::{self, Activation, Adam, AdamConfig, Cache, Mlp, MlpSpec, NnError, TanhGaussian};

fn rng(seed: u64) -> Pcg64Mcg {
    Pcg64Mcg::seed_from_u64(seed)
}

fn randn(rng: &mut Pcg64Mcg, n: usize, scale: f32) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(-scale..scale)).collect()
}

fn spec(input: usize, hidden: &[usize], output: usize, act: Activation, out_act: Activation) -> MlpSpec {
    MlpSpec {
        input,
        hidden: hidden.to_vec(),
        output,
        activation: act,
        output_activation: out_act,
        layer_norm: false,
    }
}

/// Central difference step in f64: truncation error ~h², rounding ~1e-16/h, both far below
/// what an f32 backward can resolve.
const H: f64 = 1e-6;

/// The numerical gradient of `f` at `x`.
fn numeric_grad(x: &[f64], f: impl Fn(&[f64]) -> f64) -> Vec<f64> {
    let mut x = x.to_vec();
    (0..x.len())
        .map(|i| {
            let x0 = x[i];
            x[i] = x0 + H;
            let up = f(&x);
            x[i] = x0 - H;
            let down = f(&x);
            x[i] = x0;
            (up - down) / (2.0 * H)
        })
        .collect()
}

/// An f32 analytic gradient against an f64 numerical one: the largest error must be below
/// `tol` times the largest gradient component, and every component of at least 1% of that
/// scale must be within `10·tol` relative. A wrong formula (a missing activation derivative,
/// a transposed matrix, a wrong sign) misses both by orders of magnitude.
fn assert_grad_close(what: &str, analytic: &[f32], numeric: &[f64], tol: f64) {
    assert_eq!(analytic.len(), numeric.len(), "{what}: lengths differ");
    let scale = numeric.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(scale > 1e-6, "{what}: numerical gradient is all ~0, the check would prove nothing");
    for (i, (&a, &n)) in analytic.iter().zip(numeric).enumerate() {
        let err = (a as f64 - n).abs();
        assert!(err <= tol * scale, "{what}[{i}]: analytic {a} vs numeric {n} (scale {scale})");
        if n.abs() > 0.01 * scale {
            assert!(
                err <= 10.0 * tol * n.abs(),
                "{what}[{i}]: analytic {a} vs numeric {n}, relative error {}",
                err / n.abs()
            );
        }
    }
}

fn act64(a: Activation, z: f64) -> f64 {
    match a {
        Activation::Relu => z.max(0.0),
        Activation::Tanh => z.tanh(),
        Activation::Identity => z,
    }
}

/// The MLP's forward pass written from its documented layout, in f64: per layer
/// z = x Wᵀ + b, then for a normalized layer ẑ = (z − mean z)/√(var z + 1e-5) (biased
/// variance, over the layer's units) and g ⊙ ẑ + β, then the activation.
fn ref_forward(net: &Mlp, params: &[f64], input: &[f64], batch: usize) -> Vec<f64> {
    let mut x = input.to_vec();
    for l in net.layers() {
        let mut y = vec![0.0; batch * l.output];
        for b in 0..batch {
            let mut z: Vec<f64> = (0..l.output)
                .map(|o| {
                    let w = &params[l.weight_offset + o * l.input..l.weight_offset + (o + 1) * l.input];
                    params[l.bias_offset + o]
                        + w.iter().zip(&x[b * l.input..]).map(|(w, x)| w * x).sum::<f64>()
                })
                .collect();
            if let Some(at) = l.norm_offset {
                let n = l.output as f64;
                let mean = z.iter().sum::<f64>() / n;
                let var = z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
                for (o, v) in z.iter_mut().enumerate() {
                    *v = params[at + o] * (*v - mean) / (var + 1e-5).sqrt() + params[at + l.output + o];
                }
            }
            for (o, v) in z.into_iter().enumerate() {
                y[b * l.output + o] = act64(l.activation, v);
            }
        }
        x = y;
    }
    x
}

/// Moves layer-normalization gains to U(0.5, 1.5) and biases to U(−0.5, 0.5), so that tests
/// see them away from their initial 1 and 0 (a no-op without normalization).
fn perturbed_norms(net: &mut Mlp, g: &mut Pcg64Mcg) {
    let layers = net.layers().to_vec();
    for l in layers {
        if let Some(at) = l.norm_offset {
            for k in 0..2 * l.output {
                let u: f32 = g.random_range(-0.5..0.5);
                net.params_mut()[at + k] = if k < l.output { 1.0 + u } else { u };
            }
        }
    }
}

fn to64(v: &[f32]) -> Vec<f64> {
    v.iter().map(|&x| x as f64).collect()
}

fn dot64(a: &[f64], r: &[f32]) -> f64 {
    a.iter().zip(r).map(|(a, &r)| a * r as f64).sum()
}

/// Checks forward against the reference and backward (params and input) against finite
/// differences of `L = Σ r ⊙ output` for random `r`.
fn check_mlp(spec: MlpSpec, batch: usize, seed: u64) {
    let mut g = rng(seed);
    let mut net = Mlp::new(spec.clone(), &mut g);
    perturbed_norms(&mut net, &mut g);
    let x = randn(&mut g, batch * spec.input, 1.5);
    let r = randn(&mut g, batch * spec.output, 1.0);
    let mut cache = Cache::new(&spec, batch);
    let y = net.forward(&x, batch, &mut cache).to_vec();

    let p64 = to64(net.params());
    let x64 = to64(&x);
    let y_ref = ref_forward(&net, &p64, &x64, batch);
    for (a, b) in y.iter().zip(&y_ref) {
        assert!((*a as f64 - b).abs() < 1e-5 * (1.0 + b.abs()), "forward {a} vs reference {b}");
    }

    let mut grads = vec![0.0; net.num_params()];
    let mut gx = vec![f32::NAN; x.len()];
    net.backward(&mut cache, &r, &mut grads, Some(&mut gx));

    let what = format!("{spec:?} batch {batch}");
    let num_p = numeric_grad(&p64, |p| dot64(&ref_forward(&net, p, &x64, batch), &r));
    assert_grad_close(&format!("dparams {what}"), &grads, &num_p, 1e-4);
    let num_x = numeric_grad(&x64, |xx| dot64(&ref_forward(&net, &p64, xx, batch), &r));
    assert_grad_close(&format!("dinput {what}"), &gx, &num_x, 1e-4);
}

#[test]
fn mlp_backward_matches_finite_differences_at_batch_1() {
    check_mlp(spec(3, &[16, 8], 2, Activation::Relu, Activation::Tanh), 1, 1);
    check_mlp(spec(3, &[16, 8], 2, Activation::Tanh, Activation::Identity), 1, 2);
    check_mlp(spec(5, &[], 3, Activation::Relu, Activation::Identity), 1, 3);
}

#[test]
fn mlp_backward_matches_finite_differences_at_batch_above_1() {
    // Batch 1 (the test above) runs the row loops; 3, 9 and 33 the batched kernel, with
    // register blocks of 3 rows and of 6 rows plus tails.
    for (batch, seed) in [(3, 4), (9, 5), (33, 6)] {
        check_mlp(spec(4, &[17, 9], 3, Activation::Relu, Activation::Tanh), batch, seed);
        check_mlp(spec(4, &[12], 2, Activation::Tanh, Activation::Identity), batch, seed + 10);
        check_mlp(spec(2, &[10, 10, 10], 1, Activation::Relu, Activation::Identity), batch, seed + 20);
    }
}

/// `spec` with layer normalization.
fn normed(mut s: MlpSpec) -> MlpSpec {
    s.layer_norm = true;
    s
}

fn check_normed_mlp(s: MlpSpec, batch: usize, seed: u64) {
    check_mlp(normed(s), batch, seed);
}

#[test]
fn layer_norm_backward_matches_finite_differences() {
    // Batch 1 (row loops) and 3, 9, 33 (the kernel); ReLU and tanh, one to three hidden
    // layers; the engine's random gains and biases come from `perturbed_norms` in check_mlp.
    for (batch, seed) in [(1, 40), (3, 41), (9, 42), (33, 43)] {
        check_normed_mlp(spec(4, &[17, 9], 3, Activation::Relu, Activation::Tanh), batch, seed);
        check_normed_mlp(spec(3, &[12], 2, Activation::Tanh, Activation::Identity), batch, seed + 10);
        check_normed_mlp(spec(2, &[10, 10, 10], 1, Activation::Relu, Activation::Identity), batch, seed + 20);
    }
}

#[test]
fn layer_norm_layout_init_and_predict() {
    let s = normed(spec(3, &[16, 8], 2, Activation::Relu, Activation::Tanh));
    let net = Mlp::new(s.clone(), &mut rng(5));
    // Each hidden layer adds a gain and a bias per unit; the output layer is not normalized.
    assert_eq!(net.num_params(), (3 * 16 + 16 + 2 * 16) + (16 * 8 + 8 + 2 * 8) + (8 * 2 + 2));
    let layers = net.layers();
    assert_eq!(layers[0].norm_offset, Some(3 * 16 + 16));
    assert_eq!(layers[1].weight_offset, 3 * 16 + 16 + 2 * 16);
    assert_eq!(layers[2].norm_offset, None);
    for l in &layers[..2] {
        let at = l.norm_offset.unwrap();
        assert!(net.params()[at..at + l.output].iter().all(|&g| g == 1.0), "gains start at 1");
        assert!(net.params()[at + l.output..at + 2 * l.output].iter().all(|&b| b == 0.0), "biases at 0");
    }
    // The linear layers draw exactly what the same spec without normalization draws.
    let plain = Mlp::new(spec(3, &[16, 8], 2, Activation::Relu, Activation::Tanh), &mut rng(5));
    for (a, b) in layers.iter().zip(plain.layers()) {
        assert_eq!(
            &net.params()[a.weight_offset..a.bias_offset + a.output],
            &plain.params()[b.weight_offset..b.bias_offset + b.output]
        );
    }
    // predict (no cache) agrees with forward, and a cache without normalization is refused.
    let x = randn(&mut rng(6), 20 * 3, 1.0);
    let mut cache = Cache::new(&s, 20);
    let y = net.forward(&x, 20, &mut cache).to_vec();
    let mut p = vec![0.0; 20 * 2];
    net.predict(&x, 20, &mut p);
    for (a, b) in y.iter().zip(&p) {
        assert!((a - b).abs() < 1e-5, "forward {a} vs predict {b}");
    }
    let plain_cache = Cache::new(&spec(3, &[16, 8], 2, Activation::Relu, Activation::Tanh), 20);
    let refused = std::panic::catch_unwind(move || {
        let mut c = plain_cache;
        net.forward(&x, 20, &mut c);
    });
    assert!(refused.is_err(), "a cache for the plain spec must not serve the normalized one");
}

#[test]
fn mlp_backward_matches_finite_differences_of_the_engine_itself() {
    // The f32 engine differentiated directly (coarser step and tolerance, f32 forward).
    let spec = spec(3, &[8], 2, Activation::Tanh, Activation::Tanh);
    let mut g = rng(7);
    let mut net = Mlp::new(spec.clone(), &mut g);
    let batch = 5;
    let x = randn(&mut g, batch * 3, 1.0);
    let r = randn(&mut g, batch * 2, 1.0);
    let mut cache = Cache::new(&spec, batch);
    net.forward(&x, batch, &mut cache);
    let mut grads = vec![0.0; net.num_params()];
    net.backward(&mut cache, &r, &mut grads, None);
    let h = 1e-2f32;
    let mut numeric = Vec::new();
    for i in 0..net.num_params() {
        let p0 = net.params()[i];
        let loss = |p: f32, net: &mut Mlp| {
            net.params_mut()[i] = p;
            let mut out = vec![0.0; batch * 2];
            net.predict(&x, batch, &mut out);
            out.iter().zip(&r).map(|(&o, &r)| o as f64 * r as f64).sum::<f64>()
        };
        let d = (loss(p0 + h, &mut net) - loss(p0 - h, &mut net)) / (2.0 * h as f64);
        net.params_mut()[i] = p0;
        numeric.push(d);
    }
    assert_grad_close("dparams (f32 engine)", &grads, &numeric, 1e-2);
}

#[test]
fn backward_accumulates_and_can_repeat() {
    let spec = spec(3, &[8], 2, Activation::Relu, Activation::Identity);
    let mut g = rng(8);
    let net = Mlp::new(spec.clone(), &mut g);
    let x = randn(&mut g, 6 * 3, 1.0);
    let r = randn(&mut g, 6 * 2, 1.0);
    let mut cache = Cache::new(&spec, 6);
    net.forward(&x, 6, &mut cache);
    let mut once = vec![0.0; net.num_params()];
    net.backward(&mut cache, &r, &mut once, None);
    let mut twice = vec![0.0; net.num_params()];
    net.backward(&mut cache, &r, &mut twice, None);
    net.backward(&mut cache, &r, &mut twice, None);
    for (a, b) in once.iter().zip(&twice) {
        assert!((2.0 * a - b).abs() <= 1e-6 * (1.0 + a.abs()), "{a} {b}");
    }
}

#[test]
fn backward_input_gives_backwards_input_gradient_and_no_parameter_gradient() {
    // Batch 1 (row loops) and 100 (the kernel, with a 4-wide input as a critic's [s | a]).
    for batch in [1, 100] {
        let spec = spec(4, &[64, 64], 1, Activation::Relu, Activation::Identity);
        let mut g = rng(31);
        let net = Mlp::new(spec.clone(), &mut g);
        let x = randn(&mut g, batch * 4, 1.0);
        let r = randn(&mut g, batch, 1.0);
        let mut cache = Cache::new(&spec, batch);
        net.forward(&x, batch, &mut cache);
        let mut grads = vec![0.0; net.num_params()];
        let mut full = vec![f32::NAN; x.len()];
        net.backward(&mut cache, &r, &mut grads, Some(&mut full));
        let mut only = vec![f32::NAN; x.len()];
        net.backward_input(&mut cache, &r, &mut only);
        assert_eq!(bits(&only), bits(&full), "batch {batch}");
        assert!(full.iter().any(|&v| v != 0.0));
    }
}

#[test]
fn the_preactivation_backward_starts_below_the_output_activation() {
    // A tanh actor's output z before tanh, and dL/dz fed in directly: the same gradients as
    // dL/da through tanh, where tanh′ = 1 − a²; at z = 20 tanh′ rounds to 0 in f32, while a
    // gradient on z still reaches the parameters.
    for batch in [1, 100] {
        let tanh = spec(3, &[16, 16], 2, Activation::Relu, Activation::Tanh);
        let mut g = rng(41);
        let net = Mlp::new(tanh.clone(), &mut g);
        let linear = Mlp::from_params(
            MlpSpec { output_activation: Activation::Identity, ..tanh.clone() },
            net.params().to_vec(),
        )
        .unwrap();
        let x = randn(&mut g, batch * 3, 1.0);
        let r = randn(&mut g, batch * 2, 1.0);
        let mut cache = Cache::new(&tanh, batch);
        let a = net.forward(&x, batch, &mut cache).to_vec();
        let mut z = vec![f32::NAN; batch * 2];
        net.output_preactivation(&cache, &mut z);
        let mut z_ref = vec![0.0; batch * 2];
        linear.predict(&x, batch, &mut z_ref);
        for (&zi, &zr) in z.iter().zip(&z_ref) {
            assert!((zi - zr).abs() <= 1e-5 * (1.0 + zr.abs()), "batch {batch}: z {zi} against {zr}");
        }
        let mut through = vec![0.0; net.num_params()];
        net.backward(&mut cache, &r, &mut through, None);
        let dz: Vec<f32> = r.iter().zip(&a).map(|(&r, &a)| r * (1.0 - a * a)).collect();
        let mut below = vec![0.0; net.num_params()];
        net.backward_preactivation(&mut cache, &dz, &mut below);
        assert_eq!(bits(&below), bits(&through), "batch {batch}");
    }
    let tanh = spec(3, &[4], 1, Activation::Relu, Activation::Tanh);
    let mut net = Mlp::new(tanh.clone(), &mut rng(42));
    let last = *net.layers().last().unwrap();
    net.params_mut()[last.weight_offset..last.bias_offset].fill(0.0);
    net.params_mut()[last.bias_offset] = 20.0;
    let mut cache = Cache::new(&tanh, 1);
    assert_eq!(net.forward(&[0.1, 0.2, 0.3], 1, &mut cache), &[1.0]);
    let mut z = [0.0];
    net.output_preactivation(&cache, &mut z);
    assert_eq!(z, [20.0]);
    let mut grads = vec![0.0; net.num_params()];
    net.backward(&mut cache, &[1.0], &mut grads, None);
    assert!(grads.iter().all(|&v| v == 0.0), "tanh′(20) should round to 0");
    net.backward_preactivation(&mut cache, &[1.0], &mut grads);
    assert_eq!(grads[last.bias_offset], 1.0);
}

#[test]
fn predict_matches_forward_and_the_cache_grows() {
    let spec = spec(6, &[32, 32], 3, Activation::Relu, Activation::Tanh);
    let mut g = rng(9);
    let net = Mlp::new(spec.clone(), &mut g);
    let mut cache = Cache::new(&spec, 1);
    for batch in [1, 2, 3, 4, 17, 64] {
        let x = randn(&mut g, batch * 6, 2.0);
        let y = net.forward(&x, batch, &mut cache).to_vec();
        assert_eq!(cache.batch(), batch);
        assert!(cache.capacity() >= batch);
        assert_eq!(cache.output(), &y[..]);
        let mut p = vec![0.0; batch * 3];
        net.predict(&x, batch, &mut p);
        for (a, b) in y.iter().zip(&p) {
            assert!((a - b).abs() < 1e-5, "batch {batch}: forward {a} vs predict {b}");
        }
        // Row by row gives the same as the batch, up to rounding.
        for b in 0..batch {
            let mut one = [0.0; 3];
            net.predict(&x[b * 6..(b + 1) * 6], 1, &mut one);
            for (a, c) in one.iter().zip(&y[b * 3..(b + 1) * 3]) {
                assert!((a - c).abs() < 1e-5);
            }
        }
    }
}

#[test]
#[should_panic(expected = "another network shape")]
fn a_cache_for_another_shape_is_refused() {
    let net = Mlp::new(spec(3, &[8], 1, Activation::Relu, Activation::Identity), &mut rng(0));
    let mut cache = Cache::new(&spec(3, &[9], 1, Activation::Relu, Activation::Identity), 4);
    net.forward(&[0.0; 3], 1, &mut cache);
}

#[test]
fn init_is_pytorch_uniform_and_seeded() {
    let s = spec(100, &[400], 25, Activation::Relu, Activation::Identity);
    let a = Mlp::new(s.clone(), &mut rng(42));
    let b = Mlp::new(s.clone(), &mut rng(42));
    let c = Mlp::new(s.clone(), &mut rng(43));
    assert_eq!(a.num_params(), 100 * 400 + 400 + 400 * 25 + 25);
    assert_eq!(a.num_params(), s.num_params());
    assert!(a.params().iter().zip(b.params()).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert_ne!(a.params(), c.params());
    for l in a.layers() {
        let bound = 1.0 / (l.input as f32).sqrt();
        let w = &a.params()[l.weight_offset..l.bias_offset + l.output];
        assert!(w.iter().all(|v| v.abs() <= bound));
        let max = w.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        assert!(max > 0.95 * bound, "layer {l:?}: weights reach only {max} of {bound}");
        let mean = w.iter().sum::<f32>() / w.len() as f32;
        assert!(mean.abs() < 0.05 * bound);
    }
}

#[test]
fn invalid_specs_are_refused() {
    let bad = spec(3, &[0], 1, Activation::Relu, Activation::Identity);
    assert!(matches!(bad.validate(), Err(NnError::InvalidSpec(_))));
    assert!(matches!(Mlp::from_params(bad, vec![]), Err(NnError::InvalidSpec(_))));
    let s = spec(3, &[4], 1, Activation::Relu, Activation::Identity);
    assert!(matches!(
        Mlp::from_params(s, vec![0.0; 3]),
        Err(NnError::SizeMismatch { expected: 21, found: 3, .. })
    ));
}

#[test]
fn specs_and_adam_configs_read_from_config_text() {
    let s: MlpSpec = serde_json::from_str(
        r#"{"input": 3, "hidden": [64, 64], "output": 1, "activation": "relu", "output_activation": "identity"}"#,
    )
    .unwrap();
    assert_eq!(s, spec(3, &[64, 64], 1, Activation::Relu, Activation::Identity));
    let c: AdamConfig = serde_json::from_str(r#"{"lr": 0.0003}"#).unwrap();
    assert_eq!(c, AdamConfig { lr: 3e-4, ..AdamConfig::default() });
    assert_eq!(AdamConfig::default(), AdamConfig { lr: 1e-3, beta1: 0.9, beta2: 0.999, eps: 1e-8 });
    assert!(serde_json::from_str::<AdamConfig>(r#"{"learning_rate": 0.1}"#).is_err());
}

// ---------------------------------------------------------------- heads

fn ref_dueling(raw: &[f64], n: usize) -> Vec<f64> {
    raw.chunks(1 + n)
        .flat_map(|r| {
            let mean = r[1..].iter().sum::<f64>() / n as f64;
            r[1..].iter().map(move |a| r[0] + a - mean).collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn dueling_head_forward_and_backward() {
    let (batch, n) = (4, 5);
    let mut g = rng(11);
    let raw = randn(&mut g, batch * (1 + n), 2.0);
    let mut q = vec![0.0; batch * n];
    nn::dueling_forward(&raw, batch, n, &mut q);
    for (a, b) in q.iter().zip(ref_dueling(&to64(&raw), n)) {
        assert!((*a as f64 - b).abs() < 1e-5);
    }
    // Σ_j q_j − n·v = 0 in every row: the advantages are centred.
    for (qr, r) in q.chunks(n).zip(raw.chunks(1 + n)) {
        assert!((qr.iter().sum::<f32>() - n as f32 * r[0]).abs() < 1e-4);
    }
    let r = randn(&mut g, batch * n, 1.0);
    let mut grad_raw = vec![f32::NAN; raw.len()];
    nn::dueling_backward(&r, batch, n, &mut grad_raw);
    let numeric = numeric_grad(&to64(&raw), |x| dot64(&ref_dueling(x, n), &r));
    assert_grad_close("dueling", &grad_raw, &numeric, 1e-5);
}

/// SAC's log π written directly: log N(u; μ, σ) − Σ log(1 − tanh² u), in f64.
fn ref_tanh_gaussian(raw: &[f64], noise: &[f32], d: usize) -> (Vec<f64>, Vec<f64>) {
    let (mut actions, mut logps) = (Vec::new(), Vec::new());
    for (r, e) in raw.chunks(2 * d).zip(noise.chunks(d)) {
        let mut logp = 0.0;
        for i in 0..d {
            let log_std = r[d + i].clamp(-20.0, 2.0);
            let std = log_std.exp();
            let u = r[i] + std * e[i] as f64;
            let normal =
                -0.5 * ((u - r[i]) / std).powi(2) - log_std - 0.5 * (2.0 * std::f64::consts::PI).ln();
            logp += normal - (1.0 - u.tanh().powi(2)).ln();
            actions.push(u.tanh());
        }
        logps.push(logp);
    }
    (actions, logps)
}

#[test]
fn tanh_gaussian_log_prob_matches_the_direct_formula() {
    let (batch, d) = (6, 3);
    let mut g = rng(12);
    let mut raw = randn(&mut g, batch * 2 * d, 1.5);
    // One row far into the tanh's flat part, where 1 − tanh² u is 1e-10 (0 in f32).
    raw[0] = 12.0;
    raw[d] = -3.0;
    let noise = randn(&mut g, batch * d, 2.0);
    let mut head = TanhGaussian::new(d, 2);
    let (a, logp) = head.sample_with_noise(&raw, batch, &noise);
    let (a_ref, logp_ref) = ref_tanh_gaussian(&to64(&raw), &noise, d);
    for (x, y) in a.iter().zip(&a_ref) {
        assert!((*x as f64 - y).abs() < 1e-6);
    }
    for (x, y) in logp.iter().zip(&logp_ref) {
        assert!(x.is_finite());
        assert!((*x as f64 - y).abs() < 1e-4 * (1.0 + y.abs()), "log π {x} vs {y}");
    }
    let mut m = vec![0.0; batch * d];
    TanhGaussian::mean_action(&raw, batch, d, &mut m);
    for b in 0..batch {
        for i in 0..d {
            assert_eq!(m[b * d + i], raw[b * 2 * d + i].tanh());
        }
    }
}

#[test]
fn tanh_gaussian_backward_matches_finite_differences() {
    let (batch, d) = (5, 2);
    let mut g = rng(13);
    let mut raw = randn(&mut g, batch * 2 * d, 1.2);
    // log σ beyond the clamp on both sides: the clamp must stop the gradient there.
    raw[d] = 3.0;
    raw[2 * d + d + 1] = -25.0;
    let noise = randn(&mut g, batch * d, 1.5);
    let ra = randn(&mut g, batch * d, 1.0);
    let rl = randn(&mut g, batch, 1.0);
    let mut head = TanhGaussian::new(d, batch);
    head.sample_with_noise(&raw, batch, &noise);
    let mut grad_raw = vec![f32::NAN; raw.len()];
    head.backward(&ra, &rl, &mut grad_raw);
    let numeric = numeric_grad(&to64(&raw), |x| {
        let (a, lp) = ref_tanh_gaussian(x, &noise, d);
        dot64(&a, &ra) + dot64(&lp, &rl)
    });
    assert_grad_close("tanh gaussian", &grad_raw, &numeric, 1e-4);
    assert_eq!(grad_raw[d], 0.0);
    assert_eq!(grad_raw[2 * d + d + 1], 0.0);
}

#[test]
fn tanh_gaussian_sampling_is_seeded() {
    let (batch, d) = (64, 2);
    let raw: Vec<f32> = (0..batch * 2 * d).map(|i| if i % 4 < 2 { 0.3 } else { -0.5 }).collect();
    let mut h1 = TanhGaussian::new(d, batch);
    let mut h2 = TanhGaussian::new(d, 1);
    let (a1, l1) = h1.sample(&raw, batch, &mut rng(5));
    let (a2, l2) = h2.sample(&raw, batch, &mut rng(5));
    assert_eq!(a1, a2);
    assert_eq!(l1, l2);
    assert!(a1.iter().all(|a| a.abs() < 1.0));
    // The noise was drawn row by row from a standard normal.
    let mut g = rng(5);
    let noise: Vec<f32> = (0..batch * d).map(|_| g.sample(rand_distr::StandardNormal)).collect();
    let mut h3 = TanhGaussian::new(d, batch);
    let (a3, _) = h3.sample_with_noise(&raw, batch, &noise);
    assert_eq!(a1, a3);
}

fn ref_diag_log_prob(mean: &[f64], log_std: &[f64], actions: &[f32]) -> Vec<f64> {
    let d = log_std.len();
    mean.chunks(d)
        .zip(actions.chunks(d))
        .map(|(m, a)| {
            (0..d)
                .map(|i| {
                    let s = log_std[i].exp();
                    -(a[i] as f64 - m[i]).powi(2) / (2.0 * s * s)
                        - s.ln()
                        - 0.5 * (2.0 * std::f64::consts::PI).ln()
                })
                .sum()
        })
        .collect()
}

#[test]
fn diag_gaussian_log_prob_entropy_and_backward() {
    let (batch, d) = (7, 3);
    let mut g = rng(14);
    let mean = randn(&mut g, batch * d, 1.0);
    let log_std = vec![-0.5, 0.0, 0.4];
    let actions = randn(&mut g, batch * d, 2.0);
    let mut logp = vec![0.0; batch];
    nn::diag_gaussian_log_prob(&mean, &log_std, &actions, &mut logp);
    for (x, y) in logp.iter().zip(ref_diag_log_prob(&to64(&mean), &to64(&log_std), &actions)) {
        assert!((*x as f64 - y).abs() < 1e-5 * (1.0 + y.abs()));
    }

    let r = randn(&mut g, batch, 1.0);
    let mut gm = vec![f32::NAN; mean.len()];
    let mut gs = vec![0.25; d]; // accumulates
    nn::diag_gaussian_log_prob_backward(&mean, &log_std, &actions, &r, &mut gm, &mut gs);
    let ls64 = to64(&log_std);
    let num_m = numeric_grad(&to64(&mean), |m| dot64(&ref_diag_log_prob(m, &ls64, &actions), &r));
    assert_grad_close("diag gaussian dmean", &gm, &num_m, 1e-4);
    let num_s: Vec<f64> = numeric_grad(&ls64, |s| dot64(&ref_diag_log_prob(&to64(&mean), s, &actions), &r))
        .into_iter()
        .map(|v| v + 0.25)
        .collect();
    assert_grad_close("diag gaussian dlog_std", &gs, &num_s, 1e-4);

    // Entropy of N(μ, σ²) per dimension: ½ log(2πe σ²).
    let h = nn::diag_gaussian_entropy(&log_std);
    let h_ref: f64 = ls64
        .iter()
        .map(|s| 0.5 * (2.0 * std::f64::consts::PI * std::f64::consts::E * (2.0 * s).exp()).ln())
        .sum();
    assert!((h as f64 - h_ref).abs() < 1e-5);

    // Samples have the right mean and spread.
    let n = 20_000;
    let means = [0.5f32, -1.0, 0.0].repeat(n);
    let mut out = vec![0.0; means.len()];
    nn::diag_gaussian_sample(&means, &log_std, &mut rng(15), &mut out);
    for i in 0..d {
        let col: Vec<f64> = out.iter().skip(i).step_by(d).map(|&v| v as f64).collect();
        let mu = col.iter().sum::<f64>() / n as f64;
        let sd = (col.iter().map(|v| (v - mu).powi(2)).sum::<f64>() / n as f64).sqrt();
        assert!((mu - means[i] as f64).abs() < 0.03, "mean {mu}");
        assert!((sd / (log_std[i] as f64).exp() - 1.0).abs() < 0.03, "std {sd}");
    }
}

// ---------------------------------------------------------------- losses

fn ref_loss(pred: &[f64], target: &[f32], w: Option<&[f32]>, huber: bool) -> f64 {
    let n = pred.len() as f64;
    pred.iter()
        .zip(target)
        .enumerate()
        .map(|(i, (&p, &t))| {
            let d = p - t as f64;
            let l = if !huber {
                d * d
            } else if d.abs() < 1.0 {
                0.5 * d * d
            } else {
                d.abs() - 0.5
            };
            w.map_or(1.0, |w| w[i] as f64) * l
        })
        .sum::<f64>()
        / n
}

#[test]
fn losses_match_pytorch_values() {
    let pred = [0.5f32, 3.0, -2.0];
    let target = [0.0f32; 3];
    let w = [1.0f32, 2.0, 0.5];
    let mut g = [0.0; 3];
    // torch.nn.functional.mse_loss / smooth_l1_loss of these, by hand.
    assert!((nn::mse(&pred, &target, None, &mut g) - 13.25 / 3.0).abs() < 1e-6);
    assert_eq!(g, [2.0 * 0.5 / 3.0, 2.0 * 3.0 / 3.0, 2.0 * -2.0 / 3.0]);
    assert!((nn::huber(&pred, &target, None, &mut g) - 4.125 / 3.0).abs() < 1e-6);
    assert_eq!(g, [0.5 / 3.0, 1.0 / 3.0, -1.0 / 3.0]);
    assert!((nn::huber(&pred, &target, Some(&w), &mut g) - 5.875 / 3.0).abs() < 1e-6);
    assert_eq!(g, [0.5 / 3.0, 2.0 / 3.0, -0.5 / 3.0]);
    assert_eq!(nn::mse(&[], &[], None, &mut []), 0.0);
}

#[test]
fn loss_gradients_match_finite_differences() {
    let n = 40;
    let mut g = rng(16);
    // Differences on both sides of Huber's δ = 1, none within 1e-3 of the kink.
    let pred: Vec<f32> = randn(&mut g, n, 3.0)
        .into_iter()
        .map(|p| if (p.abs() - 1.0).abs() < 1e-3 { p + 0.01 } else { p })
        .collect();
    let target = vec![0.0f32; n];
    let w: Vec<f32> = (0..n).map(|_| g.random_range(0.1..2.0)).collect();
    for huber in [false, true] {
        for weights in [None, Some(&w[..])] {
            let mut grad = vec![f32::NAN; n];
            let loss = if huber {
                nn::huber(&pred, &target, weights, &mut grad)
            } else {
                nn::mse(&pred, &target, weights, &mut grad)
            };
            let want = ref_loss(&to64(&pred), &target, weights, huber);
            assert!((loss as f64 - want).abs() < 1e-5 * want, "loss {loss} vs {want}");
            let numeric = numeric_grad(&to64(&pred), |p| ref_loss(p, &target, weights, huber));
            assert_grad_close(
                &format!("huber={huber} weighted={}", weights.is_some()),
                &grad,
                &numeric,
                1e-5,
            );
        }
    }
}

// ---------------------------------------------------------------- optimizer and updates

#[test]
fn adam_matches_pytorch_two_steps() {
    let lr = 0.01f32;
    let config = AdamConfig { lr, ..AdamConfig::default() };
    let mut params = vec![1.0f32, -2.0, 0.5, 3.0];
    let grads = [[0.1f32, -0.2, 0.3, 0.0], [-0.4, 0.5, 0.0, 0.0]];
    let mut adam = Adam::new(4, config);

    // Step 1: m̂ = g and v̂ = g², so every parameter with g ≠ 0 moves by lr against the sign.
    adam.step(&mut params, &grads[0]);
    assert_eq!(adam.step_count(), 1);
    for (p, want) in params.iter().zip([0.99f32, -1.99, 0.49, 3.0]) {
        assert!((p - want).abs() < 1e-6, "{p} vs {want}");
    }
    adam.step(&mut params, &grads[1]);
    // Step 2 of the first parameter by hand: m = 0.009 − 0.04 = −0.031,
    // v = 0.999·1e-5 + 0.001·0.16 = 1.6999e-4, m̂ = m/0.19, v̂ = v/0.001999,
    // θ = 0.99 − 0.01·m̂/(√v̂ + 1e-8) = 0.995595…
    assert!((params[0] - 0.995_595).abs() < 2e-6, "{}", params[0]);

    // All of them against torch.optim.Adam's formula in f64.
    let mut p = [1.0f64, -2.0, 0.5, 3.0];
    let (mut m, mut v) = ([0.0f64; 4], [0.0f64; 4]);
    for (t, g) in grads.iter().enumerate() {
        let t = t as f64 + 1.0;
        for i in 0..4 {
            let gi = g[i] as f64;
            m[i] = 0.9 * m[i] + 0.1 * gi;
            v[i] = 0.999 * v[i] + 0.001 * gi * gi;
            let denom = (v[i].sqrt() / (1.0 - 0.999f64.powf(t)).sqrt()) + 1e-8;
            p[i] -= (lr as f64 / (1.0 - 0.9f64.powf(t))) * m[i] / denom;
        }
    }
    for (a, b) in params.iter().zip(p) {
        assert!((*a as f64 - b).abs() < 1e-6, "{a} vs {b}");
    }
    assert_eq!(params[3], 3.0);
    adam.set_lr(0.5);
    assert_eq!(adam.config().lr, 0.5);
}

#[test]
fn clip_grad_norm_has_pytorch_semantics() {
    let mut g = vec![3.0f32, 4.0];
    assert_eq!(nn::clip_grad_norm(&mut g, 10.0), 5.0);
    assert_eq!(g, [3.0, 4.0]);
    assert_eq!(nn::clip_grad_norm(&mut g, 1.0), 5.0);
    let coef = 1.0 / (5.0 + 1e-6);
    assert!((g[0] - 3.0 * coef).abs() < 1e-7 && (g[1] - 4.0 * coef).abs() < 1e-7);
    let (mut a, mut b) = (vec![3.0f32], vec![4.0f32]);
    assert_eq!(nn::clip_grad_norm_many(&mut [&mut a, &mut b], 0.5), 5.0);
    assert!((a[0] - 0.3).abs() < 1e-6 && (b[0] - 0.4).abs() < 1e-6);
    // Long vectors sum accurately.
    let mut long = vec![0.01f32; 10_000];
    assert!((nn::clip_grad_norm(&mut long, 100.0) - 1.0).abs() < 1e-6);
    let mut bad = vec![f32::NAN, 1.0];
    assert!(nn::clip_grad_norm(&mut bad, 1.0).is_nan());
}

#[test]
fn polyak_update_blends() {
    let source = [1.0f32, 2.0, -4.0];
    let mut target = [0.0f32, 4.0, 4.0];
    nn::polyak_update(&mut target, &source, 0.25);
    assert_eq!(target, [0.25, 3.5, 2.0]);
    nn::polyak_update(&mut target, &source, 1.0);
    assert_eq!(target, source);
    nn::polyak_update(&mut target, &[9.0, 9.0, 9.0], 0.0);
    assert_eq!(target, source);
}

// ---------------------------------------------------------------- files

fn trained_pair() -> (Mlp, Adam) {
    let spec = spec(3, &[7, 5], 2, Activation::Relu, Activation::Tanh);
    let mut g = rng(21);
    let mut net = Mlp::new(spec.clone(), &mut g);
    let mut adam = Adam::new(net.num_params(), AdamConfig { lr: 3e-3, ..AdamConfig::default() });
    train_steps(&mut net, &mut adam, 3, 22);
    (net, adam)
}

fn train_steps(net: &mut Mlp, adam: &mut Adam, steps: usize, seed: u64) {
    let spec = net.spec().clone();
    let mut g = rng(seed);
    let mut cache = Cache::new(&spec, 8);
    let mut grads = vec![0.0; net.num_params()];
    for _ in 0..steps {
        let x = randn(&mut g, 8 * spec.input, 1.0);
        let r = randn(&mut g, 8 * spec.output, 1.0);
        net.forward(&x, 8, &mut cache);
        grads.fill(0.0);
        net.backward(&mut cache, &r, &mut grads, None);
        adam.step(net.params_mut(), &grads);
    }
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn save_load_round_trip_is_bit_identical() {
    let (net, adam) = trained_pair();
    let mut bytes = Vec::new();
    nn::save_to(&mut bytes, &net, Some(&adam)).unwrap();
    assert_eq!(&bytes[..8], &nn::MAGIC);
    let (net2, adam2) = nn::load_from(&mut &bytes[..]).unwrap();
    let adam2 = adam2.expect("Adam state saved");
    assert_eq!(net2.spec(), net.spec());
    assert_eq!(bits(net2.params()), bits(net.params()));
    assert_eq!(adam2, adam);
    assert_eq!(bits(adam2.first_moment()), bits(adam.first_moment()));
    assert_eq!(bits(adam2.second_moment()), bits(adam.second_moment()));

    // Training resumes exactly where it stopped.
    let (mut a, mut oa) = (net.clone(), adam.clone());
    let (mut b, mut ob) = (net2, adam2);
    train_steps(&mut a, &mut oa, 4, 23);
    train_steps(&mut b, &mut ob, 4, 23);
    assert_eq!(bits(a.params()), bits(b.params()));

    // Without Adam state, and two networks back to back in one stream.
    let mut stream = Vec::new();
    nn::save_to(&mut stream, &net, None).unwrap();
    nn::save_to(&mut stream, &a, Some(&oa)).unwrap();
    let mut r = &stream[..];
    let (n1, o1) = nn::load_from(&mut r).unwrap();
    let (n2, o2) = nn::load_from(&mut r).unwrap();
    assert!(r.is_empty());
    assert!(o1.is_none());
    assert_eq!(bits(n1.params()), bits(net.params()));
    assert_eq!(bits(n2.params()), bits(a.params()));
    assert_eq!(o2.unwrap(), oa);
}

#[test]
fn layer_norm_networks_round_trip_as_version_2_and_plain_ones_stay_version_1() {
    let s = MlpSpec { layer_norm: true, ..spec(3, &[16, 8], 2, Activation::Relu, Activation::Tanh) };
    let mut g = rng(12);
    let mut net = Mlp::new(s.clone(), &mut g);
    perturbed_norms(&mut net, &mut g);
    let mut adam = Adam::new(net.num_params(), AdamConfig::default());
    train_steps(&mut net, &mut adam, 3, 13);
    let mut bytes = Vec::new();
    nn::save_to(&mut bytes, &net, Some(&adam)).unwrap();
    assert_eq!(u32::from_le_bytes(bytes[8..12].try_into().unwrap()), 2);
    assert_eq!(bytes[26], 1);
    let (back, back_adam) = nn::load_from(&mut &bytes[..]).unwrap();
    assert_eq!(back.spec(), &s);
    assert_eq!(bits(back.params()), bits(net.params()));
    assert_eq!(back_adam.unwrap(), adam);

    // A network without normalization is written exactly as format version 1 was, so files
    // from earlier builds and for earlier builds keep reading.
    let (plain, _) = trained_pair();
    let mut bytes = Vec::new();
    nn::save_to(&mut bytes, &plain, None).unwrap();
    assert_eq!(u32::from_le_bytes(bytes[8..12].try_into().unwrap()), 1);
    assert_eq!(&bytes[24..28], &[0, 1, 0, 0], "ReLU, tanh, no normalization, zero");
    assert!(!nn::load_from(&mut &bytes[..]).unwrap().0.spec().layer_norm);
}

#[test]
fn path_save_is_atomic_and_load_refuses_trailing_bytes() {
    let dir = std::env::temp_dir().join(format!("regulus-nn-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("actor.rgnn");
    let (net, adam) = trained_pair();
    nn::save(&path, &net, Some(&adam)).unwrap();
    nn::save(&path, &net, None).unwrap(); // over an existing file
    let names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, [std::ffi::OsString::from("actor.rgnn")], "the temporary file is gone");
    let (loaded, none) = nn::load(&path).unwrap();
    assert!(none.is_none());
    assert_eq!(bits(loaded.params()), bits(net.params()));

    let mut bytes = std::fs::read(&path).unwrap();
    bytes.extend_from_slice(b"junk");
    std::fs::write(&path, &bytes).unwrap();
    let err = nn::load(&path).unwrap_err();
    assert!(matches!(err.root(), NnError::Corrupt(m) if m.contains("4 bytes follow")), "{err}");
    assert!(err.to_string().contains("actor.rgnn"), "{err}");

    let err = nn::load(dir.join("missing")).unwrap_err();
    assert!(matches!(err.root(), NnError::Io(_)), "{err}");
    let err = nn::save(dir.join("no-such-dir").join("x"), &net, None).unwrap_err();
    assert!(matches!(err.root(), NnError::Io(_)), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn every_truncation_is_reported_with_sizes() {
    let (net, adam) = trained_pair();
    let mut bytes = Vec::new();
    nn::save_to(&mut bytes, &net, Some(&adam)).unwrap();
    let full = bytes.len() as u64;
    let header = 8 + 4 + 4 + 4 + 4 + 4 + 4 + 4 * 2 + 8;
    for cut in 0..bytes.len() {
        match nn::load_from(&mut &bytes[..cut]) {
            Err(NnError::Truncated { expected, found }) => {
                assert_eq!(found, cut as u64);
                assert!(expected > found);
                if cut >= header {
                    assert_eq!(expected, full, "cut at {cut}");
                }
            }
            other => panic!("cut at {cut}: {other:?}"),
        }
    }
    let err = nn::load_from(&mut &bytes[..100]).unwrap_err();
    assert_eq!(err.to_string(), format!("truncated network file: expected {full} bytes, found 100"));
    assert!(matches!(nn::load_from(&mut &b""[..]), Err(NnError::Truncated { expected: 8, found: 0 })));
}

#[test]
fn corrupted_files_give_the_right_error() {
    let (net, adam) = trained_pair();
    let mut good = Vec::new();
    nn::save_to(&mut good, &net, Some(&adam)).unwrap();
    let load = |bytes: &[u8]| nn::load_from(&mut &bytes[..]).unwrap_err();

    let err = load(b"{\"input\": 3, \"hidden\": [64]}");
    assert!(matches!(err, NnError::NotNetworkFile { .. }));
    assert!(err.to_string().starts_with("not a regulus network file"), "{err}");

    let mut b = good.clone();
    b[8..12].copy_from_slice(&3u32.to_le_bytes());
    assert!(matches!(load(&b), NnError::UnsupportedVersion { found: 3, supported: 2 }));
    assert!(load(&b).to_string().contains("reads versions 1 to 2"), "{}", load(&b));

    // The layer-normalization byte: only version 2 may set it, and only to 0 or 1.
    let mut b = good.clone();
    b[26] = 1;
    assert!(matches!(load(&b), NnError::Corrupt(m) if m.contains("version-1")));
    let mut b = good.clone();
    b[8..12].copy_from_slice(&2u32.to_le_bytes());
    b[26] = 2;
    assert!(matches!(load(&b), NnError::Corrupt(m) if m.contains("layer-normalization byte 2")));

    let mut b = good.clone();
    b[12] = 0x80;
    assert!(matches!(load(&b), NnError::Corrupt(m) if m.contains("flag")));

    let mut b = good.clone();
    b[24] = 7;
    assert!(matches!(load(&b), NnError::Corrupt(m) if m.contains("activation code 7")));

    let mut b = good.clone();
    b[32..36].copy_from_slice(&0u32.to_le_bytes()); // a hidden width of 0
    assert!(matches!(load(&b), NnError::InvalidSpec(_)));

    let mut b = good.clone();
    b[28..32].copy_from_slice(&u32::MAX.to_le_bytes()); // absurd number of hidden layers
    assert!(matches!(load(&b), NnError::Corrupt(_)));

    let mut b = good.clone();
    let n_at = 32 + 4 * 2;
    b[n_at..n_at + 8].copy_from_slice(&(net.num_params() as u64 + 1).to_le_bytes());
    assert!(matches!(
        load(&b),
        NnError::SizeMismatch { what: "parameters", expected, found } if expected == net.num_params() as u64 && found == expected + 1
    ));

    // A flipped bit anywhere in the body, or in the checksum itself.
    for at in [n_at + 8 + 5, good.len() - 40, good.len() - 1] {
        let mut b = good.clone();
        b[at] ^= 0x10;
        assert!(matches!(load(&b), NnError::Checksum { .. }), "flip at {at}");
    }

    let wrong = Adam::new(net.num_params() + 1, AdamConfig::default());
    assert!(matches!(
        nn::save_to(&mut Vec::new(), &net, Some(&wrong)),
        Err(NnError::SizeMismatch { what: "Adam state", .. })
    ));
}

// ---------------------------------------------------------------- learning

#[test]
fn a_small_net_learns_sin() {
    let spec = spec(1, &[32], 1, Activation::Tanh, Activation::Identity);
    let mut net = Mlp::new(spec.clone(), &mut rng(31));
    let mut adam = Adam::new(net.num_params(), AdamConfig { lr: 1e-2, ..AdamConfig::default() });
    let n = 128;
    let x: Vec<f32> = (0..n)
        .map(|i| -std::f32::consts::PI + 2.0 * std::f32::consts::PI * i as f32 / (n - 1) as f32)
        .collect();
    let y: Vec<f32> = x.iter().map(|v| v.sin()).collect();
    let mut cache = Cache::new(&spec, n);
    let mut grads = vec![0.0; net.num_params()];
    let mut dy = vec![0.0; n];
    let mut loss = f32::INFINITY;
    let first = {
        let out = net.forward(&x, n, &mut cache);
        nn::mse(out, &y, None, &mut dy)
    };
    for _ in 0..2000 {
        let out = net.forward(&x, n, &mut cache);
        loss = nn::mse(out, &y, None, &mut dy);
        grads.fill(0.0);
        net.backward(&mut cache, &dy, &mut grads, None);
        adam.step(net.params_mut(), &grads);
    }
    assert!(loss < 1e-3, "mse after 2000 steps: {loss} (started at {first})");
}

/// The engine's count of multiply-adds is the products' exact work: batch × Σ in·out for a
/// forward pass, the same again for the weight gradients and for every input gradient but
/// the first layer's, and that one too when asked for — on the batched and the one-row paths.
#[test]
fn the_multiply_add_count_is_the_products_work() {
    let s = spec(3, &[64, 32], 2, Activation::Relu, Activation::Tanh);
    let net = Mlp::new(s.clone(), &mut rng(0));
    let per_row: u64 = 3 * 64 + 64 * 32 + 32 * 2;
    let first: u64 = 3 * 64;
    for batch in [1usize, 100] {
        let mut cache = Cache::new(&s, batch);
        let x = randn(&mut rng(1), batch * 3, 1.0);
        let dy = randn(&mut rng(2), batch * 2, 1.0);
        let mut grads = vec![0.0; net.num_params()];
        let mut dx = vec![0.0; batch * 3];
        let b = batch as u64;

        let before = nn::flops::multiply_adds();
        net.forward(&x, batch, &mut cache);
        assert_eq!(nn::flops::multiply_adds() - before, b * per_row, "forward, batch {batch}");

        let before = nn::flops::multiply_adds();
        net.backward(&mut cache, &dy, &mut grads, None);
        assert_eq!(nn::flops::multiply_adds() - before, b * (2 * per_row - first), "backward, batch {batch}");

        let before = nn::flops::multiply_adds();
        net.backward(&mut cache, &dy, &mut grads, Some(&mut dx));
        assert_eq!(nn::flops::multiply_adds() - before, b * 2 * per_row, "backward with dx, batch {batch}");

        let before = nn::flops::multiply_adds();
        net.backward_input(&mut cache, &dy, &mut dx);
        assert_eq!(nn::flops::multiply_adds() - before, b * per_row, "input gradient, batch {batch}");
    }
}
