//! Why a Riccati equation could not be solved.

use super::{TimeDomain, ACCEPT_RELATIVE_RESIDUAL, SYMMETRY_TOLERANCE};
use nalgebra::Complex;
use thiserror::Error;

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
    /// Q has a negative eigenvalue beyond rounding ([`super::PSD_TOLERANCE`]).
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
        /// The relative residual reached (see [`super::RiccatiSolution::relative_residual`]).
        relative_residual: f64,
    },
}
