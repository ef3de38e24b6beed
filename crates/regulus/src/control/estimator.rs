//! A steady-state Kalman estimator designed for an env's plant: which states a sensor
//! measures, the noise covariances, and the plant's linear model about upright (continuous,
//! or zero-order hold at the control interval) — what `regulus lqe`, Python's `regulus.lqe`
//! and the LQG policy share.
//!
//! The process noise enters every state (G = I) with the diagonal covariance Qn; each measured
//! state is read with independent noise of variance Rn. A single value of either is used for
//! every state or every measurement.

use super::kalman::{dlqe, lqe, ContinuousKalman, DiscreteKalman, KalmanError};
use super::linearize::{linearize, Linearization};
use super::lqr::Design;
use crate::env::Env;
use crate::plant::Plant;
use nalgebra::{DMatrix, DVector};
use thiserror::Error;

/// Why an estimator could not be designed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EstimatorError {
    /// The env has no plant model to design from.
    #[error("{0}")]
    Env(String),
    /// The measured states or the noise levels are wrong.
    #[error("{0}")]
    Settings(String),
    /// The Kalman gains do not exist for this model.
    #[error(transparent)]
    Kalman(#[from] KalmanError),
    /// The regulator of an LQG does not exist for this model.
    #[error(transparent)]
    Lqr(#[from] super::lqr::LqrError),
}

/// The steady-state gains, continuous or discrete.
#[derive(Debug, Clone, PartialEq)]
pub enum Gains {
    /// `lqe` on the continuous model.
    Continuous(ContinuousKalman),
    /// `dlqe` on the zero-order-hold model.
    Discrete(DiscreteKalman),
}

impl Gains {
    /// The predictor gain L.
    pub fn l(&self) -> &DMatrix<f64> {
        match self {
            Gains::Continuous(k) => &k.l,
            Gains::Discrete(k) => &k.l,
        }
    }

    /// The (a-priori) error covariance P.
    pub fn p(&self) -> &DMatrix<f64> {
        match self {
            Gains::Continuous(k) => &k.p,
            Gains::Discrete(k) => &k.p,
        }
    }

    /// The estimator's poles eig(A − LC).
    pub fn poles(&self) -> &[nalgebra::Complex<f64>] {
        match self {
            Gains::Continuous(k) => &k.poles,
            Gains::Discrete(k) => &k.poles,
        }
    }
}

/// A Kalman estimator for a plant's linear model and a set of measured states.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantEstimator {
    /// The model the gains are for (continuous, or discrete with its dt).
    pub model: Linearization,
    /// The measured states' names, in the order of the rows of C.
    pub measured: Vec<String>,
    /// The measurement matrix C (one row per measured state, a single 1).
    pub c: DMatrix<f64>,
    /// The process-noise covariance Qn on the states (G = I).
    pub qn: DMatrix<f64>,
    /// The measurement-noise covariance Rn.
    pub rn: DMatrix<f64>,
    /// The steady-state gains.
    pub gains: Gains,
}

/// `values` with one value broadcast to `n`, or as given when there are `n` of them.
pub(crate) fn diagonal(
    what: &str,
    values: &[f64],
    n: usize,
    of: &str,
) -> Result<DMatrix<f64>, EstimatorError> {
    let v: Vec<f64> = match values.len() {
        1 => vec![values[0]; n],
        k if k == n => values.to_vec(),
        k => {
            return Err(EstimatorError::Settings(format!(
                "{what} needs one value per {of} ({n}) or a single value for all, got {k}"
            )))
        }
    };
    if let Some(bad) = v.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
        return Err(EstimatorError::Settings(format!(
            "{what} = {bad}: a noise variance must be a finite number ≥ 0"
        )));
    }
    Ok(DMatrix::from_diagonal(&DVector::from_vec(v)))
}

impl PlantEstimator {
    /// Designs the estimator for `plant` about its upright equilibrium: `measure` names the
    /// measured states (as the plant names them), `qn` and `rn` the noise variances.
    pub fn design(
        plant: &dyn Plant,
        measure: &[String],
        qn: &[f64],
        rn: &[f64],
        design: Design,
    ) -> Result<Self, EstimatorError> {
        let names: Vec<&str> = plant.states().iter().map(|v| v.name).collect();
        if measure.is_empty() {
            return Err(EstimatorError::Settings(format!(
                "name the measured states (e.g. --measure {}); {} has {}",
                names.first().copied().unwrap_or("x"),
                plant.name(),
                names.join(", ")
            )));
        }
        let n = names.len();
        let mut c = DMatrix::zeros(measure.len(), n);
        for (row, m) in measure.iter().enumerate() {
            let Some(i) = names.iter().position(|s| s == m) else {
                return Err(EstimatorError::Settings(format!(
                    "{} has no state `{m}`; its states are {}",
                    plant.name(),
                    names.join(", ")
                )));
            };
            if measure[..row].contains(m) {
                return Err(EstimatorError::Settings(format!(
                    "`{m}` is measured twice; name each state once"
                )));
            }
            c[(row, i)] = 1.0;
        }
        let qn = diagonal("Qn", qn, n, "state")?;
        let rn = diagonal("Rn", rn, measure.len(), "measured state")?;
        let continuous = linearize(plant, &plant.upright());
        let g = DMatrix::identity(n, n);
        let (model, gains) = match design {
            Design::Continuous => {
                let k = lqe(&continuous.a, &g, &c, &qn, &rn)?;
                (continuous, Gains::Continuous(k))
            }
            Design::Discrete { dt } => {
                if !(dt.is_finite() && dt > 0.0) {
                    return Err(EstimatorError::Settings(format!(
                        "the sampling interval dt = {dt} must be > 0"
                    )));
                }
                let model = continuous.discretize(dt);
                let k = dlqe(&model.a, &g, &c, &qn, &rn)?;
                (model, Gains::Discrete(k))
            }
        };
        Ok(Self { model, measured: measure.to_vec(), c, qn, rn, gains })
    }

    /// [`PlantEstimator::design`] for an env built on a plant.
    pub fn for_env(
        env: &dyn Env,
        measure: &[String],
        qn: &[f64],
        rn: &[f64],
        design: Design,
    ) -> Result<Self, EstimatorError> {
        let plant = env.plant().ok_or_else(|| {
            EstimatorError::Env(format!(
                "{} is not built on a regulus plant; use one of the *-balance or *-swingup envs",
                env.id()
            ))
        })?;
        Self::design(plant, measure, qn, rn, design)
    }
}
