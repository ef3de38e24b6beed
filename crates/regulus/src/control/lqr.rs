//! Linear-quadratic regulators for a plant about its upright equilibrium, and the LQR as a
//! [`Policy`].
//!
//! Minimizing ∫ (x̃ᵀQx̃ + ũᵀRũ) dt (continuous) or Σ (x̃ₖᵀQx̃ₖ + ũₖᵀRũₖ) (discrete, the action
//! held over each step dt by zero-order hold) gives u = u* − K (x − x*). The discrete design
//! is the one that matches a controller sampled at the env's Δt; the thesis's MATLAB gain for
//! the pendulum (§3.3.1) is the discrete design at dt = 0.025 s.
//!
//! The policy reads the raw plant state, wraps every angle deviation to the nearest upright
//! (−π, π], and saturates at the actuator limit.

use super::linearize::{linearize, Linearization};
use super::riccati::{care, dare, RiccatiError, RiccatiSolution};
use crate::env::{Env, EnvError, Space};
use crate::plant::{wrap_angle, Equilibrium, Plant, VarKind};
use crate::policy::Policy;
use nalgebra::{Complex, DMatrix};

/// Continuous or discrete design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Design {
    /// CARE on the continuous linearization.
    Continuous,
    /// DARE on the zero-order-hold model with this step (seconds).
    Discrete {
        /// The sampling interval.
        dt: f64,
    },
}

impl Design {
    /// A discrete design at `dt` (default: the env's control interval `env_dt`) when
    /// `discrete`, else the continuous one.
    pub fn choose(discrete: bool, dt: Option<f64>, env_dt: f64) -> Self {
        if discrete {
            Design::Discrete { dt: dt.unwrap_or(env_dt) }
        } else {
            Design::Continuous
        }
    }
}

/// Why an LQR could not be designed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LqrError {
    /// The weights have the wrong length or invalid values.
    #[error("{0}")]
    Weights(String),
    /// The Riccati equation has no usable solution.
    #[error(transparent)]
    Riccati(#[from] RiccatiError),
    /// The env is not built on a plant (e.g. a Gymnasium port) or has no continuous actions.
    #[error("{0}")]
    Env(String),
}

/// A designed LQR: gain, Riccati solution and the model it came from.
#[derive(Debug, Clone)]
pub struct Lqr {
    /// The gain K (m×n) of u = u* − K (x − x*).
    pub k: DMatrix<f64>,
    /// The Riccati solution (P, residual, closed-loop eigenvalues).
    pub solution: RiccatiSolution,
    /// The linear model used.
    pub model: Linearization,
    /// Continuous or discrete.
    pub design: Design,
}

impl Lqr {
    /// Designs an LQR for `plant` about its upright equilibrium with diagonal weights.
    pub fn design(plant: &dyn Plant, q: &[f64], r: &[f64], design: Design) -> Result<Self, LqrError> {
        let (n, m) = (plant.state_dim(), plant.action_dim());
        if q.len() != n {
            return Err(LqrError::Weights(format!(
                "Q needs {n} diagonal weights for {} ({}), got {}",
                plant.name(),
                plant.states().iter().map(|v| v.name).collect::<Vec<_>>().join(", "),
                q.len()
            )));
        }
        if r.len() != m {
            return Err(LqrError::Weights(format!("R needs {m} diagonal weight(s), got {}", r.len())));
        }
        Self::design_full(
            plant,
            &DMatrix::from_diagonal(&q.into()),
            &DMatrix::from_diagonal(&r.into()),
            design,
        )
    }

    /// Designs an LQR with full weight matrices Q (n×n) and R (m×m).
    pub fn design_full(
        plant: &dyn Plant,
        q: &DMatrix<f64>,
        r: &DMatrix<f64>,
        design: Design,
    ) -> Result<Self, LqrError> {
        let continuous = linearize(plant, &plant.upright());
        let (model, solution) = match design {
            Design::Continuous => {
                let s = care(&continuous.a, &continuous.b, q, r)?;
                (continuous, s)
            }
            Design::Discrete { dt } => {
                if !(dt.is_finite() && dt > 0.0) {
                    return Err(LqrError::Weights(format!("the sampling interval dt = {dt} must be > 0")));
                }
                let discrete = continuous.discretize(dt);
                let s = dare(&discrete.a, &discrete.b, q, r)?;
                (discrete, s)
            }
        };
        Ok(Self { k: solution.k.clone(), solution, model, design })
    }

    /// Designs for an env built on a plant, with Q and R defaulting to the task's weights.
    pub fn for_env(
        env: &dyn Env,
        q: Option<&[f64]>,
        r: Option<&[f64]>,
        design: Design,
    ) -> Result<Self, LqrError> {
        let (plant, task) = match (env.plant(), env.task()) {
            (Some(p), Some(t)) => (p, t),
            _ => {
                return Err(LqrError::Env(format!(
                    "{} is not built on a regulus plant; use one of the *-balance or *-swingup envs",
                    env.id()
                )))
            }
        };
        Self::design(plant, q.unwrap_or(&task.q), r.unwrap_or(&task.r), design)
    }

    /// The closed-loop eigenvalues of A − BK (continuous: stable iff Re < 0; discrete: |λ| < 1).
    pub fn closed_loop_eigenvalues(&self) -> &[Complex<f64>] {
        &self.solution.closed_loop_eigenvalues
    }

    /// The spectral radius of the closed loop when this gain is applied with the action held
    /// over steps of `dt` (zero-order hold), as an env applies it; < 1 means stable.
    ///
    /// A continuous design is only a good sampled controller when its fastest closed-loop pole
    /// is slow against 1/dt: the Furuta pendulum's continuous design at the thesis's weights
    /// has a pole near −95 s⁻¹ and is unstable when sampled at 25 ms (radius ≈ 1.5), while its
    /// discrete design is stable by construction.
    pub fn sampled_spectral_radius(&self, dt: f64) -> f64 {
        let model = match self.design {
            Design::Continuous => self.model.discretize(dt),
            Design::Discrete { .. } => self.model.clone(),
        };
        let closed = &model.a - &model.b * &self.k;
        closed.complex_eigenvalues().iter().map(|l| l.norm()).fold(0.0, f64::max)
    }

    /// Whether the linear closed loop is asymptotically stable.
    pub fn is_stable(&self) -> bool {
        match self.design {
            Design::Continuous => self.closed_loop_eigenvalues().iter().all(|l| l.re < 0.0),
            Design::Discrete { .. } => self.closed_loop_eigenvalues().iter().all(|l| l.norm() < 1.0),
        }
    }
}

/// The LQR state feedback as a policy for an env with a `Box` action space in [-1, 1].
#[derive(Debug, Clone)]
pub struct LqrPolicy {
    k: DMatrix<f64>,
    equilibrium: Equilibrium,
    angles: Vec<bool>,
    limits: Vec<f64>,
    deviation: Vec<f64>,
    label: String,
}

impl LqrPolicy {
    /// A policy applying `lqr` to `plant` (whose actuator limits scale the action).
    pub fn new(lqr: &Lqr, plant: &dyn Plant) -> Self {
        let label = match lqr.design {
            Design::Continuous => "LQR".to_string(),
            Design::Discrete { dt } => format!("LQR (discrete, dt = {dt})"),
        };
        Self {
            k: lqr.k.clone(),
            equilibrium: plant.upright(),
            angles: plant.states().iter().map(|v| v.kind == VarKind::Angle).collect(),
            limits: plant.action_limits(),
            deviation: vec![0.0; plant.state_dim()],
            label,
        }
    }

    /// Designs the LQR for `env` (Q, R from its task unless given) and wraps it as a policy.
    pub fn for_env(
        env: &dyn Env,
        q: Option<&[f64]>,
        r: Option<&[f64]>,
        design: Design,
    ) -> Result<Self, LqrError> {
        if !matches!(env.action_space(), Space::Box { .. }) {
            return Err(LqrError::Env(format!(
                "{} has a discrete action space; the LQR needs continuous actions",
                env.id()
            )));
        }
        let lqr = Lqr::for_env(env, q, r, design)?;
        let plant = env.plant().expect("Lqr::for_env checked the plant");
        Ok(Self::new(&lqr, plant))
    }

    /// The physical control u = u* − K (x − x*), angles wrapped, saturated at the limits.
    pub fn control(&mut self, state: &[f64], u: &mut [f64]) {
        for (i, d) in self.deviation.iter_mut().enumerate() {
            let raw = state[i] - self.equilibrium.state[i];
            *d = if self.angles[i] { wrap_angle(raw) } else { raw };
        }
        for (j, uj) in u.iter_mut().enumerate() {
            let feedback: f64 = (0..self.deviation.len()).map(|i| self.k[(j, i)] * self.deviation[i]).sum();
            *uj = (self.equilibrium.action[j] - feedback).clamp(-self.limits[j], self.limits[j]);
        }
    }
}

impl Policy for LqrPolicy {
    fn name(&self) -> String {
        self.label.clone()
    }
    fn act(&mut self, _obs: &[f64], state: &[f64], action: &mut [f64]) -> Result<(), EnvError> {
        self.control(state, action);
        for (a, limit) in action.iter_mut().zip(&self.limits) {
            *a /= limit;
        }
        Ok(())
    }
}
