//! `regulus export`: a trained run's policy, the thesis's hybrid, or the LQR alone, as an ONNX
//! model or as C99 for a microcontroller (see `regulus::export`).

use crate::env_file::build_env;
use anyhow::{bail, Result};
use regulus::export::{self, Controller};
use std::path::PathBuf;

/// The file formats.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum Format {
    /// An ONNX model (opset 13, IR 7): input `obs` [N, obs_dim], output `action` [N, act_dim].
    Onnx,
    /// `PATH.h` and `PATH.c`: C99 with no heap and no stdio.
    C,
}

/// Flags of `regulus export`.
#[derive(clap::Args)]
#[command(after_help = "Example: regulus export --run runs/cartpole-dqn --format onnx --out cartpole.onnx")]
pub struct ExportArgs {
    /// The run directory made by `regulus train`.
    #[arg(long, conflicts_with = "policy")]
    run: Option<PathBuf>,
    /// Export a controller without a run: `lqr` (the env's LQR; needs --env).
    #[arg(long, value_parser = ["lqr"])]
    policy: Option<String>,
    /// The env of --policy lqr.
    #[arg(long, requires = "policy")]
    env: Option<String>,
    /// TOML file with env overrides, for --policy lqr.
    #[arg(long, requires = "policy")]
    config: Option<PathBuf>,
    /// The file format.
    #[arg(long, value_enum)]
    format: Format,
    /// Export the thesis's hybrid LF·u_LQR + (1 − LF)·u_RL of the run's policy and the env's LQR.
    #[arg(long, requires = "run")]
    hybrid: bool,
    /// The LQR designed on the zero-order-hold model at the env's step (DARE) instead of CARE.
    #[arg(long)]
    discrete: bool,
    /// Where to write: the .onnx file, or for C the path without extension (PATH.h and PATH.c).
    #[arg(long)]
    out: PathBuf,
    /// Replace files that already exist.
    #[arg(long)]
    force: bool,
    /// Print what was written as JSON on stdout (files, observation size, actions, law).
    #[arg(long)]
    json: bool,
}

/// Runs `regulus export`.
pub fn run(args: &ExportArgs) -> Result<()> {
    if args.discrete && !args.hybrid && args.policy.is_none() {
        bail!("--discrete chooses the LQR's design: add --hybrid (or export --policy lqr)");
    }
    let controller = build(args)?;
    let format = match args.format {
        Format::Onnx => export::Format::Onnx,
        Format::C => export::Format::C,
    };
    let written = export::write(&controller, format, &args.out, args.force)?;
    let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    if args.json {
        let report = serde_json::json!({
            "files": names,
            "obs_dim": controller.obs_dim(),
            "actions": controller.action_names,
            "law": describe(&controller),
        });
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "wrote {}: {} observation values -> {} ({})",
        names.join(" and "),
        controller.obs_dim(),
        controller.action_names.join(", "),
        describe(&controller)
    );
    Ok(())
}

fn build(args: &ExportArgs) -> Result<Controller> {
    match (&args.run, &args.policy) {
        (Some(run), None) => Ok(export::from_run(run, args.hybrid, args.discrete)?),
        (None, Some(_)) => {
            let Some(env) = &args.env else {
                bail!("--policy lqr needs --env (a *-balance or *-swingup env)")
            };
            let mut env = build_env(env, args.config.as_ref())?;
            Ok(export::lqr_for_env(env.as_mut(), args.discrete)?)
        }
        _ => bail!("give --run DIR (a trained run) or --policy lqr --env ENV"),
    }
}

fn describe(c: &Controller) -> String {
    match &c.law {
        export::Law::Network(_) => "the run's policy".into(),
        export::Law::Lqr(l) => l.label.clone(),
        export::Law::Hybrid { lqr, .. } => format!("hybrid of the run's policy and the {}", lqr.label),
    }
}
