//! Steady-state Kalman gains (the LQR's dual, python-control's `lqe`/`dlqe`, MATLAB's `lqe`,
//! `dlqe` and `kalman`) and the time-varying discrete Kalman filter.
//!
//! For `x[k+1] = A x[k] + B u[k] + G w[k]`, `y[k] = C x[k] + v[k]`, with w ~ N(0, Qn) and
//! v ~ N(0, Rn) white and independent:
//!
//! ```text
//! P  = A P Aᵀ − A P Cᵀ (C P Cᵀ + Rn)⁻¹ C P Aᵀ + G Qn Gᵀ    the DARE on (Aᵀ, Cᵀ, G Qn Gᵀ, Rn)
//! M  = P Cᵀ (C P Cᵀ + Rn)⁻¹                               filter (innovation) gain
//! L  = A M                                                 predictor gain
//! Z  = P − M C P                                           a-posteriori error covariance
//! predictor  x̂[k+1|k] = A x̂[k|k−1] + B u[k] + L (y[k] − C x̂[k|k−1])
//! filter     x̂[k|k]   = x̂[k|k−1] + M (y[k] − C x̂[k|k−1])
//! ```
//!
//! P is the a-priori error covariance E[(x − x̂[k|k−1])(…)ᵀ], Z the a-posteriori one, and the
//! estimator's poles are eig(A − LC). The continuous filter (`lqe`) solves the CARE on the same
//! dual, A P + P Aᵀ − P Cᵀ Rn⁻¹ C P + G Qn Gᵀ = 0, with L = P Cᵀ Rn⁻¹ and poles eig(A − LC).
//! These are python-control's conventions (`dlqe` returns L, P and the poles; MATLAB's
//! `dlqe` returns M, P and Z).
//!
//! The Riccati equations are solved by [`super::riccati`]; what they would call an
//! unstabilizable (Aᵀ, Cᵀ) is reported here as what it means for an estimator: a mode that
//! the measurements cannot see.

use super::riccati::{care, dare, RiccatiError, RiccatiSolution};
use nalgebra::{Complex, DMatrix, DVector, SymmetricEigen};
use thiserror::Error;

/// Covariances count as symmetric when ‖M − Mᵀ‖_F ≤ this × ‖M‖_F (as the Riccati solvers).
const SYMMETRY_TOLERANCE: f64 = 1e-10;

/// Why Kalman gains could not be computed. Each message names the problem and the fix.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum KalmanError {
    /// A matrix has the wrong shape.
    #[error(
        "dimension mismatch: {matrix} is {}×{} but must be {}×{} (A is n×n, G is n×k, C is p×n, \
         Qn is k×k, Rn is p×p; n = rows of A, k = columns of G, p = rows of C)",
        .found.0, .found.1, .expected.0, .expected.1
    )]
    Shape {
        /// "A", "G", "C", "Qn" or "Rn".
        matrix: &'static str,
        /// (rows, columns) given.
        found: (usize, usize),
        /// (rows, columns) required.
        expected: (usize, usize),
    },
    /// A matrix holds a NaN or an infinity.
    #[error("{0} has a non-finite entry; every entry must be a finite number")]
    NonFinite(&'static str),
    /// A covariance is not symmetric beyond rounding.
    #[error(
        "{matrix} is not symmetric (‖{matrix} − {matrix}ᵀ‖_F / ‖{matrix}‖_F = {relative_asymmetry:.2e}); \
         a covariance matrix is symmetric — pass ({matrix} + {matrix}ᵀ)/2 or a diagonal"
    )]
    NotSymmetric {
        /// "Qn" or "Rn".
        matrix: &'static str,
        /// ‖M − Mᵀ‖_F / ‖M‖_F.
        relative_asymmetry: f64,
    },
    /// A covariance has a negative eigenvalue (Qn), or Rn is not positive definite.
    #[error("{matrix} is not a valid covariance: its smallest eigenvalue is {min_eigenvalue:.3e}; {need}")]
    Indefinite {
        /// "Qn" or "Rn".
        matrix: &'static str,
        /// Its smallest eigenvalue.
        min_eigenvalue: f64,
        /// What it must be.
        need: &'static str,
    },
    /// (A, C) is not detectable: a mode in the unstable region produces no output.
    #[error(
        "(A, C) is not detectable: the mode λ = {eigenvalue:.6} of A ({region}) does not show in \
         the measurements y = Cx, so no estimator can track it and its error would grow without \
         bound — measure a state this mode moves (add a row to C)"
    )]
    NotDetectable {
        /// The unobservable eigenvalue of A.
        eigenvalue: Complex<f64>,
        /// "Re λ ≥ 0" or "|λ| ≥ 1".
        region: &'static str,
    },
    /// The process noise does not reach a mode of A on the stability boundary.
    #[error(
        "the process noise G Qn Gᵀ does not excite the mode λ = {eigenvalue:.6} of A, which lies on \
         the {boundary}: there is no unique stabilizing filter — give that mode some process noise \
         (a positive entry of Qn on a state it moves)"
    )]
    Unexcited {
        /// The eigenvalue of A on the boundary.
        eigenvalue: Complex<f64>,
        /// "imaginary axis" or "unit circle".
        boundary: &'static str,
    },
    /// The dual Riccati equation could not be solved for another reason.
    #[error("the filter's Riccati equation (on the dual pair Aᵀ, Cᵀ): {0}")]
    Riccati(RiccatiError),
}

/// The steady-state discrete Kalman filter of `dlqe`.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteKalman {
    /// Predictor gain L = A M (n×p).
    pub l: DMatrix<f64>,
    /// Filter (innovation) gain M = P Cᵀ (C P Cᵀ + Rn)⁻¹ (n×p).
    pub m: DMatrix<f64>,
    /// A-priori error covariance P (n×n), the DARE's solution.
    pub p: DMatrix<f64>,
    /// A-posteriori error covariance Z = P − M C P (n×n).
    pub z: DMatrix<f64>,
    /// The estimator's poles eig(A − LC), sorted by real part, then imaginary part.
    pub poles: Vec<Complex<f64>>,
}

/// The steady-state continuous Kalman(-Bucy) filter of `lqe`.
#[derive(Debug, Clone, PartialEq)]
pub struct ContinuousKalman {
    /// Gain L = P Cᵀ Rn⁻¹ (n×p) of dx̂/dt = A x̂ + B u + L (y − C x̂).
    pub l: DMatrix<f64>,
    /// Error covariance P (n×n), the CARE's solution.
    pub p: DMatrix<f64>,
    /// The estimator's poles eig(A − LC), sorted by real part, then imaginary part.
    pub poles: Vec<Complex<f64>>,
}

/// Steady-state gains of the discrete Kalman filter (python-control's `dlqe(A, G, C, QN, RN)`).
///
/// # Errors
/// A [`KalmanError`] for wrong shapes, non-finite entries, non-symmetric or indefinite
/// covariances (Qn ⪰ 0, Rn ≻ 0), an undetectable (A, C), or process noise that misses a mode
/// on the unit circle.
pub fn dlqe(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    c: &DMatrix<f64>,
    qn: &DMatrix<f64>,
    rn: &DMatrix<f64>,
) -> Result<DiscreteKalman, KalmanError> {
    let (w, rn) = check(a, g, c, qn, rn)?;
    let s = dual(dare(&a.transpose(), &c.transpose(), &w, &rn), "|λ| ≥ 1", "unit circle (|λ| = 1)")?;
    let p = s.p;
    // The DARE's gain on the dual is (Rn + C P Cᵀ)⁻¹ C P Aᵀ = Lᵀ.
    let l = s.k.transpose();
    let innovation = c * &p * c.transpose() + &rn;
    let m = solve_right(&(&p * c.transpose()), &innovation);
    let mut z = &p - &m * c * &p;
    symmetrize(&mut z);
    let poles = eigenvalues(&(a - &l * c));
    Ok(DiscreteKalman { l, m, p, z, poles })
}

/// Steady-state gain of the continuous Kalman-Bucy filter (python-control's
/// `lqe(A, G, C, QN, RN)`).
///
/// # Errors
/// As [`dlqe`], with the imaginary axis as the stability boundary.
pub fn lqe(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    c: &DMatrix<f64>,
    qn: &DMatrix<f64>,
    rn: &DMatrix<f64>,
) -> Result<ContinuousKalman, KalmanError> {
    let (w, rn) = check(a, g, c, qn, rn)?;
    let s = dual(care(&a.transpose(), &c.transpose(), &w, &rn), "Re λ ≥ 0", "imaginary axis (Re λ = 0)")?;
    // The CARE's gain on the dual is Rn⁻¹ C P = Lᵀ.
    let l = s.k.transpose();
    let poles = eigenvalues(&(a - &l * c));
    Ok(ContinuousKalman { l, p: s.p, poles })
}

/// Checks the estimator's inputs; returns G Qn Gᵀ and the symmetrized Rn.
fn check(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    c: &DMatrix<f64>,
    qn: &DMatrix<f64>,
    rn: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, DMatrix<f64>), KalmanError> {
    let n = a.nrows();
    let (k, p) = (g.ncols(), c.nrows());
    if n == 0 {
        return Err(KalmanError::Shape { matrix: "A", found: a.shape(), expected: (1, 1) });
    }
    if p == 0 {
        return Err(KalmanError::Shape { matrix: "C", found: c.shape(), expected: (1, n) });
    }
    for (matrix, m, expected) in
        [("A", a, (n, n)), ("G", g, (n, k)), ("C", c, (p, n)), ("Qn", qn, (k, k)), ("Rn", rn, (p, p))]
    {
        if m.shape() != expected {
            return Err(KalmanError::Shape { matrix, found: m.shape(), expected });
        }
        if m.iter().any(|x| !x.is_finite()) {
            return Err(KalmanError::NonFinite(matrix));
        }
    }
    let qn = covariance("Qn", qn, false)?;
    let rn = covariance("Rn", rn, true)?;
    let mut w = g * qn * g.transpose();
    symmetrize(&mut w);
    Ok((w, rn))
}

/// The symmetric part of a covariance after checking it is one: positive semidefinite, or
/// positive definite with `definite`.
fn covariance(matrix: &'static str, m: &DMatrix<f64>, definite: bool) -> Result<DMatrix<f64>, KalmanError> {
    let norm = m.norm();
    let asym = (m - m.transpose()).norm();
    if asym > SYMMETRY_TOLERANCE * norm {
        return Err(KalmanError::NotSymmetric { matrix, relative_asymmetry: asym / norm });
    }
    let mut s = m.clone();
    symmetrize(&mut s);
    let eig = SymmetricEigen::new(s.clone()).eigenvalues;
    let (lo, hi) = eig.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| (l.min(x), h.max(x)));
    let bad =
        if definite { lo <= s.nrows() as f64 * f64::EPSILON * hi.abs() } else { lo < -1e-10 * hi.abs() };
    if bad {
        let need = if definite {
            "every measurement needs some noise (Rn ≻ 0) for the filter's gain to exist — use a positive diagonal"
        } else {
            "a process-noise covariance is positive semidefinite — use a non-negative diagonal"
        };
        return Err(KalmanError::Indefinite { matrix, min_eigenvalue: lo, need });
    }
    Ok(s)
}

/// Translates the dual equation's failures into the estimator's terms.
fn dual(
    solved: Result<RiccatiSolution, RiccatiError>,
    region: &'static str,
    boundary: &'static str,
) -> Result<RiccatiSolution, KalmanError> {
    solved.map_err(|e| match e {
        RiccatiError::NotStabilizable { eigenvalue, .. } => KalmanError::NotDetectable { eigenvalue, region },
        RiccatiError::NotDetectable { eigenvalue, .. } => KalmanError::Unexcited { eigenvalue, boundary },
        other => KalmanError::Riccati(other),
    })
}

/// X = B A⁻¹ for the symmetric positive definite A (C P Cᵀ + Rn).
fn solve_right(b: &DMatrix<f64>, a: &DMatrix<f64>) -> DMatrix<f64> {
    let chol = a.clone().cholesky().expect("C P Cᵀ + Rn is positive definite: Rn ≻ 0 and P ⪰ 0");
    chol.solve(&b.transpose()).transpose()
}

fn symmetrize(m: &mut DMatrix<f64>) {
    let t = m.transpose();
    *m += t;
    *m *= 0.5;
}

fn eigenvalues(m: &DMatrix<f64>) -> Vec<Complex<f64>> {
    let mut eigs: Vec<Complex<f64>> = m.complex_eigenvalues().iter().copied().collect();
    eigs.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
    eigs
}

/// The time-varying discrete Kalman filter, run online: [`KalmanFilter::update`] with each
/// measurement, then [`KalmanFilter::predict`] with the input applied. From any initial
/// covariance its gain converges to [`dlqe`]'s M (for a detectable, excited model).
#[derive(Debug, Clone, PartialEq)]
pub struct KalmanFilter {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
    w: DMatrix<f64>,
    rn: DMatrix<f64>,
    x: DVector<f64>,
    p: DMatrix<f64>,
    gain: DMatrix<f64>,
}

impl KalmanFilter {
    /// A filter for x[k+1] = A x + B u + G w, y = C x + v, starting from the a-priori estimate
    /// `x0` with covariance `p0`.
    ///
    /// # Errors
    /// As [`dlqe`]'s shape and covariance checks; also `B` must have n rows, and `x0` and `p0`
    /// must be n and n×n (`p0` a covariance).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        g: &DMatrix<f64>,
        c: &DMatrix<f64>,
        qn: &DMatrix<f64>,
        rn: &DMatrix<f64>,
        x0: &DVector<f64>,
        p0: &DMatrix<f64>,
    ) -> Result<Self, KalmanError> {
        let (w, rn) = check(a, g, c, qn, rn)?;
        let n = a.nrows();
        for (matrix, found, expected) in
            [("B", b.shape(), (n, b.ncols())), ("x0", (x0.len(), 1), (n, 1)), ("P0", p0.shape(), (n, n))]
        {
            if found != expected {
                return Err(KalmanError::Shape { matrix, found, expected });
            }
        }
        let p = covariance("P0", p0, false)?;
        Ok(Self {
            gain: DMatrix::zeros(n, c.nrows()),
            a: a.clone(),
            b: b.clone(),
            c: c.clone(),
            w,
            rn,
            x: x0.clone(),
            p,
        })
    }

    /// The measurement update x̂[k|k] = x̂[k|k−1] + M_k (y − C x̂[k|k−1]), with the Joseph form
    /// of the covariance update (it keeps P symmetric positive semidefinite in floating point).
    ///
    /// # Panics
    /// If `y` does not have one value per row of C.
    pub fn update(&mut self, y: &DVector<f64>) {
        assert_eq!(y.len(), self.c.nrows(), "KalmanFilter::update: y needs one value per row of C");
        let s = &self.c * &self.p * self.c.transpose() + &self.rn;
        self.gain = solve_right(&(&self.p * self.c.transpose()), &s);
        let innovation = y - &self.c * &self.x;
        self.x += &self.gain * innovation;
        let i_kc = DMatrix::identity(self.p.nrows(), self.p.nrows()) - &self.gain * &self.c;
        self.p = &i_kc * &self.p * i_kc.transpose() + &self.gain * &self.rn * self.gain.transpose();
        symmetrize(&mut self.p);
    }

    /// The time update x̂[k+1|k] = A x̂[k|k] + B u, P ← A P Aᵀ + G Qn Gᵀ.
    ///
    /// # Panics
    /// If `u` does not have one value per column of B.
    pub fn predict(&mut self, u: &DVector<f64>) {
        assert_eq!(u.len(), self.b.ncols(), "KalmanFilter::predict: u needs one value per column of B");
        self.x = &self.a * &self.x + &self.b * u;
        self.p = &self.a * &self.p * self.a.transpose() + &self.w;
        symmetrize(&mut self.p);
    }

    /// The time update of an extended Kalman filter: the prediction `x` of the nonlinear model
    /// and its transition Jacobian `a` at the last estimate, P ← a P aᵀ + G Qn Gᵀ.
    ///
    /// # Panics
    /// If the shapes differ from the filter's.
    pub fn predict_to(&mut self, x: DVector<f64>, a: &DMatrix<f64>) {
        assert_eq!((x.len(), a.shape()), (self.x.len(), self.p.shape()), "KalmanFilter::predict_to: shapes");
        self.x = x;
        self.p = a * &self.p * a.transpose() + &self.w;
        symmetrize(&mut self.p);
    }

    /// The estimate: a posteriori after [`KalmanFilter::update`], a priori after
    /// [`KalmanFilter::predict`].
    pub fn estimate(&self) -> &DVector<f64> {
        &self.x
    }

    /// Its error covariance (Z_k after an update, P_k after a prediction).
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.p
    }

    /// The gain M_k of the last update.
    pub fn gain(&self) -> &DMatrix<f64> {
        &self.gain
    }

    /// Restarts from the a-priori estimate `x0` with covariance `p0` (same shapes as before).
    ///
    /// # Panics
    /// If the shapes differ from the filter's.
    pub fn reset(&mut self, x0: &DVector<f64>, p0: &DMatrix<f64>) {
        assert_eq!((x0.len(), p0.shape()), (self.x.len(), self.p.shape()), "KalmanFilter::reset: shapes");
        self.x = x0.clone();
        self.p = p0.clone();
        symmetrize(&mut self.p);
    }
}
