//! Simple pendulum (thesis §2.10.1, eq. 2.19; parameters §3.3.1).
//!
//! A point mass m at the tip of a massless rod of length l, driven by a torque u at the pivot
//! against viscous friction b·θ̇:
//!
//! ```text
//! θ̈ = (u − b·θ̇) / (m·l²) + (g / l)·sin θ
//! ```
//!
//! The thesis writes eq. 2.19 with θ measured from the hanging position (−(g/l)·sin θ); here θ
//! is measured from **upright** (θ_here = θ_thesis − π), the convention of every regulus
//! plant, and positive torque increases θ.
//!
//! | state | unit | meaning |
//! |---|---|---|
//! | `theta` | rad | angle from upright |
//! | `theta_dot` | rad/s | angular velocity |
//!
//! | action | unit | limit (default) |
//! |---|---|---|
//! | `torque` | N·m | ±5 (thesis §3.3.1) |

use super::{require_non_negative, require_positive, Equilibrium, Plant, PlantError, VarKind, Variable};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// Physical parameters of the simple pendulum; defaults are the thesis's (§3.3.1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PendulumParams {
    /// Tip mass m \[kg\] (default 1).
    pub mass: f64,
    /// Rod length l \[m\] (default 1).
    pub length: f64,
    /// Viscous friction b \[N·m·s/rad\] (default 0.01).
    pub friction: f64,
    /// Gravity g \[m/s²\] (default 9.81).
    pub gravity: f64,
    /// Torque limit |u| ≤ max_torque \[N·m\] (default 5).
    pub max_torque: f64,
}

impl Default for PendulumParams {
    fn default() -> Self {
        Self { mass: 1.0, length: 1.0, friction: 0.01, gravity: 9.81, max_torque: 5.0 }
    }
}

/// The simple pendulum plant.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Pendulum {
    params: PendulumParams,
}

const STATES: [Variable; 2] = [
    Variable { name: "theta", unit: "rad", kind: VarKind::Angle, description: "angle from upright" },
    Variable { name: "theta_dot", unit: "rad/s", kind: VarKind::Linear, description: "angular velocity" },
];
const ACTIONS: [Variable; 1] =
    [Variable { name: "torque", unit: "N·m", kind: VarKind::Linear, description: "torque at the pivot" }];

impl Pendulum {
    /// Builds the plant, checking that every parameter is physical.
    pub fn new(params: PendulumParams) -> Result<Self, PlantError> {
        require_positive("mass", params.mass)?;
        require_positive("length", params.length)?;
        require_non_negative("friction", params.friction)?;
        require_non_negative("gravity", params.gravity)?;
        require_positive("max_torque", params.max_torque)?;
        Ok(Self { params })
    }

    /// The parameters.
    pub fn params(&self) -> &PendulumParams {
        &self.params
    }
}

impl Plant for Pendulum {
    fn name(&self) -> &'static str {
        "pendulum"
    }
    fn states(&self) -> &'static [Variable] {
        &STATES
    }
    fn actions(&self) -> &'static [Variable] {
        &ACTIONS
    }
    fn action_limits(&self) -> Vec<f64> {
        vec![self.params.max_torque]
    }
    #[inline]
    fn derivative(&self, x: &[f64], u: &[f64], dx: &mut [f64]) {
        let p = &self.params;
        let ml2 = p.mass * p.length * p.length;
        dx[0] = x[1];
        dx[1] = (u[0] - p.friction * x[1]) / ml2 + p.gravity / p.length * x[0].sin();
    }
    fn upright(&self) -> Equilibrium {
        Equilibrium { state: vec![0.0, 0.0], action: vec![0.0] }
    }
    fn clone_box(&self) -> Box<dyn Plant> {
        Box::new(self.clone())
    }
    fn energy(&self, x: &[f64]) -> f64 {
        let p = &self.params;
        0.5 * p.mass * p.length * p.length * x[1] * x[1] + p.mass * p.gravity * p.length * x[0].cos()
    }
    fn jacobians(&self, x: &[f64], _u: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
        let p = &self.params;
        let ml2 = p.mass * p.length * p.length;
        let a =
            DMatrix::from_row_slice(2, 2, &[0.0, 1.0, p.gravity / p.length * x[0].cos(), -p.friction / ml2]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0 / ml2]);
        (a, b)
    }
}
