//! `regulus train` and `regulus eval`: start, resume and evaluate training runs.

use crate::plot;
use anyhow::{bail, Context, Result};
use regulus::train::overrides::{resolve_run, ConfigSource, RunRequest};
use regulus::train::run::{self, TrainConfig};
use regulus::train::Progress;
use serde_json::json;
use std::ops::ControlFlow;
use std::path::PathBuf;

/// Flags of `regulus train`.
#[derive(clap::Args)]
#[command(
    after_help = "Example: regulus train --env CartPole-v1 --agent dqn --seed 1 --out runs/cartpole-dqn"
)]
pub struct TrainArgs {
    /// Env id (see `regulus envs`); not needed with --resume.
    #[arg(long)]
    env: Option<String>,
    /// Agent: dqn, ddpg, ddpg-per, td3, sac, ppo, a2c, reinforce or qac.
    #[arg(long)]
    agent: Option<String>,
    /// TOML config [default: the preset configs/<ENV>.<AGENT>.toml when there is one].
    #[arg(long)]
    config: Option<PathBuf>,
    /// Total env steps (overrides the config's loop.total_steps).
    #[arg(long)]
    steps: Option<u64>,
    /// Seed (overrides the config's seed).
    #[arg(long)]
    seed: Option<u64>,
    /// Override one setting, e.g. `--set dqn.learning_rate=1e-3` or `--set loop.eval_every=0`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// The run directory to create.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue the run in this directory from its checkpoint.
    #[arg(long, conflicts_with_all = ["env", "agent", "config", "seed", "set", "out"])]
    resume: Option<PathBuf>,
    /// Print no progress.
    #[arg(long)]
    quiet: bool,
    /// Print the summary as JSON on stdout (steps, episodes, seconds, last_eval, stopped_early,
    /// interrupted, run_dir), and no progress; messages stay on stderr.
    #[arg(long)]
    json: bool,
}

fn config_of(args: &TrainArgs) -> Result<TrainConfig> {
    let (env, agent) = match (&args.env, &args.agent) {
        (Some(e), Some(a)) => (e.clone(), a.clone()),
        _ if args.config.is_some() => (String::new(), String::new()),
        _ => bail!("give --env and --agent (or --config FILE, or --resume DIR)"),
    };
    let text = match &args.config {
        Some(p) => {
            Some(std::fs::read_to_string(p).with_context(|| format!("could not read {}", p.display()))?)
        }
        None => None,
    };
    let request = RunRequest {
        env: &env,
        agent: &agent,
        config: text.as_deref(),
        steps: args.steps,
        seed: args.seed,
        set: &args.set,
    };
    let resolved = resolve_run(&request);
    let (config, source) = match (&args.config, resolved) {
        (Some(p), Err(e)) => return Err(e).with_context(|| format!("the config {}", p.display())),
        (None, resolved) => resolved?,
        (Some(_), Ok(resolved)) => resolved,
    };
    if !matches!(source, ConfigSource::Given) {
        eprintln!("using {source}");
    }
    Ok(config)
}

/// The progress line: redrawn in place once a second on a terminal; on a pipe or a file, a
/// line of its own at every 5 % of the run (and at the end), so that a log reads line by
/// line. The rate is over the steps since the last line, not since the start (which the
/// random warm-up would inflate).
fn reporter(quiet: bool) -> impl FnMut(&Progress) -> ControlFlow<()> {
    use std::io::IsTerminal;
    let started = std::time::Instant::now();
    let terminal = std::io::stderr().is_terminal();
    let mut last: Option<(f64, u64)> = None;
    let mut warned = false;
    move |p: &Progress| {
        if let (Some(w), false, false) = (&p.q_overestimate, warned, quiet) {
            warned = true;
            eprintln!("\nwarning: {w}");
        }
        let now = started.elapsed().as_secs_f64();
        let (then, from) = last.unwrap_or((0.0, p.start_step));
        let twentieth = |step: u64| step * 20 / p.total_steps.max(1);
        let due = if terminal { now - then >= 1.0 } else { twentieth(p.step) > twentieth(from) };
        if quiet || !(due || p.step >= p.total_steps) || (last.is_some() && p.step == from) {
            return ControlFlow::Continue(());
        }
        last = Some((now, p.step));
        let eval = p.last_eval.map(|e| format!(", last eval {e:.1}")).unwrap_or_default();
        let rate = (p.step - from) as f64 / (now - then).max(1e-9);
        let line = format!(
            "[{:>3.0}%] step {}/{} · episode {} · return {:.1}{eval} · {rate:.0} steps/s",
            100.0 * p.step as f64 / p.total_steps as f64,
            p.step,
            p.total_steps,
            p.episodes,
            p.last_return,
        );
        if terminal {
            eprint!("\r{line}   ");
        } else {
            eprintln!("{line}");
        }
        ControlFlow::Continue(())
    }
}

/// Runs `regulus train`.
pub fn run(args: &TrainArgs) -> Result<()> {
    let quiet = args.quiet || args.json;
    let summary = if let Some(dir) = &args.resume {
        run::resume(dir, args.steps, &mut reporter(quiet))?
    } else {
        let config = config_of(args)?;
        let out = args.out.clone().context("give --out DIR for the run directory")?;
        run::start(&config, &out, &mut reporter(quiet))?
    };
    let dir = args.resume.clone().or(args.out.clone()).expect("one of them is set");
    if !quiet && std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        // Ends the line the progress was redrawn on.
        eprintln!();
    }
    plot::training_curves(&dir)?;
    let taken = summary.steps - summary.start_step;
    let rate = if taken == 0 {
        "nothing left to train".to_string()
    } else if summary.start_step > 0 {
        format!("{taken} of them now, {:.0} steps/s", taken as f64 / summary.seconds.max(1e-9))
    } else {
        format!("{:.0} steps/s", taken as f64 / summary.seconds.max(1e-9))
    };
    if args.json {
        let report = json!({
            "steps": summary.steps,
            "start_step": summary.start_step,
            "episodes": summary.episodes,
            "seconds": summary.seconds,
            "last_eval": summary.last_eval,
            "stopped_early": summary.stopped_early,
            "interrupted": summary.interrupted,
            "run_dir": dir,
        });
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "{} steps, {} episodes in {:.1} s ({rate}){}{}; run directory {}",
            summary.steps,
            summary.episodes,
            summary.seconds,
            summary.last_eval.map(|e| format!(", last evaluation {e:.2}")).unwrap_or_default(),
            if summary.stopped_early { " (stopped at the return threshold)" } else { "" },
            dir.display()
        );
    }
    if let Some(w) = &summary.q_overestimate {
        eprintln!("warning: {w} (recorded in {})", dir.join("warnings.csv").display());
    }
    if summary.interrupted {
        eprintln!(
            "interrupted at step {}: the checkpoint and logs are written; continue with `regulus train --resume {}`",
            summary.steps,
            dir.display()
        );
    }
    Ok(())
}

/// Flags of `regulus eval`.
#[derive(clap::Args)]
#[command(after_help = "Example: regulus eval --run runs/cartpole-dqn --episodes 20 --json")]
pub struct EvalArgs {
    /// The run directory.
    #[arg(long)]
    run: PathBuf,
    /// Episodes.
    #[arg(long, default_value_t = 10)]
    episodes: usize,
    /// Sample every action from the policy's distribution (SB3's `deterministic=False`:
    /// SAC's and PPO's Gaussians, DQN's ε-greedy with its final ε) instead of acting
    /// deterministically; TD3, DDPG and the LQR act the same either way.
    #[arg(long)]
    stochastic: bool,
    /// Seed of the first episode's reset (episode k uses seed + k).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print JSON: {"mean_return", "std_return", "returns", "lengths", "mean_length"}, and
    /// "success_rate" on goal tasks.
    #[arg(long)]
    json: bool,
}

/// Runs `regulus eval`.
pub fn eval(args: &EvalArgs) -> Result<()> {
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let e = regulus::train::evaluation::evaluate_run(&args.run, args.episodes, args.seed, !args.stochastic)?;
    if args.json {
        println!("{}", serde_json::to_string(&e)?);
    } else {
        let success =
            e.success_rate.map(|r| format!(", goal reached in {:.0} %", 100.0 * r)).unwrap_or_default();
        println!(
            "{} on {}{}: mean return {:.2} ± {:.2} over {} episodes of {:.1} steps on average{success}",
            e.agent,
            e.env,
            if e.deterministic { "" } else { ", sampling its actions" },
            e.mean_return,
            e.std_return,
            e.returns.len(),
            e.mean_length
        );
    }
    Ok(())
}
