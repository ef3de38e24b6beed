//! What a sensor measures: a subset of the plant's states, with Gaussian noise and a bias, in
//! the states' own units. Wrapped around a plant env,
//! [`Measurement`](super::wrappers::Measurement) makes those readings the
//! observation, so a learning agent sees exactly what an estimator sees (thesis §2.1, the
//! slides' POMDPs):
//!
//! ```toml
//! [measurement]
//! measure = ["x", "theta"]   # the plant's state names
//! noise_std = [0.01]         # one per measured state, or one for all (default 0)
//! bias = [0.0, 0.002]        # a calibration error no controller is told of (default 0)
//! ```
//!
//! yᵢ = x_{sᵢ} + bᵢ + vᵢ, vᵢ ~ N(0, σᵢ²) independent at every step; an angle is read modulo a
//! turn, in (−π, π], as an absolute encoder reads it. The noise generator is re-seeded from the
//! reset seed, so noisy runs repeat.

use super::EnvError;
use crate::plant::{Plant, VarKind};
use serde::{Deserialize, Serialize};

/// The `[measurement]` section of an env config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasurementConfig {
    /// The measured states, by the plant's names.
    pub measure: Vec<String>,
    /// Noise standard deviations: one per measured state, or one for all.
    #[serde(default = "zero")]
    pub noise_std: Vec<f64>,
    /// Constant offsets: one per measured state, or one for all.
    #[serde(default = "zero")]
    pub bias: Vec<f64>,
}

fn zero() -> Vec<f64> {
    vec![0.0]
}

/// A resolved sensor model: which states, how noisy, how biased.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasurementModel {
    /// The measured states' names, in measurement order.
    pub names: Vec<String>,
    /// Their indices in the plant's state.
    pub states: Vec<usize>,
    /// Whether each is an angle (read modulo a turn).
    pub angles: Vec<bool>,
    /// Noise standard deviation of each.
    pub noise_std: Vec<f64>,
    /// Bias of each.
    pub bias: Vec<f64>,
}

impl MeasurementModel {
    /// Resolves `config` against `plant`'s states.
    pub fn new(plant: &dyn Plant, config: &MeasurementConfig) -> Result<Self, EnvError> {
        let vars = plant.states();
        let known = || vars.iter().map(|v| v.name).collect::<Vec<_>>().join(", ");
        if config.measure.is_empty() {
            return Err(EnvError::InvalidConfig(format!(
                "measurement.measure is empty: name the measured states of the {} plant ({})",
                plant.name(),
                known()
            )));
        }
        let mut states = Vec::new();
        for (k, name) in config.measure.iter().enumerate() {
            let Some(i) = vars.iter().position(|v| v.name == name) else {
                return Err(EnvError::InvalidConfig(format!(
                    "measurement.measure: the {} plant has no state `{name}`; its states are {}",
                    plant.name(),
                    known()
                )));
            };
            if config.measure[..k].contains(name) {
                return Err(EnvError::InvalidConfig(format!(
                    "measurement.measure names `{name}` twice; name each state once"
                )));
            }
            states.push(i);
        }
        let p = states.len();
        let noise_std = per_measurement("noise_std", &config.noise_std, p)?;
        if let Some(s) = noise_std.iter().find(|s| !(s.is_finite() && **s >= 0.0)) {
            return Err(EnvError::InvalidConfig(format!(
                "measurement.noise_std = {s}: a standard deviation must be finite and ≥ 0"
            )));
        }
        let bias = per_measurement("bias", &config.bias, p)?;
        if let Some(b) = bias.iter().find(|b| !b.is_finite()) {
            return Err(EnvError::InvalidConfig(format!("measurement.bias = {b} must be finite")));
        }
        Ok(Self {
            names: config.measure.clone(),
            angles: states.iter().map(|&i| vars[i].kind == VarKind::Angle).collect(),
            states,
            noise_std,
            bias,
        })
    }

    /// Number of measured values.
    pub fn len(&self) -> usize {
        self.states.len()
    }

    /// Whether nothing is measured (never, for a validated model).
    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }

    /// The newest measurement in an observation: its last [`MeasurementModel::len`] values
    /// (a [`FrameStack`](super::wrappers::FrameStack) puts the oldest frame first).
    pub fn latest<'a>(&self, obs: &'a [f64]) -> &'a [f64] {
        &obs[obs.len().saturating_sub(self.len())..]
    }

    /// [`MeasurementModel::latest`], or an error when the observation is too short to hold a
    /// reading (a controller built for another env).
    pub fn reading<'a>(&self, obs: &'a [f64]) -> Result<&'a [f64], EnvError> {
        if obs.len() < self.len() {
            return Err(EnvError::InvalidAction(format!(
                "the controller reads {} measured values ({}), the observation has {}",
                self.len(),
                self.names.join(", "),
                obs.len()
            )));
        }
        Ok(self.latest(obs))
    }
}

fn per_measurement(what: &str, values: &[f64], p: usize) -> Result<Vec<f64>, EnvError> {
    match values.len() {
        1 => Ok(vec![values[0]; p]),
        n if n == p => Ok(values.to_vec()),
        n => Err(EnvError::InvalidConfig(format!(
            "measurement.{what} has {n} values for {p} measured states: give 1 or {p}"
        ))),
    }
}
