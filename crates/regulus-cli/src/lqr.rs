//! `regulus lqr`: design an LQR for an env's plant and print K, P, the closed-loop
//! eigenvalues and the Riccati residual.

use crate::env_file::build_env;
use anyhow::Result;
use nalgebra::DMatrix;
use regulus::control::{Design, Lqr};
use serde_json::json;
use std::path::PathBuf;

/// Flags of `regulus lqr`.
#[derive(clap::Args)]
#[command(after_help = "Example: regulus lqr --env cartpole-balance --discrete")]
pub struct LqrArgs {
    /// Env id (a *-balance or *-swingup env).
    #[arg(long)]
    env: String,
    /// Design for the sampled plant (DARE on the zero-order-hold model) instead of CARE.
    #[arg(long)]
    discrete: bool,
    /// Sampling interval of the discrete design, seconds [default: the env's Δt, 0.025].
    #[arg(long)]
    dt: Option<f64>,
    /// Diagonal of Q, comma-separated in state order [default: the env's cost weights].
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    q: Option<Vec<f64>>,
    /// Diagonal of R, comma-separated in action order [default: the env's cost weights].
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    r: Option<Vec<f64>>,
    /// TOML file with env overrides.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print JSON: {"K", "P", "eigenvalues", "residual", ...}.
    #[arg(long)]
    json: bool,
}

/// A matrix as a list of rows, for JSON and tables.
pub(crate) fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|i| m.row(i).iter().copied().collect()).collect()
}

/// Runs `regulus lqr`.
pub fn run(args: &LqrArgs) -> Result<()> {
    let env = build_env(&args.env, args.config.as_ref())?;
    let design = Design::choose(args.discrete, args.dt, env.dt());
    let lqr = Lqr::for_env(env.as_ref(), args.q.as_deref(), args.r.as_deref(), design)?;
    let sampled = lqr.sampled_spectral_radius(args.dt.unwrap_or(env.dt()));
    let eig: Vec<[f64; 2]> = lqr.closed_loop_eigenvalues().iter().map(|l| [l.re, l.im]).collect();
    if args.json {
        let out = json!({
            "env": args.env,
            "design": if args.discrete { "discrete" } else { "continuous" },
            "dt": match design { Design::Discrete { dt } => Some(dt), Design::Continuous => None },
            "K": rows(&lqr.k),
            "P": rows(&lqr.solution.p),
            "eigenvalues": eig,
            "residual": lqr.solution.residual,
            "relative_residual": lqr.solution.relative_residual,
            "sampled_spectral_radius": sampled,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    let plant = env.plant().expect("Lqr::for_env checked the plant");
    let names: Vec<&str> = plant.states().iter().map(|v| v.name).collect();
    match design {
        Design::Continuous => println!("{}: continuous LQR (CARE), u = u* − K (x − x*)", args.env),
        Design::Discrete { dt } => {
            println!("{}: discrete LQR (DARE, zero-order hold, dt = {dt} s)", args.env)
        }
    }
    println!("state order: {}", names.join(", "));
    println!("K = {:?}", rows(&lqr.k));
    println!("P =");
    for row in rows(&lqr.solution.p) {
        println!("  {}", row.iter().map(|v| format!("{v:>14.6}")).collect::<String>());
    }
    println!("closed-loop eigenvalues of A − BK:");
    for [re, im] in &eig {
        println!("  {re:>12.6} {} {:.6}i", if *im < 0.0 { '-' } else { '+' }, im.abs());
    }
    println!(
        "Riccati residual ‖Res‖_F = {:.3e} (relative {:.3e})",
        lqr.solution.residual, lqr.solution.relative_residual
    );
    let dt = args.dt.unwrap_or(env.dt());
    if sampled < 1.0 {
        println!("sampled at dt = {dt} s with the action held: stable (spectral radius {sampled:.4})");
    } else {
        println!(
            "warning: sampled at dt = {dt} s with the action held, this gain is UNSTABLE (spectral radius {sampled:.4}); use --discrete"
        );
    }
    Ok(())
}
