//! `regulus export` from Python.

use crate::value_error;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Writes a run's controller as `format` ("onnx" or "c") to `path`; see `regulus export`.
/// Returns a dict: the files written, the dimensions, the action map onto physical units and
/// the metadata.
#[pyfunction]
#[pyo3(signature = (run_dir, format, path, hybrid = false, discrete = false, force = false))]
pub(crate) fn export(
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
