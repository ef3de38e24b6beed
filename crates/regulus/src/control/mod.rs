//! Optimal control: linearization, Riccati equations, LQR and the hybrid LQR + RL controller.

pub mod expm;
pub mod hybrid;
pub mod linearize;
pub mod lqr;
pub mod riccati;

pub use hybrid::{HybridPolicy, LinearityFactor};
pub use linearize::{linearize, zero_order_hold, Linearization};
pub use lqr::{Design, Lqr, LqrError, LqrPolicy};
