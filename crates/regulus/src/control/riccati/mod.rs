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

mod care;
mod checks;
mod dare;
mod error;
mod linalg;
mod refine;

pub use care::care;
pub use dare::dare;
pub use error::RiccatiError;

use checks::*;
use linalg::*;
use nalgebra::{Cholesky, Complex, DMatrix, Dyn, Schur, SymmetricEigen, SVD};
use refine::*;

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

#[cfg(test)]
mod tests {
    use super::linalg::project_hamiltonian;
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
