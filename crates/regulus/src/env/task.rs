//! A task on a plant: quadratic cost, initial-state distribution, termination — and
//! [`PlantEnv`], the environment that combines plant, integrator and task (thesis §2.10).
//!
//! | | |
//! |---|---|
//! | action | `Box(m, [-1, 1])`; scaled by the plant's actuator limits, clipped to them |
//! | observation | the plant state with every angle replaced by its (sin, cos) pair, in place |
//! | cost | L(x, u) = Σᵢ qᵢ x̃ᵢ² + Σⱼ rⱼ uⱼ², x̃ = x − x* with angles wrapped to (−π, π] |
//! | reward | `offset − L(x, u)` of the state reached and the physical action applied |
//! | start | uniform in `init_center ± init_half_width` (or exactly `ResetOptions::state`) |
//! | terminated | some \|x̃ᵢ\| exceeds `limits[i]` (the cart leaves the track, the pole falls) |

use super::{check_continuous, Action, Env, EnvError, Info, ResetOptions, Space, Step};
use crate::plant::{wrap_angle, Equilibrium, Integrator, Plant, VarKind, Variable};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

/// Cost, start distribution, limits and horizon put on a plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Task {
    /// Diagonal state weights Q of the quadratic cost, in state order.
    pub q: Vec<f64>,
    /// Diagonal action weights R of the quadratic cost, in action order (physical units).
    pub r: Vec<f64>,
    /// Constant added to −L so that rewards are mostly positive where episodes can end early
    /// (thesis §2.8); a policy-invariant change only when episodes cannot terminate.
    pub offset: f64,
    /// Centre of the uniform initial-state distribution.
    pub init_center: Vec<f64>,
    /// Half-widths of the uniform initial-state distribution.
    pub init_half_width: Vec<f64>,
    /// |x̃ᵢ| > limits\[i\] terminates the episode; `inf` disables a limit.
    pub limits: Vec<f64>,
    /// Episode length in steps (applied as a time limit by the registry).
    pub horizon: usize,
}

impl Task {
    /// Checks the task against a plant's dimensions and for finite, non-negative weights.
    pub fn validate(&self, plant: &dyn Plant) -> Result<(), EnvError> {
        let n = plant.state_dim();
        let m = plant.action_dim();
        for (name, len, want) in [
            ("q", self.q.len(), n),
            ("r", self.r.len(), m),
            ("init_center", self.init_center.len(), n),
            ("init_half_width", self.init_half_width.len(), n),
            ("limits", self.limits.len(), n),
        ] {
            if len != want {
                return Err(EnvError::InvalidConfig(format!(
                    "task.{name} has {len} entries but the {} plant needs {want} ({})",
                    plant.name(),
                    if name == "r" { names(plant.actions()) } else { names(plant.states()) }
                )));
            }
        }
        let weights = self.q.iter().chain(&self.r).chain(&self.init_half_width);
        if weights.clone().any(|w| !w.is_finite() || *w < 0.0) {
            return Err(EnvError::InvalidConfig(
                "task.q, task.r and task.init_half_width must be finite and ≥ 0".into(),
            ));
        }
        if self.limits.iter().any(|l| l.is_nan() || *l <= 0.0) {
            return Err(EnvError::InvalidConfig("task.limits must be > 0 (use inf for no limit)".into()));
        }
        if !self.offset.is_finite() || self.init_center.iter().any(|c| !c.is_finite()) {
            return Err(EnvError::InvalidConfig("task.offset and task.init_center must be finite".into()));
        }
        if self.horizon == 0 {
            return Err(EnvError::InvalidConfig("task.horizon must be at least 1 step".into()));
        }
        Ok(())
    }

    /// The deviation x̃ = x − x* from the plant's upright equilibrium, angles wrapped to (−π, π].
    pub fn deviation(plant: &dyn Plant, x: &[f64], out: &mut [f64]) {
        deviation_from(&plant.upright(), plant.states(), x, out);
    }

    /// The quadratic cost L(x, u) around the plant's upright equilibrium.
    pub fn cost(&self, plant: &dyn Plant, x: &[f64], u: &[f64]) -> f64 {
        let mut d = vec![0.0; x.len()];
        let eq = plant.upright();
        deviation_from(&eq, plant.states(), x, &mut d);
        self.cost_of_deviation(&d, &eq.action, u)
    }

    fn cost_of_deviation(&self, dx: &[f64], u_eq: &[f64], u: &[f64]) -> f64 {
        let state_cost: f64 = dx.iter().zip(&self.q).map(|(d, q)| q * d * d).sum();
        let action_cost: f64 =
            u.iter().zip(u_eq).zip(&self.r).map(|((u, ue), r)| r * (u - ue) * (u - ue)).sum();
        state_cost + action_cost
    }
}

/// x − x* into `out`, every angle wrapped to (−π, π] (what [`Task::deviation`] computes, for
/// callers that keep the equilibrium).
pub(crate) fn deviation_from(eq: &Equilibrium, vars: &[Variable], x: &[f64], out: &mut [f64]) {
    for (i, var) in vars.iter().enumerate() {
        let d = x[i] - eq.state[i];
        out[i] = if var.kind == VarKind::Angle { wrap_angle(d) } else { d };
    }
}

fn names(vars: &[Variable]) -> String {
    vars.iter().map(|v| v.name).collect::<Vec<_>>().join(", ")
}

/// Plant + integrator + task, with Gymnasium semantics (no time limit of its own: the
/// registry wraps it in a [`TimeLimit`](super::wrappers::TimeLimit) of `task.horizon`).
#[derive(Debug)]
pub struct PlantEnv {
    id: String,
    plant: Box<dyn Plant>,
    integrator: Integrator,
    dt: f64,
    task: Task,
    observation_space: Space,
    action_space: Space,
    action_limits: Vec<f64>,
    state: Vec<f64>,
    action: Vec<f64>,
    obs: Vec<f64>,
    deviation: Vec<f64>,
    equilibrium: Equilibrium,
    rng: Pcg64Mcg,
    ready: bool,
    elapsed: usize,
}

impl PlantEnv {
    /// Builds the env, validating the task, the integrator and Δt.
    pub fn new(
        id: impl Into<String>,
        plant: Box<dyn Plant>,
        integrator: Integrator,
        dt: f64,
        task: Task,
    ) -> Result<Self, EnvError> {
        task.validate(plant.as_ref())?;
        integrator.validate()?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(EnvError::InvalidConfig(format!("dt = {dt} must be a positive number of seconds")));
        }
        let n = plant.state_dim();
        let m = plant.action_dim();
        let (mut low, mut high) = (Vec::new(), Vec::new());
        for var in plant.states() {
            let reps = if var.kind == VarKind::Angle { 2 } else { 1 };
            for _ in 0..reps {
                let bound = if var.kind == VarKind::Angle { 1.0 } else { f64::INFINITY };
                low.push(-bound);
                high.push(bound);
            }
        }
        let obs_dim = low.len();
        let action_limits = plant.action_limits();
        Ok(Self {
            id: id.into(),
            integrator,
            dt,
            observation_space: Space::Box { low, high },
            action_space: Space::uniform_box(m, -1.0, 1.0),
            action_limits,
            state: task.init_center.clone(),
            action: vec![0.0; m],
            obs: vec![0.0; obs_dim],
            deviation: vec![0.0; n],
            equilibrium: plant.upright(),
            rng: Pcg64Mcg::seed_from_u64(0),
            ready: false,
            elapsed: 0,
            task,
            plant,
        })
    }

    fn write_observation(&mut self) {
        let mut k = 0;
        for (i, var) in self.plant.states().iter().enumerate() {
            if var.kind == VarKind::Angle {
                let (s, c) = self.state[i].sin_cos();
                self.obs[k] = s;
                self.obs[k + 1] = c;
                k += 2;
            } else {
                self.obs[k] = self.state[i];
                k += 1;
            }
        }
    }

    /// The integrator in use.
    pub fn integrator(&self) -> &Integrator {
        &self.integrator
    }
}

impl Env for PlantEnv {
    fn id(&self) -> &str {
        &self.id
    }
    fn observation_space(&self) -> &Space {
        &self.observation_space
    }
    fn action_space(&self) -> &Space {
        &self.action_space
    }
    fn reset(&mut self, seed: Option<u64>, options: &ResetOptions) -> Result<(&[f64], Info), EnvError> {
        if let Some(seed) = seed {
            self.rng = Pcg64Mcg::seed_from_u64(seed);
        }
        let n = self.plant.state_dim();
        match &options.state {
            Some(x0) => {
                if x0.len() != n {
                    return Err(EnvError::InvalidReset(format!(
                        "the initial state has {} values but {} needs {n} ({})",
                        x0.len(),
                        self.id,
                        names(self.plant.states())
                    )));
                }
                if x0.iter().any(|v| !v.is_finite()) {
                    return Err(EnvError::InvalidReset("the initial state must be finite".into()));
                }
                self.state.copy_from_slice(x0);
            }
            None => {
                for i in 0..n {
                    let w = self.task.init_half_width[i];
                    let jitter = if w > 0.0 { self.rng.random_range(-w..=w) } else { 0.0 };
                    self.state[i] = self.task.init_center[i] + jitter;
                }
            }
        }
        self.action.fill(0.0);
        self.elapsed = 0;
        self.ready = true;
        self.write_observation();
        Ok((&self.obs, Info::default()))
    }
    fn step(&mut self, action: Action<'_>) -> Result<Step<'_>, EnvError> {
        if !self.ready {
            return Err(EnvError::NotReset);
        }
        let a = check_continuous(action, self.action.len())?;
        for (j, &aj) in a.iter().enumerate() {
            self.action[j] = aj.clamp(-1.0, 1.0) * self.action_limits[j];
        }
        if let Err(e) = self.integrator.advance(self.plant.as_ref(), &mut self.state, &self.action, self.dt) {
            // A failed step leaves no valid state to continue from.
            self.ready = false;
            return Err(e.into());
        }
        self.elapsed += 1;
        deviation_from(&self.equilibrium, self.plant.states(), &self.state, &mut self.deviation);
        let cost = self.task.cost_of_deviation(&self.deviation, &self.equilibrium.action, &self.action);
        if !cost.is_finite() {
            self.ready = false;
            return Err(EnvError::NonFinite(format!(
                "{}: the cost of step {} is {cost}, at the state {:?}: the state is too large for \
                 the quadratic cost; start from a smaller state",
                self.id, self.elapsed, self.state
            )));
        }
        let terminated = self.deviation.iter().zip(&self.task.limits).any(|(d, l)| d.abs() > *l);
        self.write_observation();
        Ok(Step {
            obs: &self.obs,
            reward: self.task.offset - cost,
            terminated,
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
        self.plant.states().iter().map(|v| v.name).collect()
    }
    fn action_names(&self) -> Vec<&'static str> {
        self.plant.actions().iter().map(|v| v.name).collect()
    }
    fn applied_action(&self) -> &[f64] {
        &self.action
    }
    fn dt(&self) -> f64 {
        self.dt
    }
    fn plant(&self) -> Option<&dyn Plant> {
        Some(self.plant.as_ref())
    }
    fn task(&self) -> Option<&Task> {
        Some(&self.task)
    }
    /// `offset − L(x, u)` with L ≥ 0 (non-negative weights): at most the offset.
    fn reward_bound(&self) -> Option<f64> {
        Some(self.task.offset)
    }
}
