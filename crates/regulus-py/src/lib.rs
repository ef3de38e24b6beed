//! Python bindings of regulus (`regulus._core`): the envs, the vector env, the LQR design,
//! the MDP solvers and the trainers. The Gymnasium classes around them live in
//! `python/regulus/__init__.py`.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use regulus::env::{make_with_config, registered, Action, ResetOptions, Space, VecEnv as RustVecEnv};
use regulus::policy::to_env_action;
use std::ops::ControlFlow;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// ("box", low, high) or ("discrete", n).
fn space_tuple(py: Python<'_>, space: &Space) -> PyResult<PyObject> {
    Ok(match space {
        Space::Box { low, high } => ("box", low.clone(), high.clone()).into_pyobject(py)?.into_any().unbind(),
        Space::Discrete { n } => ("discrete", *n).into_pyobject(py)?.into_any().unbind(),
    })
}

/// Reads a Python action (an int for `Discrete`, a float sequence or array for `Box`).
fn read_action(space: &Space, action: &Bound<'_, PyAny>, buffer: &mut Vec<f64>) -> PyResult<()> {
    buffer.clear();
    match space {
        Space::Discrete { n } => {
            let index: i64 = match action.extract::<i64>() {
                Ok(i) => i,
                // A one-element array, as some libraries pass.
                Err(_) => action
                    .extract::<Vec<f64>>()
                    .ok()
                    .filter(|v| v.len() == 1)
                    .map(|v| v[0] as i64)
                    .ok_or_else(|| {
                        value_error(format!("this env takes an integer action in 0..{n}, got {action}"))
                    })?,
            };
            if index < 0 || index as usize >= *n {
                return Err(value_error(format!("action {index} is outside Discrete({n})")));
            }
            buffer.push(index as f64);
        }
        Space::Box { low, .. } => {
            if let Ok(a) = action.extract::<PyReadonlyArray1<'_, f32>>() {
                buffer.extend(a.as_slice()?.iter().map(|&v| v as f64));
            } else if let Ok(a) = action.extract::<PyReadonlyArray1<'_, f64>>() {
                buffer.extend_from_slice(a.as_slice()?);
            } else if let Ok(v) = action.extract::<f64>() {
                buffer.push(v);
            } else {
                buffer.extend(action.extract::<Vec<f64>>().map_err(|_| {
                    value_error(format!("this env takes {} float action value(s), got {action}", low.len()))
                })?);
            }
            if buffer.len() != low.len() {
                return Err(value_error(format!(
                    "expected {} action value(s), got {}",
                    low.len(),
                    buffer.len()
                )));
            }
        }
    }
    Ok(())
}

/// One regulus env.
#[pyclass(module = "regulus._core", unsendable)]
struct Env {
    inner: Box<dyn regulus::env::Env>,
    action: Vec<f64>,
    /// The last step ended the episode and no reset has come since.
    ended: bool,
}

#[pymethods]
impl Env {
    /// Builds env `id` with TOML overrides `config` (empty for the defaults).
    #[new]
    #[pyo3(signature = (id, config = ""))]
    fn new(id: &str, config: &str) -> PyResult<Self> {
        let inner = make_with_config(id, config).map_err(value_error)?;
        Ok(Self { inner, action: Vec::new(), ended: false })
    }

    /// ("box", low, high) or ("discrete", n).
    fn observation_space(&self, py: Python<'_>) -> PyResult<PyObject> {
        space_tuple(py, self.inner.observation_space())
    }

    /// ("box", low, high) or ("discrete", n).
    fn action_space(&self, py: Python<'_>) -> PyResult<PyObject> {
        space_tuple(py, self.inner.action_space())
    }

    /// Resets; `state` sets the exact initial plant state. Returns the observation (float32).
    #[pyo3(signature = (seed = None, state = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        state: Option<Vec<f64>>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let (obs, _) = self.inner.reset(seed, &ResetOptions { state }).map_err(value_error)?;
        self.ended = false;
        Ok(PyArray1::from_iter(py, obs.iter().map(|&v| v as f32)))
    }

    /// Steps; returns (obs, reward, terminated, truncated, cost, elapsed_steps, shield), with
    /// shield = (corrected, magnitude, infeasible) for a shielded env and None otherwise.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, f64, bool, bool, f64, usize, Option<(bool, f64, bool)>)> {
        if self.ended {
            // As Gymnasium's PassiveEnvChecker: the plant goes on, but the episode is over.
            PyErr::warn(
                py,
                &py.get_type::<pyo3::exceptions::PyUserWarning>(),
                c"step() called after the episode ended (terminated or truncated); call reset() to start a new one",
                1,
            )?;
        }
        let space = self.inner.action_space().clone();
        read_action(&space, action, &mut self.action)?;
        let s = self.inner.step(to_env_action(&space, &self.action)).map_err(value_error)?;
        self.ended = s.terminated || s.truncated;
        let obs = PyArray1::from_iter(py, s.obs.iter().map(|&v| v as f32));
        let shield = s.info.shield.map(|c| (c.corrected, c.magnitude, c.infeasible));
        Ok((obs, s.reward, s.terminated, s.truncated, s.info.cost, s.info.elapsed_steps, shield))
    }

    /// The raw plant state.
    fn state(&self) -> Vec<f64> {
        self.inner.state().to_vec()
    }

    /// Names of the raw state variables.
    fn state_names(&self) -> Vec<&'static str> {
        self.inner.state_names()
    }

    /// The control interval in seconds.
    fn dt(&self) -> f64 {
        self.inner.dt()
    }

    /// The time limit in steps.
    fn max_episode_steps(&self) -> Option<usize> {
        self.inner.max_episode_steps()
    }
}

/// N copies of an env stepped together in Rust (same-step autoreset).
#[pyclass(module = "regulus._core", unsendable)]
struct VecEnv {
    inner: RustVecEnv,
    actions: Vec<f64>,
}

#[pymethods]
impl VecEnv {
    /// `num_envs` copies of env `id` with TOML overrides `config`.
    #[new]
    #[pyo3(signature = (id, num_envs, config = ""))]
    fn new(id: &str, num_envs: usize, config: &str) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(value_error("num_envs must be at least 1"));
        }
        let envs = (0..num_envs)
            .map(|_| make_with_config(id, config))
            .collect::<Result<Vec<_>, _>>()
            .map_err(value_error)?;
        Ok(Self { inner: RustVecEnv::new(envs).map_err(value_error)?, actions: Vec::new() })
    }

    /// Resets every copy (copy i with seed + i); returns the observations (N × obs_dim).
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let n = self.inner.num_envs();
        let obs = self.inner.reset(seed).map_err(value_error)?;
        let d = obs.len() / n;
        let flat = PyArray1::from_iter(py, obs.iter().map(|&v| v as f32));
        flat.reshape([n, d])
    }

    /// Steps all copies with actions (N × act_dim floats, or N integers); returns
    /// (obs, rewards, terminated, truncated, final_obs, has_final).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray1<bool>>,
    )> {
        let n = self.inner.num_envs();
        let space = self.inner.action_space().clone();
        let dim = space.dim();
        self.actions.clear();
        match &space {
            Space::Discrete { n: k } => {
                let a: Vec<i64> = actions.extract().map_err(|_| value_error("actions must be N integers"))?;
                if a.len() != n || a.iter().any(|&i| i < 0 || i as usize >= *k) {
                    return Err(value_error(format!("give {n} actions in 0..{k}")));
                }
                self.actions.extend(a.iter().map(|&i| i as f64));
            }
            Space::Box { .. } => {
                if let Ok(a) = actions.extract::<PyReadonlyArray2<'_, f32>>() {
                    self.actions.extend(a.as_array().iter().map(|&v| v as f64));
                } else if let Ok(a) = actions.extract::<PyReadonlyArray2<'_, f64>>() {
                    self.actions.extend(a.as_array().iter().copied());
                } else {
                    let a: Vec<Vec<f64>> =
                        actions.extract().map_err(|_| value_error("actions must be an N × act_dim array"))?;
                    self.actions.extend(a.into_iter().flatten());
                }
                if self.actions.len() != n * dim {
                    return Err(value_error(format!("give an array of shape ({n}, {dim})")));
                }
            }
        }
        let acts: Vec<Action<'_>> = self.actions.chunks(dim).map(|a| to_env_action(&space, a)).collect();
        let step = self.inner.step(&acts).map_err(value_error)?;
        let d = step.observations.len() / n;
        let obs = PyArray1::from_iter(py, step.observations.iter().map(|&v| v as f32)).reshape([n, d])?;
        let rewards = PyArray1::from_slice(py, step.rewards);
        let terminated = PyArray1::from_slice(py, step.terminated);
        let truncated = PyArray1::from_slice(py, step.truncated);
        let mut finals = vec![0.0f32; n * d];
        let mut has = vec![false; n];
        for i in 0..n {
            if let Some(f) = self.inner.final_observation(i) {
                has[i] = true;
                for (dst, src) in finals[i * d..(i + 1) * d].iter_mut().zip(f) {
                    *dst = *src as f32;
                }
            }
        }
        let finals = PyArray1::from_vec(py, finals).reshape([n, d])?;
        Ok((obs, rewards, terminated, truncated, finals, PyArray1::from_vec(py, has)))
    }

    /// Number of copies.
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }
}

/// Every registered id with (description, horizon).
#[pyfunction]
fn env_ids() -> Vec<(&'static str, &'static str, usize)> {
    registered().iter().map(|s| (s.id, s.description, s.horizon)).collect()
}

/// The LQR gain K (m × n) for env `id`: continuous, or discrete with step `dt` (default: the
/// env's control interval).
#[pyfunction]
#[pyo3(signature = (env_id, discrete = false, dt = None, q = None, r = None))]
fn lqr<'py>(
    py: Python<'py>,
    env_id: &str,
    discrete: bool,
    dt: Option<f64>,
    q: Option<Vec<f64>>,
    r: Option<Vec<f64>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    use regulus::control::{Design, Lqr};
    let env = make_with_config(env_id, "").map_err(value_error)?;
    let design = if discrete { Design::Discrete { dt: dt.unwrap_or(env.dt()) } } else { Design::Continuous };
    let lqr = Lqr::for_env(env.as_ref(), q.as_deref(), r.as_deref(), design).map_err(value_error)?;
    let (m, n) = lqr.k.shape();
    let rows: Vec<Vec<f64>> = (0..m).map(|i| (0..n).map(|j| lqr.k[(i, j)]).collect()).collect();
    PyArray2::from_vec2(py, &rows).map_err(value_error)
}

fn dmatrix(name: &str, m: PyReadonlyArray2<'_, f64>) -> PyResult<nalgebra::DMatrix<f64>> {
    let a = m.as_array();
    let (r, c) = a.dim();
    if r == 0 || c == 0 {
        return Err(value_error(format!("{name} is empty ({r}×{c}); pass a 2-D array")));
    }
    Ok(nalgebra::DMatrix::from_fn(r, c, |i, j| a[[i, j]]))
}

fn to_numpy<'py>(py: Python<'py>, m: &nalgebra::DMatrix<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<Vec<f64>> = (0..m.nrows()).map(|i| m.row(i).iter().copied().collect()).collect();
    PyArray2::from_vec2(py, &rows).map_err(value_error)
}

fn poles(py: Python<'_>, p: &[nalgebra::Complex<f64>]) -> PyResult<PyObject> {
    let v: Vec<(f64, f64)> = p.iter().map(|z| (z.re, z.im)).collect();
    Ok(v.into_pyobject(py)?.into_any().unbind())
}

/// A NumPy matrix handed back to Python.
type Array2<'py> = Bound<'py, PyArray2<f64>>;

type Matrices<'py> = (
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
);

fn estimator_inputs(m: Matrices<'_>) -> PyResult<[nalgebra::DMatrix<f64>; 5]> {
    Ok([dmatrix("A", m.0)?, dmatrix("G", m.1)?, dmatrix("C", m.2)?, dmatrix("QN", m.3)?, dmatrix("RN", m.4)?])
}

/// The continuous Kalman gain, python-control's `lqe(A, G, C, QN, RN)`: (L, P, poles as
/// (re, im) pairs).
#[pyfunction]
#[pyo3(name = "lqe")]
fn lqe_py<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    g: PyReadonlyArray2<'py, f64>,
    c: PyReadonlyArray2<'py, f64>,
    qn: PyReadonlyArray2<'py, f64>,
    rn: PyReadonlyArray2<'py, f64>,
) -> PyResult<(Array2<'py>, Array2<'py>, PyObject)> {
    let [a, g, c, qn, rn] = estimator_inputs((a, g, c, qn, rn))?;
    let k = regulus::control::lqe(&a, &g, &c, &qn, &rn).map_err(value_error)?;
    Ok((to_numpy(py, &k.l)?, to_numpy(py, &k.p)?, poles(py, &k.poles)?))
}

/// The discrete Kalman gains, python-control's `dlqe(A, G, C, QN, RN)` and MATLAB's `dlqe`:
/// (L, M, P, Z, poles as (re, im) pairs).
#[pyfunction]
#[pyo3(name = "dlqe")]
fn dlqe_py<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    g: PyReadonlyArray2<'py, f64>,
    c: PyReadonlyArray2<'py, f64>,
    qn: PyReadonlyArray2<'py, f64>,
    rn: PyReadonlyArray2<'py, f64>,
) -> PyResult<(Array2<'py>, Array2<'py>, Array2<'py>, Array2<'py>, PyObject)> {
    let [a, g, c, qn, rn] = estimator_inputs((a, g, c, qn, rn))?;
    let k = regulus::control::dlqe(&a, &g, &c, &qn, &rn).map_err(value_error)?;
    Ok((
        to_numpy(py, &k.l)?,
        to_numpy(py, &k.m)?,
        to_numpy(py, &k.p)?,
        to_numpy(py, &k.z)?,
        poles(py, &k.poles)?,
    ))
}

/// Solves a finite MDP: the slides' gridworld (`mdp = "gridworld"`) or a file (a gridworld
/// `.txt`/`.toml` map, a graph MDP `.csv`/`.toml`), by `method` ("vi", "pi", "lp",
/// "q-learning", "sarsa", "qac"), as `regulus solve` does; returns (values, policy) with one entry
/// per state (policy: action name or None at terminal states).
#[pyfunction]
#[pyo3(signature = (mdp = "gridworld", method = "vi", gamma = None, noise = None, living_reward = None, iterations = None, seed = 0))]
#[allow(clippy::too_many_arguments)]
fn solve(
    mdp: &str,
    method: &str,
    gamma: Option<f64>,
    noise: Option<f64>,
    living_reward: Option<f64>,
    iterations: Option<usize>,
    seed: u64,
) -> PyResult<(Vec<f64>, Vec<Option<String>>)> {
    use regulus::mdp::problem::{self, Problem, ProblemOptions, SolveOptions};
    let method: problem::Method = method.parse().map_err(value_error)?;
    let problem = Problem::load(mdp, &ProblemOptions { gamma, noise, living_reward }).map_err(value_error)?;
    let options = SolveOptions { iterations, seed, ..SolveOptions::default() };
    let solution = problem::solve(problem.mdp(), method, &options).map_err(value_error)?.solution;
    let model = problem.mdp();
    let policy = (0..model.n_states())
        .map(|s| solution.policy[s].map(|a| model.action_name(s, a).to_string()))
        .collect();
    Ok((solution.values, policy))
}

/// The progress callback's dict: what just happened (`event`: "episode", "rollout",
/// "evaluation" or "checkpoint"), the counters, the last evaluation and update row of this
/// call, and the step of the run directory's checkpoint.
fn progress_dict<'py>(py: Python<'py>, p: &regulus::train::Progress) -> PyResult<Bound<'py, PyDict>> {
    use regulus::train::ProgressEvent;
    let d = PyDict::new(py);
    let event = match p.event {
        ProgressEvent::Episode => "episode",
        ProgressEvent::Rollout => "rollout",
        ProgressEvent::Evaluation => "evaluation",
        ProgressEvent::Checkpoint => "checkpoint",
    };
    d.set_item("event", event)?;
    d.set_item("step", p.step)?;
    d.set_item("start_step", p.start_step)?;
    d.set_item("total_steps", p.total_steps)?;
    d.set_item("episodes", p.episodes)?;
    d.set_item("episode_return", p.last_return)?;
    d.set_item("last_eval", p.last_eval)?;
    d.set_item("seconds", p.seconds)?;
    d.set_item("checkpoint_step", p.checkpoint_step)?;
    let eval = match p.evaluation {
        Some(e) => {
            let ed = PyDict::new(py);
            ed.set_item("step", e.step)?;
            ed.set_item("mean_return", e.mean_return)?;
            ed.set_item("std_return", e.std_return)?;
            ed.set_item("mean_length", e.mean_length)?;
            ed.set_item("success_rate", e.success_rate)?;
            Some(ed)
        }
        None => None,
    };
    d.set_item("evaluation", eval)?;
    let update = match p.update {
        Some(u) => {
            let ud = PyDict::new(py);
            ud.set_item("step", u.step)?;
            ud.set_item("updates", u.updates)?;
            ud.set_item("loss", u.loss)?;
            ud.set_item("actor_loss", u.actor_loss)?;
            ud.set_item("mean_q", u.mean_q)?;
            ud.set_item("mean_q2", u.mean_q2)?;
            ud.set_item("grad_norm", u.grad_norm)?;
            Some(ud)
        }
        None => None,
    };
    d.set_item("update", update)?;
    Ok(d)
}

/// Trains a new run into `out` (the config resolved as `regulus train` resolves it: `config`
/// TOML text, else the env and agent's preset, else the agent's defaults; then `steps`,
/// `seed` and the `KEY=VALUE` overrides of `set`), or with `resume` continues the run in
/// `out` (to `steps` when given). The GIL is released while training; `callback`, if given,
/// is called with a dict at every progress event (see `progress_dict`) and stops the run when
/// it returns False. Returns a dict summary.
#[pyfunction]
#[pyo3(signature = (env_id, agent, out, config = None, steps = None, seed = None, set = Vec::new(), resume = false, callback = None))]
#[allow(clippy::too_many_arguments)]
fn train(
    py: Python<'_>,
    env_id: &str,
    agent: &str,
    out: &str,
    config: Option<&str>,
    steps: Option<u64>,
    seed: Option<u64>,
    set: Vec<String>,
    resume: bool,
    callback: Option<PyObject>,
) -> PyResult<PyObject> {
    use regulus::train::overrides::{resolve_run, ConfigSource, RunRequest};
    use regulus::train::run;
    let out = std::path::PathBuf::from(out);
    let resolved = if resume {
        if config.is_some() || seed.is_some() || !set.is_empty() {
            return Err(PyValueError::new_err(
                "resume=True continues the run in `out` with its own config: leave out config, seed and set (steps may extend it)",
            ));
        }
        None
    } else {
        let request = RunRequest { env: env_id, agent, config, steps, seed, set: &set };
        Some(resolve_run(&request).map_err(value_error)?)
    };
    // An exception from the callback, or a KeyboardInterrupt, stops the run (which writes its
    // checkpoint) and is raised once training has returned.
    let mut raised: Option<PyErr> = None;
    let summary = py
        .allow_threads(|| {
            let mut progress = |p: &regulus::train::Progress| {
                Python::with_gil(|py| {
                    if let Err(e) = py.check_signals() {
                        raised = Some(e);
                        return ControlFlow::Break(());
                    }
                    let Some(cb) = &callback else { return ControlFlow::Continue(()) };
                    let answer = progress_dict(py, p).and_then(|d| cb.call1(py, (d,)));
                    match answer {
                        Ok(r) if r.bind(py).extract::<bool>().ok() == Some(false) => ControlFlow::Break(()),
                        Ok(_) => ControlFlow::Continue(()),
                        Err(e) => {
                            raised = Some(e);
                            ControlFlow::Break(())
                        }
                    }
                })
            };
            match &resolved {
                Some((config, _)) => run::start(config, &out, &mut progress),
                None => run::resume(&out, steps, &mut progress),
            }
        })
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    if let Some(e) = raised {
        return Err(e);
    }
    let d = PyDict::new(py);
    d.set_item("steps", summary.steps)?;
    d.set_item("start_step", summary.start_step)?;
    d.set_item("episodes", summary.episodes)?;
    d.set_item("last_eval", summary.last_eval)?;
    d.set_item("stopped_early", summary.stopped_early)?;
    d.set_item("interrupted", summary.interrupted)?;
    d.set_item("seconds", summary.seconds)?;
    d.set_item("run_dir", out.to_string_lossy().into_owned())?;
    let source = match &resolved {
        Some((_, ConfigSource::Preset(p))) => Some(p.name.clone()),
        _ => None,
    };
    d.set_item("preset", source)?;
    d.set_item("config_source", resolved.as_ref().map(|(_, s)| s.to_string()))?;
    Ok(d.into_any().unbind())
}

/// A trained policy loaded from a run directory.
#[pyclass(module = "regulus._core", unsendable)]
struct Policy {
    policy: Box<dyn regulus::policy::Policy>,
    space: Space,
    action: Vec<f64>,
    env_id: String,
    /// An env like the run's, whose own transform turns states into observations.
    env: Box<dyn regulus::env::Env>,
    /// For a policy that reads the plant state (the hybrid): how to recover it from an
    /// observation.
    state_of: Option<regulus::export::Controller>,
}

#[pymethods]
impl Policy {
    /// The deterministic action for `obs` (an int for discrete actions, else a float64 array).
    fn predict(&mut self, py: Python<'_>, obs: Vec<f64>) -> PyResult<PyObject> {
        if let Some(i) = obs.iter().position(|v| !v.is_finite()) {
            return Err(value_error(format!(
                "observation element {i} is {}: a policy acts on finite numbers only",
                obs[i]
            )));
        }
        let state = match &self.state_of {
            Some(c) if obs.len() == c.obs_dim() => c.state_of(&obs).unwrap_or_default(),
            Some(c) => {
                return Err(value_error(format!(
                    "the policy takes {} observation values, got {}",
                    c.obs_dim(),
                    obs.len()
                )))
            }
            None => Vec::new(),
        };
        self.policy.act(&obs, &state, &mut self.action).map_err(value_error)?;
        self.action_object(py)
    }

    /// The deterministic action for a raw plant state, observed through the env's own
    /// observation transform.
    fn predict_state(&mut self, py: Python<'_>, state: Vec<f64>) -> PyResult<PyObject> {
        if let Some(i) = state.iter().position(|v| !v.is_finite()) {
            return Err(value_error(format!("state element {i} is {}: give finite numbers", state[i])));
        }
        let options = ResetOptions { state: Some(state) };
        let (obs, _) = self.env.reset(Some(0), &options).map_err(value_error)?;
        let obs = obs.to_vec();
        let state = self.env.state().to_vec();
        self.policy.act(&obs, &state, &mut self.action).map_err(value_error)?;
        self.action_object(py)
    }

    /// The env id the policy was trained on.
    #[getter]
    fn env_id(&self) -> &str {
        &self.env_id
    }
}

impl Policy {
    fn action_object(&self, py: Python<'_>) -> PyResult<PyObject> {
        Ok(match self.space {
            Space::Discrete { .. } => (self.action[0] as usize).into_pyobject(py)?.into_any().unbind(),
            Space::Box { .. } => PyArray1::from_slice(py, &self.action).into_any().unbind(),
        })
    }
}

/// Loads the trained policy of a run directory; with `hybrid`, the thesis's blend of it with
/// the env's LQR (`discrete`: designed by the DARE at the env's step).
#[pyfunction]
#[pyo3(signature = (run_dir, hybrid = false, discrete = false))]
fn load(run_dir: &str, hybrid: bool, discrete: bool) -> PyResult<Policy> {
    use regulus::control::{Design, HybridPolicy, LinearityFactor, LqrPolicy};
    let path = std::path::Path::new(run_dir);
    let run = regulus::train::run::load_policy(path).map_err(value_error)?;
    let (mut env, mut policy) = (run.env, run.policy);
    let mut state_of = None;
    if hybrid {
        // The export's checks (continuous actions, a state the observation determines) first.
        state_of = Some(regulus::export::from_run(path, true, discrete).map_err(value_error)?);
        let design = Design::choose(discrete, None, env.dt());
        let lqr = LqrPolicy::for_env(env.as_ref(), None, None, design).map_err(value_error)?;
        let factor = LinearityFactor::for_plant(env.plant().expect("the export checked the plant"));
        policy = Box::new(HybridPolicy::new(Box::new(lqr), policy, factor));
    } else if discrete {
        return Err(value_error("discrete=True chooses the LQR's design, so it needs hybrid=True"));
    }
    let space = env.action_space().clone();
    env.reset(Some(0), &ResetOptions::default()).map_err(value_error)?;
    Ok(Policy { action: vec![0.0; space.dim()], policy, space, env_id: run.config.env, env, state_of })
}

/// Writes a run's controller as `format` ("onnx" or "c") to `path`; see `regulus export`.
/// Returns a dict: the files written, the dimensions, the action map onto physical units and
/// the metadata.
#[pyfunction]
#[pyo3(signature = (run_dir, format, path, hybrid = false, discrete = false, force = false))]
fn export(
    py: Python<'_>,
    run_dir: &str,
    format: &str,
    path: &str,
    hybrid: bool,
    discrete: bool,
    force: bool,
) -> PyResult<PyObject> {
    let format: regulus::export::Format = format.parse().map_err(value_error)?;
    let controller =
        regulus::export::from_run(std::path::Path::new(run_dir), hybrid, discrete).map_err(value_error)?;
    let files = regulus::export::write(&controller, format, std::path::Path::new(path), force)
        .map_err(value_error)?;
    let d = PyDict::new(py);
    d.set_item("files", files.iter().map(|p| p.display().to_string()).collect::<Vec<_>>())?;
    d.set_item("obs_dim", controller.obs_dim())?;
    d.set_item("state_dim", controller.state_dim())?;
    d.set_item("act_dim", controller.action_map.dim())?;
    d.set_item("discrete", controller.action_map.discrete)?;
    d.set_item("action_low", controller.action_map.low.clone())?;
    d.set_item("action_high", controller.action_map.high.clone())?;
    d.set_item("action_scale", controller.action_map.scale.clone())?;
    d.set_item("action_offset", controller.action_map.offset.clone())?;
    d.set_item("has_state", controller.observation.is_some())?;
    let meta = PyDict::new(py);
    for (k, v) in &controller.metadata {
        meta.set_item(k, v)?;
    }
    d.set_item("metadata", meta)?;
    Ok(d.into_any().unbind())
}

/// The native module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Env>()?;
    m.add_class::<VecEnv>()?;
    m.add_class::<Policy>()?;
    m.add_function(wrap_pyfunction!(env_ids, m)?)?;
    m.add_function(wrap_pyfunction!(lqr, m)?)?;
    m.add_function(wrap_pyfunction!(lqe_py, m)?)?;
    m.add_function(wrap_pyfunction!(dlqe_py, m)?)?;
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    m.add_function(wrap_pyfunction!(train, m)?)?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(export, m)?)?;
    Ok(())
}
