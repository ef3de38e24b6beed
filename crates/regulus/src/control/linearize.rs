//! Linearization of a plant about an equilibrium, in continuous time and, by zero-order hold,
//! in discrete time.
//!
//! Continuous: δẋ = A δx + B δu with A = ∂f/∂x, B = ∂f/∂u at (x*, u*).
//! Discrete (the action held over each interval dt, as the envs do):
//! exp(dt · [A B; 0 0]) = [A_d B_d; 0 I], so A_d = e^{A dt} and B_d = ∫₀^dt e^{Aτ} dτ B.

use super::expm::expm;
use crate::plant::{Equilibrium, Plant};
use nalgebra::DMatrix;

/// A linear model about an equilibrium.
#[derive(Debug, Clone, PartialEq)]
pub struct Linearization {
    /// State matrix (continuous A, or discrete A_d).
    pub a: DMatrix<f64>,
    /// Input matrix (continuous B, or discrete B_d).
    pub b: DMatrix<f64>,
    /// The equilibrium linearized about.
    pub equilibrium: Equilibrium,
    /// `None` for continuous time, `Some(dt)` for a zero-order-hold model with step dt.
    pub dt: Option<f64>,
}

/// The continuous-time (A, B) of `plant` at `equilibrium`.
pub fn linearize(plant: &dyn Plant, equilibrium: &Equilibrium) -> Linearization {
    let (a, b) = plant.jacobians(&equilibrium.state, &equilibrium.action);
    Linearization { a, b, equilibrium: equilibrium.clone(), dt: None }
}

/// The zero-order-hold discretization (A_d, B_d) of a continuous (A, B) for the step `dt`.
pub fn zero_order_hold(a: &DMatrix<f64>, b: &DMatrix<f64>, dt: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, m) = (a.nrows(), b.ncols());
    let mut augmented = DMatrix::zeros(n + m, n + m);
    augmented.view_mut((0, 0), (n, n)).copy_from(&(a * dt));
    augmented.view_mut((0, n), (n, m)).copy_from(&(b * dt));
    let e = expm(&augmented);
    (e.view((0, 0), (n, n)).into_owned(), e.view((0, n), (n, m)).into_owned())
}

impl Linearization {
    /// The zero-order-hold model of this continuous linearization for the step `dt`
    /// (a model that is already discrete is returned unchanged).
    pub fn discretize(&self, dt: f64) -> Linearization {
        if self.dt.is_some() {
            return self.clone();
        }
        let (a, b) = zero_order_hold(&self.a, &self.b, dt);
        Linearization { a, b, equilibrium: self.equilibrium.clone(), dt: Some(dt) }
    }
}
