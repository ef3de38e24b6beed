//! Control barrier functions h(x) on a plant's deviation from upright x̃ = x − x* (angles
//! wrapped): the safe set is h ≥ 0, and each barrier turns into a constraint a·u ≥ b on the
//! action, linear because the plants are control-affine, ẋ = f(x) + g(x) u.

use super::SafetyError;
use crate::plant::Plant;
use nalgebra::DMatrix;

/// A barrier on the deviation from upright.
#[derive(Debug, Clone, PartialEq)]
pub enum Barrier {
    /// h = 1 − Σᵢ (x̃ᵢ / x̄ᵢ)² (safe-control-gym's), an infinite half-axis x̄ᵢ leaving state i
    /// out. With the velocities in it, u appears in ḣ (relative degree 1) and the constraint
    /// is ḣ ≥ −α h.
    Ellipsoid {
        /// x̄ᵢ per state (`f64::INFINITY`: unconstrained).
        half_axes: Vec<f64>,
    },
    /// h = 1 − x̃ᵀ M x̃ / c, a general ellipsoid: with M the LQR's Riccati solution P and c a
    /// level the LQR keeps ([`super::LqrShield::verify`]), the LQR itself satisfies the
    /// condition inside it, so it is a valid barrier where the axis-aligned one need not be.
    Quadratic {
        /// M, symmetric positive semidefinite, n×n.
        matrix: DMatrix<f64>,
        /// The level c > 0.
        level: f64,
    },
    /// |x̃ᵢ| ≤ `limit` for a position `state` whose rate is the state `velocity`: two barriers
    /// h = limit ∓ x̃ᵢ of relative degree 2 (u first appears in ḧ), each kept by the
    /// exponential CBF ḧ + 2α ḣ + α² h ≥ 0 (Nguyen and Sreenath 2016), which puts both poles of
    /// the boundary's dynamics at −α.
    Limit {
        /// The constrained state's index.
        state: usize,
        /// The index of its rate.
        velocity: usize,
        /// The bound on |x̃ᵢ|.
        limit: f64,
    },
}

impl Barrier {
    /// An ellipsoid with the named states' half-axes (the others unconstrained).
    pub fn ellipsoid(plant: &dyn Plant, half_axes: &[(&str, f64)]) -> Result<Self, SafetyError> {
        let mut axes = vec![f64::INFINITY; plant.state_dim()];
        if half_axes.is_empty() {
            return Err(SafetyError::Settings("an ellipsoid barrier needs at least one half-axis".into()));
        }
        for (name, axis) in half_axes {
            let i = index(plant, name)?;
            if axis.is_nan() || *axis <= 0.0 {
                return Err(SafetyError::Settings(format!(
                    "the half-axis of `{name}` is {axis}; it must be > 0"
                )));
            }
            axes[i] = *axis;
        }
        Ok(Barrier::Ellipsoid { half_axes: axes })
    }

    /// The quadratic barrier x̃ᵀ `matrix` x̃ ≤ `level`.
    pub fn quadratic(plant: &dyn Plant, matrix: DMatrix<f64>, level: f64) -> Result<Self, SafetyError> {
        let n = plant.state_dim();
        if matrix.shape() != (n, n) {
            return Err(SafetyError::Settings(format!(
                "the quadratic barrier's matrix is {}×{}; the {} plant needs {n}×{n}",
                matrix.nrows(),
                matrix.ncols(),
                plant.name()
            )));
        }
        if (&matrix - matrix.transpose()).amax() > 1e-9 * matrix.amax().max(1.0) {
            return Err(SafetyError::Settings("the quadratic barrier's matrix must be symmetric".into()));
        }
        if matrix.symmetric_eigenvalues().min() < -1e-12 * matrix.amax().max(1.0) {
            return Err(SafetyError::Settings(
                "the quadratic barrier's matrix must be positive semidefinite".into(),
            ));
        }
        if !(level.is_finite() && level > 0.0) {
            return Err(SafetyError::Settings(format!("the quadratic barrier's level {level} must be > 0")));
        }
        Ok(Barrier::Quadratic { matrix, level })
    }

    /// |x̃| ≤ `limit` on the named state, whose rate must be the state `<name>_dot`.
    pub fn limit(plant: &dyn Plant, name: &str, limit: f64) -> Result<Self, SafetyError> {
        let state = index(plant, name)?;
        let velocity = index(plant, &format!("{name}_dot")).map_err(|_| {
            SafetyError::Settings(format!(
                "`{name}` has no rate `{name}_dot` among the {} plant's states; a limit needs a position",
                plant.name()
            ))
        })?;
        if limit.is_nan() || limit <= 0.0 {
            return Err(SafetyError::Settings(format!("the limit on `{name}` is {limit}; it must be > 0")));
        }
        Ok(Barrier::Limit { state, velocity, limit })
    }

    /// h(x̃): for a limit, the smaller of its two sides.
    pub fn value(&self, deviation: &[f64]) -> f64 {
        match self {
            Barrier::Ellipsoid { half_axes } => {
                1.0 - deviation.iter().zip(half_axes).map(|(d, a)| (d / a).powi(2)).sum::<f64>()
            }
            Barrier::Quadratic { matrix, level } => {
                let d = nalgebra::DVector::from_column_slice(deviation);
                1.0 - d.dot(&(matrix * &d)) / level
            }
            Barrier::Limit { state, limit, .. } => limit - deviation[*state].abs(),
        }
    }

    /// The margin of the set the filter keeps invariant: h for a barrier of relative degree 1;
    /// for a limit, the smaller of h and ψ = ḣ + α h on each side (Nguyen and Sreenath's set:
    /// a state inside the limit but moving toward it faster than α h is already lost).
    pub fn invariant_margin(&self, deviation: &[f64], x: &[f64], alpha: f64) -> f64 {
        match self {
            Barrier::Limit { state, velocity, limit } => [1.0, -1.0]
                .iter()
                .map(|side| {
                    let h = limit - side * deviation[*state];
                    h.min(-side * x[*velocity] + alpha * h)
                })
                .fold(f64::INFINITY, f64::min),
            _ => self.value(deviation),
        }
    }

    /// Appends the constraints (a, b), meaning a·u ≥ b, that keep this barrier at the state
    /// with deviation `d` and raw velocities in `x`, where ẋ = f + g u.
    pub(crate) fn constraints(
        &self,
        d: &[f64],
        x: &[f64],
        f: &[f64],
        g: &DMatrix<f64>,
        alpha: f64,
        out: &mut Vec<(Vec<f64>, f64)>,
    ) {
        let m = g.ncols();
        match self {
            Barrier::Ellipsoid { half_axes } => {
                let h = self.value(d);
                // ∇h = −2 x̃ᵢ / x̄ᵢ²; ḣ = ∇h·(f + g u) ≥ −α h.
                let grad: Vec<f64> = d.iter().zip(half_axes).map(|(di, ai)| -2.0 * di / (ai * ai)).collect();
                let a = (0..m).map(|j| grad.iter().enumerate().map(|(i, gi)| gi * g[(i, j)]).sum()).collect();
                let b = -alpha * h - grad.iter().zip(f).map(|(gi, fi)| gi * fi).sum::<f64>();
                out.push((a, b));
            }
            Barrier::Quadratic { matrix, level } => {
                let h = self.value(d);
                let dv = nalgebra::DVector::from_column_slice(d);
                let grad = (matrix * dv) * (-2.0 / level);
                let a = (0..m).map(|j| (0..d.len()).map(|i| grad[i] * g[(i, j)]).sum()).collect();
                let b = -alpha * h - (0..d.len()).map(|i| grad[i] * f[i]).sum::<f64>();
                out.push((a, b));
            }
            Barrier::Limit { state, velocity, limit } => {
                let (i, v) = (*state, *velocity);
                for side in [1.0, -1.0] {
                    // h = limit − side·x̃ᵢ, ḣ = −side·ẋᵢ, ḧ = −side·(f_v + g_v u).
                    let h = limit - side * d[i];
                    let h_dot = -side * x[v];
                    let a = (0..m).map(|j| -side * g[(v, j)]).collect();
                    let b = side * f[v] - 2.0 * alpha * h_dot - alpha * alpha * h;
                    out.push((a, b));
                }
            }
        }
    }
}

fn index(plant: &dyn Plant, name: &str) -> Result<usize, SafetyError> {
    plant.states().iter().position(|v| v.name == name).ok_or_else(|| {
        SafetyError::Settings(format!(
            "the {} plant has no state `{name}`; its states are {}",
            plant.name(),
            plant.states().iter().map(|v| v.name).collect::<Vec<_>>().join(", ")
        ))
    })
}
