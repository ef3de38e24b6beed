//! Training, with progress reported to a Python callback.

use crate::value_error;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::ops::ControlFlow;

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
pub(crate) fn train(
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
