//! The envs and the vector env: what `regulus.RegulusEnv` and `RegulusVectorEnv` wrap.

use crate::value_error;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use regulus::env::{make_with_config, registered, Action, ResetOptions, Space, VecEnv as RustVecEnv};
use regulus::policy::to_env_action;

/// ("box", low, high) or ("discrete", n).
pub(crate) fn space_tuple(py: Python<'_>, space: &Space) -> PyResult<PyObject> {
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
pub(crate) struct Env {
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
pub(crate) struct VecEnv {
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
pub(crate) fn env_ids() -> Vec<(&'static str, &'static str, usize)> {
    registered().iter().map(|s| (s.id, s.description, s.horizon)).collect()
}
