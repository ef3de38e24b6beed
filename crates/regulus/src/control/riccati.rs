//! Algebraic Riccati equations: the continuous (CARE) and the discrete (DARE) one.
//!
//! # Equations
//! For A ∈ ℝⁿˣⁿ, B ∈ ℝⁿˣᵐ, Q = Qᵀ ⪰ 0 (n×n) and R = Rᵀ ≻ 0 (m×m), with G = B R⁻¹ Bᵀ:
//!
//! ```text
//! CARE:  AᵀP + PA − PBR⁻¹BᵀP + Q = 0,                 K = R⁻¹BᵀP,            A − BK Hurwitz
//! DARE:  AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q = 0,     K = (R + BᵀPB)⁻¹BᵀPA,  ρ(A − BK) < 1
//! ```
//!
//! Both solvers return the unique *stabilizing* solution P = Pᵀ ⪰ 0: the one whose gain K
//! makes the closed loop A − BK stable. It is the cost-to-go matrix of the infinite-horizon
//! LQR, J = xᵀPx, with u = −Kx. It exists if and only if (A, B) is stabilizable and (A, Q) has
//! no unobservable mode on the stability boundary (Re λ = 0, resp. |λ| = 1); both are checked
//! before solving (PBH tests, see [`RiccatiError::NotStabilizable`] and
//! [`RiccatiError::NotDetectable`]). A mode of A that is unstable and unobservable through Q is
//! allowed: the stabilizing solution still exists and is unique, it is simply not the only
//! positive semidefinite solution (SciPy returns the same one).
//!
//! # Methods
//! **CARE — matrix sign function** (Roberts 1971/1980; Laub, "A Schur method for solving
//! algebraic Riccati equations", IEEE TAC 24, 1979, for the invariant-subspace formulation;
//! Byers, "Solving the algebraic Riccati equation with the matrix sign function", Linear Algebra
//! Appl. 85, 1987, for the scaled, structure-preserving iteration):
//! 1. Form the Hamiltonian H = [[A, −G], [−Q, −Aᵀ]]. Its stable invariant subspace is spanned
//!    by [I; P].
//! 2. Newton iteration Z₀ = H, Z_{k+1} = (Z_k / c_k + c_k Z_k⁻¹) / 2 with determinant scaling
//!    c_k = |det Z_k|^{1/2n} while the iterates move by more than 1%, unscaled after that. Each
//!    iterate is projected back onto the Hamiltonian matrices (J Z symmetric), the structure
//!    the exact iteration preserves (Byers 1987). Z_k → W = sign(H).
//! 3. W + I annihilates the stable subspace, so (W + I)[I; P] = 0, i.e. the overdetermined,
//!    consistent system [W₁₂; W₂₂ + I] P = −[W₁₁ + I; W₂₁], solved by least squares (QR).
//!
//! **DARE — structure-preserving doubling algorithm** (Chu, Fan, Lin, Wang, "Structure-preserving
//! algorithms for periodic discrete-time algebraic Riccati equations", Int. J. Control 77, 2004;
//! Chu, Fan, Lin, "A structure-preserving doubling algorithm for continuous-time algebraic
//! Riccati equations", Linear Algebra Appl. 396, 2005; Lin & Xu, "Convergence analysis of
//! structure-preserving doubling algorithms for Riccati-type matrix equations", SIAM J. Matrix
//! Anal. Appl. 28, 2006): with A₀ = A, G₀ = G, H₀ = Q,
//!
//! ```text
//! W_k     = I + G_k H_k
//! A_{k+1} = A_k W_k⁻¹ A_k
//! G_{k+1} = G_k + A_k W_k⁻¹ G_k A_kᵀ
//! H_{k+1} = H_k + A_kᵀ H_k W_k⁻¹ A_k        H_k → P quadratically (error ~ ρ(A − BK)^{2^k})
//! ```
//! W_k is always invertible (G_k, H_k ⪰ 0 ⇒ the eigenvalues of G_k H_k are ≥ 0).
//! SDA's convergence proof needs (A, Q) detectable; when Q misses an unstable mode it can stop
//! at a non-stabilizing solution (with Q = 0, H_k = 0 throughout). Then SDA is run on Q + δI
//! (δ = ‖Q‖_F, or 1 for Q = 0), whose gain is stabilizing, and Hewer's Newton iteration from that
//! gain converges to the stabilizing solution of the original equation (Hewer 1971).
//!
//! **Refinement** — at most [`MAX_REFINEMENT_STEPS`] Newton steps in defect-correction form:
//! Kleinman (1968) for the CARE, A_cᵀ ΔP + ΔP A_c = −Res(P); Hewer (1971) for the DARE,
//! A_cᵀ ΔP A_c − ΔP = −Res(P); with A_c = A − BK(P). A step is kept only if it lowers the
//! residual, so refinement never makes an answer worse.
//!
//! **Acceptance** — a result is returned only if A − BK is stable and the relative residual is
//! at most [`ACCEPT_RELATIVE_RESIDUAL`]; otherwise an error says why. A wrong gain is never
//! returned.

use nalgebra::{Cholesky, Complex, DMatrix, Dyn, Schur, SymmetricEigen, SVD};
use thiserror::Error;

/// The largest number of sign-function (CARE) or doubling (DARE) iterations before giving up.
/// Both converge quadratically; well-posed problems need 5–15.
pub const MAX_ITERATIONS: usize = 100;

/// The most Newton (Kleinman / Hewer) refinement steps taken after the direct method.
pub const MAX_REFINEMENT_STEPS: usize = 2;

/// The largest relative residual (see [`RiccatiSolution::relative_residual`]) an answer may have:
/// √ε. Well-posed problems reach ~1e-15; above √ε more than half of f64's digits were lost.
pub const ACCEPT_RELATIVE_RESIDUAL: f64 = 1.5e-8;

/// Q and R count as symmetric when ‖M − Mᵀ‖_F ≤ this × ‖M‖_F; they are then symmetrized.
pub const SYMMETRY_TOLERANCE: f64 = 1e-10;

/// Q counts as positive semidefinite when λ_min(Q) ≥ −this × ‖Q‖₂ (rounding in Q = CᵀC).
pub const PSD_TOLERANCE: f64 = 1e-10;

/// An eigenvalue λ of A within this (relative to ‖A‖_F for the CARE, absolute for |λ| in the
/// DARE) of the stability boundary counts as on it for the PBH tests. It is √ε: a defective
/// eigenvalue is only computable to about that accuracy.
pub const BOUNDARY_TOLERANCE: f64 = 1.5e-8;

/// The PBH rank test declares rank loss when the smallest singular value of [A − λI, B̃]
/// (resp. [A − λI; C̃]) is at most this × the norm of the stacked matrix. B̃ = B L⁻ᵀ with
/// R = LLᵀ and C̃ᵀC̃ = Q, so rescaling an input together with its cost leaves the test unchanged.
pub const PBH_TOLERANCE: f64 = 1e-9;

/// Continuous or discrete time: which Riccati equation, and which stability region.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeDomain {
    /// ẋ = Ax + Bu; stable means Re λ < 0 (CARE).
    Continuous,
    /// x_{k+1} = Ax_k + Bu_k; stable means |λ| < 1 (DARE).
    Discrete,
}

impl TimeDomain {
    fn unstable_region(self) -> &'static str {
        match self {
            TimeDomain::Continuous => "Re λ ≥ 0",
            TimeDomain::Discrete => "|λ| ≥ 1",
        }
    }

    fn boundary(self) -> &'static str {
        match self {
            TimeDomain::Continuous => "imaginary axis (Re λ = 0)",
            TimeDomain::Discrete => "unit circle (|λ| = 1)",
        }
    }
}

impl std::fmt::Display for TimeDomain {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            TimeDomain::Continuous => "continuous-time (CARE)",
            TimeDomain::Discrete => "discrete-time (DARE)",
        })
    }
}

/// The stabilizing solution of a Riccati equation, with the LQR gain and accuracy figures.
#[derive(Debug, Clone, PartialEq)]
pub struct RiccatiSolution {
    /// P = Pᵀ ⪰ 0, n×n: the stabilizing solution (LQR cost-to-go xᵀPx).
    pub p: DMatrix<f64>,
    /// K, m×n, for u = −Kx: R⁻¹BᵀP (continuous) or (R + BᵀPB)⁻¹BᵀPA (discrete).
    pub k: DMatrix<f64>,
    /// ‖Res(P)‖_F, the Frobenius norm of the left-hand side of the equation at the returned P
    /// (computed with the symmetrized Q and R).
    pub residual: f64,
    /// The residual relative to the size of the terms it is made of:
    /// ‖Res‖_F / (‖Q‖_F + 2‖AᵀP‖_F + ‖PGP‖_F) for the CARE and
    /// ‖Res‖_F / (‖Q‖_F + ‖P‖_F + ‖AᵀPA‖_F + ‖AᵀPB(R + BᵀPB)⁻¹BᵀPA‖_F) for the DARE
    /// (G = BR⁻¹Bᵀ); 0 when every term is 0. A backward-stable solver reaches a small multiple
    /// of 1e-16; it is invariant under scaling Q and R together.
    pub relative_residual: f64,
    /// ‖Res‖_F / ‖P‖_F (∞ when P = 0 but Res ≠ 0), for comparison with tools that report it.
    pub residual_over_p: f64,
    /// The eigenvalues of A − BK, sorted by real part, then imaginary part.
    pub closed_loop_eigenvalues: Vec<Complex<f64>>,
    /// Sign-function (CARE) or doubling (DARE) iterations taken.
    pub iterations: usize,
    /// Newton refinement steps kept (0 when none lowered the residual).
    pub refinement_steps: usize,
}

/// Why a Riccati equation could not be solved. Each message names the problem and what to
/// change.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum RiccatiError {
    /// A is 0×0: there is no state to control.
    #[error("A is 0×0: a Riccati equation needs at least one state")]
    Empty,
    /// A matrix has the wrong shape. A is n×n and fixes n; B is n×m and fixes m; Q is n×n and
    /// R is m×m.
    #[error(
        "dimension mismatch: {matrix} is {}×{} but must be {}×{} \
         (A is n×n, B is n×m, Q is n×n, R is m×m; n = rows of A, m = columns of B)",
        .found.0, .found.1, .expected.0, .expected.1
    )]
    DimensionMismatch {
        /// "A", "B", "Q" or "R".
        matrix: &'static str,
        /// (rows, columns) given.
        found: (usize, usize),
        /// (rows, columns) required.
        expected: (usize, usize),
    },
    /// A matrix has a NaN or infinite entry.
    #[error("{matrix} has a non-finite entry ({value}) at row {row}, column {col}")]
    NonFinite {
        /// "A", "B", "Q" or "R".
        matrix: &'static str,
        /// Row of the first such entry.
        row: usize,
        /// Column of the first such entry.
        col: usize,
        /// The entry.
        value: f64,
    },
    /// Q or R is not symmetric beyond rounding ([`SYMMETRY_TOLERANCE`]).
    #[error(
        "{matrix} is not symmetric: ‖{matrix} − {matrix}ᵀ‖_F / ‖{matrix}‖_F = {relative_asymmetry:.2e} \
         (at most {SYMMETRY_TOLERANCE:.0e} is taken as rounding); a quadratic cost only depends on \
         the symmetric part, so pass ({matrix} + {matrix}ᵀ)/2"
    )]
    NotSymmetric {
        /// "Q" or "R".
        matrix: &'static str,
        /// ‖M − Mᵀ‖_F / ‖M‖_F.
        relative_asymmetry: f64,
    },
    /// R is not (numerically) positive definite.
    #[error(
        "R is not symmetric positive definite: its eigenvalues range from {min_eigenvalue:.3e} to \
         {max_eigenvalue:.3e}; every input needs a positive cost (R ≻ 0) for the optimal gain to \
         exist — make R positive definite (e.g. a positive diagonal)"
    )]
    RNotPositiveDefinite {
        /// Smallest eigenvalue of (R + Rᵀ)/2.
        min_eigenvalue: f64,
        /// Largest eigenvalue of (R + Rᵀ)/2.
        max_eigenvalue: f64,
    },
    /// Q has a negative eigenvalue beyond rounding ([`PSD_TOLERANCE`]).
    #[error(
        "Q is not symmetric positive semidefinite: its smallest eigenvalue is {min_eigenvalue:.3e} \
         (largest {max_eigenvalue:.3e}); a state cost must never be negative — use Q = CᵀC or a \
         non-negative diagonal"
    )]
    QNotPositiveSemidefinite {
        /// Smallest eigenvalue of (Q + Qᵀ)/2.
        min_eigenvalue: f64,
        /// Largest eigenvalue of (Q + Qᵀ)/2.
        max_eigenvalue: f64,
    },
    /// (A, B) is not stabilizable: a mode of A in the unstable region is not reachable from B
    /// (PBH: rank [A − λI, B] < n).
    #[error(
        "(A, B) is not stabilizable ({domain}): the mode λ = {eigenvalue:.6} of A ({}) cannot be \
         moved by the inputs (PBH test: smallest singular value of [A − λI, B] is {relative_singular_value:.2e} \
         of its norm); no gain stabilizes it — add or re-place an actuator that acts on this mode, \
         or remove the mode from the model if it is not real",
        .domain.unstable_region()
    )]
    NotStabilizable {
        /// Which equation was asked for.
        domain: TimeDomain,
        /// The uncontrollable eigenvalue of A.
        eigenvalue: Complex<f64>,
        /// σ_min([A − λI, B̃]) / ‖[A, B̃]‖_F, with B̃ = B L⁻ᵀ, R = LLᵀ.
        relative_singular_value: f64,
    },
    /// (A, Q) has an unobservable mode on the stability boundary: the Hamiltonian (or
    /// symplectic) pencil has an eigenvalue on the boundary, no solution is stabilizing and
    /// the non-stabilizing ones are not unique.
    #[error(
        "(A, Q) is not detectable on the {}: the mode λ = {eigenvalue:.6} of A is not seen by the \
         state cost Q (PBH test: smallest singular value of [A − λI; Q^½] is {relative_singular_value:.2e} \
         of its norm), so the LQR has no reason to stabilize it and no stabilizing Riccati solution \
         exists — put weight on this mode in Q",
        .domain.boundary()
    )]
    NotDetectable {
        /// Which equation was asked for.
        domain: TimeDomain,
        /// The unobservable eigenvalue of A on the boundary.
        eigenvalue: Complex<f64>,
        /// σ_min([A − λI; C̃]) / ‖[A; C̃]‖_F, with C̃ᵀC̃ = Q.
        relative_singular_value: f64,
    },
    /// An iteration did not converge within its limit.
    #[error(
        "the {method} did not converge in {iterations} iterations (last relative change \
         {last_change:.2e}); the problem is too ill-conditioned — typically a mode that is nearly \
         uncontrollable, or nearly unobservable on the stability boundary, or states and inputs \
         scaled very differently: rescale them to comparable magnitudes or strengthen Q on the \
         weak mode"
    )]
    NotConverged {
        /// What was iterating.
        method: &'static str,
        /// Iterations taken.
        iterations: usize,
        /// ‖X_k − X_{k−1}‖₁ / ‖X_k‖₁ at the last iterate (NaN when the iterate became singular).
        last_change: f64,
    },
    /// The computed gain does not stabilize the closed loop (numerically ill-posed problem).
    #[error(
        "the computed {domain} solution is not stabilizing: A − BK has the eigenvalue \
         {eigenvalue:.6} ({}); the problem is too ill-conditioned to solve in f64 — rescale states \
         and inputs, or strengthen Q and R on the weak modes",
        .domain.unstable_region()
    )]
    NotStabilizing {
        /// Which equation was asked for.
        domain: TimeDomain,
        /// The closed-loop eigenvalue outside the stable region.
        eigenvalue: Complex<f64>,
    },
    /// The computed solution satisfies the equation too poorly to be trusted.
    #[error(
        "the computed {domain} solution is inaccurate: relative residual {relative_residual:.2e} \
         exceeds {ACCEPT_RELATIVE_RESIDUAL:.1e}; the problem is too ill-conditioned to solve in f64 \
         — rescale states and inputs to comparable magnitudes"
    )]
    Inaccurate {
        /// Which equation was asked for.
        domain: TimeDomain,
        /// The relative residual reached (see [`RiccatiSolution::relative_residual`]).
        relative_residual: f64,
    },
}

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
fn sda(a: &DMatrix<f64>, g: &DMatrix<f64>, h0: &DMatrix<f64>) -> Result<(DMatrix<f64>, usize), RiccatiError> {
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
fn hewer(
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

/// Whether P's gain stabilizes the loop and P satisfies the equation to the acceptance bound.
fn is_acceptable(domain: TimeDomain, a: &DMatrix<f64>, b: &DMatrix<f64>, eval: &Eval) -> bool {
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
fn residual_accepted(relative_residual: f64) -> bool {
    relative_residual <= ACCEPT_RELATIVE_RESIDUAL
}

fn is_stable(domain: TimeDomain, l: Complex<f64>) -> bool {
    match domain {
        TimeDomain::Continuous => l.re < 0.0,
        TimeDomain::Discrete => l.norm() < 1.0,
    }
}

// ---------------------------------------------------------------------------------------------
// Input checks
// ---------------------------------------------------------------------------------------------

/// Validated inputs: symmetrized Q and R, and the factors the solvers and PBH tests share.
struct Inputs {
    n: usize,
    q: DMatrix<f64>,
    r: DMatrix<f64>,
    /// R = LLᵀ.
    r_chol: Cholesky<f64, Dyn>,
    /// B L⁻ᵀ, so that G = BR⁻¹Bᵀ = B̃B̃ᵀ.
    b_tilde: DMatrix<f64>,
}

fn check_inputs(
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

fn indexed(m: &DMatrix<f64>) -> impl Iterator<Item = ((usize, usize), &f64)> {
    let rows = m.nrows().max(1);
    m.iter().enumerate().map(move |(i, x)| ((i % rows, i / rows), x))
}

fn symmetric_part(name: &'static str, m: &DMatrix<f64>) -> Result<DMatrix<f64>, RiccatiError> {
    let norm = m.norm();
    let asym = (m - m.transpose()).norm();
    if asym > SYMMETRY_TOLERANCE * norm {
        return Err(RiccatiError::NotSymmetric { matrix: name, relative_asymmetry: asym / norm });
    }
    let mut s = m.clone();
    symmetrize(&mut s);
    Ok(s)
}

fn sym_eigenvalues(m: &DMatrix<f64>) -> Result<Vec<f64>, RiccatiError> {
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

fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)))
}

/// Eigenvalues of a real square matrix, sorted by (re, im).
fn eigenvalues(m: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, RiccatiError> {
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

fn smallest_singular_value(m: DMatrix<Complex<f64>>) -> Result<f64, RiccatiError> {
    let svd = SVD::try_new(m, false, false, f64::EPSILON, 10_000).ok_or(RiccatiError::NotConverged {
        method: "singular value decomposition (PBH test)",
        iterations: 10_000,
        last_change: f64::NAN,
    })?;
    Ok(svd.singular_values.iter().copied().fold(f64::INFINITY, f64::min))
}

// ---------------------------------------------------------------------------------------------
// Residuals, gains, refinement
// ---------------------------------------------------------------------------------------------

/// The gain, residual matrix and residual figures at one P.
struct Eval {
    k: Option<DMatrix<f64>>,
    res: DMatrix<f64>,
    residual: f64,
    relative_residual: f64,
}

impl Eval {
    fn closed_loop(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> Option<DMatrix<f64>> {
        self.k.as_ref().map(|k| a - b * k)
    }
}

fn relative(residual: f64, scale: f64) -> f64 {
    if scale > 0.0 {
        residual / scale
    } else if residual == 0.0 {
        0.0
    } else {
        f64::INFINITY
    }
}

/// Res = AᵀP + PA − PGP + Q, K = R⁻¹BᵀP.
fn care_eval(a: &DMatrix<f64>, inp: &Inputs, p: &DMatrix<f64>) -> Eval {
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
fn dare_eval(a: &DMatrix<f64>, b: &DMatrix<f64>, inp: &Inputs, p: &DMatrix<f64>) -> Eval {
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
const KRONECKER_MAX: usize = 12;

/// X with A_cᵀX + XA_c + C = 0 (A_c Hurwitz), or None if that fails numerically.
fn solve_lyapunov(ac: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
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
fn solve_stein(ac: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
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
fn finish(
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

// ---------------------------------------------------------------------------------------------
// Small helpers
// ---------------------------------------------------------------------------------------------

fn symmetrize(m: &mut DMatrix<f64>) {
    let t = m.transpose();
    *m += t;
    *m *= 0.5;
}

fn norm1(a: &DMatrix<f64>) -> f64 {
    a.column_iter().map(|c| c.iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max)
}

/// Z ← the nearest Hamiltonian matrix: Z₁₂ and Z₂₁ symmetric, Z₂₂ = −Z₁₁ᵀ.
fn project_hamiltonian(z: &mut DMatrix<f64>, n: usize) {
    let z11 = z.view((0, 0), (n, n)).clone_owned();
    let z22 = z.view((n, n), (n, n)).clone_owned();
    let e = (z11 - z22.transpose()) * 0.5;
    z.view_mut((n, n), (n, n)).copy_from(&(-e.transpose()));
    z.view_mut((0, 0), (n, n)).copy_from(&e);
    for (r0, c0) in [(0, n), (n, 0)] {
        let mut blk = z.view((r0, c0), (n, n)).clone_owned();
        symmetrize(&mut blk);
        z.view_mut((r0, c0), (n, n)).copy_from(&blk);
    }
}

/// The least-squares solution of the full-column-rank system M X = R (M tall), by Householder
/// QR; None when M is numerically rank-deficient.
fn least_squares(m: DMatrix<f64>, rhs: DMatrix<f64>) -> Option<DMatrix<f64>> {
    let scale = m.norm();
    let qr = m.qr();
    let r = qr.r();
    let min_diag = r.diagonal().iter().fold(f64::INFINITY, |a, x| a.min(x.abs()));
    if min_diag.is_nan() || min_diag <= f64::EPSILON * scale {
        return None;
    }
    let qtb = qr.q().transpose() * rhs;
    let x = r.solve_upper_triangular(&qtb)?;
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_care_closed_form() {
        // 2ap − p²b²/r + q = 0 ⇒ p = r(a + √(a² + b²q/r))/b².
        let (a, b, q, r) = (0.7_f64, 1.3_f64, 2.0_f64, 0.5_f64);
        let want = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
        let m = |x| DMatrix::from_element(1, 1, x);
        let sol = care(&m(a), &m(b), &m(q), &m(r)).unwrap();
        assert!((sol.p[(0, 0)] - want).abs() <= 4.0 * f64::EPSILON * want);
    }

    #[test]
    fn hamiltonian_projection_is_idempotent_on_hamiltonians() {
        let mut z = DMatrix::from_row_slice(
            4,
            4,
            &[1.0, 2.0, 5.0, 6.0, 3.0, 4.0, 6.0, 7.0, 8.0, 9.0, -1.0, -3.0, 9.0, 1.0, -2.0, -4.0],
        );
        let before = z.clone();
        project_hamiltonian(&mut z, 2);
        assert_eq!(z, before);
    }
}
