//! `regulus simulate` from Python: one recorded episode as columns.

use crate::value_error;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;
use regulus::simulate::{simulate as run, SimulateRequest};

/// One episode of `policy` (a name of `regulus::simulate::POLICY_NAMES` or a run directory)
/// on `env_id`, as `regulus simulate` runs it: (the CSV's column names, its rows as a
/// steps × columns float64 array, warnings, how it ended, the shield's corrections).
#[pyfunction]
#[pyo3(signature = (env_id, policy = "random", steps = None, seed = 0, init = None, hybrid = false, discrete = false, shield = None, config = ""))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub(crate) fn simulate<'py>(
    py: Python<'py>,
    env_id: &str,
    policy: &str,
    steps: Option<usize>,
    seed: u64,
    init: Option<Vec<f64>>,
    hybrid: bool,
    discrete: bool,
    shield: Option<&str>,
    config: &str,
) -> PyResult<(Vec<String>, Bound<'py, PyArray2<f64>>, Vec<String>, &'static str, Option<usize>)> {
    if steps == Some(0) {
        return Err(value_error("steps=0 runs nothing; give at least 1"));
    }
    let request = SimulateRequest {
        env: env_id,
        env_config: config,
        policy,
        discrete,
        hybrid,
        steps,
        seed,
        shield,
        init,
    };
    let sim = run(&request).map_err(value_error)?;
    let names = sim.column_names();
    let mut data = Vec::with_capacity(sim.trajectory.steps.len() * names.len());
    for s in &sim.trajectory.steps {
        data.push(s.step as f64);
        data.push(s.time);
        data.extend(s.state.iter().chain(&s.action));
        data.extend([s.reward, f64::from(u8::from(s.terminated)), f64::from(u8::from(s.truncated))]);
    }
    let rows = sim.trajectory.steps.len();
    let array = numpy::ndarray::Array2::from_shape_vec((rows, names.len()), data)
        .map_err(value_error)?
        .into_pyarray(py);
    Ok((names, array, sim.warnings.clone(), sim.ending(), sim.shield_corrections().map(|(c, _)| c)))
}
