//! A trained (or hybrid) policy loaded from a run directory, and its evaluation.

use crate::value_error;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;
use regulus::env::{ResetOptions, Space};
use regulus::train::evaluation::{evaluate_run as evaluate_dir, Evaluation};

/// A trained policy loaded from a run directory.
#[pyclass(module = "regulus._core", unsendable)]
pub(crate) struct Policy {
    policy: Box<dyn regulus::policy::Policy>,
    space: Space,
    action: Vec<f64>,
    env_id: String,
    /// The policy's name for `evaluate` (the agent's, or the hybrid's).
    agent: String,
    /// An env like the run's: its observation transform turns states into observations, and
    /// `evaluate` runs in it.
    env: Box<dyn regulus::env::Env>,
    /// For a policy that reads the plant state (the hybrid): how to recover it from an
    /// observation.
    state_of: Option<regulus::export::Controller>,
    /// The draws of sampled actions (`deterministic=False`).
    rng: rand_pcg::Pcg64Mcg,
}

#[pymethods]
impl Policy {
    /// The actions for a batch of observations (n × obs_dim, float64), deterministic or
    /// sampled: an n × act_dim array in the env's action units (discrete actions: one column
    /// of indices).
    #[pyo3(signature = (obs, deterministic = true))]
    fn predict_batch<'py>(
        &mut self,
        py: Python<'py>,
        obs: PyReadonlyArray2<'py, f64>,
        deterministic: bool,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let obs = obs.as_array();
        let (rows, width) = obs.dim();
        let mut out = Vec::with_capacity(rows * self.space.dim());
        let mut row = Vec::with_capacity(width);
        for (r, o) in obs.outer_iter().enumerate() {
            row.clear();
            row.extend(o.iter().copied());
            self.act(&row, deterministic)
                .map_err(|e| value_error(if rows > 1 { format!("row {r}: {e}") } else { e.to_string() }))?;
            out.extend_from_slice(&self.action);
        }
        Ok(numpy::ndarray::Array2::from_shape_vec((rows, self.space.dim()), out)
            .map_err(value_error)?
            .into_pyarray(py))
    }

    /// The deterministic action for a raw plant state, observed through the env's own
    /// observation transform (an int for discrete actions, else a float64 array).
    fn predict_state(&mut self, py: Python<'_>, state: Vec<f64>) -> PyResult<PyObject> {
        if let Some(i) = state.iter().position(|v| !v.is_finite()) {
            return Err(value_error(format!("state element {i} is {}: give finite numbers", state[i])));
        }
        let options = ResetOptions { state: Some(state) };
        let (obs, _) = self.env.reset(Some(0), &options).map_err(value_error)?;
        let obs = obs.to_vec();
        let state = self.env.state().to_vec();
        self.policy.act(&obs, &state, &mut self.action).map_err(value_error)?;
        Ok(match self.space {
            Space::Discrete { .. } => (self.action[0] as usize).into_pyobject(py)?.into_any().unbind(),
            Space::Box { .. } => numpy::PyArray1::from_slice(py, &self.action).into_any().unbind(),
        })
    }

    /// ("box", low, high) or ("discrete", n) of the observations it takes.
    fn observation_space(&self, py: Python<'_>) -> PyResult<PyObject> {
        crate::envs::space_tuple(py, self.env.observation_space())
    }

    /// ("box", low, high) or ("discrete", n) of the actions it gives.
    fn action_space(&self, py: Python<'_>) -> PyResult<PyObject> {
        crate::envs::space_tuple(py, &self.space)
    }

    /// Reseeds the draws of sampled actions, and starts the policy afresh (gSDE draws a new
    /// exploration matrix at its next sampled action).
    fn set_random_seed(&mut self, seed: u64) {
        self.rng = regulus::policy::sampling_rng(seed);
        self.policy.reset(Some(seed));
    }

    /// `episodes` episodes on the policy's env (or on `env_id` with the default settings),
    /// deterministic or sampled, as `regulus eval --json` scores a run: its JSON text.
    #[pyo3(signature = (episodes = 10, seed = 0, env_id = None, deterministic = true))]
    fn evaluate(
        &mut self,
        episodes: usize,
        seed: u64,
        env_id: Option<&str>,
        deterministic: bool,
    ) -> PyResult<String> {
        let mut other = match env_id {
            Some(id) if id != self.env_id => {
                Some(regulus::env::make_with_config(id, "").map_err(value_error)?)
            }
            _ => None,
        };
        let id = env_id.unwrap_or(&self.env_id).to_string();
        let env = match other.as_mut() {
            Some(e) => e.as_mut(),
            None => self.env.as_mut(),
        };
        let e = Evaluation::run(&id, &self.agent, env, self.policy.as_mut(), episodes, seed, deterministic)
            .map_err(value_error)?;
        // The policy's own env is left at a fresh reset, as `predict_state` expects it.
        self.env.reset(Some(0), &ResetOptions::default()).map_err(value_error)?;
        serde_json::to_string(&e).map_err(value_error)
    }

    /// The env id the policy was trained on.
    #[getter]
    fn env_id(&self) -> &str {
        &self.env_id
    }

    /// The policy's name: the agent's, or the hybrid's.
    #[getter]
    fn agent(&self) -> &str {
        &self.agent
    }
}

impl Policy {
    /// The action for one observation into `self.action`, sampled unless `deterministic`.
    fn act(&mut self, obs: &[f64], deterministic: bool) -> Result<(), String> {
        if let Some(i) = obs.iter().position(|v| !v.is_finite()) {
            return Err(format!(
                "observation element {i} is {}: a policy acts on finite numbers only",
                obs[i]
            ));
        }
        let state = match &self.state_of {
            Some(c) if obs.len() == c.obs_dim() => c.state_of(obs).unwrap_or_default(),
            Some(c) => {
                return Err(format!("the policy takes {} observation values, got {}", c.obs_dim(), obs.len()))
            }
            None => Vec::new(),
        };
        let rng = (!deterministic).then_some(&mut self.rng);
        regulus::policy::act_maybe_sampled(self.policy.as_mut(), obs, &state, &mut self.action, rng)
            .map_err(|e| e.to_string())
    }
}

/// Loads the trained policy of a run directory; with `hybrid`, the thesis's blend of it with
/// the env's LQR (`discrete`: designed by the DARE at the env's step).
#[pyfunction]
#[pyo3(signature = (run_dir, hybrid = false, discrete = false))]
pub(crate) fn load(run_dir: &str, hybrid: bool, discrete: bool) -> PyResult<Policy> {
    use regulus::control::{Design, HybridPolicy, LinearityFactor, LqrPolicy};
    let path = std::path::Path::new(run_dir);
    let run = regulus::train::run::load_policy(path).map_err(value_error)?;
    let (mut env, mut policy) = (run.env, run.policy);
    let mut agent = run.config.agent.name().to_string();
    let mut state_of = None;
    if hybrid {
        // The export's checks (continuous actions, a state the observation determines) first.
        state_of = Some(regulus::export::from_run(path, true, discrete).map_err(value_error)?);
        let design = Design::choose(discrete, None, env.dt());
        let lqr = LqrPolicy::for_env(env.as_ref(), None, None, design).map_err(value_error)?;
        let factor = LinearityFactor::for_plant(env.plant().expect("the export checked the plant"));
        policy = Box::new(HybridPolicy::new(Box::new(lqr), policy, factor));
        agent = policy.name();
    } else if discrete {
        return Err(value_error("discrete=True chooses the LQR's design, so it needs hybrid=True"));
    }
    let space = env.action_space().clone();
    env.reset(Some(0), &ResetOptions::default()).map_err(value_error)?;
    Ok(Policy {
        action: vec![0.0; space.dim()],
        policy,
        space,
        env_id: run.config.env,
        agent,
        env,
        state_of,
        rng: regulus::policy::sampling_rng(0),
    })
}

/// `regulus eval --json RUN_DIR --episodes N --seed S [--stochastic]`: its JSON text.
#[pyfunction]
#[pyo3(signature = (run_dir, episodes = 10, seed = 0, deterministic = true))]
pub(crate) fn evaluate_run(
    run_dir: &str,
    episodes: usize,
    seed: u64,
    deterministic: bool,
) -> PyResult<String> {
    let e =
        evaluate_dir(std::path::Path::new(run_dir), episodes, seed, deterministic).map_err(value_error)?;
    serde_json::to_string(&e).map_err(value_error)
}
