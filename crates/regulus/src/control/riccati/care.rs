//! The CARE by the matrix sign function of the Hamiltonian, then Kleinman refinement.

use super::*;

/// Solves the continuous-time algebraic Riccati equation AᵀP + PA − PBR⁻¹BᵀP + Q = 0 for its
/// stabilizing solution, with the LQR gain K = R⁻¹BᵀP.
///
/// Matrix sign function on the Hamiltonian, then Kleinman refinement (see the module docs).
/// Q and R may be asymmetric by rounding ([`SYMMETRY_TOLERANCE`]); their symmetric parts are
/// used.
///
/// # Errors
/// A [`RiccatiError`] for wrong shapes, non-finite entries, R not positive definite, Q not
/// positive semidefinite, (A, B) not stabilizable, (A, Q) with an unobservable mode on the
/// imaginary axis, or an ill-conditioned problem whose answer could not be trusted.
pub fn care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<RiccatiSolution, RiccatiError> {
    let domain = TimeDomain::Continuous;
    let inp = check_inputs(domain, a, b, q, r)?;
    let n = inp.n;
    let g = &inp.b_tilde * inp.b_tilde.transpose();

    // Step 1: the Hamiltonian.
    let mut z = DMatrix::<f64>::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-&g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-&inp.q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));

    // Step 2: scaled Newton iteration for sign(H).
    let dim = 2 * n;
    let tol = 10.0 * dim as f64 * f64::EPSILON;
    let mut scaling = true;
    let mut prev_change = f64::INFINITY;
    let mut iterations = 0;
    let mut converged = false;
    while iterations < MAX_ITERATIONS {
        iterations += 1;
        let lu = z.clone().lu();
        let log_det: f64 = lu.lu_internal().diagonal().iter().map(|d| d.abs().ln()).sum();
        let inv = match lu.try_inverse() {
            Some(inv) if log_det.is_finite() && inv.iter().all(|x| x.is_finite()) => inv,
            // A singular iterate means H has an eigenvalue at (or numerically on) the imaginary
            // axis, which the PBH tests let through only for borderline cases.
            _ => {
                return Err(RiccatiError::NotConverged {
                    method: "matrix sign iteration on the Hamiltonian",
                    iterations,
                    last_change: f64::NAN,
                })
            }
        };
        // |det Z|^{1/2n} makes the iterate's eigenvalues have geometric mean modulus 1, which
        // pulls far-off eigenvalues in fast (Byers 1987); log form avoids det overflow.
        let c = if scaling { (log_det / dim as f64).exp() } else { 1.0 };
        let mut next = (&z / c + inv * c) * 0.5;
        project_hamiltonian(&mut next, n);
        let change = norm1(&(&next - &z)) / norm1(&next).max(f64::MIN_POSITIVE);
        z = next;
        if change < 1e-2 {
            scaling = false;
        }
        // Converged to rounding, or stagnated there (the change stops shrinking once rounding
        // dominates; more iterations only add noise).
        if change <= tol || (change < 1e-6 && change >= prev_change) {
            converged = true;
            break;
        }
        prev_change = change;
    }
    if !converged {
        return Err(RiccatiError::NotConverged {
            method: "matrix sign iteration on the Hamiltonian",
            iterations,
            last_change: prev_change,
        });
    }

    // Step 3: P from (W + I)[I; P] = 0 by least squares.
    let mut lhs = DMatrix::<f64>::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&z.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n)).copy_from(&(z.view((n, n), (n, n)) + DMatrix::identity(n, n)));
    let mut rhs = DMatrix::<f64>::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n)).copy_from(&(-(z.view((0, 0), (n, n)) + DMatrix::identity(n, n))));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-z.view((n, 0), (n, n))));
    let mut p = least_squares(lhs, rhs).ok_or(RiccatiError::NotConverged {
        method: "least-squares solve for P from sign(H)",
        iterations,
        last_change: prev_change,
    })?;
    symmetrize(&mut p);

    // Step 4: Kleinman refinement, each step kept only if it lowers the residual.
    let mut eval = care_eval(a, &inp, &p);
    let mut refinement_steps = 0;
    for _ in 0..MAX_REFINEMENT_STEPS {
        let Some(ac) = eval.closed_loop(a, b) else {
            break;
        };
        let Some(dp) = solve_lyapunov(&ac, &eval.res) else {
            break;
        };
        let mut p_new = &p + dp;
        symmetrize(&mut p_new);
        let eval_new = care_eval(a, &inp, &p_new);
        if eval_new.residual >= eval.residual {
            break;
        }
        p = p_new;
        eval = eval_new;
        refinement_steps += 1;
    }

    finish(domain, a, b, p, eval, iterations, refinement_steps)
}
