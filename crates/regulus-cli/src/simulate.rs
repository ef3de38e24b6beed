//! `regulus simulate`: run a policy in an env, write the trajectory as CSV and a plot.

use crate::env_file::build_env;
use crate::plot;
use anyhow::{bail, Context, Result};
use regulus::control::hybrid::{HybridPolicy, LinearityFactor};
use regulus::control::safety::ShieldConfig;
use regulus::control::{FiniteDifferenceLqr, LqgPolicy, LqgSettings, Lqr, LqrPolicy};
use regulus::env::wrappers::Shielded;
use regulus::env::{Env, ResetOptions};
use regulus::policy::{rollout, Policy, RandomPolicy, Trajectory, ZeroPolicy};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Flags of `regulus simulate`.
#[derive(clap::Args)]
#[command(after_help = "Example: regulus simulate --env cartpole-balance --policy lqr --plot cartpole.png")]
pub struct SimulateArgs {
    /// Env id (see `regulus envs`).
    #[arg(long)]
    env: String,
    /// Policy: `zero` (action 0), `random` (uniform over the action space), `lqr` (on the
    /// true state), `lqg` (a Kalman filter on the env's sensor readings, then the LQR),
    /// `lqg-ekf` (the same with an extended Kalman filter on the nonlinear plant),
    /// `lqr-fd` (the LQR on the raw readings, finite-difference velocities), or a run
    /// directory made by `regulus train` (its trained policy). `lqg`, `lqg-ekf` and `lqr-fd` need an env
    /// with a `[measurement]` section in `--config`.
    #[arg(long, default_value = "random")]
    policy: String,
    /// With `--policy lqr` or `--hybrid`: the discrete design (DARE at the env's Δt) instead of
    /// the continuous one.
    #[arg(long)]
    discrete: bool,
    /// With a run directory as `--policy`: the thesis's hybrid controller (eqs. 2.15–2.16),
    /// u = LF·u_LQR + (1 − LF)·u_RL with LF = exp(−2.6 θ⁶), the LQR as `--discrete` chooses.
    #[arg(long)]
    hybrid: bool,
    /// Most steps to run [default: the env's horizon]; the run also stops when the episode ends.
    #[arg(long)]
    steps: Option<usize>,
    /// Seed of the env's and the policy's generators.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Put a safety filter between the policy and the plant: `lqr` (the LQR fallback shield on
    /// its verified set) or `cbf` (the CBF filter on the LQR's ellipsoid); for other barriers,
    /// use `shield = { ... }` in `--config`.
    #[arg(long, value_parser = ["lqr", "cbf"])]
    shield: Option<String>,
    /// Exact initial plant state, comma-separated in the plant's state order (raw state).
    #[arg(long, allow_hyphen_values = true, value_delimiter = ',')]
    init: Option<Vec<f64>>,
    /// TOML file with env overrides (`dt`, `integrator`, `[plant]`, `[task]`, `[measurement]`,
    /// `frame_stack`, `shield`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Write the trajectory here as CSV (`-`: to standard output).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the summary as JSON on stdout (env, steps, total_reward, ending, and the shield's
    /// corrections); messages stay on stderr. Not with `--out -`.
    #[arg(long)]
    json: bool,
    /// Draw the states and the action over time (PNG or SVG, by extension).
    #[arg(long)]
    plot: Option<PathBuf>,
}

fn build_policy(name: &str, env: &dyn Env, seed: u64, discrete: bool) -> Result<Box<dyn Policy>> {
    match name {
        "zero" => Ok(Box::new(ZeroPolicy)),
        "random" => Ok(Box::new(RandomPolicy::new(env.action_space().clone(), seed))),
        "lqr" => {
            let design = regulus::control::Design::choose(discrete, None, env.dt());
            let lqr = Lqr::for_env(env, None, None, design)?;
            let radius = lqr.sampled_spectral_radius(env.dt());
            if radius >= 1.0 {
                eprintln!(
                    "warning: this LQR is unstable when sampled at dt = {} s (spectral radius {radius:.3}); try --discrete",
                    env.dt()
                );
            }
            Ok(Box::new(LqrPolicy::new(&lqr, env.plant().expect("Lqr::for_env checked the plant"))))
        }
        "lqg" => Ok(Box::new(LqgPolicy::for_env(env, &LqgSettings::default())?)),
        "lqg-ekf" => Ok(Box::new(LqgPolicy::for_env(env, &LqgSettings { extended: true, ..LqgSettings::default() })?)),
        "lqr-fd" => Ok(Box::new(FiniteDifferenceLqr::for_env(env)?)),
        other => bail!(
            "unknown policy `{other}`; choose one of: zero, random, lqr, lqg, lqg-ekf, lqr-fd, or a run directory"
        ),
    }
}

/// The CSV text of a trajectory: `step,t,<states>,<actions>,reward,terminated,truncated`.
pub fn trajectory_csv(env: &dyn Env, trajectory: &Trajectory) -> String {
    let mut out = String::from("step,t");
    for name in env.state_names().iter().chain(env.action_names().iter()) {
        out.push(',');
        out.push_str(name);
    }
    out.push_str(",reward,terminated,truncated\n");
    for s in &trajectory.steps {
        let _ = write!(out, "{},{}", s.step, s.time);
        for v in s.state.iter().chain(&s.action) {
            let _ = write!(out, ",{v}");
        }
        let _ = writeln!(out, ",{},{},{}", s.reward, s.terminated, s.truncated);
    }
    out
}

/// Runs `regulus simulate`.
pub fn run(args: &SimulateArgs) -> Result<()> {
    if args.json && args.out.as_ref().is_some_and(|p| p.as_os_str() == "-") {
        bail!("--json and --out - would both write to standard output; write the CSV to a file");
    }
    let run_dir = std::path::Path::new(&args.policy);
    let (mut env, mut policy, env_config, trained) = if run_dir.join("config.toml").exists() {
        let regulus::train::run::TrainedRun { policy, env, config } =
            regulus::train::run::load_policy(run_dir)?;
        if config.env != args.env {
            bail!(
                "the run in {} was trained on {}, not {}; pass --env {}",
                args.policy,
                config.env,
                args.env,
                config.env
            );
        }
        if args.config.is_some() {
            bail!(
                "--config cannot change the env of a trained run; its env comes from the run's config.toml"
            );
        }
        let env_config = config.env_config.as_ref().map(toml::to_string).transpose()?.unwrap_or_default();
        (env, policy, env_config, true)
    } else {
        let env = build_env(&args.env, args.config.as_ref())?;
        let policy = build_policy(&args.policy, env.as_ref(), args.seed, args.discrete)?;
        let env_config = match &args.config {
            Some(p) => std::fs::read_to_string(p)?,
            None => String::new(),
        };
        (env, policy, env_config, false)
    };
    if args.hybrid {
        if !trained {
            bail!("--hybrid blends a trained policy with the LQR: give a run directory made by `regulus train` as --policy");
        }
        if !matches!(env.action_space(), regulus::env::Space::Box { .. }) {
            bail!(
                "--hybrid needs a run with continuous actions (the LQR's are); {} acts on a discretized env",
                args.policy
            );
        }
        let lqr = build_policy("lqr", env.as_ref(), args.seed, args.discrete)?;
        let plant = env.plant().expect("build_policy(\"lqr\") checked the plant");
        policy = Box::new(HybridPolicy::new(lqr, policy, LinearityFactor::for_plant(plant)));
    }
    if let Some(kind) = &args.shield {
        if env.plant().is_none() {
            bail!("--shield needs an env built on a regulus plant; {} is not", args.env);
        }
        let config: ShieldConfig = toml::from_str(&format!("kind = \"{kind}\""))?;
        let filter = config.build(env.as_ref())?;
        env = Box::new(Shielded::new(env, filter, 0.0)?);
    }
    let steps = args.steps.or(env.max_episode_steps()).unwrap_or(1000);
    if steps == 0 {
        bail!("--steps 0 runs nothing; give at least 1");
    }
    let options = ResetOptions { state: args.init.clone() };
    let trajectory = rollout(env.as_mut(), policy.as_mut(), steps, Some(args.seed), &options)?;
    if let Some(path) = &args.out {
        let csv = trajectory_csv(env.as_ref(), &trajectory);
        if path.as_os_str() == "-" {
            use std::io::Write;
            std::io::stdout()
                .write_all(csv.as_bytes())
                .context("could not write the trajectory to stdout")?;
        } else {
            regulus::files::write_atomic(path, csv.as_bytes())
                .with_context(|| format!("could not write {}", path.display()))?;
            eprintln!("wrote {}", path.display());
        }
    }
    if let Some(path) = &args.plot {
        let title = format!("{} — policy {}", args.env, policy.name());
        if args.env.starts_with("robot-") {
            crate::plot_robot::episode_with_config(path, &title, env.as_ref(), &env_config, &trajectory)?;
            if trained {
                let stem = path.file_stem().unwrap_or_default().to_string_lossy();
                let strip = path.with_file_name(format!("{stem}-strip.png"));
                crate::plot_robot::strip(&strip, &title, env.as_ref(), &env_config, &trajectory, 6)?;
                eprintln!("wrote {}", strip.display());
            }
        } else {
            plot::trajectory(path, &title, env.as_ref(), &trajectory)?;
        }
        eprintln!("wrote {}", path.display());
    }
    let last = trajectory.steps.last();
    let ending = match last {
        Some(s) if s.terminated => "terminated",
        Some(s) if s.truncated => "truncated (time limit)",
        _ => "stopped at --steps",
    };
    let shielded: Vec<bool> = trajectory.steps.iter().filter_map(|s| s.shield_corrected).collect();
    if args.json {
        let corrected = shielded.iter().filter(|c| **c).count();
        let report = serde_json::json!({
            "env": args.env,
            "steps": trajectory.steps.len(),
            "total_reward": trajectory.total_reward(),
            "ending": ending.split(' ').next(),
            "shield_corrected": (!shielded.is_empty()).then_some(corrected),
        });
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    let mut summary = format!(
        "{}: {} steps, total reward {:.4}, {ending}",
        args.env,
        trajectory.steps.len(),
        trajectory.total_reward()
    );
    if !shielded.is_empty() {
        let corrected = shielded.iter().filter(|c| **c).count();
        let _ = write!(summary, ", the shield corrected {corrected} of {} actions", shielded.len());
    }
    // With the trajectory on standard output, the summary goes beside it, not into it.
    if args.out.as_ref().is_some_and(|p| p.as_os_str() == "-") {
        eprintln!("{summary}");
    } else {
        println!("{summary}");
    }
    Ok(())
}
