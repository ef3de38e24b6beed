//! Swing-up and hybrid control (thesis §3.4, Figs. 18–20, Table 2): one deterministic
//! episode from the hanging state with the trained RL policy alone and with the hybrid
//! u = LF·u_LQR + (1 − LF)·u_RL (eqs. 2.15–2.16), and the total cost J = Σ L(x, u) of each.
//!
//! The LQR is the discrete design at the env's Δt: it is stable when sampled by construction,
//! while the continuous design of the Furuta pendulum is not at 25 ms (see
//! [`crate::control::lqr::Lqr::sampled_spectral_radius`]).

use crate::control::hybrid::{HybridPolicy, LinearityFactor};
use crate::control::lqr::{Design, LqrPolicy};
use crate::env::{Env, ResetOptions};
use crate::plant::wrap_angle;
use crate::policy::{rollout, Policy, Trajectory};
use serde::Serialize;

/// How close to upright, and for how much of the episode's end, counts as "held".
pub const HELD_TOLERANCE_RAD: f64 = 0.2;
/// The final fraction of the episode that must stay within [`HELD_TOLERANCE_RAD`].
pub const HELD_FRACTION: f64 = 0.1;

/// One controller's episode.
#[derive(Debug, Clone, PartialEq)]
pub struct SwingUpRun {
    /// The controller's name.
    pub label: String,
    /// The recorded episode.
    pub trajectory: Trajectory,
    /// J = Σ L(x, u) over the episode (the task's cost, without the reward offset).
    pub total_cost: f64,
    /// The pole stayed within [`HELD_TOLERANCE_RAD`] of upright over the last
    /// [`HELD_FRACTION`] of the episode.
    pub held_upright: bool,
    /// The first time (s) after which the pole stays within the tolerance, if it does.
    pub settled_at: Option<f64>,
}

/// Pure RL against the hybrid on one plant.
#[derive(Debug, Clone, PartialEq)]
pub struct SwingUpComparison {
    /// Env id.
    pub env: String,
    /// The RL policy alone.
    pub pure: SwingUpRun,
    /// LQR near upright blended with the RL policy.
    pub hybrid: SwingUpRun,
}

impl SwingUpComparison {
    /// ΔJ / J_RL = (J_RL − J_hybrid) / J_RL, the thesis's figure of merit (Table 2).
    pub fn relative_reduction(&self) -> f64 {
        (self.pure.total_cost - self.hybrid.total_cost) / self.pure.total_cost
    }
}

/// Summary numbers of a comparison (for JSON and the report).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SwingUpSummary {
    /// Env id.
    pub env: String,
    /// J of the RL policy alone.
    pub cost_pure: f64,
    /// J of the hybrid.
    pub cost_hybrid: f64,
    /// ΔJ / J_RL.
    pub relative_reduction: f64,
    /// The RL policy alone held the pole upright at the end.
    pub held_pure: bool,
    /// The hybrid held it.
    pub held_hybrid: bool,
    /// When the RL policy alone was upright for good (s), if it was.
    pub settled_pure: Option<f64>,
    /// When the hybrid was.
    pub settled_hybrid: Option<f64>,
    /// The step at which the RL policy's episode terminated, if it did before the horizon.
    pub terminated_pure: Option<usize>,
    /// The step at which the hybrid's did.
    pub terminated_hybrid: Option<usize>,
}

impl From<&SwingUpComparison> for SwingUpSummary {
    fn from(c: &SwingUpComparison) -> Self {
        Self {
            env: c.env.clone(),
            cost_pure: c.pure.total_cost,
            cost_hybrid: c.hybrid.total_cost,
            relative_reduction: c.relative_reduction(),
            held_pure: c.pure.held_upright,
            held_hybrid: c.hybrid.held_upright,
            settled_pure: c.pure.settled_at,
            settled_hybrid: c.hybrid.settled_at,
            terminated_pure: c.pure.terminated_at(),
            terminated_hybrid: c.hybrid.terminated_at(),
        }
    }
}

impl SwingUpRun {
    /// The step (1-based) at which the episode terminated, if it did.
    pub fn terminated_at(&self) -> Option<usize> {
        self.trajectory.steps.last().filter(|s| s.terminated).map(|_| self.trajectory.steps.len())
    }
}

/// Where an episode starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// Exactly at the task's start state (hanging at rest).
    Center,
    /// Drawn from the task's start distribution with this reset seed.
    Random(u64),
}

fn run_one(
    env: &mut dyn Env,
    label: String,
    policy: &mut dyn Policy,
    pole: usize,
    start: Start,
) -> Result<SwingUpRun, super::StudyError> {
    let task = env.task().cloned().ok_or_else(|| {
        super::StudyError::Config(format!(
            "{} has no quadratic-cost task; the swing-up study needs one",
            env.id()
        ))
    })?;
    let trajectory = match start {
        Start::Center => {
            rollout(env, policy, task.horizon, Some(0), &ResetOptions::from_state(task.init_center.clone()))?
        }
        Start::Random(seed) => rollout(env, policy, task.horizon, Some(seed), &ResetOptions::default())?,
    };
    let total_cost = trajectory.steps.iter().map(|s| task.offset - s.reward).sum();
    let within = |s: &crate::policy::Transition| wrap_angle(s.state[pole]).abs() <= HELD_TOLERANCE_RAD;
    let n = trajectory.steps.len();
    let tail = ((n as f64 * HELD_FRACTION).ceil() as usize).max(1);
    let held_upright = n == task.horizon && trajectory.steps[n - tail..].iter().all(within);
    let last_outside = trajectory.steps.iter().rposition(|s| !within(s));
    let settled_at = match last_outside {
        None => Some(0.0),
        Some(k) if k + 1 < n => Some(trajectory.steps[k].time),
        Some(_) => None,
    };
    Ok(SwingUpRun { label, trajectory, total_cost, held_upright, settled_at })
}

/// Runs the RL policy alone (`rl`) and blended with the discrete LQR of `env` (`rl_in_hybrid`,
/// a second copy, so that neither run sees the other's internal state) from the task's start
/// state.
pub fn compare(
    env: &mut dyn Env,
    rl: Box<dyn Policy>,
    rl_in_hybrid: Box<dyn Policy>,
) -> Result<SwingUpComparison, super::StudyError> {
    Ok(compare_at(env, rl, rl_in_hybrid, &[Start::Center])?.remove(0))
}

/// [`compare`] from each of `starts`, one comparison per start.
pub fn compare_at(
    env: &mut dyn Env,
    mut rl: Box<dyn Policy>,
    rl_in_hybrid: Box<dyn Policy>,
    starts: &[Start],
) -> Result<Vec<SwingUpComparison>, super::StudyError> {
    let plant = env
        .plant()
        .ok_or_else(|| super::StudyError::Config(format!("{} is not built on a regulus plant", env.id())))?;
    let factor = LinearityFactor::for_plant(plant);
    let lqr = LqrPolicy::for_env(env, None, None, Design::Discrete { dt: env.dt() })
        .map_err(|e| super::StudyError::Config(format!("LQR for {}: {e}", env.id())))?;
    let mut hybrid_policy = HybridPolicy::new(Box::new(lqr), rl_in_hybrid, factor);
    starts
        .iter()
        .map(|&start| {
            let pure = run_one(env, "TD3".into(), rl.as_mut(), factor.state_index, start)?;
            let hybrid =
                run_one(env, "hybrid (LQR + TD3)".into(), &mut hybrid_policy, factor.state_index, start)?;
            Ok(SwingUpComparison { env: env.id().to_string(), pure, hybrid })
        })
        .collect()
}
