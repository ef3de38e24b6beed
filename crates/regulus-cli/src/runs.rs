//! `regulus runs [DIR]`: the run directories under DIR (searched a few levels down, as a
//! sweep or a reproduction nests them), each with its env, agent, seed, steps done and
//! target, last evaluation, and whether it is finished or can be resumed.

use anyhow::{bail, Result};
use regulus::train::checkpoint;
use regulus::train::run::read_config;
use serde_json::json;
use std::path::{Path, PathBuf};

/// Flags of `regulus runs`.
#[derive(clap::Args)]
#[command(after_help = "Example: regulus runs out/reproduce/runs --json")]
pub struct RunsArgs {
    /// The directory to search [default: the working directory].
    #[arg(default_value = ".")]
    dir: PathBuf,
    /// Print JSON (one object per run) instead of a table.
    #[arg(long)]
    json: bool,
}

/// How deep below DIR run directories are looked for (a reproduction's are at `runs/NAME`,
/// a Tune trial's at `TRIAL/run`).
pub(crate) const DEPTH: usize = 4;

pub(crate) fn find(dir: &Path, depth: usize, out: &mut Vec<PathBuf>) {
    if dir.join("config.toml").is_file() {
        out.push(dir.to_path_buf());
        return;
    }
    if depth == 0 {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let mut children: Vec<PathBuf> =
        entries.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.is_dir()).collect();
    children.sort();
    for child in children {
        find(&child, depth - 1, out);
    }
}

/// The last `mean_return` of `evaluations.csv`.
fn last_evaluation(dir: &Path) -> Option<f64> {
    let text = std::fs::read_to_string(dir.join("evaluations.csv")).ok()?;
    text.lines().skip(1).last()?.split(',').nth(1)?.parse().ok()
}

/// Runs `regulus runs`.
pub fn run(args: &RunsArgs) -> Result<()> {
    if !args.dir.is_dir() {
        bail!("{} is not a directory; give the directory that holds your runs", args.dir.display());
    }
    let mut dirs = Vec::new();
    find(&args.dir, DEPTH, &mut dirs);
    let mut rows = Vec::new();
    for dir in &dirs {
        let Ok(config) = read_config(dir) else {
            rows.push(json!({ "run": dir, "status": "unreadable config.toml" }));
            continue;
        };
        let target = config.loop_config.total_steps;
        let (steps, status) = match checkpoint::read_state(&dir.join("checkpoint.bin")) {
            Ok(state) if state.is_done(&config.loop_config) => (Some(state.step), "finished"),
            Ok(state) => (Some(state.step), "resumable"),
            Err(_) if !dir.join("checkpoint.bin").exists() => (None, "no checkpoint yet"),
            Err(_) => (None, "damaged checkpoint"),
        };
        rows.push(json!({
            "run": dir,
            "env": config.env,
            "agent": config.agent.name(),
            "seed": config.seed,
            "steps": steps,
            "total_steps": target,
            "last_eval": last_evaluation(dir),
            "status": status,
        }));
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    if rows.is_empty() {
        eprintln!("no run directories (holding config.toml) under {}", args.dir.display());
        return Ok(());
    }
    let cell = |v: &serde_json::Value| match v {
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Null => "–".to_string(),
        serde_json::Value::Number(n) => match n.as_f64() {
            Some(f) if n.is_f64() => format!("{f:.1}"),
            _ => n.to_string(),
        },
        other => other.to_string(),
    };
    let table: Vec<[String; 7]> = rows
        .iter()
        .map(|r| {
            let run = r["run"].as_str().unwrap_or_default().to_string();
            let steps = format!("{}/{}", cell(&r["steps"]), cell(&r["total_steps"]));
            [
                run,
                cell(&r["env"]),
                cell(&r["agent"]),
                cell(&r["seed"]),
                steps,
                cell(&r["last_eval"]),
                cell(&r["status"]),
            ]
        })
        .collect();
    let header = ["run", "env", "agent", "seed", "steps", "last eval", "status"];
    let widths: Vec<usize> = (0..7)
        .map(|i| table.iter().map(|row| row[i].chars().count()).chain([header[i].len()]).max().unwrap_or(0))
        .collect();
    let line = |cells: [&str; 7]| {
        let padded: Vec<String> = cells.iter().zip(&widths).map(|(c, w)| format!("{c:<w$}")).collect();
        padded.join("  ").trim_end().to_string()
    };
    println!("{}", line(header));
    for row in &table {
        println!("{}", line([&row[0], &row[1], &row[2], &row[3], &row[4], &row[5], &row[6]]));
    }
    Ok(())
}
