//! Rotary (Furuta) pendulum (thesis §2.10.3, eq. 2.27, after Gäfvert 1998; parameters §3.3.3
//! and Table 1).
//!
//! A motor with inertia I turns a horizontal arm (length l_a, uniform mass m_a); at its end a
//! vertical arm (length l_p, uniform mass m_p, tip mass M) swings freely. With q = (φ, θ):
//!
//! ```text
//! D(θ) q̈ + C(θ, q̇) q̇ + g(θ) = (τ − b_φ φ̇, −b_θ θ̇)
//! D = ⎡ α + β sin²θ   γ cos θ ⎤   C = ⎡ β cos θ sin θ θ̇     β cos θ sin θ φ̇ − γ sin θ θ̇ ⎤
//!     ⎣ γ cos θ       β       ⎦       ⎣ −β cos θ sin θ φ̇   0                            ⎦
//! g = (0, −δ sin θ)
//! α = I + (M + m_a/3 + m_p) l_a²,  β = (M + m_p/3) l_p²,
//! γ = (M + m_p/2) l_a l_p,         δ = (M + m_p/2) g l_p
//! ```
//!
//! φ grows with positive torque τ (counter-clockwise seen from above); θ is measured from
//! **upright** (anti-clockwise positive, thesis Fig. 7). The friction terms b_φ, b_θ are not in
//! the thesis and default to 0.
//!
//! Table 1 (the swing-up set, [`FurutaParams::swing_up`]) quotes det D(0) = 0.429 kg²m⁴; its
//! listed parameters give 0.511 with the formulas above. The listed parameters are used.
//!
//! | state | unit | meaning |
//! |---|---|---|
//! | `phi` | rad | horizontal arm angle |
//! | `phi_dot` | rad/s | arm angular velocity |
//! | `theta` | rad | pendulum angle from upright |
//! | `theta_dot` | rad/s | pendulum angular velocity |
//!
//! | action | unit | limit (default) |
//! |---|---|---|
//! | `torque` | N·m | ±20 (thesis §3.3.3) |

use super::{require_non_negative, require_positive, Equilibrium, Plant, PlantError, VarKind, Variable};
use serde::{Deserialize, Serialize};

/// Physical parameters of the Furuta pendulum; defaults are the thesis's §3.3.3 set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FurutaParams {
    /// Pendulum (vertical arm) mass m_p, uniform \[kg\] (default 0.2).
    pub pendulum_mass: f64,
    /// Horizontal arm mass m_a, uniform \[kg\] (default 0.01).
    pub arm_mass: f64,
    /// Tip mass M \[kg\] (default 1.0).
    pub tip_mass: f64,
    /// Pendulum length l_p \[m\] (default 1.0).
    pub pendulum_length: f64,
    /// Arm length l_a \[m\] (default 0.5).
    pub arm_length: f64,
    /// Motor and pillar inertia I \[kg·m²\] (default 1.21e-3).
    pub inertia: f64,
    /// Viscous friction on φ \[N·m·s/rad\] (default 0).
    pub arm_friction: f64,
    /// Viscous friction on θ \[N·m·s/rad\] (default 0).
    pub pendulum_friction: f64,
    /// Gravity g \[m/s²\] (default 9.81).
    pub gravity: f64,
    /// Torque limit |τ| ≤ max_torque \[N·m\] (default 20).
    pub max_torque: f64,
}

impl Default for FurutaParams {
    fn default() -> Self {
        Self {
            pendulum_mass: 0.2,
            arm_mass: 0.01,
            tip_mass: 1.0,
            pendulum_length: 1.0,
            arm_length: 0.5,
            inertia: 1.21e-3,
            arm_friction: 0.0,
            pendulum_friction: 0.0,
            gravity: 9.81,
            max_torque: 20.0,
        }
    }
}

impl FurutaParams {
    /// The swing-up parameter set of thesis Table 1 (§3.4.1).
    pub fn swing_up() -> Self {
        Self { tip_mass: 1.2, pendulum_length: 2.0, arm_length: 1.2, ..Self::default() }
    }

    /// The shorthand constants (α, β, γ, δ) of eq. 2.27.
    pub fn constants(&self) -> (f64, f64, f64, f64) {
        let (mp, ma, m) = (self.pendulum_mass, self.arm_mass, self.tip_mass);
        let (lp, la) = (self.pendulum_length, self.arm_length);
        let alpha = self.inertia + (m + ma / 3.0 + mp) * la * la;
        let beta = (m + mp / 3.0) * lp * lp;
        let gamma = (m + mp / 2.0) * la * lp;
        let delta = (m + mp / 2.0) * self.gravity * lp;
        (alpha, beta, gamma, delta)
    }
}

/// The rotary (Furuta) pendulum plant.
#[derive(Debug, Clone, PartialEq)]
pub struct Furuta {
    params: FurutaParams,
    alpha: f64,
    beta: f64,
    gamma: f64,
    delta: f64,
}

const STATES: [Variable; 4] = [
    Variable { name: "phi", unit: "rad", kind: VarKind::Angle, description: "horizontal arm angle" },
    Variable { name: "phi_dot", unit: "rad/s", kind: VarKind::Linear, description: "arm angular velocity" },
    Variable { name: "theta", unit: "rad", kind: VarKind::Angle, description: "pendulum angle from upright" },
    Variable {
        name: "theta_dot",
        unit: "rad/s",
        kind: VarKind::Linear,
        description: "pendulum angular velocity",
    },
];
const ACTIONS: [Variable; 1] =
    [Variable {
        name: "torque", unit: "N·m", kind: VarKind::Linear, description: "motor torque on the arm"
    }];

impl Furuta {
    /// Builds the plant, checking that every parameter is physical and D is regular.
    pub fn new(params: FurutaParams) -> Result<Self, PlantError> {
        require_positive("pendulum_mass", params.pendulum_mass)?;
        require_non_negative("arm_mass", params.arm_mass)?;
        require_non_negative("tip_mass", params.tip_mass)?;
        require_positive("pendulum_length", params.pendulum_length)?;
        require_positive("arm_length", params.arm_length)?;
        require_non_negative("inertia", params.inertia)?;
        require_non_negative("arm_friction", params.arm_friction)?;
        require_non_negative("pendulum_friction", params.pendulum_friction)?;
        require_non_negative("gravity", params.gravity)?;
        require_positive("max_torque", params.max_torque)?;
        let (alpha, beta, gamma, delta) = params.constants();
        // D(θ) is most nearly singular at θ = 0 (cos²θ = 1, sin²θ = 0).
        let det = alpha * beta - gamma * gamma;
        if det <= 1e-12 * (alpha * beta) {
            return Err(PlantError::SingularMassMatrix {
                det,
                hint: "the arm and the pendulum decouple; increase the inertia or the arm mass",
            });
        }
        Ok(Self { params, alpha, beta, gamma, delta })
    }

    /// The parameters.
    pub fn params(&self) -> &FurutaParams {
        &self.params
    }

    /// det D(θ = 0), the quantity the thesis uses to judge how hard the plant is to control.
    pub fn mass_matrix_determinant_upright(&self) -> f64 {
        self.alpha * self.beta - self.gamma * self.gamma
    }
}

impl Default for Furuta {
    fn default() -> Self {
        Self::new(FurutaParams::default()).expect("the default parameters are regular")
    }
}

impl Plant for Furuta {
    fn name(&self) -> &'static str {
        "furuta"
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
        let (alpha, beta, gamma, delta) = (self.alpha, self.beta, self.gamma, self.delta);
        let (phi_dot, theta, theta_dot) = (x[1], x[2], x[3]);
        let (s, c) = theta.sin_cos();
        let d11 = alpha + beta * s * s;
        let d12 = gamma * c;
        let d22 = beta;
        let c11 = beta * c * s * theta_dot;
        let c12 = beta * c * s * phi_dot - gamma * s * theta_dot;
        let c21 = -beta * c * s * phi_dot;
        let r1 = u[0] - self.params.arm_friction * phi_dot - c11 * phi_dot - c12 * theta_dot;
        let r2 = -self.params.pendulum_friction * theta_dot - c21 * phi_dot + delta * s;
        let det = d11 * d22 - d12 * d12;
        dx[0] = phi_dot;
        dx[1] = (d22 * r1 - d12 * r2) / det;
        dx[2] = theta_dot;
        dx[3] = (d11 * r2 - d12 * r1) / det;
    }
    fn upright(&self) -> Equilibrium {
        Equilibrium { state: vec![0.0; 4], action: vec![0.0] }
    }
    fn clone_box(&self) -> Box<dyn Plant> {
        Box::new(self.clone())
    }
    fn energy(&self, x: &[f64]) -> f64 {
        let (phi_dot, theta, theta_dot) = (x[1], x[2], x[3]);
        let (s, c) = theta.sin_cos();
        let kinetic = 0.5 * (self.alpha + self.beta * s * s) * phi_dot * phi_dot
            + self.gamma * c * phi_dot * theta_dot
            + 0.5 * self.beta * theta_dot * theta_dot;
        kinetic + self.delta * c
    }
}
