//! The checks before solving: shapes, finiteness, symmetry and definiteness of Q and R, and the
//! PBH tests of stabilizability and detectability.

use super::*;

/// Validated inputs: symmetrized Q and R, and the factors the solvers and PBH tests share.
pub(super) struct Inputs {
    pub(super) n: usize,
    pub(super) q: DMatrix<f64>,
    pub(super) r: DMatrix<f64>,
    /// R = LLᵀ.
    pub(super) r_chol: Cholesky<f64, Dyn>,
    /// B L⁻ᵀ, so that G = BR⁻¹Bᵀ = B̃B̃ᵀ.
    pub(super) b_tilde: DMatrix<f64>,
}

pub(super) fn check_inputs(
    domain: TimeDomain,
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<Inputs, RiccatiError> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(RiccatiError::DimensionMismatch { matrix: "A", found: a.shape(), expected: (n, n) });
    }
    if n == 0 {
        return Err(RiccatiError::Empty);
    }
    let m = b.ncols();
    for (name, mat, expected) in [("B", b, (n, m)), ("Q", q, (n, n)), ("R", r, (m, m))] {
        if mat.shape() != expected {
            return Err(RiccatiError::DimensionMismatch { matrix: name, found: mat.shape(), expected });
        }
    }
    for (name, mat) in [("A", a), ("B", b), ("Q", q), ("R", r)] {
        if let Some(((row, col), &value)) = indexed(mat).find(|(_, x)| !x.is_finite()) {
            return Err(RiccatiError::NonFinite { matrix: name, row, col, value });
        }
    }
    let q = symmetric_part("Q", q)?;
    let r = symmetric_part("R", r)?;

    // R ≻ 0, judged on its eigenvalues so the error can say how far off it is.
    let r_eig = sym_eigenvalues(&r)?;
    let (r_min, r_max) = min_max(&r_eig);
    if m > 0 && r_min <= m as f64 * f64::EPSILON * r_max.abs() {
        return Err(RiccatiError::RNotPositiveDefinite { min_eigenvalue: r_min, max_eigenvalue: r_max });
    }
    let r_chol = Cholesky::new(r.clone())
        .ok_or(RiccatiError::RNotPositiveDefinite { min_eigenvalue: r_min, max_eigenvalue: r_max })?;
    let b_tilde = r_chol
        .l()
        .solve_lower_triangular(&b.transpose())
        .map(|x| x.transpose())
        .ok_or(RiccatiError::RNotPositiveDefinite { min_eigenvalue: r_min, max_eigenvalue: r_max })?;

    // Q ⪰ 0; its eigen-decomposition also gives C̃ = Λ^½Vᵀ for the detectability test.
    let q_eig = SymmetricEigen::try_new(q.clone(), f64::EPSILON, 0).ok_or(RiccatiError::NotConverged {
        method: "symmetric eigenvalue decomposition of Q",
        iterations: 0,
        last_change: f64::NAN,
    })?;
    let (q_min, q_max) = min_max(q_eig.eigenvalues.as_slice());
    let q_scale = q_min.abs().max(q_max.abs());
    if q_min < -PSD_TOLERANCE * q_scale {
        return Err(RiccatiError::QNotPositiveSemidefinite { min_eigenvalue: q_min, max_eigenvalue: q_max });
    }
    let mut c_tilde = q_eig.eigenvectors.transpose();
    for (i, lam) in q_eig.eigenvalues.iter().enumerate() {
        c_tilde.row_mut(i).scale_mut(lam.max(0.0).sqrt());
    }

    // PBH tests on the eigenvalues of A that matter.
    let a_eigs = eigenvalues(a)?;
    let a_scale = a.norm();
    let ac = a.map(Complex::from);
    let ab_norm = (a_scale.powi(2) + b_tilde.norm_squared()).sqrt();
    let ac_norm = (a_scale.powi(2) + c_tilde.norm_squared()).sqrt();
    for &lam in &a_eigs {
        let (unstable, on_boundary) = match domain {
            TimeDomain::Continuous => {
                let tol = BOUNDARY_TOLERANCE * a_scale;
                (lam.re >= -tol, lam.re.abs() <= tol)
            }
            TimeDomain::Discrete => {
                let modulus = lam.norm();
                (modulus >= 1.0 - BOUNDARY_TOLERANCE, (modulus - 1.0).abs() <= BOUNDARY_TOLERANCE)
            }
        };
        if unstable {
            // [A − λI, B̃]: n × (n + m); its n-th singular value measures reachability of λ.
            let mut mat = DMatrix::<Complex<f64>>::zeros(n, n + m);
            mat.view_mut((0, 0), (n, n)).copy_from(&ac);
            for i in 0..n {
                mat[(i, i)] -= lam;
            }
            mat.view_mut((0, n), (n, m)).copy_from(&b_tilde.map(Complex::from));
            let sigma = smallest_singular_value(mat)?;
            if sigma <= PBH_TOLERANCE * ab_norm {
                return Err(RiccatiError::NotStabilizable {
                    domain,
                    eigenvalue: lam,
                    relative_singular_value: sigma / ab_norm.max(f64::MIN_POSITIVE),
                });
            }
        }
        if on_boundary {
            let mut mat = DMatrix::<Complex<f64>>::zeros(2 * n, n);
            mat.view_mut((0, 0), (n, n)).copy_from(&ac);
            for i in 0..n {
                mat[(i, i)] -= lam;
            }
            mat.view_mut((n, 0), (n, n)).copy_from(&c_tilde.map(Complex::from));
            let sigma = smallest_singular_value(mat)?;
            if sigma <= PBH_TOLERANCE * ac_norm {
                return Err(RiccatiError::NotDetectable {
                    domain,
                    eigenvalue: lam,
                    relative_singular_value: sigma / ac_norm.max(f64::MIN_POSITIVE),
                });
            }
        }
    }

    Ok(Inputs { n, q, r, r_chol, b_tilde })
}

pub(super) fn indexed(m: &DMatrix<f64>) -> impl Iterator<Item = ((usize, usize), &f64)> {
    let rows = m.nrows().max(1);
    m.iter().enumerate().map(move |(i, x)| ((i % rows, i / rows), x))
}

pub(super) fn symmetric_part(name: &'static str, m: &DMatrix<f64>) -> Result<DMatrix<f64>, RiccatiError> {
    let norm = m.norm();
    let asym = (m - m.transpose()).norm();
    if asym > SYMMETRY_TOLERANCE * norm {
        return Err(RiccatiError::NotSymmetric { matrix: name, relative_asymmetry: asym / norm });
    }
    let mut s = m.clone();
    symmetrize(&mut s);
    Ok(s)
}

pub(super) fn sym_eigenvalues(m: &DMatrix<f64>) -> Result<Vec<f64>, RiccatiError> {
    if m.is_empty() {
        return Ok(Vec::new());
    }
    SymmetricEigen::try_new(m.clone(), f64::EPSILON, 0)
        .map(|e| e.eigenvalues.iter().copied().collect())
        .ok_or(RiccatiError::NotConverged {
            method: "symmetric eigenvalue decomposition",
            iterations: 0,
            last_change: f64::NAN,
        })
}

pub(super) fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)))
}

/// Eigenvalues of a real square matrix, sorted by (re, im).
pub(super) fn eigenvalues(m: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, RiccatiError> {
    let max_iter = 10_000 + 100 * m.nrows();
    let schur = Schur::try_new(m.clone(), f64::EPSILON, max_iter).ok_or(RiccatiError::NotConverged {
        method: "Schur decomposition (eigenvalues)",
        iterations: max_iter,
        last_change: f64::NAN,
    })?;
    let mut eigs: Vec<Complex<f64>> = schur.complex_eigenvalues().iter().copied().collect();
    eigs.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
    Ok(eigs)
}

pub(super) fn smallest_singular_value(m: DMatrix<Complex<f64>>) -> Result<f64, RiccatiError> {
    let svd = SVD::try_new(m, false, false, f64::EPSILON, 10_000).ok_or(RiccatiError::NotConverged {
        method: "singular value decomposition (PBH test)",
        iterations: 10_000,
        last_change: f64::NAN,
    })?;
    Ok(svd.singular_values.iter().copied().fold(f64::INFINITY, f64::min))
}
