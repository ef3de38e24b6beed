//! Cart-pole with a uniform pole (thesis §2.10.2, eq. 2.24; parameters §3.3.2).
//!
//! A cart of mass M on a horizontal track carries a uniform pole of mass m and length l on a
//! frictional pivot. The force F pushes the cart along +x. With x_tip = x + l·sin θ:
//!
//! ```text
//! ⎡ M + m          (m l/2) cos θ ⎤ ⎡ ẍ ⎤   ⎡ F + (m l/2) θ̇² sin θ − b ẋ ⎤
//! ⎣ (m l/2) cos θ  m l²/3        ⎦ ⎣ θ̈ ⎦ = ⎣ m g (l/2) sin θ − β θ̇      ⎦
//! ```
//!
//! θ is measured from **upright** and grows when the pole leans towards +x. The mass matrix
//! has determinant ≥ m l² (M/3 + m/12) > 0, so the model is regular for any positive masses.
//!
//! | state | unit | meaning |
//! |---|---|---|
//! | `x` | m | cart position |
//! | `x_dot` | m/s | cart velocity |
//! | `theta` | rad | pole angle from upright |
//! | `theta_dot` | rad/s | pole angular velocity |
//!
//! | action | unit | limit (default) |
//! |---|---|---|
//! | `force` | N | ±70 (thesis §3.3.2) |

use super::{require_non_negative, require_positive, Equilibrium, Plant, PlantError, VarKind, Variable};
use serde::{Deserialize, Serialize};

/// Physical parameters of the cart-pole; defaults are the thesis's (§3.3.2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CartPoleParams {
    /// Cart mass M \[kg\] (default 2).
    pub cart_mass: f64,
    /// Pole mass m, uniformly distributed \[kg\] (default 1).
    pub pole_mass: f64,
    /// Pole length l \[m\] (default 1).
    pub pole_length: f64,
    /// Viscous friction of the cart b \[N·s/m\] (default 0).
    pub cart_friction: f64,
    /// Viscous friction at the pivot β \[N·m·s/rad\] (default 0).
    pub pole_friction: f64,
    /// Gravity g \[m/s²\] (default 9.81).
    pub gravity: f64,
    /// Force limit |F| ≤ max_force \[N\] (default 70).
    pub max_force: f64,
}

impl Default for CartPoleParams {
    fn default() -> Self {
        Self {
            cart_mass: 2.0,
            pole_mass: 1.0,
            pole_length: 1.0,
            cart_friction: 0.0,
            pole_friction: 0.0,
            gravity: 9.81,
            max_force: 70.0,
        }
    }
}

/// The cart-pole plant.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CartPole {
    params: CartPoleParams,
}

const STATES: [Variable; 4] = [
    Variable { name: "x", unit: "m", kind: VarKind::Linear, description: "cart position" },
    Variable { name: "x_dot", unit: "m/s", kind: VarKind::Linear, description: "cart velocity" },
    Variable { name: "theta", unit: "rad", kind: VarKind::Angle, description: "pole angle from upright" },
    Variable {
        name: "theta_dot",
        unit: "rad/s",
        kind: VarKind::Linear,
        description: "pole angular velocity",
    },
];
const ACTIONS: [Variable; 1] =
    [Variable { name: "force", unit: "N", kind: VarKind::Linear, description: "force on the cart along +x" }];

impl CartPole {
    /// Builds the plant, checking that every parameter is physical.
    pub fn new(params: CartPoleParams) -> Result<Self, PlantError> {
        require_positive("cart_mass", params.cart_mass)?;
        require_positive("pole_mass", params.pole_mass)?;
        require_positive("pole_length", params.pole_length)?;
        require_non_negative("cart_friction", params.cart_friction)?;
        require_non_negative("pole_friction", params.pole_friction)?;
        require_non_negative("gravity", params.gravity)?;
        require_positive("max_force", params.max_force)?;
        Ok(Self { params })
    }

    /// The parameters.
    pub fn params(&self) -> &CartPoleParams {
        &self.params
    }
}

impl Plant for CartPole {
    fn name(&self) -> &'static str {
        "cartpole"
    }
    fn states(&self) -> &'static [Variable] {
        &STATES
    }
    fn actions(&self) -> &'static [Variable] {
        &ACTIONS
    }
    fn action_limits(&self) -> Vec<f64> {
        vec![self.params.max_force]
    }
    #[inline]
    fn derivative(&self, x: &[f64], u: &[f64], dx: &mut [f64]) {
        let p = &self.params;
        let (s, c) = x[2].sin_cos();
        let half_ml = 0.5 * p.pole_mass * p.pole_length;
        // Cramer's rule on the 2×2 mass matrix of eq. 2.24.
        let m11 = p.cart_mass + p.pole_mass;
        let m12 = half_ml * c;
        let m22 = p.pole_mass * p.pole_length * p.pole_length / 3.0;
        let r1 = u[0] + half_ml * x[3] * x[3] * s - p.cart_friction * x[1];
        let r2 = half_ml * p.gravity * s - p.pole_friction * x[3];
        let det = m11 * m22 - m12 * m12;
        dx[0] = x[1];
        dx[1] = (m22 * r1 - m12 * r2) / det;
        dx[2] = x[3];
        dx[3] = (m11 * r2 - m12 * r1) / det;
    }
    fn upright(&self) -> Equilibrium {
        Equilibrium { state: vec![0.0; 4], action: vec![0.0] }
    }
    fn clone_box(&self) -> Box<dyn Plant> {
        Box::new(self.clone())
    }
    fn energy(&self, x: &[f64]) -> f64 {
        let p = &self.params;
        let (m, l) = (p.pole_mass, p.pole_length);
        0.5 * (p.cart_mass + m) * x[1] * x[1]
            + 0.5 * m * l * x[1] * x[3] * x[2].cos()
            + m * l * l / 6.0 * x[3] * x[3]
            + m * p.gravity * 0.5 * l * x[2].cos()
    }
}
