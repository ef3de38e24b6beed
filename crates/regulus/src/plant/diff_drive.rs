//! Differential-drive (unicycle) mobile robot, TurtleBot3-Burger-like (survey §1: mapless
//! navigation of a TurtleBot with laser ranges and the goal position).
//!
//! The wheels are abstracted into the commanded linear speed v_c and turn rate ω_c, each
//! saturated to its limits. Without actuator lag the velocities follow the commands at once
//! (a kinematic unicycle, three states):
//!
//! ```text
//! ẋ = v_c·cos θ      ẏ = v_c·sin θ      θ̇ = ω_c
//! ```
//!
//! With first-order actuator lag (time constants τ_v, τ_ω > 0) the velocities become states:
//!
//! ```text
//! ẋ = v·cos θ   ẏ = v·sin θ   θ̇ = ω   v̇ = (v_c − v)/τ_v   ω̇ = (ω_c − ω)/τ_ω
//! ```
//!
//! The body is a disc of radius `radius` centred on (x, y); θ is the heading, measured
//! counter-clockwise from +x. Positive ω turns left.
//!
//! | state | unit | meaning |
//! |---|---|---|
//! | `x` | m | position |
//! | `y` | m | position |
//! | `heading` | rad | heading θ (an angle, counter-clockwise from +x) |
//! | `v` | m/s | linear speed (only with actuator lag) |
//! | `omega` | rad/s | turn rate (only with actuator lag) |
//!
//! | action | unit | limit (default) |
//! |---|---|---|
//! | `v_cmd` | m/s | \[min_linear, max_linear\] = \[0, 0.22\] (TurtleBot3 Burger) |
//! | `omega_cmd` | rad/s | ±2.84 (TurtleBot3 Burger) |
//!
//! The linear-speed range need not be symmetric (forward-only by default);
//! [`Plant::action_limits`] reports the symmetric bound max(|min|, |max|), and
//! [`Plant::derivative`] saturates each command to its exact range.

use super::{require_non_negative, require_positive, Equilibrium, Plant, PlantError, VarKind, Variable};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// Parameters of the differential-drive robot; defaults are the TurtleBot3 Burger's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DiffDriveParams {
    /// Radius of the circular body \[m\] (default 0.105).
    pub radius: f64,
    /// Mass \[kg\] (default 1.0), only for [`Plant::energy`].
    pub mass: f64,
    /// Lowest linear speed \[m/s\] (default 0: forward only); must lie in \[−max_linear, max_linear).
    pub min_linear: f64,
    /// Highest linear speed \[m/s\] (default 0.22).
    pub max_linear: f64,
    /// Turn-rate limit |ω| ≤ max_angular \[rad/s\] (default 2.84).
    pub max_angular: f64,
    /// Time constant τ_v of the linear-speed lag \[s\] (default 0: no lag). τ_v and τ_ω are
    /// both 0 (kinematic, 3 states) or both > 0 (5 states).
    pub linear_lag: f64,
    /// Time constant τ_ω of the turn-rate lag \[s\] (default 0: no lag).
    pub angular_lag: f64,
}

impl Default for DiffDriveParams {
    fn default() -> Self {
        Self {
            radius: 0.105,
            mass: 1.0,
            min_linear: 0.0,
            max_linear: 0.22,
            max_angular: 2.84,
            linear_lag: 0.0,
            angular_lag: 0.0,
        }
    }
}

impl DiffDriveParams {
    /// Whether the velocities lag the commands (the plant then has 5 states).
    pub fn has_lag(&self) -> bool {
        self.linear_lag > 0.0 || self.angular_lag > 0.0
    }
}

/// The differential-drive robot plant.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DiffDrive {
    params: DiffDriveParams,
}

const STATES_LAG: [Variable; 5] = [
    Variable { name: "x", unit: "m", kind: VarKind::Linear, description: "position along x" },
    Variable { name: "y", unit: "m", kind: VarKind::Linear, description: "position along y" },
    Variable {
        name: "heading",
        unit: "rad",
        kind: VarKind::Angle,
        description: "heading, counter-clockwise from +x",
    },
    Variable { name: "v", unit: "m/s", kind: VarKind::Linear, description: "linear speed" },
    Variable { name: "omega", unit: "rad/s", kind: VarKind::Linear, description: "turn rate" },
];
const ACTIONS: [Variable; 2] = [
    Variable { name: "v_cmd", unit: "m/s", kind: VarKind::Linear, description: "commanded linear speed" },
    Variable { name: "omega_cmd", unit: "rad/s", kind: VarKind::Linear, description: "commanded turn rate" },
];

impl DiffDrive {
    /// Builds the plant, checking that every parameter is physical.
    pub fn new(params: DiffDriveParams) -> Result<Self, PlantError> {
        require_positive("radius", params.radius)?;
        require_positive("mass", params.mass)?;
        require_positive("max_linear", params.max_linear)?;
        require_positive("max_angular", params.max_angular)?;
        if !(params.min_linear.is_finite()
            && params.min_linear >= -params.max_linear
            && params.min_linear < params.max_linear)
        {
            return Err(PlantError::OutOfRange {
                name: "min_linear",
                value: params.min_linear,
                requirement: "finite, ≥ −max_linear and < max_linear",
            });
        }
        require_non_negative("linear_lag", params.linear_lag)?;
        require_non_negative("angular_lag", params.angular_lag)?;
        if params.has_lag() && (params.linear_lag == 0.0 || params.angular_lag == 0.0) {
            let (name, value) = if params.linear_lag == 0.0 {
                ("linear_lag", params.linear_lag)
            } else {
                ("angular_lag", params.angular_lag)
            };
            return Err(PlantError::OutOfRange {
                name,
                value,
                requirement: "> 0 when the other lag is > 0 (give both lags or neither)",
            });
        }
        Ok(Self { params })
    }

    /// The parameters.
    pub fn params(&self) -> &DiffDriveParams {
        &self.params
    }

    /// The commands saturated to their ranges: (v_c, ω_c).
    #[inline]
    pub fn saturate(&self, u: &[f64]) -> (f64, f64) {
        let p = &self.params;
        (u[0].clamp(p.min_linear, p.max_linear), u[1].clamp(-p.max_angular, p.max_angular))
    }

    /// The exact solution of the kinematic (lag-free) unicycle over `dt` with the commands held:
    /// an arc of radius v/ω (a straight line when ω = 0). `x` is (x, y, θ); θ is not wrapped.
    pub fn exact_kinematic_step(&self, x: &mut [f64], u: &[f64], dt: f64) {
        let (v, w) = self.saturate(u);
        let th = x[2];
        let th1 = th + w * dt;
        if (w * dt).abs() < 1e-9 {
            // Second-order series of the arc, exact to round-off for tiny turns.
            let mid = th + 0.5 * w * dt;
            x[0] += v * dt * mid.cos();
            x[1] += v * dt * mid.sin();
        } else {
            x[0] += v / w * (th1.sin() - th.sin());
            x[1] += v / w * (th.cos() - th1.cos());
        }
        x[2] = th1;
    }
}

impl Plant for DiffDrive {
    fn name(&self) -> &'static str {
        "diff_drive"
    }
    fn states(&self) -> &'static [Variable] {
        if self.params.has_lag() {
            &STATES_LAG
        } else {
            &STATES_LAG[..3]
        }
    }
    fn actions(&self) -> &'static [Variable] {
        &ACTIONS
    }
    fn action_limits(&self) -> Vec<f64> {
        let p = &self.params;
        vec![p.max_linear.max(p.min_linear.abs()), p.max_angular]
    }
    #[inline]
    fn derivative(&self, x: &[f64], u: &[f64], dx: &mut [f64]) {
        let (vc, wc) = self.saturate(u);
        let (s, c) = x[2].sin_cos();
        if self.params.has_lag() {
            let (v, w) = (x[3], x[4]);
            dx[0] = v * c;
            dx[1] = v * s;
            dx[2] = w;
            dx[3] = (vc - v) / self.params.linear_lag;
            dx[4] = (wc - w) / self.params.angular_lag;
        } else {
            dx[0] = vc * c;
            dx[1] = vc * s;
            dx[2] = wc;
        }
    }
    /// At rest at the origin, heading +x (every pose at rest is an equilibrium).
    fn upright(&self) -> Equilibrium {
        Equilibrium { state: vec![0.0; self.state_dim()], action: vec![0.0; 2] }
    }
    /// Kinetic energy ½mv² + ½Iω² of a uniform disc (I = ½mr²) when the velocities are
    /// states (lag on); 0 for the kinematic model, whose state holds no velocity.
    fn clone_box(&self) -> Box<dyn Plant> {
        Box::new(self.clone())
    }
    fn energy(&self, x: &[f64]) -> f64 {
        let p = &self.params;
        if p.has_lag() {
            let inertia = 0.5 * p.mass * p.radius * p.radius;
            0.5 * p.mass * x[3] * x[3] + 0.5 * inertia * x[4] * x[4]
        } else {
            0.0
        }
    }
    /// Closed form; a command outside its range has zero effect (∂ saturation = 0).
    fn jacobians(&self, x: &[f64], u: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
        let p = &self.params;
        let (s, c) = x[2].sin_cos();
        let gain_v = if u[0] > p.min_linear && u[0] < p.max_linear { 1.0 } else { 0.0 };
        let gain_w = if u[1].abs() < p.max_angular { 1.0 } else { 0.0 };
        if p.has_lag() {
            let (v, tv, tw) = (x[3], p.linear_lag, p.angular_lag);
            let mut a = DMatrix::zeros(5, 5);
            a[(0, 2)] = -v * s;
            a[(0, 3)] = c;
            a[(1, 2)] = v * c;
            a[(1, 3)] = s;
            a[(2, 4)] = 1.0;
            a[(3, 3)] = -1.0 / tv;
            a[(4, 4)] = -1.0 / tw;
            let mut b = DMatrix::zeros(5, 2);
            b[(3, 0)] = gain_v / tv;
            b[(4, 1)] = gain_w / tw;
            (a, b)
        } else {
            let (v, _) = self.saturate(u);
            let mut a = DMatrix::zeros(3, 3);
            a[(0, 2)] = -v * s;
            a[(1, 2)] = v * c;
            let mut b = DMatrix::zeros(3, 2);
            b[(0, 0)] = gain_v * c;
            b[(1, 0)] = gain_v * s;
            b[(2, 1)] = gain_w;
            (a, b)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{central_difference_jacobians, Integrator};

    #[test]
    fn rk4_matches_the_exact_arc() {
        let p = DiffDrive::default();
        let u = [0.2, 2.0];
        let mut exact = [0.3, -0.2, 0.7];
        let mut rk = exact;
        for _ in 0..50 {
            p.exact_kinematic_step(&mut exact, &u, 0.1);
            Integrator::Rk4 { substeps: 1 }.advance(&p, &mut rk, &u, 0.1).unwrap();
        }
        for i in 0..3 {
            assert!((exact[i] - rk[i]).abs() < 1e-5, "state {i}: {} vs {}", exact[i], rk[i]);
        }
        // A full circle of radius v/ω returns to the start.
        let mut x = [0.0, 0.0, 0.0];
        let period = std::f64::consts::TAU / 2.0;
        p.exact_kinematic_step(&mut x, &u, period);
        assert!(x[0].abs() < 1e-12 && x[1].abs() < 1e-12);
    }

    #[test]
    fn commands_saturate_and_lag_converges() {
        let p = DiffDrive::new(DiffDriveParams { linear_lag: 0.2, angular_lag: 0.1, ..Default::default() })
            .unwrap();
        assert_eq!(p.state_dim(), 5);
        let mut x = [0.0; 5];
        for _ in 0..100 {
            Integrator::Rk4 { substeps: 2 }.advance(&p, &mut x, &[5.0, -9.0], 0.1).unwrap();
        }
        assert!((x[3] - 0.22).abs() < 1e-9, "v = {}", x[3]);
        assert!((x[4] + 2.84).abs() < 1e-9, "ω = {}", x[4]);
        let kinematic = DiffDrive::default();
        let mut dx = [0.0; 3];
        kinematic.derivative(&[0.0, 0.0, 0.0], &[-1.0, 0.0], &mut dx);
        assert_eq!(dx[0], 0.0, "forward-only by default");
    }

    #[test]
    fn jacobians_match_central_differences() {
        for params in [
            DiffDriveParams::default(),
            DiffDriveParams { linear_lag: 0.3, angular_lag: 0.2, ..Default::default() },
        ] {
            let p = DiffDrive::new(params).unwrap();
            let n = p.state_dim();
            let x: Vec<f64> = [0.4, -1.0, 0.8, 0.1, -0.5][..n].to_vec();
            let u = [0.1, 1.2];
            let (a, b) = p.jacobians(&x, &u);
            let (an, bn) = central_difference_jacobians(&p, &x, &u);
            assert!((a - an).abs().max() < 1e-8);
            assert!((b - bn).abs().max() < 1e-8);
        }
    }

    #[test]
    fn bad_parameters_are_rejected() {
        assert!(DiffDrive::new(DiffDriveParams { radius: 0.0, ..Default::default() }).is_err());
        assert!(DiffDrive::new(DiffDriveParams { min_linear: 0.3, ..Default::default() }).is_err());
        let e = DiffDrive::new(DiffDriveParams { linear_lag: 0.2, ..Default::default() }).unwrap_err();
        assert!(e.to_string().contains("angular_lag"), "{e}");
    }
}
