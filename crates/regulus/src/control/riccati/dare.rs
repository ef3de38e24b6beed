//! The DARE by structure-preserving doubling, with Hewer's Newton iteration where doubling
//! alone stops short of the stabilizing solution.

use super::*;

/// Solves the discrete-time algebraic Riccati equation
/// AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q = 0 for its stabilizing solution, with the LQR gain
/// K = (R + BᵀPB)⁻¹BᵀPA.
///
/// Structure-preserving doubling, then Hewer refinement (see the module docs). Q and R may be
/// asymmetric by rounding ([`SYMMETRY_TOLERANCE`]); their symmetric parts are used.
///
/// # Errors
/// A [`RiccatiError`] for wrong shapes, non-finite entries, R not positive definite, Q not
/// positive semidefinite, (A, B) not stabilizable, (A, Q) with an unobservable mode on the unit
/// circle, or an ill-conditioned problem whose answer could not be trusted.
pub fn dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<RiccatiSolution, RiccatiError> {
    let domain = TimeDomain::Discrete;
    let inp = check_inputs(domain, a, b, q, r)?;
    let n = inp.n;

    let g = &inp.b_tilde * inp.b_tilde.transpose();

    // Steps 1–2: doubling.
    let (mut p, mut iterations) = sda(a, &g, &inp.q)?;
    let mut eval = dare_eval(a, b, &inp, &p);

    // SDA converges to the stabilizing solution when (A, Q) is detectable (Lin & Xu 2006); with
    // an unstable mode that Q does not see it can settle on another solution (with Q = 0 it
    // stays at H_k = 0). Newton's method converges to the stabilizing solution from any
    // stabilizing gain (Hewer 1971), and SDA on Q + δI (detectable) supplies one.
    if !is_acceptable(domain, a, b, &eval) {
        let q_norm = inp.q.norm();
        let delta = if q_norm > 0.0 { q_norm } else { 1.0 };
        let q0 = &inp.q + DMatrix::<f64>::identity(n, n) * delta;
        let (p0, it0) = sda(a, &g, &q0)?;
        let k0 = dare_eval(a, b, &inp, &p0).k;
        if let Some(k0) = k0 {
            let (p_newton, it1) = hewer(a, b, &inp, k0)?;
            p = p_newton;
            eval = dare_eval(a, b, &inp, &p);
            iterations += it0 + it1;
        }
    }

    // Step 3: Hewer refinement, each step kept only if it lowers the residual.
    let mut refinement_steps = 0;
    for _ in 0..MAX_REFINEMENT_STEPS {
        let Some(ac) = eval.closed_loop(a, b) else {
            break;
        };
        let Some(dp) = solve_stein(&ac, &eval.res) else {
            break;
        };
        let mut p_new = &p + dp;
        symmetrize(&mut p_new);
        let eval_new = dare_eval(a, b, &inp, &p_new);
        if eval_new.residual >= eval.residual {
            break;
        }
        p = p_new;
        eval = eval_new;
        refinement_steps += 1;
    }

    finish(domain, a, b, p, eval, iterations, refinement_steps)
}

/// The structure-preserving doubling iteration for X = AᵀX(I + GX)⁻¹A + H₀; returns H_∞ and
/// the iterations taken.
pub(super) fn sda(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    h0: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, usize), RiccatiError> {
    const METHOD: &str = "structure-preserving doubling";
    let n = a.nrows();
    let ident = DMatrix::<f64>::identity(n, n);
    let mut ak = a.clone();
    let mut gk = g.clone();
    let mut hk = h0.clone();
    let tol = 10.0 * n as f64 * f64::EPSILON;
    let mut prev_change = f64::INFINITY;
    for iterations in 1..=MAX_ITERATIONS {
        let lu = (&ident + &gk * &hk).lu();
        let (Some(y1), Some(y2)) = (lu.solve(&ak), lu.solve(&gk)) else {
            return Err(RiccatiError::NotConverged { method: METHOD, iterations, last_change: f64::NAN });
        };
        let a_next = &ak * &y1;
        let mut g_next = &gk + &ak * y2 * ak.transpose();
        let mut h_next = &hk + ak.transpose() * &hk * &y1;
        // G_k and H_k are symmetric in exact arithmetic; keeping them so is the "structure".
        symmetrize(&mut g_next);
        symmetrize(&mut h_next);
        let h_norm = norm1(&h_next);
        let change = if h_norm > 0.0 { norm1(&(&h_next - &hk)) / h_norm } else { 0.0 };
        if !change.is_finite() || !a_next.iter().all(|x| x.is_finite()) {
            return Err(RiccatiError::NotConverged { method: METHOD, iterations, last_change: change });
        }
        ak = a_next;
        gk = g_next;
        hk = h_next;
        // Converged to rounding, or stagnated there.
        if change <= tol || (change < 1e-6 && change >= prev_change) {
            return Ok((hk, iterations));
        }
        prev_change = change;
    }
    Err(RiccatiError::NotConverged { method: METHOD, iterations: MAX_ITERATIONS, last_change: prev_change })
}

/// Hewer's Newton iteration from a stabilizing gain: P_{j+1} = A_jᵀP_{j+1}A_j + Q + K_jᵀRK_j
/// with A_j = A − BK_j, K_{j+1} = K(P_{j+1}); monotone and quadratically convergent.
pub(super) fn hewer(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    inp: &Inputs,
    k0: DMatrix<f64>,
) -> Result<(DMatrix<f64>, usize), RiccatiError> {
    const METHOD: &str = "Newton (Hewer) iteration";
    let n = a.nrows();
    let tol = 10.0 * n as f64 * f64::EPSILON;
    let mut k = k0;
    let mut p_prev: Option<DMatrix<f64>> = None;
    let mut prev_change = f64::INFINITY;
    for iterations in 1..=MAX_ITERATIONS {
        let ac = a - b * &k;
        let c = &inp.q + k.transpose() * &inp.r * &k;
        let fail = RiccatiError::NotConverged { method: METHOD, iterations, last_change: prev_change };
        let mut p = solve_stein(&ac, &c).ok_or(fail.clone())?;
        symmetrize(&mut p);
        k = dare_eval(a, b, inp, &p).k.ok_or(fail)?;
        if let Some(prev) = &p_prev {
            let p_norm = norm1(&p);
            let change = if p_norm > 0.0 { norm1(&(&p - prev)) / p_norm } else { 0.0 };
            if change <= tol || (change < 1e-6 && change >= prev_change) {
                return Ok((p, iterations));
            }
            prev_change = change;
        }
        p_prev = Some(p);
    }
    Err(RiccatiError::NotConverged { method: METHOD, iterations: MAX_ITERATIONS, last_change: prev_change })
}
