//! [`RobotNav`]: mapless navigation of a differential-drive robot to a goal among obstacles,
//! from laser ranges and the goal's position in the robot frame (survey §1). See the table in
//! the [module docs](super).

use super::arena::{named_map_spec, Arena, ArenaError, FreeGrid, GeneratorParams, MapSpec, Vec2};
use super::lidar::{Lidar, LidarParams};
use crate::env::{check_continuous, Action, Env, EnvError, Info, ResetOptions, Space, Step};
use crate::plant::{wrap_angle, DiffDrive, DiffDriveParams, Integrator, Plant};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::de::Error as _;
use serde::{Deserialize, Deserializer, Serialize};
use std::f64::consts::PI;

/// Reward, arrival and episode settings of the navigation task.
///
/// The reward of a step s → s′ is
/// `r = −time_cost + F(s, s′) + arrival_bonus·[arrived] − collision_penalty·[collided]`,
/// where F = γ_s·Φ(s′) − Φ(s) is potential-based shaping (thesis eq. 2.14, Ng et al. 1999)
/// with Φ(s) = −progress_scale · d(s), d the distance to the goal, γ_s = `shaping_gamma`, and
/// Φ = 0 on terminal states (the condition of the invariance proof for episodic tasks). With
/// γ_s = 1, F is the plain progress k·(d − d′) — the "difference of distances" — and over an
/// episode the F sum telescopes to Φ(s_T) − Φ(s_0) (−Φ(s_0) if it terminated), a constant per
/// start: the optimal policy is that of the sparse reward alone. Set γ_s to the learner's
/// discount for exact invariance of discounted returns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NavTask {
    /// Arrival when the centre is closer than this to the goal \[m\] (default 0.2).
    pub goal_radius: f64,
    /// k in Φ = −k·d \[1/m\] (default 2: at most 0.044 per step at full speed).
    pub progress_scale: f64,
    /// γ_s of the shaping term (default 1).
    pub shaping_gamma: f64,
    /// Reward on arrival (default 10).
    pub arrival_bonus: f64,
    /// Penalty on collision (default 15; above the largest refund −Φ of a terminal step in
    /// the named maps, so a collision never pays).
    pub collision_penalty: f64,
    /// Cost per step (default 0.005).
    pub time_cost: f64,
    /// Episode length in steps, applied as a time limit by the registry (default 500 = 50 s).
    pub horizon: usize,
    /// Least start–goal distance of a random start or goal \[m\] (default 1).
    pub min_start_goal_distance: f64,
    /// Free margin around a random start beyond the body radius \[m\] (default 0.1).
    pub start_margin: f64,
}

impl Default for NavTask {
    fn default() -> Self {
        Self {
            goal_radius: 0.2,
            progress_scale: 2.0,
            shaping_gamma: 1.0,
            arrival_bonus: 10.0,
            collision_penalty: 15.0,
            time_cost: 0.005,
            horizon: 500,
            min_start_goal_distance: 1.0,
            start_margin: 0.1,
        }
    }
}

impl NavTask {
    fn validate(&self) -> Result<(), EnvError> {
        let non_negative = [
            ("progress_scale", self.progress_scale),
            ("arrival_bonus", self.arrival_bonus),
            ("collision_penalty", self.collision_penalty),
            ("time_cost", self.time_cost),
            ("min_start_goal_distance", self.min_start_goal_distance),
            ("start_margin", self.start_margin),
        ];
        if let Some((name, v)) = non_negative.iter().find(|(_, v)| !(v.is_finite() && *v >= 0.0)) {
            return Err(EnvError::InvalidConfig(format!("task.{name} = {v} must be finite and ≥ 0")));
        }
        if !(self.goal_radius.is_finite() && self.goal_radius > 0.0) {
            return Err(EnvError::InvalidConfig(format!(
                "task.goal_radius = {} must be finite and > 0",
                self.goal_radius
            )));
        }
        if !(0.0..=1.0).contains(&self.shaping_gamma) {
            return Err(EnvError::InvalidConfig(format!(
                "task.shaping_gamma = {} must lie in [0, 1]",
                self.shaping_gamma
            )));
        }
        if self.horizon == 0 {
            return Err(EnvError::InvalidConfig("task.horizon must be at least 1 step".into()));
        }
        Ok(())
    }

    /// The potential Φ(d) = −k·d of a non-terminal state at distance `d` from the goal.
    pub fn potential(&self, distance: f64) -> f64 {
        -self.progress_scale * distance
    }
}

/// The discrete action set of `robot-nav-discrete`: turn rates at a constant forward speed
/// (the TurtleBot3 DQN setting: 0.15 m/s and 5 rates of 0, ±0.75, ±1.5 rad/s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DiscreteActions {
    /// Forward speed \[m/s\] (default 0.15).
    pub forward_speed: f64,
    /// Turn rate of each action index \[rad/s\] (default \[−1.5, −0.75, 0, 0.75, 1.5\]).
    pub turn_rates: Vec<f64>,
}

impl Default for DiscreteActions {
    fn default() -> Self {
        Self { forward_speed: 0.15, turn_rates: vec![-1.5, -0.75, 0.0, 0.75, 1.5] }
    }
}

/// Where the arena comes from: `map = "stage"` (a named map), `map = "random"` (a new
/// procedural layout every reset, set by `[generator]`) or an inline `[map]` table.
#[derive(Debug, Clone, PartialEq)]
pub enum MapChoice {
    /// One of [`NAMED_MAPS`](super::arena::NAMED_MAPS).
    Named(String),
    /// Procedural layouts.
    Random,
    /// A map given in full.
    Inline(MapSpec),
}

impl Default for MapChoice {
    fn default() -> Self {
        MapChoice::Named("stage".into())
    }
}

impl<'de> Deserialize<'de> for MapChoice {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        match toml::Value::deserialize(d)? {
            toml::Value::String(s) if s == "random" => Ok(MapChoice::Random),
            toml::Value::String(s) => Ok(MapChoice::Named(s)),
            table @ toml::Value::Table(_) => table
                .try_into::<MapSpec>()
                .map(MapChoice::Inline)
                .map_err(|e| D::Error::custom(format!("map: {}", e.message()))),
            other => Err(D::Error::custom(format!(
                "`map` must be a map name (\"stage\", \"random\", ...) or a [map] table, not a {}",
                other.type_str()
            ))),
        }
    }
}

/// The whole configuration of a robot-navigation env, as read from TOML by
/// [`make_with_config`](crate::env::make_with_config); every key is optional.
///
/// ```toml
/// dt = 0.1
/// integrator = { method = "rk4", substeps = 1 }
/// map = "stage"              # or "clutter", "rooms", "random", or a [map] table
/// [plant]                    # DiffDriveParams
/// max_linear = 0.22
/// [lidar]                    # LidarParams
/// beams = 10
/// [task]                     # NavTask
/// goal_radius = 0.2
/// [generator]                # GeneratorParams, only with map = "random"
/// obstacles = 10
/// [discrete]                 # DiscreteActions, only for robot-nav-discrete
/// forward_speed = 0.15
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotNavConfig {
    /// Control interval \[s\] (default 0.1, the 10 Hz of the TurtleBot3 examples).
    pub dt: f64,
    /// Integrator (default RK4 with one step per interval: within 1e-6 m of the exact arc).
    pub integrator: Integrator,
    /// The robot (default TurtleBot3 Burger).
    pub plant: DiffDriveParams,
    /// The laser scanner.
    pub lidar: LidarParams,
    /// Rewards and episode settings.
    pub task: NavTask,
    /// The arena (default the named map `stage`).
    pub map: MapChoice,
    /// The procedural generator's settings (with `map = "random"` only).
    pub generator: Option<GeneratorParams>,
    /// The discrete action set (for `robot-nav-discrete` only).
    pub discrete: Option<DiscreteActions>,
}

impl Default for RobotNavConfig {
    fn default() -> Self {
        Self {
            dt: 0.1,
            integrator: Integrator::Rk4 { substeps: 1 },
            plant: DiffDriveParams::default(),
            lidar: LidarParams::default(),
            task: NavTask::default(),
            map: MapChoice::default(),
            generator: None,
            discrete: None,
        }
    }
}

impl RobotNavConfig {
    /// Parses a TOML config (empty for the defaults).
    pub fn from_toml(id: &str, text: &str) -> Result<Self, EnvError> {
        toml::from_str(text).map_err(|e| EnvError::InvalidConfig(format!("{id}: {}", e.message())))
    }
}

/// How an episode ended, if it did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Still running (or cut by a time limit outside this env).
    Running,
    /// The robot's centre came within the goal radius.
    Arrived,
    /// The body touched a wall or an obstacle.
    Collided,
}

#[derive(Debug, Clone)]
enum Source {
    Fixed { arena: Arena, grid: FreeGrid },
    Random(GeneratorParams),
}

/// Names of the env-state entries after the plant's.
const EXTRA_STATES: [&str; 3] = ["goal_x", "goal_y", "layout"];

/// The robot-navigation env (ids `robot-nav`, `robot-nav-discrete`).
#[derive(Debug, Clone)]
pub struct RobotNav {
    id: String,
    config: RobotNavConfig,
    plant: DiffDrive,
    n: usize,
    lidar: Lidar,
    source: Source,
    arena: Arena,
    goal: Vec2,
    discrete: Option<DiscreteActions>,
    observation_space: Space,
    action_space: Space,
    /// Plant state, then goal_x, goal_y, layout.
    state: Vec<f64>,
    applied: Vec<f64>,
    last_command: Vec2,
    obs: Vec<f64>,
    potential: f64,
    outcome: Outcome,
    rng: Pcg64Mcg,
    ready: bool,
    elapsed: usize,
}

fn config_error(e: impl std::fmt::Display) -> EnvError {
    EnvError::InvalidConfig(e.to_string())
}

impl RobotNav {
    /// Builds the env `id` (`robot-nav-discrete` gets the discrete action set) from TOML.
    pub fn from_config(id: &str, config: &str) -> Result<Self, EnvError> {
        let cfg = RobotNavConfig::from_toml(id, config)?;
        Self::new(id, cfg, id.ends_with("-discrete"))
    }

    /// Builds the env, validating every setting and the map: a bad map (a fixed start or goal
    /// inside or touching a shape, no free space, an unreachable goal) is an error naming it.
    pub fn new(id: impl Into<String>, config: RobotNavConfig, discrete: bool) -> Result<Self, EnvError> {
        let id = id.into();
        if !(config.dt.is_finite() && config.dt > 0.0) {
            return Err(config_error(format!("dt = {} must be a positive number of seconds", config.dt)));
        }
        config.integrator.validate()?;
        let plant = DiffDrive::new(config.plant)?;
        let lidar = Lidar::new(config.lidar)?;
        config.task.validate()?;
        let radius = config.plant.radius;
        let source = match &config.map {
            MapChoice::Random => {
                let generator = config.generator.clone().unwrap_or_default();
                generator.validate()?;
                Source::Random(generator)
            }
            other => {
                if config.generator.is_some() {
                    return Err(config_error("[generator] applies only with map = \"random\""));
                }
                let spec = match other {
                    MapChoice::Named(name) => named_map_spec(name).map_err(config_error)?,
                    MapChoice::Inline(spec) => spec.clone(),
                    MapChoice::Random => unreachable!(),
                };
                let arena = Arena::new(&spec).map_err(config_error)?;
                arena.check_fixed_points(radius).map_err(config_error)?;
                let grid = FreeGrid::new(&arena, radius);
                if !grid.any_free() {
                    return Err(config_error(ArenaError::NoFreeSpace {
                        context: format!("map `{}`", arena.name()),
                        radius,
                        margin: 0.0,
                        tries: grid.cells(),
                    }));
                }
                Source::Fixed { arena, grid }
            }
        };
        let discrete = match (discrete, &config.discrete) {
            (false, Some(_)) => {
                return Err(config_error(format!(
                    "{id} has continuous actions; [discrete] is for the -discrete id"
                )))
            }
            (false, None) => None,
            (true, d) => {
                let d = d.clone().unwrap_or_default();
                let p = &config.plant;
                if !(d.forward_speed >= p.min_linear && d.forward_speed <= p.max_linear) {
                    return Err(config_error(format!(
                        "discrete.forward_speed = {} lies outside the plant's [{}, {}] m/s",
                        d.forward_speed, p.min_linear, p.max_linear
                    )));
                }
                if d.turn_rates.is_empty()
                    || d.turn_rates.iter().any(|w| w.is_nan() || w.abs() > p.max_angular)
                {
                    return Err(config_error(format!(
                        "discrete.turn_rates {:?} must be non-empty and within ±{} rad/s",
                        d.turn_rates, p.max_angular
                    )));
                }
                Some(d)
            }
        };
        let n = plant.state_dim();
        let beams = lidar.beams();
        let lag = config.plant.has_lag();
        let obs_dim = beams + 5 + if lag { 2 } else { 0 };
        let mut low = vec![-1.0; obs_dim];
        let high = vec![1.0; obs_dim];
        low[..=beams].fill(0.0);
        let action_space = match &discrete {
            Some(d) => Space::Discrete { n: d.turn_rates.len() },
            None => Space::uniform_box(2, -1.0, 1.0),
        };
        let arena = match &source {
            Source::Fixed { arena, .. } => arena.clone(),
            Source::Random(g) => Arena::new(&MapSpec {
                name: String::new(),
                bounds: [-0.5 * g.size[0], -0.5 * g.size[1], 0.5 * g.size[0], 0.5 * g.size[1]],
                obstacles: vec![],
                start: None,
                goal: None,
            })
            .map_err(config_error)?,
        };
        let mut env = Self {
            id,
            plant,
            n,
            lidar,
            source,
            arena,
            goal: [0.0; 2],
            discrete,
            observation_space: Space::Box { low, high },
            action_space,
            state: vec![0.0; n + EXTRA_STATES.len()],
            applied: vec![0.0; 2],
            last_command: [0.0; 2],
            obs: vec![0.0; obs_dim],
            potential: 0.0,
            outcome: Outcome::Running,
            rng: Pcg64Mcg::seed_from_u64(0),
            ready: false,
            elapsed: 0,
            config,
        };
        // A trial reset finds a map whose random start or goal cannot be placed now, not later.
        env.reset(Some(0), &ResetOptions::default()).map_err(|e| match e {
            EnvError::InvalidReset(m) => EnvError::InvalidConfig(m),
            e => e,
        })?;
        env.ready = false;
        Ok(env)
    }

    /// The configuration.
    pub fn config(&self) -> &RobotNavConfig {
        &self.config
    }
    /// The robot plant.
    pub fn diff_drive(&self) -> &DiffDrive {
        &self.plant
    }
    /// The laser scanner.
    pub fn lidar(&self) -> &Lidar {
        &self.lidar
    }
    /// The current episode's arena.
    pub fn arena(&self) -> &Arena {
        &self.arena
    }
    /// The current goal.
    pub fn goal(&self) -> Vec2 {
        self.goal
    }
    /// The current pose (x, y, heading).
    pub fn pose(&self) -> [f64; 3] {
        [self.state[0], self.state[1], self.state[2]]
    }
    /// The plant's state dimension (the env state adds goal_x, goal_y and layout).
    pub fn plant_dim(&self) -> usize {
        self.n
    }
    /// How the episode stands after the last step.
    pub fn outcome(&self) -> Outcome {
        self.outcome
    }
    /// The distance from the robot's centre to the goal \[m\].
    pub fn goal_distance(&self) -> f64 {
        (self.goal[0] - self.state[0]).hypot(self.goal[1] - self.state[1])
    }
    /// Whether the layout is drawn anew every reset (`map = "random"`).
    pub fn is_procedural(&self) -> bool {
        matches!(self.source, Source::Random(_))
    }

    /// The arena and goal of an env state (as recorded in a trajectory): a fixed map's arena,
    /// or the procedural layout named by the state's `layout` entry, rebuilt from its seed.
    pub fn scene_of(&self, state: &[f64]) -> Result<(Arena, Vec2), EnvError> {
        let n = self.n;
        if state.len() != n + EXTRA_STATES.len() {
            return Err(EnvError::InvalidReset(format!(
                "{} has {} state entries ({}), not {}",
                self.id,
                n + EXTRA_STATES.len(),
                self.state_names().join(", "),
                state.len()
            )));
        }
        let goal = [state[n], state[n + 1]];
        match &self.source {
            Source::Fixed { arena, .. } => Ok((arena.clone(), goal)),
            Source::Random(g) => {
                let seed = layout_seed(state[n + 2])?;
                let layout = g
                    .layout(seed, self.config.plant.radius, self.config.task.min_start_goal_distance)
                    .map_err(|e| EnvError::InvalidReset(e.to_string()))?;
                Ok((layout.arena, goal))
            }
        }
    }

    /// Draws a start and goal on a fixed map: each fixed one kept, the others drawn in free
    /// space, at least `min_start_goal_distance` apart and connected.
    fn draw_start_goal(
        &mut self,
        start: Option<[f64; 3]>,
        goal: Option<Vec2>,
    ) -> Result<([f64; 3], Vec2), EnvError> {
        let Source::Fixed { arena, grid } = &self.source else { unreachable!("fixed maps only") };
        let task = &self.config.task;
        let radius = self.config.plant.radius;
        if let (Some(s), Some(g)) = (start, goal) {
            return Ok((s, g));
        }
        const TRIES: usize = 10_000;
        for _ in 0..TRIES {
            let s = match start {
                Some(s) => s,
                None => match arena.sample_free(&mut self.rng, radius + task.start_margin, 1) {
                    Some(p) => [p[0], p[1], self.rng.random_range(-PI..PI)],
                    None => continue,
                },
            };
            let g = match goal {
                Some(g) => g,
                None => match arena.sample_free(&mut self.rng, radius, 1) {
                    Some(g) => g,
                    None => continue,
                },
            };
            if (g[0] - s[0]).hypot(g[1] - s[1]) >= task.min_start_goal_distance
                && grid.connected([s[0], s[1]], g)
            {
                return Ok((s, g));
            }
        }
        Err(EnvError::InvalidReset(
            ArenaError::NoFreeSpace {
                context: format!(
                    "map `{}`: a start and goal {} m apart joined by free space",
                    arena.name(),
                    task.min_start_goal_distance
                ),
                radius,
                margin: task.start_margin,
                tries: TRIES,
            }
            .to_string(),
        ))
    }

    /// Maps an action to the commands (v_c, ω_c) and the normalized command of the observation.
    fn command(&self, action: Action<'_>) -> Result<(Vec2, Vec2), EnvError> {
        let p = &self.config.plant;
        let span = p.max_linear - p.min_linear;
        match &self.discrete {
            Some(d) => {
                let n = d.turn_rates.len();
                let i = match action {
                    Action::Discrete(i) if i < n => i,
                    Action::Discrete(i) => {
                        return Err(EnvError::InvalidAction(format!("action {i} is outside Discrete({n})")))
                    }
                    Action::Continuous(_) => {
                        return Err(EnvError::InvalidAction(format!(
                            "{} takes a discrete action in 0..{n}",
                            self.id
                        )))
                    }
                };
                let (v, w) = (d.forward_speed, d.turn_rates[i]);
                Ok(([v, w], [2.0 * (v - p.min_linear) / span - 1.0, w / p.max_angular]))
            }
            None => {
                let a = check_continuous(action, 2)?;
                let (a0, a1) = (a[0].clamp(-1.0, 1.0), a[1].clamp(-1.0, 1.0));
                Ok(([p.min_linear + 0.5 * (a0 + 1.0) * span, a1 * p.max_angular], [a0, a1]))
            }
        }
    }

    fn write_observation(&mut self) {
        let beams = self.lidar.beams();
        let pose = self.pose();
        let max_range = self.lidar.params().max_range;
        self.lidar.scan_noisy(&self.arena, pose, &mut self.rng, &mut self.obs[..beams]);
        for o in &mut self.obs[..beams] {
            *o /= max_range;
        }
        let (dx, dy) = (self.goal[0] - pose[0], self.goal[1] - pose[1]);
        let d = dx.hypot(dy);
        let bearing = dy.atan2(dx) - pose[2];
        let (s, c) = bearing.sin_cos();
        self.obs[beams] = (d / self.arena.diagonal()).min(1.0);
        self.obs[beams + 1] = s;
        self.obs[beams + 2] = c;
        self.obs[beams + 3] = self.last_command[0];
        self.obs[beams + 4] = self.last_command[1];
        if self.n == 5 {
            let p = &self.config.plant;
            let span = p.max_linear - p.min_linear;
            self.obs[beams + 5] = (2.0 * (self.state[3] - p.min_linear) / span - 1.0).clamp(-1.0, 1.0);
            self.obs[beams + 6] = (self.state[4] / p.max_angular).clamp(-1.0, 1.0);
        }
    }
}

fn layout_seed(v: f64) -> Result<u64, EnvError> {
    if v.is_finite() && v >= 0.0 && v <= u32::MAX as f64 && v.fract() == 0.0 {
        Ok(v as u64)
    } else {
        Err(EnvError::InvalidReset(format!("layout = {v} must be a whole number in 0..=4294967295")))
    }
}

impl Env for RobotNav {
    fn id(&self) -> &str {
        &self.id
    }
    fn observation_space(&self) -> &Space {
        &self.observation_space
    }
    fn action_space(&self) -> &Space {
        &self.action_space
    }

    /// Draws (or takes from `options.state`) the layout, start and goal. `options.state` is
    /// either the plant state alone (the goal is then drawn) or the full env state
    /// (plant state, goal_x, goal_y, layout) to replay an episode exactly.
    fn reset(&mut self, seed: Option<u64>, options: &ResetOptions) -> Result<(&[f64], Info), EnvError> {
        if let Some(seed) = seed {
            self.rng = Pcg64Mcg::seed_from_u64(seed);
        }
        self.ready = false;
        let n = self.n;
        let full = n + EXTRA_STATES.len();
        let given = options.state.as_deref();
        if let Some(x0) = given {
            if x0.len() != n && x0.len() != full {
                return Err(EnvError::InvalidReset(format!(
                    "{} takes an initial state of {n} values ({}) or {full} ({}), not {}",
                    self.id,
                    self.plant.states().iter().map(|v| v.name).collect::<Vec<_>>().join(", "),
                    self.state_names().join(", "),
                    x0.len()
                )));
            }
            if x0.iter().any(|v| !v.is_finite()) {
                return Err(EnvError::InvalidReset("the initial state must be finite".into()));
            }
        }
        let given_pose = given.map(|x| [x[0], x[1], x[2]]);
        let given_goal = given.filter(|x| x.len() == full).map(|x| [x[n], x[n + 1]]);
        let radius = self.config.plant.radius;
        let (layout, start, goal) = match &self.source {
            Source::Random(g) => {
                let seed = match given.filter(|x| x.len() == full) {
                    Some(x) => layout_seed(x[n + 2])?,
                    None => u64::from(self.rng.random::<u32>()),
                };
                let l = g
                    .layout(seed, radius, self.config.task.min_start_goal_distance)
                    .map_err(|e| EnvError::InvalidReset(e.to_string()))?;
                self.arena = l.arena;
                (seed as f64, given_pose.unwrap_or(l.start), given_goal.unwrap_or(l.goal))
            }
            Source::Fixed { arena, .. } => {
                if let Some([x, y, _]) = given_pose {
                    arena
                        .check_point("start", [x, y], radius)
                        .map_err(|e| EnvError::InvalidReset(e.to_string()))?;
                }
                let fixed_start = arena.fixed_start().map(|[x, y, h]| [x, y, h.to_radians()]);
                let fixed_goal = arena.fixed_goal();
                let (s, g) = self.draw_start_goal(given_pose.or(fixed_start), given_goal.or(fixed_goal))?;
                (0.0, s, g)
            }
        };
        if given.is_some() {
            let bad = |e: ArenaError| EnvError::InvalidReset(e.to_string());
            self.arena.check_point("start", [start[0], start[1]], radius).map_err(bad)?;
            self.arena.check_point("goal", goal, radius).map_err(bad)?;
        }
        self.state.fill(0.0);
        self.state[..3].copy_from_slice(&[start[0], start[1], wrap_angle(start[2])]);
        if let Some(x0) = given {
            self.state[3..n].copy_from_slice(&x0[3..n]);
        }
        self.state[n] = goal[0];
        self.state[n + 1] = goal[1];
        self.state[n + 2] = layout;
        self.goal = goal;
        self.applied.fill(0.0);
        let p = &self.config.plant;
        self.last_command = [2.0 * (0.0 - p.min_linear) / (p.max_linear - p.min_linear) - 1.0, 0.0];
        self.potential = self.config.task.potential(self.goal_distance());
        self.outcome = Outcome::Running;
        self.elapsed = 0;
        self.write_observation();
        self.ready = true;
        Ok((&self.obs, Info::default()))
    }

    fn step(&mut self, action: Action<'_>) -> Result<Step<'_>, EnvError> {
        if !self.ready {
            return Err(EnvError::NotReset);
        }
        let (cmd, normalized) = self.command(action)?;
        let n = self.n;
        if let Err(e) =
            self.config.integrator.advance(&self.plant, &mut self.state[..n], &cmd, self.config.dt)
        {
            self.ready = false;
            return Err(e.into());
        }
        self.state[2] = wrap_angle(self.state[2]);
        let (v, w) = self.plant.saturate(&cmd);
        self.applied[0] = v;
        self.applied[1] = w;
        self.last_command = normalized;
        self.elapsed += 1;

        let task = &self.config.task;
        let distance = self.goal_distance();
        self.outcome = if self.arena.collides([self.state[0], self.state[1]], self.config.plant.radius) {
            Outcome::Collided
        } else if distance < task.goal_radius {
            Outcome::Arrived
        } else {
            Outcome::Running
        };
        let terminated = self.outcome != Outcome::Running;
        // Potential-based shaping F = γ_s Φ(s′) − Φ(s), with Φ = 0 on terminal states.
        let phi = if terminated { 0.0 } else { task.potential(distance) };
        let shaping = task.shaping_gamma * phi - self.potential;
        self.potential = phi;
        let cost = task.time_cost
            + match self.outcome {
                Outcome::Collided => task.collision_penalty,
                Outcome::Arrived => -task.arrival_bonus,
                Outcome::Running => 0.0,
            };
        self.write_observation();
        Ok(Step {
            obs: &self.obs,
            reward: shaping - cost,
            terminated,
            truncated: false,
            info: Info {
                cost,
                elapsed_steps: self.elapsed,
                is_success: Some(self.outcome == Outcome::Arrived),
                shield: None,
            },
        })
    }

    fn observation(&self) -> &[f64] {
        &self.obs
    }
    /// The plant state (x, y, heading\[, v, omega\]) followed by goal_x, goal_y and layout (the
    /// procedural layout's seed; 0 on a fixed map).
    fn state(&self) -> &[f64] {
        &self.state
    }
    fn state_names(&self) -> Vec<&'static str> {
        self.plant.states().iter().map(|v| v.name).chain(EXTRA_STATES).collect()
    }
    fn action_names(&self) -> Vec<&'static str> {
        self.plant.actions().iter().map(|v| v.name).collect()
    }
    fn applied_action(&self) -> &[f64] {
        &self.applied
    }
    fn dt(&self) -> f64 {
        self.config.dt
    }
    /// The largest of the three kinds of step, with s the top speed, D the arena's diagonal
    /// (no distance to the goal exceeds it) and k = `progress_scale`: running,
    /// k·(d − γ_s·d′) ≤ k·(s·Δt + (1 − γ_s)·D); arriving, k·d + bonus with
    /// d < goal_radius + s·Δt; colliding, k·D − penalty; each less the time cost.
    fn reward_bound(&self) -> Option<f64> {
        let (task, plant) = (&self.config.task, &self.config.plant);
        let reach = plant.max_linear.abs().max(plant.min_linear.abs()) * self.config.dt;
        let (k, diagonal) = (task.progress_scale, self.arena.diagonal());
        let running = k * (reach + (1.0 - task.shaping_gamma) * diagonal);
        let arriving = k * (task.goal_radius + reach) + task.arrival_bonus;
        let colliding = k * diagonal - task.collision_penalty;
        Some(running.max(arriving).max(colliding) - task.time_cost)
    }
}
