//! The registered env ids (Gymnasium's `gymnasium.make`).
//!
//! | id | plant | horizon | start | terminates when |
//! |---|---|---|---|---|
//! | `pendulum-balance` | pendulum (§3.3.1), cost eq. 3.1 | 100 | θ ~ U(±45°) | never |
//! | `cartpole-balance` | cart-pole (§3.3.2), cost eq. 3.2, offset 5 | 300 | θ ~ U(±45°) | \|x\| > 5 m or \|θ\| > 90° |
//! | `furuta-balance` | Furuta (§3.3.3), cost eq. 3.3, offset 5 | 300 | θ ~ U(±45°) | \|θ\| > 90° |
//! | `pendulum-swingup` | pendulum, cost eq. 3.1 | 200 | hanging, θ = π ± 0.05 | never |
//! | `cartpole-swingup` | cart-pole, cost eq. 3.2, offset 20 | 400 | hanging, θ = π ± 0.05 | \|x\| > 5 m |
//! | `furuta-swingup` | Furuta, Table 1 parameters, cost of §3.4.1, offset 100 | 400 | hanging, θ = π ± 0.05 | \|φ\| > 170° (the arm's stop) |
//! | `Pendulum-v1` | Gymnasium port | 200 | Gymnasium's | never |
//! | `CartPole-v1` | Gymnasium port | 500 | Gymnasium's | Gymnasium's |
//! | `robot-nav` | diff-drive robot, 10-beam lidar, map `stage` (survey §1); Δt = 0.1 s | 500 | start, goal random in free space | collision or arrival |
//! | `robot-nav-discrete` | the same, 5 turn rates at 0.15 m/s (TurtleBot3 DQN) | 500 | as `robot-nav` | collision or arrival |
//! | `tiger` | the tiger POMDP ([`crate::pomdp::env`]) | 100 | tiger side ~ b₀ | never |
//! | `gridworld-pomdp` | the slides' gridworld as a POMDP ([`crate::pomdp::gridworld`]) | 100 | the `S` cell | after an exit |
//!
//! All thesis envs use Δt = 0.025 s and adaptive RK4; for the robot envs see [`super::robot`],
//! whose config keys are those of [`RobotNavConfig`](super::robot::RobotNavConfig). The offsets
//! make rewards mostly positive where an episode can end early (thesis §2.8): 5 exceeds the cost
//! of a 45° tilt, 20 that of hanging at rest. The §3.4.1 Furuta swing-up cost is printed with φ̇ and θ̇ twice
//! (`0.3φ̇² + 0.03θ̇² + 10θ² + 1.0θ̇² + 0.0001u²`); it is read as
//! 0.3φ² + 0.03φ̇² + 10θ² + θ̇² + 0.0001u², the balance cost's pattern with a heavier θ.
//! Without a stop, TD3 settles on the local optimum the thesis describes in §2.8: the arm spins
//! at ~7 rad/s and holds the pole near horizontal, where the wrapped φ costs little (seed 0 of
//! the 200k-step preset, evaluation −13 329). As the thesis did, the swing-up therefore ends
//! when the arm turns past a stop, at 170° either way — below 180°, so (sin φ, cos φ) still tell
//! the agent how far it is from it — and the offset of 100 (above the 98.7 of hanging at rest)
//! keeps the episode's end from paying.
//!
//! [`make_with_config`] overrides any of it from TOML:
//! ```toml
//! dt = 0.025
//! integrator = { method = "rk4", substeps = 4 }
//! [plant]          # the plant's parameter struct, e.g. PendulumParams
//! mass = 1.2
//! [task]           # any field of Task
//! offset = 1.0
//! horizon = 150
//! [measurement]    # observe a sensor's reading instead of the state (MeasurementConfig)
//! measure = ["x", "theta"]
//! noise_std = [0.01]
//! ```
//! and `frame_stack = k` (a top-level key) makes the observation the last k of them;
//! `shield = { kind = "cbf" | "lqr", ... }` puts a safety filter on the actions
//! ([`crate::control::safety::ShieldConfig`]).

use super::gym::{CartPoleV1, PendulumV1};
use super::measurement::MeasurementConfig;
use super::robot::RobotNav;
use super::wrappers::{FrameStack, Measurement, Shielded, TimeLimit};
use super::{Env, EnvError, PlantEnv, Task};
use crate::control::safety::ShieldConfig;
use crate::plant::{
    CartPole, CartPoleParams, Furuta, FurutaParams, Integrator, Pendulum, PendulumParams, Plant,
};
use serde::de::DeserializeOwned;
use serde::Deserialize;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// A registered env: its id, horizon and a one-line description.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvSpec {
    /// The id passed to [`make`].
    pub id: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// Episode length in steps.
    pub horizon: usize,
}

/// Where `furuta-swingup`'s arm meets its stop: 170°.
const ARM_STOP_RAD: f64 = 170.0 * PI / 180.0;

const SPECS: [EnvSpec; 12] = [
    EnvSpec {
        id: "pendulum-balance",
        description: "simple pendulum, balance upright from up to 45° (thesis §3.3.1)",
        horizon: 100,
    },
    EnvSpec {
        id: "cartpole-balance",
        description: "cart-pole, balance upright from up to 45° (thesis §3.3.2)",
        horizon: 300,
    },
    EnvSpec {
        id: "furuta-balance",
        description: "rotary (Furuta) pendulum, balance upright from up to 45° (thesis §3.3.3)",
        horizon: 300,
    },
    EnvSpec {
        id: "pendulum-swingup",
        description: "simple pendulum, swing up from hanging and hold (thesis §3.4)",
        horizon: 200,
    },
    EnvSpec {
        id: "cartpole-swingup",
        description: "cart-pole, swing up from hanging and hold (thesis §3.4)",
        horizon: 400,
    },
    EnvSpec {
        id: "furuta-swingup",
        description:
            "Furuta pendulum with Table 1 parameters, swing up and hold, arm stop at ±170° (thesis §3.4.1)",
        horizon: 400,
    },
    EnvSpec { id: "Pendulum-v1", description: "exact port of Gymnasium's Pendulum-v1", horizon: 200 },
    EnvSpec { id: "CartPole-v1", description: "exact port of Gymnasium's CartPole-v1", horizon: 500 },
    EnvSpec {
        id: "robot-nav",
        description: "differential-drive robot to a goal by laser ranges, continuous (v, ω) (survey §1)",
        horizon: 500,
    },
    EnvSpec {
        id: "robot-nav-discrete",
        description: "differential-drive robot to a goal by laser ranges, 5 turn rates (TurtleBot3 DQN)",
        horizon: 500,
    },
    EnvSpec {
        id: "tiger",
        description: "the tiger POMDP (Kaelbling, Littman & Cassandra 1998): observations only",
        horizon: 100,
    },
    EnvSpec {
        id: "gridworld-pomdp",
        description: "the slides' gridworld as a POMDP: noisy wall readings, the cell hidden",
        horizon: 100,
    },
];

/// Every registered env.
pub fn registered() -> &'static [EnvSpec] {
    &SPECS
}

/// Builds the env `id` with its default configuration, wrapped in its time limit.
pub fn make(id: &str) -> Result<Box<dyn Env>, EnvError> {
    make_with_config(id, "")
}

/// Per-env overrides read from TOML; every key is optional, unknown keys are errors.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EnvConfig<P> {
    dt: Option<f64>,
    integrator: Option<Integrator>,
    plant: Option<P>,
    task: Option<TaskOverrides>,
    measurement: Option<MeasurementConfig>,
    frame_stack: Option<usize>,
    shield: Option<ShieldConfig>,
}

impl<P> EnvConfig<P> {
    /// The settings between the agent and the plant, which every plant env applies alike.
    fn observe(&mut self) -> Observe {
        Observe {
            measurement: self.measurement.take(),
            frame_stack: self.frame_stack,
            shield: self.shield.take(),
        }
    }
}

/// What stands between the agent and the plant: a safety filter on the actions, a sensor's
/// reading instead of the state, and stacked frames.
struct Observe {
    measurement: Option<MeasurementConfig>,
    frame_stack: Option<usize>,
    shield: Option<ShieldConfig>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct TaskOverrides {
    q: Option<Vec<f64>>,
    r: Option<Vec<f64>>,
    offset: Option<f64>,
    init_center: Option<Vec<f64>>,
    init_half_width: Option<Vec<f64>>,
    limits: Option<Vec<f64>>,
    horizon: Option<usize>,
}

impl TaskOverrides {
    fn apply(self, task: &mut Task) {
        macro_rules! set {
            ($($f:ident),*) => { $( if let Some(v) = self.$f { task.$f = v; } )* };
        }
        set!(q, r, offset, init_center, init_half_width, limits, horizon);
    }
}

/// Builds the env `id` with the overrides in `config` (TOML text; empty for the defaults).
pub fn make_with_config(id: &str, config: &str) -> Result<Box<dyn Env>, EnvError> {
    let spec = SPECS.iter().find(|s| s.id == id).ok_or_else(|| EnvError::UnknownId {
        id: id.to_string(),
        known: SPECS.iter().map(|s| s.id.to_string()).collect(),
    })?;
    let inner: Box<dyn Env> = match id {
        "Pendulum-v1" | "CartPole-v1" => {
            if !config.trim().is_empty() {
                return Err(EnvError::InvalidConfig(format!(
                    "{id} is an exact Gymnasium port and takes no config; use a regulus env id to change parameters"
                )));
            }
            if id == "Pendulum-v1" {
                Box::new(PendulumV1::new())
            } else {
                Box::new(CartPoleV1::new())
            }
        }
        "pendulum-balance" | "pendulum-swingup" => {
            let mut cfg: EnvConfig<PendulumParams> = parse(id, config)?;
            let plant = Pendulum::new(cfg.plant.unwrap_or_default())?;
            let swing = id.ends_with("swingup");
            let task = Task {
                q: vec![1.0, 0.2],
                r: vec![0.1],
                offset: 0.0,
                init_center: vec![if swing { PI } else { 0.0 }, 0.0],
                init_half_width: vec![if swing { 0.05 } else { FRAC_PI_4 }, 0.0],
                limits: vec![f64::INFINITY; 2],
                horizon: spec.horizon,
            };
            build(id, Box::new(plant), task, cfg.observe(), cfg.dt, cfg.integrator, cfg.task)?
        }
        "cartpole-balance" | "cartpole-swingup" => {
            let mut cfg: EnvConfig<CartPoleParams> = parse(id, config)?;
            let plant = CartPole::new(cfg.plant.unwrap_or_default())?;
            let swing = id.ends_with("swingup");
            let task = Task {
                q: vec![3.0, 0.1, 2.0, 0.2],
                r: vec![0.01],
                offset: if swing { 20.0 } else { 5.0 },
                init_center: vec![0.0, 0.0, if swing { PI } else { 0.0 }, 0.0],
                init_half_width: vec![0.0, 0.0, if swing { 0.05 } else { FRAC_PI_4 }, 0.0],
                limits: vec![
                    5.0,
                    f64::INFINITY,
                    if swing { f64::INFINITY } else { FRAC_PI_2 },
                    f64::INFINITY,
                ],
                horizon: spec.horizon,
            };
            build(id, Box::new(plant), task, cfg.observe(), cfg.dt, cfg.integrator, cfg.task)?
        }
        "furuta-balance" | "furuta-swingup" => {
            let swing = id.ends_with("swingup");
            let mut cfg: EnvConfig<FurutaParams> = parse(id, config)?;
            let default = if swing { FurutaParams::swing_up() } else { FurutaParams::default() };
            let plant = Furuta::new(cfg.plant.unwrap_or(default))?;
            let task = if swing {
                Task {
                    q: vec![0.3, 0.03, 10.0, 1.0],
                    r: vec![1e-4],
                    offset: 100.0,
                    init_center: vec![0.0, 0.0, PI, 0.0],
                    init_half_width: vec![0.0, 0.0, 0.05, 0.0],
                    limits: vec![ARM_STOP_RAD, f64::INFINITY, f64::INFINITY, f64::INFINITY],
                    horizon: spec.horizon,
                }
            } else {
                Task {
                    q: vec![0.3, 0.03, 3.0, 1.0],
                    r: vec![0.1],
                    offset: 5.0,
                    init_center: vec![0.0; 4],
                    init_half_width: vec![0.0, 0.0, FRAC_PI_4, 0.0],
                    limits: vec![f64::INFINITY, f64::INFINITY, FRAC_PI_2, f64::INFINITY],
                    horizon: spec.horizon,
                }
            };
            build(id, Box::new(plant), task, cfg.observe(), cfg.dt, cfg.integrator, cfg.task)?
        }
        "robot-nav" | "robot-nav-discrete" => {
            let nav = RobotNav::from_config(id, config)?;
            let horizon = nav.config().task.horizon;
            return Ok(Box::new(TimeLimit::new(Box::new(nav), horizon)?));
        }
        "tiger" | "gridworld-pomdp" => return crate::pomdp::env::make(spec.id, config, spec.horizon),
        _ => unreachable!("every id in SPECS has a builder"),
    };
    let horizon = inner.task().map_or(spec.horizon, |t| t.horizon);
    Ok(Box::new(TimeLimit::new(inner, horizon)?))
}

fn parse<P: DeserializeOwned>(id: &str, config: &str) -> Result<EnvConfig<P>, EnvError> {
    toml::from_str(config).map_err(|e| EnvError::InvalidConfig(format!("{id}: {}", e.message())))
}

fn build(
    id: &str,
    plant: Box<dyn Plant>,
    mut task: Task,
    observe: Observe,
    dt: Option<f64>,
    integrator: Option<Integrator>,
    overrides: Option<TaskOverrides>,
) -> Result<Box<dyn Env>, EnvError> {
    overrides.unwrap_or_default().apply(&mut task);
    let mut env: Box<dyn Env> =
        Box::new(PlantEnv::new(id, plant, integrator.unwrap_or_default(), dt.unwrap_or(0.025), task)?);
    if let Some(shield) = observe.shield {
        let filter =
            shield.build(env.as_ref()).map_err(|e| EnvError::InvalidConfig(format!("shield: {e}")))?;
        env = Box::new(Shielded::new(env, filter, shield.intervention_penalty())?);
    }
    if let Some(m) = observe.measurement {
        env = Box::new(Measurement::new(env, &m)?);
    }
    if let Some(k) = observe.frame_stack {
        env = Box::new(FrameStack::new(env, k)?);
    }
    Ok(env)
}
