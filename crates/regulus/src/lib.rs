//! # regulus
//!
//! Controllers for physical plants designed with reinforcement learning, side by side with
//! optimal control.
//!
//! One model of the physics serves everything: a [`plant`] is a continuous-time model
//! ẋ = f(x, u); a task puts a cost, an initial-state distribution and a termination rule on it;
//! an [`env`](mod@env) is plant + integrator + task with Gymnasium semantics. The same plant is
//! linearized for the LQR in [`control`]. Small finite problems live in [`mdp`].
//!
//! ## Angle convention (all plants)
//! Every pendulum angle θ is measured from the **upright** position: θ = 0 is upright,
//! θ = ±π hangs down, and θ grows in the direction a positive actuator command pushes the
//! pole. Arm angles (the Furuta pendulum's φ) grow in the direction of positive torque.
#![deny(missing_docs)]

pub mod agent;
pub mod bench;
pub mod control;
pub mod env;
pub mod export;
pub mod files;
pub mod mdp;
pub mod memory;
pub mod nn;
pub mod plant;
pub mod policy;
pub mod pomdp;
pub mod replay;
pub mod simulate;
pub mod study;
pub mod train;
