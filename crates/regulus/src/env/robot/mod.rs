//! Mobile-robot navigation (survey §1): a TurtleBot3-like differential-drive robot
//! ([`DiffDrive`](crate::plant::DiffDrive)) drives to a goal through an arena of walls and
//! obstacles, seeing only laser ranges and the goal's distance and bearing — the mapless
//! navigation setting of the work the survey cites (10 beams, goal position, the last action).
//!
//! | | `robot-nav` | `robot-nav-discrete` |
//! |---|---|---|
//! | action | `Box(2, [-1, 1])`: a₀ ↦ v = v_min + (a₀+1)/2·(v_max − v_min), a₁ ↦ ω = a₁·ω_max | `Discrete(5)`: ω ∈ {−1.5, −0.75, 0, 0.75, 1.5} rad/s at v = 0.15 m/s (TurtleBot3 DQN) |
//! | observation | N ranges / max_range ∈ \[0, 1\]; goal distance / arena diagonal ∈ \[0, 1\]; sin, cos of the goal bearing in the robot frame; the last command normalized to \[-1, 1\] (v, ω); with actuator lag also the current v, ω normalized | same |
//! | reward | −time_cost + F + arrival_bonus·\[arrived\] − collision_penalty·\[collided\], F = γ_s Φ(s′) − Φ(s), Φ = −k·d (thesis eq. 2.14), Φ = 0 on terminal states | same |
//! | start | map `stage`: start and goal uniform in free space, ≥ 1 m apart, connected; a map's fixed start/goal if it has them; `map = "random"`: a new procedural layout per reset | same |
//! | terminated | the body touches a wall or an obstacle (collision), or the centre is within `goal_radius` of the goal (arrival; a collision on the same step wins) | same |
//! | truncated | after `task.horizon` = 500 steps (50 s) | same |
//!
//! Defaults: Δt = 0.1 s, RK4 with one step per interval, TurtleBot3 Burger limits
//! (radius 0.105 m, v ∈ \[0, 0.22\] m/s, |ω| ≤ 2.84 rad/s), 10 beams over 180°, 3.5 m range,
//! goal radius 0.2 m, k = 2 /m, arrival bonus 10, collision penalty 15, time cost 0.005.
//!
//! The env state ([`Env::state`](crate::env::Env::state)) is the plant state followed by
//! `goal_x`, `goal_y` and `layout` (the seed of the procedural layout, 0 on a fixed map), so a
//! recorded trajectory determines its scene: [`RobotNav::scene_of`] rebuilds the arena and
//! goal from it, and `ResetOptions::state` with the full env state replays an episode.
//!
//! Stepping allocates nothing: the lidar writes into the observation buffer and the
//! integrator works on the state in place. See [`arena`] for the map format and the named maps
//! (`stage`, `clutter`, `rooms` in `configs/maps/`), [`lidar`] for the scanner.

pub mod arena;
pub mod lidar;
pub mod nav;

pub use arena::{Arena, ArenaError, GeneratorParams, Layout, MapSpec, ObstacleSpec, NAMED_MAPS};
pub use lidar::{Lidar, LidarParams};
pub use nav::{DiscreteActions, MapChoice, NavTask, Outcome, RobotNav, RobotNavConfig};
