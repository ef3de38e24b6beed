//! The `shield` key of an env config: which filter stands between the agent and the plant.
//!
//! ```toml
//! shield = { kind = "lqr" }                                  # the LQR fallback, verified level
//! shield = { kind = "lqr", level = 30.0 }                    # … at a given level of xᵀPx
//! shield = { kind = "cbf" }                                  # CBF on the LQR's ellipsoid
//! shield = { kind = "cbf", limits = { theta = 0.4 }, alpha = 3.0 }
//! shield = { kind = "cbf", ellipsoid = { x = 1.5, x_dot = 3.0, theta = 0.5, theta_dot = 3.0 } }
//! ```
//!
//! A CBF shield with neither `ellipsoid` nor `limits` keeps the LQR's Lyapunov ellipsoid at the
//! level the LQR shield verifies: the one barrier that is valid on every balance plant by
//! construction (the LQR itself satisfies its condition). `intervention_penalty = p` subtracts
//! p · |Δa| from the reward of a corrected step (Δa in the env's [-1, 1] action units); it is
//! 0 unless asked for, so a correction is not punished by default.

use super::{Barrier, CbfFilter, LqrShield, SafetyError, SafetyFilter};
use crate::env::Env;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The default α of a CBF shield.
const DEFAULT_ALPHA: f64 = 3.0;

/// A shield's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum ShieldConfig {
    /// The CBF filter.
    Cbf {
        /// Half-axes of an axis-aligned ellipsoid barrier, by state name.
        #[serde(default)]
        ellipsoid: BTreeMap<String, f64>,
        /// |x̃| limits, by state name (each a position with a `<name>_dot` rate).
        #[serde(default)]
        limits: BTreeMap<String, f64>,
        /// Add the LQR's Lyapunov ellipsoid (the default when nothing else is given).
        #[serde(default)]
        lyapunov: bool,
        /// α of the class-K function α·h.
        #[serde(default = "default_alpha")]
        alpha: f64,
        /// Reward subtracted per unit of correction.
        #[serde(default)]
        intervention_penalty: f64,
    },
    /// The LQR fallback shield.
    Lqr {
        /// The level of x̃ᵀPx̃ (default: the largest one verified).
        level: Option<f64>,
        /// Reward subtracted per unit of correction.
        #[serde(default)]
        intervention_penalty: f64,
    },
}

fn default_alpha() -> f64 {
    DEFAULT_ALPHA
}

impl ShieldConfig {
    /// The reward subtracted per unit of correction.
    pub fn intervention_penalty(&self) -> f64 {
        match self {
            ShieldConfig::Cbf { intervention_penalty, .. }
            | ShieldConfig::Lqr { intervention_penalty, .. } => *intervention_penalty,
        }
    }

    /// Builds the filter for `env` (which must be built on a plant).
    pub fn build(&self, env: &dyn Env) -> Result<Box<dyn SafetyFilter>, SafetyError> {
        let penalty = self.intervention_penalty();
        if !(penalty.is_finite() && penalty >= 0.0) {
            return Err(SafetyError::Settings(format!(
                "shield.intervention_penalty = {penalty} must be ≥ 0"
            )));
        }
        let plant = env.plant().ok_or_else(|| {
            SafetyError::Plant(format!(
                "{} is not built on a regulus plant, so there is no model to shield with",
                env.id()
            ))
        })?;
        match self {
            ShieldConfig::Lqr { level, .. } => Ok(Box::new(LqrShield::for_env(env, *level)?.0)),
            ShieldConfig::Cbf { ellipsoid, limits, lyapunov, alpha, .. } => {
                let mut barriers = Vec::new();
                if !ellipsoid.is_empty() {
                    let axes: Vec<(&str, f64)> = ellipsoid.iter().map(|(k, v)| (k.as_str(), *v)).collect();
                    barriers.push(Barrier::ellipsoid(plant, &axes)?);
                }
                for (name, limit) in limits {
                    barriers.push(Barrier::limit(plant, name, *limit)?);
                }
                if *lyapunov || barriers.is_empty() {
                    let (shield, level) = LqrShield::for_env(env, None)?;
                    barriers.push(Barrier::quadratic(plant, shield.lyapunov_matrix().clone(), level.level)?);
                }
                Ok(Box::new(CbfFilter::new(plant, barriers, *alpha)?))
            }
        }
    }
}
