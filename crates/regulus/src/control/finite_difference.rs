//! The LQR on a sensor's raw readings, the way a controller is often first put on hardware:
//! each measured state is used as read, a velocity that is not measured is the backward
//! difference of its position's last two readings, (y_k − y_{k−1}) / Δt, and a state that is
//! neither is taken at its upright value. It differentiates the sensor's noise, which is what
//! the Kalman filter of [`super::lqg`] avoids: at σ = 0.01 rad and Δt = 25 ms the difference
//! alone carries 0.57 rad/s of noise.

use super::estimator::EstimatorError;
use super::lqr::{Design, LqrPolicy};
use crate::env::{Env, EnvError, MeasurementModel};
use crate::plant::{wrap_angle, Equilibrium};
use crate::policy::Policy;

/// How one plant state is obtained from the readings.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Source {
    /// The k-th measured value.
    Measured(usize),
    /// The backward difference of the k-th measured value (an angle's modulo a turn if set).
    Difference(usize, bool),
    /// Not observed: the equilibrium's value.
    Upright,
}

/// The discrete LQR acting on the raw readings with finite-difference velocities.
#[derive(Debug, Clone)]
pub struct FiniteDifferenceLqr {
    lqr: LqrPolicy,
    sensor: MeasurementModel,
    sources: Vec<Source>,
    equilibrium: Equilibrium,
    dt: f64,
    previous: Option<Vec<f64>>,
    state: Vec<f64>,
}

impl FiniteDifferenceLqr {
    /// The policy for `env`, which must observe a sensor's reading of a plant. A state named
    /// `<s>_dot` is the velocity of the state `<s>`.
    pub fn for_env(env: &dyn Env) -> Result<Self, EstimatorError> {
        let sensor = env.measurement().cloned().ok_or_else(|| {
            EstimatorError::Env(format!(
                "{} observes its full state; give it a sensor in its config, e.g. [measurement] \
                 measure = [\"x\", \"theta\"]",
                env.id()
            ))
        })?;
        let lqr = LqrPolicy::for_env(env, None, None, Design::Discrete { dt: env.dt() })?;
        let plant = env.plant().expect("LqrPolicy::for_env checked the plant");
        let names: Vec<&str> = plant.states().iter().map(|v| v.name).collect();
        let measured = |name: &str| sensor.names.iter().position(|m| m == name);
        let sources = names
            .iter()
            .map(|name| {
                if let Some(k) = measured(name) {
                    return Source::Measured(k);
                }
                match name.strip_suffix("_dot").and_then(measured) {
                    Some(k) => Source::Difference(k, sensor.angles[k]),
                    None => Source::Upright,
                }
            })
            .collect();
        Ok(Self {
            lqr,
            sources,
            equilibrium: plant.upright(),
            dt: env.dt(),
            previous: None,
            state: vec![0.0; names.len()],
            sensor,
        })
    }
}

impl Policy for FiniteDifferenceLqr {
    fn name(&self) -> String {
        "LQR (raw readings, finite differences)".into()
    }

    fn act(&mut self, obs: &[f64], _state: &[f64], action: &mut [f64]) -> Result<(), EnvError> {
        let reading = self.sensor.reading(obs)?;
        for (i, source) in self.sources.iter().enumerate() {
            self.state[i] = match *source {
                Source::Measured(k) => reading[k],
                // The first step has no earlier reading: the velocity is taken as 0.
                Source::Difference(k, angle) => self.previous.as_ref().map_or(0.0, |p| {
                    let d = reading[k] - p[k];
                    (if angle { wrap_angle(d) } else { d }) / self.dt
                }),
                Source::Upright => self.equilibrium.state[i],
            };
        }
        self.previous = Some(reading.to_vec());
        self.lqr.act(obs, &self.state, action)
    }

    fn reset(&mut self, _seed: Option<u64>) {
        self.previous = None;
    }
}
