//! The Riccati solvers and `expm` against SciPy fixtures (tools/make_riccati_fixtures.py), plus
//! reconstruction checks that do not trust the solver's own figures, and the error cases.

#[path = "common/fixture_matrix.rs"]
mod fixture_matrix;
use fixture_matrix::matrix as mat;
use nalgebra::{Complex, DMatrix};
use regulus::control::expm::expm;
use regulus::control::riccati::{care, dare, RiccatiError, RiccatiSolution, TimeDomain};
use serde_json::Value;

fn fixture(name: &str) -> Value {
    let path = format!("{}/../../tests/fixtures/riccati/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{path}: {e} (run tools/make_riccati_fixtures.py)"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn m(rows: usize, cols: usize, data: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(rows, cols, data)
}

fn rel_diff(x: &DMatrix<f64>, y: &DMatrix<f64>) -> f64 {
    (x - y).norm() / y.norm().max(f64::MIN_POSITIVE)
}

struct Case {
    name: String,
    domain: TimeDomain,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    q: DMatrix<f64>,
    r: DMatrix<f64>,
    p: DMatrix<f64>,
    k: DMatrix<f64>,
}

impl Case {
    fn from_json(name: String, domain: TimeDomain, v: &Value) -> Self {
        Case {
            name,
            domain,
            a: mat(&v["a"]),
            b: mat(&v["b"]),
            q: mat(&v["q"]),
            r: mat(&v["r"]),
            p: mat(&v["p"]),
            k: mat(&v["k"]),
        }
    }

    fn solve(&self) -> Result<RiccatiSolution, RiccatiError> {
        match self.domain {
            TimeDomain::Continuous => care(&self.a, &self.b, &self.q, &self.r),
            TimeDomain::Discrete => dare(&self.a, &self.b, &self.q, &self.r),
        }
    }
}

fn random_cases() -> Vec<Case> {
    let f = fixture("random.json");
    let cases = f["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 80, "fixture changed size");
    cases
        .iter()
        .map(|c| {
            let domain = match c["kind"].as_str() {
                Some("continuous") => TimeDomain::Continuous,
                Some("discrete") => TimeDomain::Discrete,
                other => panic!("bad kind {other:?}"),
            };
            Case::from_json(c["name"].as_str().expect("name").to_owned(), domain, c)
        })
        .collect()
}

fn balance_cases() -> Vec<Case> {
    let f = fixture("balance.json");
    let mut out = Vec::new();
    for plant in ["pendulum_balance", "cartpole_balance", "furuta_balance"] {
        for (kind, domain) in [("continuous", TimeDomain::Continuous), ("discrete", TimeDomain::Discrete)] {
            out.push(Case::from_json(format!("{plant}/{kind}"), domain, &f[plant][kind]));
        }
    }
    out
}

/// The Riccati residual recomputed here from the definition, relative to ‖P‖_F.
fn residual_over_p(c: &Case, p: &DMatrix<f64>) -> f64 {
    let (a, b, q, r) = (&c.a, &c.b, &c.q, &c.r);
    let res = match c.domain {
        TimeDomain::Continuous => {
            let rinv = r.clone().try_inverse().expect("R invertible");
            a.transpose() * p + p * a - p * b * rinv * b.transpose() * p + q
        }
        TimeDomain::Discrete => {
            let s = (r + b.transpose() * p * b).try_inverse().expect("S invertible");
            a.transpose() * p * a - p - a.transpose() * p * b * s * b.transpose() * p * a + q
        }
    };
    res.norm() / p.norm()
}

/// Everything a correct solution satisfies, checked without trusting the solver's figures.
fn check_solution(c: &Case, sol: &RiccatiSolution, p_tol: f64, k_tol: f64) {
    let n = c.a.nrows();
    let dp = rel_diff(&sol.p, &c.p);
    let dk = rel_diff(&sol.k, &c.k);
    assert!(dp <= p_tol, "{}: P differs from SciPy by {dp:e}", c.name);
    assert!(dk <= k_tol, "{}: K differs from SciPy by {dk:e}", c.name);
    assert_eq!(sol.p, sol.p.transpose(), "{}: P not symmetric", c.name);
    // The gain is the one the returned P defines.
    let k_from_p = match c.domain {
        TimeDomain::Continuous => c.r.clone().try_inverse().expect("R invertible") * c.b.transpose() * &sol.p,
        TimeDomain::Discrete => {
            (&c.r + c.b.transpose() * &sol.p * &c.b).try_inverse().expect("S invertible")
                * c.b.transpose()
                * &sol.p
                * &c.a
        }
    };
    assert!(rel_diff(&sol.k, &k_from_p) < 1e-12, "{}: K ≠ K(P)", c.name);
    // Residual: recomputed, and the reported one consistent with it.
    let res = residual_over_p(c, &sol.p);
    assert!(res < 1e-11, "{}: residual/‖P‖ = {res:e}", c.name);
    assert!(
        sol.residual_over_p < 1e-12 && sol.relative_residual < 1e-13,
        "{}: reported residuals {:e}, {:e}",
        c.name,
        sol.residual_over_p,
        sol.relative_residual
    );
    // Closed loop: n eigenvalues, stable, and they are those of A − BK (trace = sum).
    let acl = &c.a - &c.b * &sol.k;
    assert_eq!(sol.closed_loop_eigenvalues.len(), n);
    let sum: Complex<f64> = sol.closed_loop_eigenvalues.iter().sum();
    assert!(
        (sum.re - acl.trace()).abs() <= 1e-9 * (1.0 + acl.norm()) && sum.im.abs() < 1e-9,
        "{}: eigenvalues do not sum to tr(A − BK)",
        c.name
    );
    for l in &sol.closed_loop_eigenvalues {
        match c.domain {
            TimeDomain::Continuous => assert!(l.re < 0.0, "{}: unstable {l}", c.name),
            TimeDomain::Discrete => assert!(l.norm() < 1.0, "{}: unstable {l}", c.name),
        }
    }
}

#[test]
fn random_systems_match_scipy() {
    let mut worst_p = 0.0_f64;
    let mut worst_k = 0.0_f64;
    for c in random_cases() {
        let sol = c.solve().unwrap_or_else(|e| panic!("{}: unexpected error: {e}", c.name));
        check_solution(&c, &sol, 1e-9, 1e-9);
        worst_p = worst_p.max(rel_diff(&sol.p, &c.p));
        worst_k = worst_k.max(rel_diff(&sol.k, &c.k));
    }
    eprintln!("worst relative difference from SciPy: P {worst_p:e}, K {worst_k:e}");
}

#[test]
fn balance_plants_match_scipy() {
    for c in balance_cases() {
        let sol = c.solve().unwrap_or_else(|e| panic!("{}: unexpected error: {e}", c.name));
        check_solution(&c, &sol, 1e-10, 1e-10);
        eprintln!("{}: K = {:.4}", c.name, sol.k.transpose());
    }
}

#[test]
fn pendulum_discrete_gain_matches_thesis() {
    // seeds/001 §3.3.1: MATLAB's infinite-horizon gain K = [-19.3141, 6.2241] (printed to four
    // decimals; its sign convention differs from u = −Kx, so compare magnitudes).
    let c = balance_cases().into_iter().find(|c| c.name == "pendulum_balance/discrete").expect("fixture");
    let sol = c.solve().expect("solvable");
    for (got, want) in sol.k.iter().zip([19.3141, 6.2241]) {
        assert!((got.abs() - want).abs() < 5e-5, "K = {}", sol.k);
    }
}

#[test]
fn scalar_continuous_and_discrete_closed_forms() {
    // CARE: 2ap − b²p²/r + q = 0 ⇒ p = r(a + √(a² + b²q/r))/b².
    let (a, b, q, r) = (-0.3_f64, 2.0_f64, 5.0_f64, 0.7_f64);
    let want = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
    let one = |x| DMatrix::from_element(1, 1, x);
    let sol = care(&one(a), &one(b), &one(q), &one(r)).expect("solvable");
    assert!((sol.p[(0, 0)] - want).abs() < 1e-15 * want);
    assert!((sol.k[(0, 0)] - b * want / r).abs() < 1e-14 * want);
    // DARE: p = a²p − a²b²p²/(r + b²p) + q ⇒ b²p² + (r(1 − a²) − qb²)p − qr = 0.
    let (a, b, q, r) = (1.4_f64, 0.5_f64, 2.0_f64, 3.0_f64);
    let bb = r * (1.0 - a * a) - q * b * b;
    let want = (-bb + (bb * bb + 4.0 * b * b * q * r).sqrt()) / (2.0 * b * b);
    let sol = dare(&one(a), &one(b), &one(q), &one(r)).expect("solvable");
    assert!((sol.p[(0, 0)] - want).abs() < 1e-14 * want);
}

#[test]
fn unstable_mode_unseen_by_q_is_still_stabilized() {
    // A = 1, Q = 0: the Riccati equation 2p − p² = 0 has p = 0 (not stabilizing) and p = 2
    // (stabilizing); the solver must return p = 2, as SciPy does.
    let one = |x| DMatrix::from_element(1, 1, x);
    let sol = care(&one(1.0), &one(1.0), &one(0.0), &one(1.0)).expect("solvable");
    assert!((sol.p[(0, 0)] - 2.0).abs() < 1e-14);
    assert!(sol.closed_loop_eigenvalues[0].re < 0.0);
    // Discrete: p = 4p − 4p²/(1 + p) ⇒ p = 3 (stabilizing; closed loop 2/(1 + p) = 0.5).
    let sol = dare(&one(2.0), &one(1.0), &one(0.0), &one(1.0)).expect("solvable");
    assert!((sol.p[(0, 0)] - 3.0).abs() < 1e-13);
    assert!((sol.closed_loop_eigenvalues[0].re - 0.5).abs() < 1e-13);
    // Two states, the unstable one unseen by Q, for both equations.
    let a = m(2, 2, &[1.5, 0.3, 0.0, 0.5]);
    let b = m(2, 1, &[1.0, 1.0]);
    let q = m(2, 2, &[0.0, 0.0, 0.0, 1.0]);
    let r = m(1, 1, &[0.2]);
    for (domain, sol) in
        [(TimeDomain::Continuous, care(&a, &b, &q, &r)), (TimeDomain::Discrete, dare(&a, &b, &q, &r))]
    {
        let sol = sol.expect("solvable");
        let c = Case {
            name: format!("{domain}"),
            domain,
            a: a.clone(),
            b: b.clone(),
            q: q.clone(),
            r: r.clone(),
            p: sol.p.clone(),
            k: sol.k.clone(),
        };
        check_solution(&c, &sol, 0.0, 0.0);
    }
}

#[test]
fn no_inputs_reduces_to_a_lyapunov_equation() {
    // m = 0: K is 0×n and P solves AᵀP + PA + Q = 0 (A must be stable).
    let a = m(2, 2, &[-1.0, 0.5, 0.0, -2.0]);
    let q = DMatrix::identity(2, 2);
    let sol = care(&a, &DMatrix::zeros(2, 0), &q, &DMatrix::zeros(0, 0)).expect("stable A");
    assert_eq!(sol.k.shape(), (0, 2));
    let res = a.transpose() * &sol.p + &sol.p * &a + &q;
    assert!(res.norm() < 1e-14);
    let e = care(&(-a), &DMatrix::zeros(2, 0), &q, &DMatrix::zeros(0, 0)).unwrap_err();
    assert!(matches!(e, RiccatiError::NotStabilizable { .. }), "{e}");
}

#[test]
fn stable_system_with_zero_state_cost_needs_no_control() {
    let a = m(2, 2, &[-1.0, 2.0, 0.0, -3.0]);
    let b = m(2, 1, &[1.0, 1.0]);
    let q = DMatrix::zeros(2, 2);
    let r = m(1, 1, &[1.0]);
    for sol in
        [care(&a, &b, &q, &r).expect("solvable"), dare(&(a.clone() * 0.3), &b, &q, &r).expect("solvable")]
    {
        assert_eq!(sol.p.norm(), 0.0);
        assert_eq!(sol.k.norm(), 0.0);
    }
}

#[test]
fn rescaling_an_input_and_its_cost_changes_nothing() {
    // (B, R) → (cB, c²R) is the same LQR problem in other input units: same P, K/c.
    let c = balance_cases().into_iter().find(|c| c.name == "cartpole_balance/continuous").expect("fixture");
    let base = c.solve().expect("solvable");
    let scale = 1e3;
    let scaled = care(&c.a, &(&c.b * scale), &c.q, &(&c.r * (scale * scale))).expect("solvable");
    assert!(rel_diff(&scaled.p, &base.p) < 1e-12);
    assert!(rel_diff(&(scaled.k * scale), &base.k) < 1e-12);
}

#[test]
fn slightly_asymmetric_q_and_r_are_accepted() {
    let a = m(2, 2, &[0.0, 1.0, 2.0, -0.1]);
    let b = m(2, 1, &[0.0, 1.0]);
    let q = m(2, 2, &[1.0, 0.1, 0.1 + 1e-15, 2.0]);
    let r = m(1, 1, &[0.5]);
    let sol = care(&a, &b, &q, &r).expect("rounding-level asymmetry is fine");
    let sym = care(&a, &b, &((&q + q.transpose()) * 0.5), &r).expect("solvable");
    assert!(rel_diff(&sol.p, &sym.p) < 1e-14);
}

// --- errors ----------------------------------------------------------------------------------

fn pendulum() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    (m(2, 2, &[0.0, 1.0, 9.81, -0.01]), m(2, 1, &[0.0, 1.0]), m(2, 2, &[1.0, 0.0, 0.0, 0.2]), m(1, 1, &[0.1]))
}

type Solver =
    fn(&DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>) -> Result<RiccatiSolution, RiccatiError>;

const BOTH: [(&str, Solver); 2] = [("care", care), ("dare", dare)];

#[test]
fn wrong_sizes_name_the_matrix_and_sizes() {
    let (a, b, q, r) = pendulum();
    for (name, solve) in BOTH {
        let e = solve(&m(2, 3, &[0.0; 6]), &b, &q, &r).unwrap_err();
        assert_eq!(
            e,
            RiccatiError::DimensionMismatch { matrix: "A", found: (2, 3), expected: (2, 2) },
            "{name}"
        );
        let e = solve(&a, &m(3, 1, &[0.0; 3]), &q, &r).unwrap_err();
        assert_eq!(
            e,
            RiccatiError::DimensionMismatch { matrix: "B", found: (3, 1), expected: (2, 1) },
            "{name}"
        );
        let e = solve(&a, &b, &DMatrix::identity(3, 3), &r).unwrap_err();
        assert!(matches!(e, RiccatiError::DimensionMismatch { matrix: "Q", .. }), "{name}: {e}");
        let e = solve(&a, &b, &q, &DMatrix::identity(2, 2)).unwrap_err();
        assert_eq!(
            e,
            RiccatiError::DimensionMismatch { matrix: "R", found: (2, 2), expected: (1, 1) },
            "{name}"
        );
        assert!(e.to_string().contains("R is 2×2 but must be 1×1"), "{e}");
        let e =
            solve(&DMatrix::zeros(0, 0), &DMatrix::zeros(0, 0), &DMatrix::zeros(0, 0), &DMatrix::zeros(0, 0))
                .unwrap_err();
        assert_eq!(e, RiccatiError::Empty, "{name}");
    }
}

#[test]
fn non_finite_entries_are_refused() {
    let (a, b, q, r) = pendulum();
    let mut bad = q.clone();
    bad[(1, 0)] = f64::NAN;
    for (name, solve) in BOTH {
        let e = solve(&a, &b, &bad, &r).unwrap_err();
        assert!(matches!(e, RiccatiError::NonFinite { matrix: "Q", row: 1, col: 0, .. }), "{name}: {e}");
    }
}

#[test]
fn indefinite_or_asymmetric_r_is_refused() {
    let (a, _, q, _) = pendulum();
    let b = m(2, 2, &[1.0, 0.0, 0.0, 1.0]);
    for (name, solve) in BOTH {
        // Eigenvalues 3 and −1.
        let e = solve(&a, &b, &q, &m(2, 2, &[1.0, 2.0, 2.0, 1.0])).unwrap_err();
        match e {
            RiccatiError::RNotPositiveDefinite { min_eigenvalue, .. } => {
                assert!((min_eigenvalue + 1.0).abs() < 1e-12, "{name}")
            }
            other => panic!("{name}: {other}"),
        }
        // Positive semidefinite but singular is not enough.
        let e = solve(&a, &b, &q, &m(2, 2, &[1.0, 0.0, 0.0, 0.0])).unwrap_err();
        assert!(matches!(e, RiccatiError::RNotPositiveDefinite { .. }), "{name}: {e}");
        let e = solve(&a, &b, &q, &m(2, 2, &[1.0, 0.5, 0.0, 1.0])).unwrap_err();
        assert!(matches!(e, RiccatiError::NotSymmetric { matrix: "R", .. }), "{name}: {e}");
    }
}

#[test]
fn indefinite_q_is_refused() {
    let (a, b, _, r) = pendulum();
    for (name, solve) in BOTH {
        let e = solve(&a, &b, &m(2, 2, &[1.0, 0.0, 0.0, -1e-6]), &r).unwrap_err();
        match e {
            RiccatiError::QNotPositiveSemidefinite { min_eigenvalue, .. } => {
                assert!((min_eigenvalue + 1e-6).abs() < 1e-18, "{name}")
            }
            other => panic!("{name}: {other}"),
        }
    }
}

#[test]
fn non_stabilizable_pairs_are_refused_with_the_mode() {
    // The first state is unstable and B does not reach it.
    let b = m(2, 1, &[0.0, 1.0]);
    let q = DMatrix::identity(2, 2);
    let r = m(1, 1, &[1.0]);
    let e = care(&m(2, 2, &[0.5, 0.0, 1.0, -1.0]), &b, &q, &r).unwrap_err();
    match &e {
        RiccatiError::NotStabilizable { domain: TimeDomain::Continuous, eigenvalue, .. } => {
            assert!((eigenvalue - Complex::new(0.5, 0.0)).norm() < 1e-12)
        }
        other => panic!("{other}"),
    }
    assert!(e.to_string().contains("not stabilizable"), "{e}");
    let e = dare(&m(2, 2, &[1.5, 0.0, 1.0, 0.2]), &b, &q, &r).unwrap_err();
    match e {
        RiccatiError::NotStabilizable { domain: TimeDomain::Discrete, eigenvalue, .. } => {
            assert!((eigenvalue - Complex::new(1.5, 0.0)).norm() < 1e-12)
        }
        other => panic!("{other}"),
    }
    // Marginal modes count as unstable: an unreachable integrator (continuous) / unit root.
    let e = care(&m(2, 2, &[0.0, 0.0, 1.0, -1.0]), &b, &q, &r).unwrap_err();
    assert!(matches!(e, RiccatiError::NotStabilizable { .. }), "care: {e}");
    let e = dare(&m(2, 2, &[1.0, 0.0, 1.0, 0.2]), &b, &q, &r).unwrap_err();
    assert!(matches!(e, RiccatiError::NotStabilizable { .. }), "dare: {e}");
    // An unreachable complex pair (a lightly damped oscillator next to a driven state).
    let a = m(3, 3, &[0.1, 2.0, 0.0, -2.0, 0.1, 0.0, 0.3, 0.0, -1.0]);
    let b3 = m(3, 1, &[0.0, 0.0, 1.0]);
    let e = care(&a, &b3, &DMatrix::identity(3, 3), &r).unwrap_err();
    match e {
        RiccatiError::NotStabilizable { eigenvalue, .. } => {
            assert!((eigenvalue.re - 0.1).abs() < 1e-12 && (eigenvalue.im.abs() - 2.0).abs() < 1e-12)
        }
        other => panic!("{other}"),
    }
    // A stable unreachable mode is fine: stabilizable, not controllable.
    let sol = care(&m(2, 2, &[-0.5, 0.0, 1.0, 1.0]), &b, &q, &r).expect("stabilizable");
    assert!(sol.closed_loop_eigenvalues.iter().all(|l| l.re < 0.0));
}

#[test]
fn unobservable_boundary_modes_are_refused() {
    // An integrator that Q does not see: the LQR has no reason to stabilize it, and no
    // stabilizing solution exists.
    let one = |x| DMatrix::from_element(1, 1, x);
    let e = care(&one(0.0), &one(1.0), &one(0.0), &one(1.0)).unwrap_err();
    assert!(matches!(e, RiccatiError::NotDetectable { domain: TimeDomain::Continuous, .. }), "{e}");
    let e = dare(&one(-1.0), &one(1.0), &one(0.0), &one(1.0)).unwrap_err();
    assert!(matches!(e, RiccatiError::NotDetectable { domain: TimeDomain::Discrete, .. }), "{e}");
    // An undamped oscillator with cost on neither coordinate (Q sees only a third state).
    let a = m(3, 3, &[0.0, 1.0, 0.0, -4.0, 0.0, 0.0, 0.0, 0.0, -1.0]);
    let b = m(3, 1, &[0.0, 1.0, 1.0]);
    let q = m(3, 3, &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    let e = care(&a, &b, &q, &one(1.0)).unwrap_err();
    match e {
        RiccatiError::NotDetectable { eigenvalue, .. } => {
            assert!(eigenvalue.re.abs() < 1e-12 && (eigenvalue.im.abs() - 2.0).abs() < 1e-12)
        }
        other => panic!("{other}"),
    }
}

#[test]
fn error_messages_say_what_to_change() {
    let (a, b, q, _) = pendulum();
    let e = care(&a, &b, &q, &m(1, 1, &[-1.0])).unwrap_err().to_string();
    assert!(e.contains("R is not symmetric positive definite"), "{e}");
    let e = care(&a, &DMatrix::zeros(2, 1), &q, &m(1, 1, &[1.0])).unwrap_err().to_string();
    assert!(e.contains("actuator"), "{e}");
}

// --- expm ------------------------------------------------------------------------------------

/// 1-norm (largest absolute column sum).
fn norm1(a: &DMatrix<f64>) -> f64 {
    a.column_iter().map(|c| c.iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max)
}

#[test]
fn expm_matches_scipy_and_a_60_digit_reference() {
    let f = fixture("expm.json");
    let cases = f["cases"].as_array().expect("cases");
    assert!(cases.len() >= 10);
    for c in cases {
        let name = c["name"].as_str().expect("name");
        let a = mat(&c["a"]);
        let got = expm(&a);
        let scipy = mat(&c["expm"]);
        let exact = mat(&c["expm_60_digit"]);
        // The relative condition number of e^A grows with ‖A‖ (≥ ‖A‖ for normal A), so the
        // attainable accuracy is about ‖A‖·ε.
        let attainable = 8.0 * f64::EPSILON * norm1(&a).max(1.0);
        let d_exact = rel_diff(&got, &exact);
        let d_scipy = rel_diff(&got, &scipy);
        let scipy_error = rel_diff(&scipy, &exact);
        eprintln!(
            "{name}: vs 60-digit {d_exact:.1e}, vs SciPy {d_scipy:.1e} (SciPy's own error {scipy_error:.1e})"
        );
        assert!(d_exact <= attainable, "{name}: error {d_exact:e} > {attainable:e}");
        assert!(d_scipy <= attainable + scipy_error, "{name}: differs from SciPy by {d_scipy:e}");
    }
}

#[test]
fn expm_of_augmented_matrix_gives_the_zero_order_hold() {
    // e^([[A, B], [0, 0]] dt) = [[A_d, B_d], [0, I]]: compare with SciPy's cont2discrete.
    let f = fixture("balance.json");
    let (a, b) =
        (mat(&f["cartpole_balance"]["continuous"]["a"]), mat(&f["cartpole_balance"]["continuous"]["b"]));
    let dt = f["cartpole_balance"]["discrete"]["dt"].as_f64().expect("dt");
    let mut aug = DMatrix::zeros(5, 5);
    aug.view_mut((0, 0), (4, 4)).copy_from(&a);
    aug.view_mut((0, 4), (4, 1)).copy_from(&b);
    let e = expm(&(aug * dt));
    let ad = mat(&f["cartpole_balance"]["discrete"]["a"]);
    let bd = mat(&f["cartpole_balance"]["discrete"]["b"]);
    assert!(rel_diff(&e.view((0, 0), (4, 4)).clone_owned(), &ad) < 1e-14);
    assert!(rel_diff(&e.view((0, 4), (4, 1)).clone_owned(), &bd) < 1e-14);
    assert_eq!(e[(4, 4)], 1.0);
}
