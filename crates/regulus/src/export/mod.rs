//! Deployment: a trained policy, the LQR, or the thesis's hybrid of both, as a file an engineer
//! can run elsewhere: ONNX ([`onnx`], opset 13, for ONNX Runtime and the like) or C99 without
//! heap or stdio ([`c_source`], for a microcontroller).
//!
//! Both writers translate one description of the controller ([`Controller`]), which
//! [`Controller::act`] also evaluates here, so the files are checked against one reference.
//! Their output is the action in the plant's physical units (N, N·m), not the policy's
//! [−1, 1]: the scaling a hand-written exporter forgets is inside.

mod build;
pub mod c_source;
mod controller;
pub mod onnx;

pub use build::{for_hybrid, for_lqr, for_policy};
pub use controller::{
    ActionMap, Blend, Controller, Dense, Head, Law, LayerNorm, LinearFeedback, Network, ObsNorm, ObsPart,
    StateFrom,
};

use crate::control::Design;
use crate::env::EnvError;
use std::path::{Path, PathBuf};

/// The file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// An ONNX model.
    Onnx,
    /// `PATH.h` and `PATH.c`.
    C,
}

impl std::str::FromStr for Format {
    type Err = ExportError;
    fn from_str(s: &str) -> Result<Self, ExportError> {
        match s {
            "onnx" => Ok(Format::Onnx),
            "c" => Ok(Format::C),
            other => {
                Err(ExportError::Unsupported(format!("unknown export format `{other}`; give onnx or c")))
            }
        }
    }
}

/// Writes `controller` as `format` to `path` (for C, `path` without its extension names
/// `PATH.h` and `PATH.c`), atomically; existing files are replaced only with `force`.
/// Returns the files written.
pub fn write(
    controller: &Controller,
    format: Format,
    path: &Path,
    force: bool,
) -> Result<Vec<PathBuf>, ExportError> {
    let files: Vec<(PathBuf, Vec<u8>)> = match format {
        Format::Onnx => vec![(path.to_path_buf(), onnx::to_onnx(controller))],
        Format::C => {
            let stem = path.with_extension("");
            let name =
                stem.file_name().and_then(|n| n.to_str()).filter(|n| !n.is_empty()).ok_or_else(|| {
                    ExportError::Unsupported(format!(
                        "{} has no file name to call the C files by",
                        path.display()
                    ))
                })?;
            let source = c_source::to_c(controller, name)?;
            vec![
                (stem.with_extension("h"), source.header.into_bytes()),
                (stem.with_extension("c"), source.source.into_bytes()),
            ]
        }
    };
    if !force {
        if let Some((p, _)) = files.iter().find(|(p, _)| p.exists()) {
            return Err(ExportError::Exists(p.clone()));
        }
    }
    for (p, bytes) in &files {
        crate::files::write_atomic(p, bytes)
            .map_err(|e| ExportError::Io(format!("writing {}: {e}", p.display())))?;
    }
    Ok(files.into_iter().map(|(p, _)| p).collect())
}

/// Why a controller could not be exported.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The run, env or policy is of a kind export does not handle; the message says which
    /// and what would work.
    #[error("{0}")]
    Unsupported(String),
    /// The env failed while it was probed.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// The run directory could not be loaded.
    #[error(transparent)]
    Run(#[from] crate::train::TrainError),
    /// A file to write exists already.
    #[error("{} already exists; pass --force (Python: force=True) to replace it, or choose another path", .0.display())]
    Exists(PathBuf),
    /// Writing failed.
    #[error("{0}")]
    Io(String),
}

/// The controller of the run in `dir`: its trained policy, or with `hybrid` the thesis's
/// blend of it with the env's LQR (`discrete`: the LQR designed on the zero-order-hold model
/// at the env's step). The metadata names the run's env, the names and units of observations
/// and actions, this version of regulus and the CRC-32C of the run's `config.toml`.
pub fn from_run(dir: &Path, hybrid: bool, discrete: bool) -> Result<Controller, ExportError> {
    if discrete && !hybrid {
        return Err(ExportError::Unsupported(
            "--discrete chooses the LQR's design, so it needs --hybrid (or --policy lqr)".into(),
        ));
    }
    let run = crate::train::run::load_policy(dir)?;
    let mut env = run.env;
    let design = Design::choose(discrete, None, env.dt());
    let mut controller = if hybrid {
        if !matches!(env.action_space(), crate::env::Space::Box { .. }) {
            return Err(ExportError::Unsupported(format!(
                "--hybrid blends the run's policy with the LQR, whose actions are continuous; the run in {} acts on {} with discrete actions",
                dir.display(),
                run.config.env
            )));
        }
        for_hybrid(env.as_mut(), run.policy.as_ref(), design)?
    } else {
        for_policy(env.as_mut(), run.policy.as_ref())?
    };
    let config = std::fs::read(dir.join("config.toml")).unwrap_or_default();
    controller.metadata = metadata(&controller, &format!("{:08x}", crc32c::crc32c(&config)));
    controller.metadata.push(("regulus.run".into(), dir.display().to_string()));
    Ok(controller)
}

/// The controller of the LQR of env `id` alone (the baseline), with `discrete` as in
/// [`from_run`].
pub fn lqr_for_env(env: &mut dyn crate::env::Env, discrete: bool) -> Result<Controller, ExportError> {
    let design = Design::choose(discrete, None, env.dt());
    let mut controller = for_lqr(env, design)?;
    controller.metadata = metadata(&controller, "none");
    Ok(controller)
}

/// The metadata both writers carry.
fn metadata(c: &Controller, config_hash: &str) -> Vec<(String, String)> {
    let law = match &c.law {
        Law::Network(_) => "policy".to_string(),
        Law::Lqr(lqr) => lqr.label.clone(),
        Law::Hybrid { lqr, blend, .. } => format!(
            "hybrid: LF·u_{} + (1 − LF)·u_RL, LF = exp(−{} |{}|^{})",
            lqr.label.replace(' ', "_"),
            blend.gain,
            c.state_names[blend.state_index].split(" [").next().unwrap_or(""),
            blend.power
        ),
    };
    vec![
        ("regulus.env_id".into(), c.env_id.clone()),
        ("regulus.controller".into(), law),
        ("regulus.observation".into(), c.obs_names.join(", ")),
        ("regulus.state".into(), c.state_names.join(", ")),
        ("regulus.action".into(), c.action_names.join(", ")),
        ("regulus.version".into(), env!("CARGO_PKG_VERSION").into()),
        ("regulus.config_crc32c".into(), config_hash.into()),
    ]
}
