//! `regulus compare`: several runs' learning curves on one figure, the runs that differ only
//! by seed grouped into a mean with its 95 % band, and their final values as a markdown table
//! ([`regulus::study::compare`]).

use crate::plot;
use anyhow::{bail, Context, Result};
use regulus::study::compare::{compare, GroupBy, Metric};
use std::path::PathBuf;

/// Flags of `regulus compare`.
#[derive(clap::Args)]
#[command(after_help = "Example: regulus compare sweeps/pendulum --group-by td3.learning_rate --plot lr.png")]
pub struct CompareArgs {
    /// Run directories, or directories holding runs (found as `regulus runs` finds them).
    #[arg(required = true)]
    runs: Vec<PathBuf>,
    /// The metric: eval/mean_reward, eval/success_rate (goal tasks), rollout/ep_rew_mean or
    /// train/mean_q.
    #[arg(long, default_value = "eval/mean_reward")]
    metric: String,
    /// Group by agent, env or a config key (td3.learning_rate) [default: runs whose configs
    /// differ only by the seed].
    #[arg(long)]
    group_by: Option<String>,
    /// Draw the curves into this file (.png or .svg).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Write every run's curve as CSV (group,run,step,value).
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Print the final values as JSON on stdout (one object per group) instead of the table.
    #[arg(long)]
    json: bool,
}

/// Runs `regulus compare`.
pub fn run(args: &CompareArgs) -> Result<()> {
    let metric = Metric::parse(&args.metric)?;
    let mut dirs = Vec::new();
    for path in &args.runs {
        if !path.is_dir() {
            bail!(
                "{} is not a directory; give run directories (or directories holding them)",
                path.display()
            );
        }
        let before = dirs.len();
        crate::runs::find(path, crate::runs::DEPTH, &mut dirs);
        if dirs.len() == before {
            bail!("no run directory (holding config.toml) in {}", path.display());
        }
    }
    let comparison = compare(&dirs, metric, &GroupBy::parse(args.group_by.as_deref()))?;
    if args.json {
        let groups: Vec<serde_json::Value> = comparison
            .groups
            .iter()
            .map(|g| {
                serde_json::json!({
                    "group": g.label,
                    "runs": g.runs,
                    "finals": g.finals,
                    "mean": g.interval.mean,
                    "ci95": [g.interval.lo, g.interval.hi],
                    "iqm": g.iqm,
                })
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&groups)?);
    } else {
        print!("{}", comparison.table());
    }
    if let Some(path) = &args.plot {
        plot::draw_figure(path, &comparison.figure(""))?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(path) = &args.csv {
        regulus::files::write_atomic(path, comparison.csv().as_bytes())
            .with_context(|| format!("could not write {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
