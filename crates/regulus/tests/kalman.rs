//! Kalman gains against python-control (`tests/fixtures/kalman/kalman.json`, from
//! `tools/make_kalman_fixtures.py`), the errors on bad input, the time-varying filter's
//! convergence to the steady-state gain, and its error covariance against a χ² test.

#[path = "common/fixture_matrix.rs"]
mod fixture_matrix;
use fixture_matrix::matrix;
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;
use regulus::control::{dlqe, lqe, KalmanError, KalmanFilter};
use serde_json::Value;

fn fixture() -> Value {
    let path = format!("{}/../../tests/fixtures/kalman/kalman.json", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))).unwrap()
}

fn assert_close(what: &str, got: &DMatrix<f64>, want: &DMatrix<f64>) {
    assert_eq!(got.shape(), want.shape(), "{what}: shape");
    let err = (got - want).norm();
    assert!(
        err <= 1e-8 * want.norm().max(1e-300),
        "{what}: ‖Δ‖ = {err:.3e} against ‖ref‖ = {:.3e}",
        want.norm()
    );
}

#[test]
fn gains_and_covariances_match_python_control() {
    let f = fixture();
    let cases: Vec<&Value> =
        f["random"].as_array().unwrap().iter().chain(f["plants"].as_array().unwrap()).collect();
    assert!(cases.len() > 80);
    for case in cases {
        let name = case["name"].as_str().unwrap();
        let [a, g, c, qn, rn] = ["a", "g", "c", "qn", "rn"].map(|k| matrix(&case[k]));
        let want_poles: Vec<(f64, f64)> = case["poles"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
            .collect();
        let poles = if case["kind"] == "discrete" {
            let k = dlqe(&a, &g, &c, &qn, &rn).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_close(&format!("{name} L"), &k.l, &matrix(&case["l"]));
            assert_close(&format!("{name} P"), &k.p, &matrix(&case["p"]));
            assert_close(&format!("{name} M"), &k.m, &matrix(&case["m"]));
            assert_close(&format!("{name} Z"), &k.z, &matrix(&case["z"]));
            assert_close(&format!("{name} L = AM"), &k.l, &(&a * &k.m));
            k.poles
        } else {
            let k = lqe(&a, &g, &c, &qn, &rn).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_close(&format!("{name} L"), &k.l, &matrix(&case["l"]));
            assert_close(&format!("{name} P"), &k.p, &matrix(&case["p"]));
            k.poles
        };
        // Both sides sort by (re, im); a conjugate pair's order is fixed by the sign of im.
        assert_eq!(poles.len(), want_poles.len(), "{name}");
        for (p, w) in poles.iter().zip(&want_poles) {
            let scale = (w.0.hypot(w.1)).max(1.0);
            assert!(
                (p.re - w.0).abs() <= 1e-7 * scale && (p.im - w.1).abs() <= 1e-7 * scale,
                "{name}: {p} vs {w:?}"
            );
        }
    }
}

fn double_integrator() -> (DMatrix<f64>, DMatrix<f64>) {
    let dt = 0.1;
    (DMatrix::from_row_slice(2, 2, &[1.0, dt, 0.0, 1.0]), DMatrix::from_row_slice(2, 1, &[0.5 * dt * dt, dt]))
}

#[test]
fn bad_inputs_are_refused_with_the_reason() {
    let (a, _) = double_integrator();
    let i2 = DMatrix::<f64>::identity(2, 2);
    let c = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
    let r = DMatrix::from_element(1, 1, 0.01);
    let text = |e: KalmanError| e.to_string();
    // Measuring the velocity only leaves the position (a mode at λ = 1) unseen.
    let velocity = DMatrix::from_row_slice(1, 2, &[0.0, 1.0]);
    let e = dlqe(&a, &i2, &velocity, &i2, &r).unwrap_err();
    assert!(matches!(e, KalmanError::NotDetectable { .. }), "{e}");
    assert!(text(e).contains("add a row to C"));
    let asym = DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.0, 1.0]);
    assert!(text(dlqe(&a, &i2, &c, &asym, &r).unwrap_err()).contains("Qn is not symmetric"));
    let indefinite = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
    assert!(text(dlqe(&a, &i2, &c, &indefinite, &r).unwrap_err()).contains("Qn is not a valid covariance"));
    let zero_r = DMatrix::from_element(1, 1, 0.0);
    assert!(text(lqe(&a, &i2, &c, &i2, &zero_r).unwrap_err()).contains("Rn ≻ 0"));
    let wide = DMatrix::<f64>::identity(2, 3);
    assert!(text(dlqe(&a, &i2, &wide, &i2, &r).unwrap_err()).contains("C is 2×3 but must be"));
    let nan = DMatrix::from_element(1, 1, f64::NAN);
    assert!(text(dlqe(&a, &i2, &c, &i2, &nan).unwrap_err()).contains("Rn has a non-finite entry"));
    // No process noise on a marginally stable plant: no unique stabilizing filter.
    let zero_q = DMatrix::<f64>::zeros(2, 2);
    assert!(matches!(dlqe(&a, &i2, &c, &zero_q, &r), Err(KalmanError::Unexcited { .. })));
}

#[test]
fn the_time_varying_filter_converges_to_the_steady_state_gain() {
    let (a, b) = double_integrator();
    let g = DMatrix::<f64>::identity(2, 2);
    let c = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
    let qn = DMatrix::from_diagonal(&DVector::from_vec(vec![1e-4, 1e-3]));
    let rn = DMatrix::from_element(1, 1, 0.05);
    let steady = dlqe(&a, &g, &c, &qn, &rn).unwrap();
    let p0 = DMatrix::<f64>::identity(2, 2) * 10.0;
    let mut kf = KalmanFilter::new(&a, &b, &g, &c, &qn, &rn, &DVector::zeros(2), &p0).unwrap();
    for _ in 0..400 {
        kf.update(&DVector::from_element(1, 0.3));
        kf.predict(&DVector::from_element(1, 0.1));
    }
    // After a prediction the covariance is the a-priori P; the last update's gain is M.
    assert_close("M_k → M", kf.gain(), &steady.m);
    assert_close("P_k → P", kf.covariance(), &steady.p);
}

#[test]
fn the_filter_error_covariance_passes_a_chi_square_test() {
    // A linear plant with exactly the modelled noise: over R independent runs, the
    // a-posteriori errors e = x − x̂[k|k] at the last step make Σ eᵀ Z⁻¹ e a χ² variable with
    // R·n degrees of freedom. Its ±3.3σ interval (99.9 %) for R·n = 8000 is ±5.2 % of 8000; a
    // Z off by 10 % in scale, or a filter with the wrong gain, falls outside it.
    let (a, b) = double_integrator();
    let g = DMatrix::<f64>::identity(2, 2);
    let c = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
    let (q_diag, r_var) = ([1e-4, 1e-3], 0.05);
    let qn = DMatrix::from_diagonal(&DVector::from_vec(q_diag.to_vec()));
    let rn = DMatrix::from_element(1, 1, r_var);
    let steady = dlqe(&a, &g, &c, &qn, &rn).unwrap();
    let z_inv = steady.z.clone().try_inverse().unwrap();
    let mut rng = Pcg64Mcg::seed_from_u64(11);
    let mut normal = || -> f64 { StandardNormal.sample(&mut rng) };
    let runs = 4000;
    let mut chi2 = 0.0;
    for _ in 0..runs {
        // x₀ ~ N(0, P): the filter's prior is exact from the first step on.
        let p_chol = steady.p.clone().cholesky().unwrap();
        let mut x = p_chol.l() * DVector::from_fn(2, |_, _| normal());
        let mut kf = KalmanFilter::new(&a, &b, &g, &c, &qn, &rn, &DVector::zeros(2), &steady.p).unwrap();
        for k in 0..60 {
            let y = &c * &x + DVector::from_element(1, r_var.sqrt() * normal());
            kf.update(&y);
            if k == 59 {
                let e = &x - kf.estimate();
                chi2 += (e.transpose() * &z_inv * &e)[(0, 0)];
                break;
            }
            let u = DVector::from_element(1, (k as f64 * 0.3).sin());
            kf.predict(&u);
            let w = DVector::from_fn(2, |i, _| q_diag[i].sqrt() * normal());
            x = &a * &x + &b * &u + &g * w;
        }
    }
    let dof = (runs * 2) as f64;
    assert!((chi2 - dof).abs() < 3.3 * (2.0 * dof).sqrt(), "Σ eᵀZ⁻¹e = {chi2:.1}, χ²({dof}) expected");
    // The same errors against a covariance 10 % too small or too large would fail.
    assert!(
        (chi2 / 1.1 - dof).abs() > 3.3 * (2.0 * dof).sqrt()
            && (chi2 / 0.9 - dof).abs() > 3.3 * (2.0 * dof).sqrt()
    );
}
