//! Residuals and gains at a candidate P, Newton refinement in defect-correction form, and the
//! acceptance test every answer passes.

use super::*;

/// The gain, residual matrix and residual figures at one P.
pub(super) struct Eval {
    pub(super) k: Option<DMatrix<f64>>,
    pub(super) res: DMatrix<f64>,
    pub(super) residual: f64,
    pub(super) relative_residual: f64,
}

impl Eval {
    pub(super) fn closed_loop(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> Option<DMatrix<f64>> {
        self.k.as_ref().map(|k| a - b * k)
    }
}

pub(super) fn relative(residual: f64, scale: f64) -> f64 {
    if scale > 0.0 {
        residual / scale
    } else if residual == 0.0 {
        0.0
    } else {
        f64::INFINITY
    }
}

/// Res = AᵀP + PA − PGP + Q, K = R⁻¹BᵀP.
pub(super) fn care_eval(a: &DMatrix<f64>, inp: &Inputs, p: &DMatrix<f64>) -> Eval {
    let atp = a.transpose() * p;
    let btp = inp.b_tilde.transpose() * p; // L⁻¹BᵀP
    let pgp = btp.transpose() * &btp;
    let mut res = &atp + atp.transpose() - &pgp + &inp.q;
    symmetrize(&mut res);
    let residual = res.norm();
    let scale = inp.q.norm() + 2.0 * atp.norm() + pgp.norm();
    // K = L⁻ᵀ(L⁻¹BᵀP).
    let k = inp.r_chol.l().tr_solve_lower_triangular(&btp);
    Eval {
        k,
        res,
        residual: if residual.is_finite() { residual } else { f64::INFINITY },
        relative_residual: relative(residual, scale),
    }
}

/// Res = AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q, K = (R + BᵀPB)⁻¹BᵀPA.
pub(super) fn dare_eval(a: &DMatrix<f64>, b: &DMatrix<f64>, inp: &Inputs, p: &DMatrix<f64>) -> Eval {
    let pa = p * a;
    let atpa = a.transpose() * &pa;
    let f = b.transpose() * &pa; // BᵀPA
    let mut s = &inp.r + b.transpose() * p * b;
    symmetrize(&mut s);
    let k = s.lu().solve(&f).filter(|k| k.iter().all(|x| x.is_finite()));
    let (correction, k) = match k {
        Some(k) => (f.transpose() * &k, Some(k)),
        None => (DMatrix::from_element(a.nrows(), a.nrows(), f64::NAN), None),
    };
    let mut res = &atpa - p - &correction + &inp.q;
    symmetrize(&mut res);
    let residual = res.norm();
    let scale = inp.q.norm() + p.norm() + atpa.norm() + correction.norm();
    Eval {
        k,
        res,
        residual: if residual.is_finite() { residual } else { f64::INFINITY },
        relative_residual: relative(residual, scale),
    }
}

/// Systems up to this size solve Lyapunov/Stein equations through the n²×n² Kronecker system
/// (exact to rounding, ≤ 144² entries); larger ones iterate (O(n³) per step).
pub(super) const KRONECKER_MAX: usize = 12;

/// X with A_cᵀX + XA_c + C = 0 (A_c Hurwitz), or None if that fails numerically.
pub(super) fn solve_lyapunov(ac: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = ac.nrows();
    let x = if n <= KRONECKER_MAX {
        let act = ac.transpose();
        let ident = DMatrix::<f64>::identity(n, n);
        // vec(AᵀX + XA) = (I ⊗ Aᵀ + Aᵀ ⊗ I) vec X, column-major vec.
        let kron = ident.kronecker(&act) + act.kronecker(&ident);
        let rhs = DMatrix::from_column_slice(n * n, 1, (-c).as_slice());
        let v = kron.lu().solve(&rhs)?;
        DMatrix::from_column_slice(n, n, v.as_slice())
    } else {
        // Roberts' sign-function iteration: A_k → −I, C_k → 2X (A_c stable).
        let mut ak = ac.clone();
        let mut ck = c.clone();
        for _ in 0..MAX_ITERATIONS {
            let lu = ak.clone().lu();
            let log_det: f64 = lu.lu_internal().diagonal().iter().map(|d| d.abs().ln()).sum();
            let inv = lu.try_inverse()?;
            let mu = (log_det / n as f64).exp();
            let a_next = (&ak / mu + &inv * mu) * 0.5;
            let mut c_next = (&ck / mu + inv.transpose() * &ck * &inv * mu) * 0.5;
            symmetrize(&mut c_next);
            let change = norm1(&(&a_next - &ak)) / norm1(&a_next).max(f64::MIN_POSITIVE);
            ak = a_next;
            ck = c_next;
            if change <= 10.0 * n as f64 * f64::EPSILON || !change.is_finite() {
                break;
            }
        }
        ck * 0.5
    };
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// X with A_cᵀXA_c − X + C = 0 (ρ(A_c) < 1), or None if that fails numerically.
pub(super) fn solve_stein(ac: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = ac.nrows();
    let x = if n <= KRONECKER_MAX {
        let act = ac.transpose();
        // vec(AᵀXA) = (Aᵀ ⊗ Aᵀ) vec X.
        let kron = act.kronecker(&act) - DMatrix::<f64>::identity(n * n, n * n);
        let rhs = DMatrix::from_column_slice(n * n, 1, (-c).as_slice());
        let v = kron.lu().solve(&rhs)?;
        DMatrix::from_column_slice(n, n, v.as_slice())
    } else {
        // Squared Smith iteration: X = Σ (Aᵀ)^j C A^j, doubling the number of terms each step.
        let mut fk = ac.clone();
        let mut xk = c.clone();
        for _ in 0..MAX_ITERATIONS {
            let term = fk.transpose() * &xk * &fk;
            let small = term.norm() <= f64::EPSILON * xk.norm();
            xk += term;
            fk = &fk * &fk;
            if small || !xk.iter().all(|v| v.is_finite()) {
                break;
            }
        }
        xk
    };
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// The acceptance checks and the closed-loop spectrum.
pub(super) fn finish(
    domain: TimeDomain,
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    p: DMatrix<f64>,
    eval: Eval,
    iterations: usize,
    refinement_steps: usize,
) -> Result<RiccatiSolution, RiccatiError> {
    let not_accurate = RiccatiError::Inaccurate { domain, relative_residual: eval.relative_residual };
    let Some(k) = eval.k.clone() else {
        return Err(not_accurate);
    };
    if !p.iter().all(|x| x.is_finite()) {
        return Err(not_accurate);
    }
    let closed_loop_eigenvalues = eigenvalues(&(a - b * &k))?;
    let unstable = closed_loop_eigenvalues.iter().copied().find(|l| !is_stable(domain, *l));
    if let Some(eigenvalue) = unstable {
        return Err(RiccatiError::NotStabilizing { domain, eigenvalue });
    }
    if !residual_accepted(eval.relative_residual) {
        return Err(not_accurate);
    }
    let p_norm = p.norm();
    Ok(RiccatiSolution {
        residual_over_p: relative(eval.residual, p_norm),
        p,
        k,
        residual: eval.residual,
        relative_residual: eval.relative_residual,
        closed_loop_eigenvalues,
        iterations,
        refinement_steps,
    })
}

/// Whether P's gain stabilizes the loop and P satisfies the equation to the acceptance bound.
pub(super) fn is_acceptable(domain: TimeDomain, a: &DMatrix<f64>, b: &DMatrix<f64>, eval: &Eval) -> bool {
    let Some(ac) = eval.closed_loop(a, b) else {
        return false;
    };
    if !residual_accepted(eval.relative_residual) {
        return false;
    }
    match eigenvalues(&ac) {
        Ok(eigs) => eigs.iter().all(|l| is_stable(domain, *l)),
        Err(_) => false,
    }
}

/// NaN (a broken P) is not accepted.
pub(super) fn residual_accepted(relative_residual: f64) -> bool {
    relative_residual <= ACCEPT_RELATIVE_RESIDUAL
}

pub(super) fn is_stable(domain: TimeDomain, l: Complex<f64>) -> bool {
    match domain {
        TimeDomain::Continuous => l.re < 0.0,
        TimeDomain::Discrete => l.norm() < 1.0,
    }
}
