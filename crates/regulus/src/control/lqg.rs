//! The LQG controller: a Kalman filter follows the env's sensor readings and the discrete LQR
//! acts on its estimate, u = u* − K x̂[k|k] (separation principle; thesis §2.1, the slides'
//! remark that the linear-Gaussian POMDP is solved exactly).
//!
//! Both halves come from the env itself: K is the discrete LQR at the env's Δt with its task's
//! Q and R, and the filter uses the same zero-order-hold model with the env's sensor
//! ([`MeasurementModel`]) for C and Rn = diag(σ²). Process noise stands for what the linear
//! model leaves out (the plant's nonlinearity away from upright); it is a setting
//! ([`LqgSettings`]), by default a disturbance at the input.
//!
//! Around the operating point: the filter works on deviations x̃ = x − x*, an angle reading is
//! compared with the estimate modulo a turn (so a reading of π − ε next to an estimate of
//! −π + ε is a small innovation), and the filter predicts with the input actually applied,
//! after saturation, so the estimate stays right while the actuator is at its limit.

use super::estimator::{diagonal, EstimatorError};
use super::kalman::KalmanFilter;
use super::linearize::zero_order_hold;
use super::lqr::{Design, Lqr, LqrPolicy};
use crate::env::{Env, EnvError, MeasurementModel, Space};
use crate::plant::{wrap_angle, Equilibrium, Integrator, Plant};
use crate::policy::Policy;
use nalgebra::{DMatrix, DVector};

/// The filter's noise model beyond the sensor's own.
#[derive(Debug, Clone, PartialEq)]
pub struct LqgSettings {
    /// Process-noise variance per step on each state: one value for all, or one per state.
    pub qn: Vec<f64>,
    /// Standard deviation of a disturbance at the plant's input, as a fraction of each
    /// actuator's limit: one value for all, or one per input (it enters through B).
    pub input_noise: Vec<f64>,
    /// The smallest measurement standard deviation the filter assumes, in the measured units:
    /// a noiseless sensor is modelled as this exact, which keeps Rn invertible.
    pub min_noise_std: f64,
    /// Predict with the plant's nonlinear model and its Jacobian at the estimate (an extended
    /// Kalman filter) instead of the linear model about upright. The regulator stays the LQR.
    pub extended: bool,
}

impl Default for LqgSettings {
    /// A disturbance of 5 % of the actuator's limit at the input and none on the states
    /// directly, with a floor of 10⁻³ on the sensor's noise.
    ///
    /// Modelling what the linear model misses as an input disturbance (G = B) is the classic
    /// choice of loop-transfer recovery (Doyle and Stein 1979): the larger it is, the closer the
    /// LQG comes to the LQR's own robustness, at the price of passing more sensor noise. On the
    /// balance plants a state noise of 10⁻⁴ per step did worse: from 15° on the Furuta
    /// pendulum it followed the arm too slowly and let the pole fall where the LQR on the true
    /// state holds it.
    fn default() -> Self {
        Self { qn: vec![0.0], input_noise: vec![0.05], min_noise_std: 1e-3, extended: false }
    }
}

/// The plant as the extended filter simulates it: its own copy, stepped by RK4.
#[derive(Debug)]
struct PlantModel {
    plant: Box<dyn Plant>,
    integrator: Integrator,
    dt: f64,
}

impl Clone for PlantModel {
    fn clone(&self) -> Self {
        Self { plant: self.plant.clone_box(), integrator: self.integrator, dt: self.dt }
    }
}

/// The LQG controller as a [`Policy`] for an env whose observation is a sensor reading.
#[derive(Debug, Clone)]
pub struct LqgPolicy {
    model: Option<PlantModel>,
    lqr: LqrPolicy,
    filter: KalmanFilter,
    sensor: MeasurementModel,
    equilibrium: Equilibrium,
    limits: Vec<f64>,
    x0: DVector<f64>,
    p0: DMatrix<f64>,
    y: DVector<f64>,
    state: Vec<f64>,
    du: DVector<f64>,
}

impl LqgPolicy {
    /// Designs the LQG for `env`, which must observe a [`Measurement`](crate::env::wrappers::Measurement)
    /// of a plant (possibly frame-stacked; the newest reading is used).
    pub fn for_env(env: &dyn Env, settings: &LqgSettings) -> Result<Self, EstimatorError> {
        let sensor = env.measurement().cloned().ok_or_else(|| {
            EstimatorError::Env(format!(
                "{} observes its full state, so there is nothing to estimate; give it a sensor in its \
                 config, e.g. [measurement] measure = [\"x\", \"theta\"] noise_std = [0.01]",
                env.id()
            ))
        })?;
        if !matches!(env.action_space(), Space::Box { .. }) {
            return Err(EstimatorError::Env(format!(
                "{} has a discrete action space; the LQG needs continuous actions",
                env.id()
            )));
        }
        let (plant, task) = match (env.plant(), env.task()) {
            (Some(p), Some(t)) => (p, t),
            _ => return Err(EstimatorError::Env(format!("{} is not built on a regulus plant", env.id()))),
        };
        if !(settings.min_noise_std.is_finite() && settings.min_noise_std > 0.0) {
            return Err(EstimatorError::Settings(format!(
                "min_noise_std = {} must be > 0 (it keeps Rn invertible)",
                settings.min_noise_std
            )));
        }
        let lqr = Lqr::for_env(env, None, None, Design::Discrete { dt: env.dt() })?;
        let n = plant.state_dim();
        let m = plant.action_dim();
        let limits = plant.action_limits();
        let input: Vec<f64> = diagonal("input_noise", &settings.input_noise, m, "input")?
            .diagonal()
            .iter()
            .zip(&limits)
            .map(|(f, l)| (f * l).powi(2))
            .collect();
        let state = diagonal("Qn", &settings.qn, n, "state")?;
        let mut qn = DMatrix::zeros(n + m, n + m);
        qn.view_mut((0, 0), (n, n)).copy_from(&state);
        for (j, v) in input.iter().enumerate() {
            qn[(n + j, n + j)] = *v;
        }
        let mut g = DMatrix::zeros(n, n + m);
        g.view_mut((0, 0), (n, n)).fill_with_identity();
        g.view_mut((0, n), (n, m)).copy_from(&lqr.model.b);
        let mut c = DMatrix::zeros(sensor.len(), n);
        for (row, &i) in sensor.states.iter().enumerate() {
            c[(row, i)] = 1.0;
        }
        let rn = DMatrix::from_diagonal(&DVector::from_iterator(
            sensor.len(),
            sensor.noise_std.iter().map(|s| s.max(settings.min_noise_std).powi(2)),
        ));
        // The prior is the task's start distribution (uniform: variance w²/3), widened by
        // 0.1 units so that a start outside it (a given initial state) is still followed.
        let p0 = DMatrix::from_diagonal(&DVector::from_iterator(
            n,
            task.init_half_width.iter().map(|w| w * w / 3.0 + 0.01),
        ));
        let equilibrium = plant.upright();
        let x0 =
            DVector::from_iterator(n, task.init_center.iter().zip(&equilibrium.state).map(|(c, e)| c - e));
        let filter = KalmanFilter::new(&lqr.model.a, &lqr.model.b, &g, &c, &qn, &rn, &x0, &p0)?;
        let model = settings.extended.then(|| PlantModel {
            plant: plant.clone_box(),
            integrator: Integrator::Rk4 { substeps: 4 },
            dt: env.dt(),
        });
        Ok(Self {
            model,
            lqr: LqrPolicy::new(&lqr, plant),
            filter,
            limits,
            y: DVector::zeros(sensor.len()),
            state: vec![0.0; n],
            du: DVector::zeros(m),
            sensor,
            equilibrium,
            x0,
            p0,
        })
    }

    /// The current estimate of the deviation x − x* (a posteriori after an action).
    pub fn estimate(&self) -> &DVector<f64> {
        self.filter.estimate()
    }
}

impl Policy for LqgPolicy {
    fn name(&self) -> String {
        if self.model.is_some() { "LQG (extended Kalman filter)" } else { "LQG" }.into()
    }

    fn act(&mut self, obs: &[f64], _state: &[f64], action: &mut [f64]) -> Result<(), EnvError> {
        let reading = self.sensor.reading(obs)?;
        let estimate = self.filter.estimate();
        for (k, &i) in self.sensor.states.iter().enumerate() {
            let y = reading[k] - self.equilibrium.state[i];
            self.y[k] = if self.sensor.angles[k] { estimate[i] + wrap_angle(y - estimate[i]) } else { y };
        }
        self.filter.update(&self.y);
        for (i, s) in self.state.iter_mut().enumerate() {
            *s = self.equilibrium.state[i] + self.filter.estimate()[i];
        }
        self.lqr.control(&self.state, action);
        for (j, u) in action.iter().enumerate() {
            self.du[j] = u - self.equilibrium.action[j];
        }
        match &self.model {
            None => self.filter.predict(&self.du),
            Some(m) => {
                let (ac, bc) = m.plant.jacobians(&self.state, action);
                let (a, _) = zero_order_hold(&ac, &bc, m.dt);
                m.integrator.advance(m.plant.as_ref(), &mut self.state, action, m.dt).map_err(|e| {
                    EnvError::NonFinite(format!("the LQG's model of the plant failed to step: {e}"))
                })?;
                let next = DVector::from_iterator(
                    self.state.len(),
                    self.state.iter().zip(&self.equilibrium.state).map(|(x, e)| x - e),
                );
                self.filter.predict_to(next, &a);
            }
        }
        for (a, limit) in action.iter_mut().zip(&self.limits) {
            *a /= limit;
        }
        Ok(())
    }

    fn reset(&mut self, _seed: Option<u64>) {
        self.filter.reset(&self.x0, &self.p0);
    }
}
