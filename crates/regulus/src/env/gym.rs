//! Exact ports of Gymnasium's classic-control `Pendulum-v1` and `CartPole-v1` (Gymnasium
//! 1.x `gymnasium/envs/classic_control/{pendulum,cartpole}.py`): the same constants,
//! integrator, reward, termination and spaces, so results compare 1:1 with published
//! Stable-Baselines3 and CleanRL numbers. The time limits (200 and 500 steps) are applied by
//! the registry, as `gymnasium.make` does. They keep Gymnasium's own action spaces and angle
//! conventions rather than regulus's [-1, 1] actions, because that is what makes them ports.
//! Only the random initial state differs (NumPy's generator is not reproduced); set the exact
//! state through [`ResetOptions::state`] to replay a Gymnasium trajectory.
//!
//! ## `Pendulum-v1`
//! | | |
//! |---|---|
//! | state | (θ, θ̇), θ = 0 upright |
//! | observation | `Box([-1, -1, -8], [1, 1, 8])`: (cos θ, sin θ, θ̇) |
//! | action | `Box(1, [-2, 2])`: torque, clipped |
//! | dynamics | θ̇ ← clip(θ̇ + (3g/(2l) sin θ + 3/(m l²) u) dt, ±8); θ ← θ + θ̇ dt; g = 10, m = l = 1, dt = 0.05 |
//! | reward | −(normalize(θ)² + 0.1 θ̇² + 0.001 u²), computed on the state before the step |
//! | start | θ ~ U(−π, π), θ̇ ~ U(−1, 1) |
//! | termination | never (truncated at 200 steps) |
//!
//! ## `CartPole-v1`
//! | | |
//! |---|---|
//! | state | (x, ẋ, θ, θ̇), θ = 0 upright |
//! | observation | `Box([-4.8, -inf, -0.4189, -inf], [4.8, inf, 0.4189, inf])` |
//! | action | `Discrete(2)`: 0 pushes left (−10 N), 1 pushes right (+10 N) |
//! | dynamics | Barto–Sutton–Anderson equations, explicit Euler, τ = 0.02 s |
//! | reward | +1 every step, including the terminating one; 0 for steps after termination |
//! | start | each state variable ~ U(−0.05, 0.05) |
//! | termination | \|x\| > 2.4 or \|θ\| > 12° (truncated at 500 steps) |

use super::{check_continuous, Action, Env, EnvError, Info, ResetOptions, Space, Step};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use std::f64::consts::PI;

/// Gymnasium's `Pendulum-v1`.
#[derive(Debug, Clone)]
pub struct PendulumV1 {
    state: [f64; 2],
    obs: [f64; 3],
    action: [f64; 1],
    observation_space: Space,
    action_space: Space,
    rng: Pcg64Mcg,
    ready: bool,
    elapsed: usize,
}

impl PendulumV1 {
    const MAX_SPEED: f64 = 8.0;
    const MAX_TORQUE: f64 = 2.0;
    const DT: f64 = 0.05;
    const G: f64 = 10.0;
    const M: f64 = 1.0;
    const L: f64 = 1.0;

    /// A new env (not yet reset).
    pub fn new() -> Self {
        Self {
            state: [0.0; 2],
            obs: [1.0, 0.0, 0.0],
            action: [0.0],
            observation_space: Space::Box { low: vec![-1.0, -1.0, -8.0], high: vec![1.0, 1.0, 8.0] },
            action_space: Space::uniform_box(1, -Self::MAX_TORQUE, Self::MAX_TORQUE),
            rng: Pcg64Mcg::seed_from_u64(0),
            ready: false,
            elapsed: 0,
        }
    }

    fn write_observation(&mut self) {
        self.obs = [self.state[0].cos(), self.state[0].sin(), self.state[1]];
    }
}

impl Default for PendulumV1 {
    fn default() -> Self {
        Self::new()
    }
}

/// Python's `((x + π) % 2π) − π`, which maps into [−π, π).
fn angle_normalize(x: f64) -> f64 {
    (x + PI).rem_euclid(2.0 * PI) - PI
}

fn reset_state<const N: usize>(
    rng: &mut Pcg64Mcg,
    seed: Option<u64>,
    options: &ResetOptions,
    high: [f64; N],
    state: &mut [f64; N],
    id: &str,
) -> Result<(), EnvError> {
    if let Some(seed) = seed {
        *rng = Pcg64Mcg::seed_from_u64(seed);
    }
    match &options.state {
        Some(x0) => {
            if x0.len() != N || x0.iter().any(|v| !v.is_finite()) {
                return Err(EnvError::InvalidReset(format!(
                    "{id} needs an initial state of {N} finite values, got {x0:?}"
                )));
            }
            state.copy_from_slice(x0);
        }
        None => {
            for (s, h) in state.iter_mut().zip(high) {
                *s = rng.random_range(-h..h);
            }
        }
    }
    Ok(())
}

impl Env for PendulumV1 {
    fn id(&self) -> &str {
        "Pendulum-v1"
    }
    fn observation_space(&self) -> &Space {
        &self.observation_space
    }
    fn action_space(&self) -> &Space {
        &self.action_space
    }
    fn reset(&mut self, seed: Option<u64>, options: &ResetOptions) -> Result<(&[f64], Info), EnvError> {
        reset_state(&mut self.rng, seed, options, [PI, 1.0], &mut self.state, "Pendulum-v1")?;
        self.ready = true;
        self.elapsed = 0;
        self.action = [0.0];
        self.write_observation();
        Ok((&self.obs, Info::default()))
    }
    fn step(&mut self, action: Action<'_>) -> Result<Step<'_>, EnvError> {
        if !self.ready {
            return Err(EnvError::NotReset);
        }
        let a = check_continuous(action, 1)?;
        let [th, thdot] = self.state;
        let u = a[0].clamp(-Self::MAX_TORQUE, Self::MAX_TORQUE);
        let cost = angle_normalize(th).powi(2) + 0.1 * thdot * thdot + 0.001 * u * u;
        let mut newthdot = thdot
            + (3.0 * Self::G / (2.0 * Self::L) * th.sin() + 3.0 / (Self::M * Self::L * Self::L) * u)
                * Self::DT;
        newthdot = newthdot.clamp(-Self::MAX_SPEED, Self::MAX_SPEED);
        let newth = th + newthdot * Self::DT;
        self.state = [newth, newthdot];
        self.action = [u];
        self.elapsed += 1;
        self.write_observation();
        Ok(Step {
            obs: &self.obs,
            reward: -cost,
            terminated: false,
            truncated: false,
            info: Info { cost, elapsed_steps: self.elapsed, is_success: None, shield: None },
        })
    }
    fn observation(&self) -> &[f64] {
        &self.obs
    }
    fn state(&self) -> &[f64] {
        &self.state
    }
    fn state_names(&self) -> Vec<&'static str> {
        vec!["theta", "theta_dot"]
    }
    fn action_names(&self) -> Vec<&'static str> {
        vec!["torque"]
    }
    fn applied_action(&self) -> &[f64] {
        &self.action
    }
    fn dt(&self) -> f64 {
        Self::DT
    }
    /// −(θ² + 0.1 θ̇² + 0.001 u²) ≤ 0, reached upright at rest with no torque.
    fn reward_bound(&self) -> Option<f64> {
        Some(0.0)
    }
}

/// Gymnasium's `CartPole-v1`.
#[derive(Debug, Clone)]
pub struct CartPoleV1 {
    state: [f64; 4],
    force: [f64; 1],
    observation_space: Space,
    action_space: Space,
    rng: Pcg64Mcg,
    ready: bool,
    elapsed: usize,
    steps_beyond_terminated: Option<usize>,
}

impl CartPoleV1 {
    const GRAVITY: f64 = 9.8;
    const MASSCART: f64 = 1.0;
    const MASSPOLE: f64 = 0.1;
    const TOTAL_MASS: f64 = Self::MASSPOLE + Self::MASSCART;
    const LENGTH: f64 = 0.5;
    const POLEMASS_LENGTH: f64 = Self::MASSPOLE * Self::LENGTH;
    const FORCE_MAG: f64 = 10.0;
    const TAU: f64 = 0.02;
    const THETA_THRESHOLD: f64 = 12.0 * 2.0 * PI / 360.0;
    const X_THRESHOLD: f64 = 2.4;

    /// A new env (not yet reset).
    pub fn new() -> Self {
        let high = vec![Self::X_THRESHOLD * 2.0, f64::INFINITY, Self::THETA_THRESHOLD * 2.0, f64::INFINITY];
        Self {
            state: [0.0; 4],
            force: [0.0],
            observation_space: Space::Box { low: high.iter().map(|h| -h).collect(), high },
            action_space: Space::Discrete { n: 2 },
            rng: Pcg64Mcg::seed_from_u64(0),
            ready: false,
            elapsed: 0,
            steps_beyond_terminated: None,
        }
    }
}

impl Default for CartPoleV1 {
    fn default() -> Self {
        Self::new()
    }
}

impl Env for CartPoleV1 {
    fn id(&self) -> &str {
        "CartPole-v1"
    }
    fn observation_space(&self) -> &Space {
        &self.observation_space
    }
    fn action_space(&self) -> &Space {
        &self.action_space
    }
    fn reset(&mut self, seed: Option<u64>, options: &ResetOptions) -> Result<(&[f64], Info), EnvError> {
        reset_state(&mut self.rng, seed, options, [0.05; 4], &mut self.state, "CartPole-v1")?;
        self.ready = true;
        self.elapsed = 0;
        self.force = [0.0];
        self.steps_beyond_terminated = None;
        Ok((&self.state, Info::default()))
    }
    fn step(&mut self, action: Action<'_>) -> Result<Step<'_>, EnvError> {
        if !self.ready {
            return Err(EnvError::NotReset);
        }
        let force = match action {
            Action::Discrete(0) => -Self::FORCE_MAG,
            Action::Discrete(1) => Self::FORCE_MAG,
            Action::Discrete(i) => {
                return Err(EnvError::InvalidAction(format!("CartPole-v1 takes the action 0 or 1, got {i}")))
            }
            Action::Continuous(_) => {
                return Err(EnvError::InvalidAction(
                    "CartPole-v1 has a Discrete(2) action space; pass Action::Discrete(0 or 1)".into(),
                ))
            }
        };
        let [x, x_dot, theta, theta_dot] = self.state;
        let (sintheta, costheta) = theta.sin_cos();
        let temp = (force + Self::POLEMASS_LENGTH * theta_dot * theta_dot * sintheta) / Self::TOTAL_MASS;
        let thetaacc = (Self::GRAVITY * sintheta - costheta * temp)
            / (Self::LENGTH * (4.0 / 3.0 - Self::MASSPOLE * costheta * costheta / Self::TOTAL_MASS));
        let xacc = temp - Self::POLEMASS_LENGTH * thetaacc * costheta / Self::TOTAL_MASS;
        // Gymnasium's default kinematics_integrator = "euler": positions use the old velocities.
        self.state = [
            x + Self::TAU * x_dot,
            x_dot + Self::TAU * xacc,
            theta + Self::TAU * theta_dot,
            theta_dot + Self::TAU * thetaacc,
        ];
        self.force = [force];
        self.elapsed += 1;
        let [x, _, theta, _] = self.state;
        let terminated = !(-Self::X_THRESHOLD..=Self::X_THRESHOLD).contains(&x)
            || !(-Self::THETA_THRESHOLD..=Self::THETA_THRESHOLD).contains(&theta);
        let reward = if !terminated {
            1.0
        } else if let Some(beyond) = self.steps_beyond_terminated.as_mut() {
            *beyond += 1;
            0.0
        } else {
            self.steps_beyond_terminated = Some(0);
            1.0
        };
        Ok(Step {
            obs: &self.state,
            reward,
            terminated,
            truncated: false,
            info: Info { cost: 0.0, elapsed_steps: self.elapsed, is_success: None, shield: None },
        })
    }
    fn observation(&self) -> &[f64] {
        &self.state
    }
    fn state(&self) -> &[f64] {
        &self.state
    }
    fn state_names(&self) -> Vec<&'static str> {
        vec!["x", "x_dot", "theta", "theta_dot"]
    }
    fn action_names(&self) -> Vec<&'static str> {
        vec!["force"]
    }
    fn applied_action(&self) -> &[f64] {
        &self.force
    }
    fn dt(&self) -> f64 {
        Self::TAU
    }
    /// Every step pays 1.
    fn reward_bound(&self) -> Option<f64> {
        Some(1.0)
    }
}
