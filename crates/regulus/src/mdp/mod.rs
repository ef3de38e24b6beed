//! Finite Markov decision processes and their exact and tabular solvers.
//!
//! * [`model`]: the validated finite MDP ([`Mdp`]) with sparse transitions, and what every
//!   solver returns ([`Solution`]: V, Q and π).
//! * [`gridworld`]: the slides' gridworld ("Example: MDP") from a text map.
//! * [`graph`]: deterministic graph MDPs from an adjacency matrix (thesis §3.1).
//! * Exact solvers: [`value_iteration`], [`policy_iteration`], [`lp`] (the slides' linear
//!   program). They agree to round-off on every MDP.
//! * [`tabular`]: Q-learning (thesis eq. 2.8) and SARSA, which only sample the model.
//! * [`actor_critic`]: the slides' simple actor-critic (their Algorithm 3) with tables.
//! * [`problem`]: loading a problem by name or file and solving it by any method (what the
//!   CLI's `regulus solve` and Python's `regulus.solve` share).
//!
//! ```
//! use regulus::mdp::{gridworld::Gridworld, value_iteration::{value_iteration, ValueIterationConfig}};
//! let grid = Gridworld::slides();
//! let vi = value_iteration(grid.mdp(), &ValueIterationConfig::default()).unwrap();
//! assert!(vi.converged);
//! ```

pub mod actor_critic;
pub mod env;
mod error;
pub mod graph;
pub mod gridworld;
pub mod lp;
pub mod model;
pub mod policy_iteration;
pub mod problem;
pub mod tabular;
pub mod value_iteration;

pub use error::MdpError;
pub use model::{ActionSpec, Mdp, QTable, Solution, StateSpec, Transition};
