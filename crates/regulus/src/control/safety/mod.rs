//! Safety filters (the slides' "Safety"; Ames et al. 2019, Alshiekh et al. 2018): between an
//! agent and the plant, a filter passes the agent's action when it is safe and corrects it
//! minimally when it is not.
//!
//! - [`CbfFilter`]: a control-barrier-function filter for the control-affine plants
//!   ẋ = f(x) + g(x) u, which keeps every barrier h(x) ≥ 0 by min ½‖u − u_rl‖² subject to
//!   ḣ(x, u) ≥ −α h(x) (in closed form for a single input);
//! - [`LqrShield`]: a post-posed shield with the LQR as its fallback, on a verified sublevel
//!   set of the LQR's Lyapunov function.
//!
//! Both work on the raw plant state and physical actions; the env wrapper
//! [`Shielded`](crate::env::wrappers::Shielded) puts one between an agent and an env.

mod barrier;
mod cbf;
mod config;
mod shield;

pub use barrier::Barrier;
pub use cbf::{CbfFilter, Validity};
pub use config::ShieldConfig;
pub use shield::{LqrShield, ShieldLevel};

use thiserror::Error;

/// What a filter did to one action.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Correction {
    /// The applied action differs from the proposed one.
    pub corrected: bool,
    /// ‖applied − proposed‖ in physical units.
    pub magnitude: f64,
    /// No action within the actuator limits satisfies the constraints here; the applied action
    /// is the one that violates them least.
    pub infeasible: bool,
}

/// Given the plant state and a proposed action, the action to apply.
pub trait SafetyFilter: Send + std::fmt::Debug {
    /// A short name for tables and logs.
    fn name(&self) -> String;
    /// Writes the safe action for `proposed` at raw plant state `state` into `applied`
    /// (physical units, one value per actuator) and says what it changed.
    fn filter(&mut self, state: &[f64], proposed: &[f64], applied: &mut [f64]) -> Correction;
    /// A boxed copy.
    fn clone_box(&self) -> Box<dyn SafetyFilter>;
}

/// Why a filter could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SafetyError {
    /// The settings are wrong for this plant.
    #[error("{0}")]
    Settings(String),
    /// The plant or the env does not fit the filter.
    #[error("{0}")]
    Plant(String),
}
