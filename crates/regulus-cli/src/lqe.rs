//! `regulus lqe`: design a steady-state Kalman estimator for an env's plant and print its
//! gains, error covariances and poles.

use crate::env_file::build_env;
use crate::lqr::rows;
use anyhow::Result;
use nalgebra::DMatrix;
use regulus::control::estimator::{Gains, PlantEstimator};
use regulus::control::Design;
use serde_json::{json, Value};
use std::path::PathBuf;

/// Flags of `regulus lqe`.
#[derive(clap::Args)]
#[command(
    after_help = "Example: regulus lqe --env cartpole-balance --discrete --measure x,theta --qn 1 --rn 0.01"
)]
pub struct LqeArgs {
    /// Env id (a *-balance or *-swingup env).
    #[arg(long)]
    env: String,
    /// Design for the sampled plant (dlqe on the zero-order-hold model) instead of lqe.
    #[arg(long)]
    discrete: bool,
    /// Sampling interval of the discrete design, seconds [default: the env's Δt].
    #[arg(long)]
    dt: Option<f64>,
    /// The measured states, comma-separated, as the plant names them (e.g. x,theta).
    #[arg(long, value_delimiter = ',', required = true)]
    measure: Vec<String>,
    /// Diagonal of the process-noise covariance Qn on the states (G = I); one value is used
    /// for every state.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, required = true)]
    qn: Vec<f64>,
    /// Diagonal of the measurement-noise covariance Rn, one value per measured state (or
    /// one for all).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, required = true)]
    rn: Vec<f64>,
    /// TOML file with env overrides.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print JSON: {"A", "C", "Qn", "Rn", "L", "M", "P", "Z", "poles", ...}.
    #[arg(long)]
    json: bool,
}

fn print_matrix(name: &str, m: &DMatrix<f64>) {
    println!("{name} =");
    for row in rows(m) {
        println!("  {}", row.iter().map(|v| format!("{v:>14.6e}")).collect::<String>());
    }
}

/// Runs `regulus lqe`.
pub fn run(args: &LqeArgs) -> Result<()> {
    let env = build_env(&args.env, args.config.as_ref())?;
    let design = Design::choose(args.discrete, args.dt, env.dt());
    let est = PlantEstimator::for_env(env.as_ref(), &args.measure, &args.qn, &args.rn, design)?;
    let poles: Vec<[f64; 2]> = est.gains.poles().iter().map(|l| [l.re, l.im]).collect();
    let (m, z) = match &est.gains {
        Gains::Discrete(k) => (Some(&k.m), Some(&k.z)),
        Gains::Continuous(_) => (None, None),
    };
    let states: Vec<&str> =
        env.plant().expect("the estimator checked the plant").states().iter().map(|v| v.name).collect();
    if args.json {
        let opt = |m: Option<&DMatrix<f64>>| m.map_or(Value::Null, |m| json!(rows(m)));
        let out = json!({
            "env": args.env,
            "design": if args.discrete { "discrete" } else { "continuous" },
            "dt": est.model.dt,
            "states": states,
            "measured": est.measured,
            "A": rows(&est.model.a),
            "C": rows(&est.c),
            "Qn": rows(&est.qn),
            "Rn": rows(&est.rn),
            "L": rows(est.gains.l()),
            "M": opt(m),
            "P": rows(est.gains.p()),
            "Z": opt(z),
            "poles": poles,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    match est.model.dt {
        None => println!("{}: continuous Kalman-Bucy filter (lqe), dx̂/dt = A x̂ + B u + L (y − C x̂)", args.env),
        Some(dt) => println!(
            "{}: discrete Kalman filter (dlqe, zero-order hold, dt = {dt} s), x̂[k|k] = x̂[k|k−1] + M (y − C x̂[k|k−1]), L = A M",
            args.env
        ),
    }
    println!("state order: {}; measured: {}", states.join(", "), est.measured.join(", "));
    print_matrix("L", est.gains.l());
    if let Some(m) = m {
        print_matrix("M", m);
    }
    print_matrix("P (a-priori error covariance)", est.gains.p());
    if let Some(z) = z {
        print_matrix("Z (a-posteriori error covariance)", z);
    }
    println!("estimator poles, eig(A − LC):");
    for [re, im] in &poles {
        println!("  {re:>12.6} {} {:.6}i", if *im < 0.0 { '-' } else { '+' }, im.abs());
    }
    Ok(())
}
