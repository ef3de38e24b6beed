//! Plants: continuous-time models ẋ = f(x, u) with named states, actions and parameters.
//!
//! Every plant follows the crate's angle convention (see the crate docs): pendulum angles are
//! zero upright. States are plain `f64` slices in the order of [`Plant::states`]; the
//! integrators in [`integrate`] advance them without allocating.

pub mod cartpole;
pub mod diff_drive;
pub mod furuta;
pub mod integrate;
pub mod pendulum;

pub use cartpole::{CartPole, CartPoleParams};
pub use diff_drive::{DiffDrive, DiffDriveParams};
pub use furuta::{Furuta, FurutaParams};
pub use integrate::{IntegrationError, Integrator};
pub use pendulum::{Pendulum, PendulumParams};

use nalgebra::DMatrix;

/// The largest state dimension any plant may have; integrators keep their stages on the stack.
pub const MAX_STATE: usize = 8;

/// What kind of quantity a state variable is; angles are wrapped and observed as (sin, cos).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarKind {
    /// An angle in radians, periodic with period 2π.
    Angle,
    /// Any other (non-periodic) quantity.
    Linear,
}

/// A named state or action variable with its unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Variable {
    /// Short machine name, used as the CSV column header (`theta_dot`).
    pub name: &'static str,
    /// SI unit (`rad/s`).
    pub unit: &'static str,
    /// Angle or linear quantity.
    pub kind: VarKind,
    /// One-line human description.
    pub description: &'static str,
}

/// An equilibrium (x*, u*) with f(x*, u*) = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Equilibrium {
    /// The state x*.
    pub state: Vec<f64>,
    /// The action u*.
    pub action: Vec<f64>,
}

/// Invalid plant parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// A parameter is outside its physical range.
    #[error("parameter `{name}` = {value} is out of range: it must be {requirement}")]
    OutOfRange {
        /// Parameter name as in the parameter struct.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The rule it breaks ("> 0", "≥ 0", ...).
        requirement: &'static str,
    },
    /// The parameters make the plant's mass matrix singular.
    #[error("the mass matrix is singular (determinant {det:e}); {hint}")]
    SingularMassMatrix {
        /// Determinant at the upright state.
        det: f64,
        /// How to fix it.
        hint: &'static str,
    },
}

/// Checks that a parameter is finite and strictly positive.
pub(crate) fn require_positive(name: &'static str, value: f64) -> Result<(), PlantError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(PlantError::OutOfRange { name, value, requirement: "finite and > 0" })
    }
}

/// Checks that a parameter is finite and non-negative.
pub(crate) fn require_non_negative(name: &'static str, value: f64) -> Result<(), PlantError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(PlantError::OutOfRange { name, value, requirement: "finite and ≥ 0" })
    }
}

/// A continuous-time plant ẋ = f(x, u).
pub trait Plant: Send + Sync + std::fmt::Debug {
    /// Short name (`pendulum`, `cartpole`, `furuta`).
    fn name(&self) -> &'static str;
    /// The state variables, in state order.
    fn states(&self) -> &'static [Variable];
    /// The action (actuator) variables, in action order.
    fn actions(&self) -> &'static [Variable];
    /// Symmetric actuator limits: |u_i| ≤ limit_i, in the action's unit.
    fn action_limits(&self) -> Vec<f64>;
    /// Writes f(x, u) into `dx`. `x`, `u` and `dx` have the plant's dimensions.
    fn derivative(&self, x: &[f64], u: &[f64], dx: &mut [f64]);
    /// The upright (unstable) equilibrium the balance tasks and the LQR work around.
    fn upright(&self) -> Equilibrium;
    /// Total mechanical energy (kinetic + potential), for conservation checks and shaping.
    fn energy(&self, x: &[f64]) -> f64;
    /// A boxed copy (a controller that simulates the plant keeps its own).
    fn clone_box(&self) -> Box<dyn Plant>;
    /// Jacobians (∂f/∂x, ∂f/∂u) at (x, u). The default uses central differences with a step
    /// scaled to each coordinate; plants with closed forms override it.
    fn jacobians(&self, x: &[f64], u: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
        central_difference_jacobians(self, x, u)
    }
    /// State dimension.
    fn state_dim(&self) -> usize {
        self.states().len()
    }
    /// Action dimension.
    fn action_dim(&self) -> usize {
        self.actions().len()
    }
}

/// Central-difference Jacobians of `plant.derivative` at (x, u).
///
/// The step h = ε^(1/3)·max(1, |x_i|) balances truncation (O(h²)) against round-off (O(ε/h)),
/// which leaves about 1e-10 relative error for smooth plants.
pub fn central_difference_jacobians<P: Plant + ?Sized>(
    plant: &P,
    x: &[f64],
    u: &[f64],
) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = x.len();
    let m = u.len();
    let mut a = DMatrix::zeros(n, n);
    let mut b = DMatrix::zeros(n, m);
    let mut xp = x.to_vec();
    let mut up = u.to_vec();
    let mut fp = vec![0.0; n];
    let mut fm = vec![0.0; n];
    let cbrt_eps = f64::EPSILON.cbrt();
    for j in 0..n {
        let h = cbrt_eps * x[j].abs().max(1.0);
        xp[j] = x[j] + h;
        plant.derivative(&xp, u, &mut fp);
        xp[j] = x[j] - h;
        plant.derivative(&xp, u, &mut fm);
        xp[j] = x[j];
        for i in 0..n {
            a[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    for j in 0..m {
        let h = cbrt_eps * u[j].abs().max(1.0);
        up[j] = u[j] + h;
        plant.derivative(x, &up, &mut fp);
        up[j] = u[j] - h;
        plant.derivative(x, &up, &mut fm);
        up[j] = u[j];
        for i in 0..n {
            b[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    (a, b)
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(theta: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut w = theta.rem_euclid(two_pi);
    if w > std::f64::consts::PI {
        w -= two_pi;
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn wrap_angle_maps_into_half_open_interval() {
        assert_eq!(wrap_angle(0.0), 0.0);
        assert!((wrap_angle(PI) - PI).abs() < 1e-15);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-15);
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        assert!((wrap_angle(-7.0 * PI / 2.0) - PI / 2.0).abs() < 1e-12);
    }
}
