//! Optimal control and estimation: linearization, Riccati equations, LQR, Kalman filters and
//! the hybrid LQR + RL controller, and the safety filters that stand between an agent and a plant.

pub mod estimator;
pub mod expm;
pub mod finite_difference;
pub mod hybrid;
pub mod kalman;
pub mod linearize;
pub mod lqg;
pub mod lqr;
pub mod riccati;
pub mod safety;

pub use finite_difference::FiniteDifferenceLqr;
pub use hybrid::{HybridPolicy, LinearityFactor};
pub use kalman::{dlqe, lqe, ContinuousKalman, DiscreteKalman, KalmanError, KalmanFilter};
pub use linearize::{linearize, zero_order_hold, Linearization};
pub use lqg::{LqgPolicy, LqgSettings};
pub use lqr::{Design, Lqr, LqrError, LqrPolicy};
