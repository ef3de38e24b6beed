//! `regulus reproduce`: every experiment of the thesis and the survey's open comparison in one
//! call — train the agents (in parallel), run the studies on the trained policies, and write
//! the data, the figures' data and `REPORT.md` into one directory:
//!
//! ```text
//! DIR/REPORT.md          every table and figure, next to the thesis's numbers
//! DIR/summary.json       the headline numbers
//! DIR/data/*.csv         the data behind every figure and table
//! DIR/figures/*.png      drawn by the caller from Reproduction::figures
//! DIR/runs/<env>.<agent>.s<seed>/   the training runs (reused by --resume)
//! ```

pub mod analysis;
pub mod plan;
pub mod report;
pub mod runner;

use super::figure::Figure;
use super::StudyError;
use crate::train::checkpoint::write_atomic;
use plan::Budget;
use runner::{JobEvent, PresetSource};
use std::path::Path;

/// Settings of a reproduction.
#[derive(Debug, Clone, PartialEq)]
pub struct ReproduceOptions {
    /// The size of every experiment.
    pub budget: Budget,
    /// Training runs at once.
    pub workers: usize,
    /// Continue or reuse the runs already in the output directory.
    pub resume: bool,
}

/// What a reproduction produced.
#[derive(Debug, Clone)]
pub struct Reproduction {
    /// The figures REPORT.md shows, to be drawn into the output directory.
    pub figures: Vec<Figure>,
    /// The findings checked against the thesis.
    pub findings: Vec<analysis::Finding>,
    /// The headline numbers (also in `summary.json`).
    pub summary: serde_json::Value,
}

/// Events of a reproduction, for progress output.
#[derive(Debug, Clone, PartialEq)]
pub enum ReproduceEvent {
    /// The plan: this many training runs.
    Planned {
        /// Runs in all.
        jobs: usize,
    },
    /// A training run started or finished.
    Job(JobEvent),
    /// A study (after training) started.
    Study(String),
}

fn preset_steps(presets: &PresetSource) -> impl Fn(&str, &str) -> u64 + '_ {
    move |env, agent| {
        presets(env, agent)
            .and_then(|text| text.parse::<toml::Table>().ok())
            .and_then(|t| t.get("loop")?.get("total_steps")?.as_integer())
            .map_or(0, |n| n.max(0) as u64)
    }
}

/// Runs the whole reproduction into `out`.
pub fn reproduce(
    options: &ReproduceOptions,
    presets: &PresetSource,
    out: &Path,
    events: &(dyn Fn(&ReproduceEvent) + Sync),
) -> Result<Reproduction, StudyError> {
    let budget = &options.budget;
    let jobs = plan::jobs(budget, &preset_steps(presets));
    let runs = out.join("runs");
    if !options.resume && runs.read_dir().is_ok_and(|mut d| d.next().is_some()) {
        return Err(StudyError::Config(format!(
            "{} already holds training runs; pass --resume to reuse them, or choose a new --out directory",
            out.display()
        )));
    }
    events(&ReproduceEvent::Planned { jobs: jobs.len() });
    runner::train_jobs(&jobs, presets, out, options.workers, options.resume, &|e| {
        events(&ReproduceEvent::Job(e.clone()))
    })?;
    let data = out.join("data");
    std::fs::create_dir_all(&data)
        .map_err(|e| StudyError::Io { context: format!("creating {}", data.display()), source: e })?;
    let study = |name: &str| events(&ReproduceEvent::Study(name.to_string()));
    study("region of attraction");
    let roa = analysis::regions_of_attraction(&runs, budget)?;
    study("learning stability");
    let stability = analysis::stability(&runs)?;
    study("swing-up and hybrid control");
    let swingup = analysis::swing_ups(&runs)?;
    study("DP against DQN");
    let dp = analysis::dp_vs_dqn(budget)?;
    study("DDPG / DDPG-PER / TD3 comparison");
    let comparison = analysis::comparison(&runs, budget)?;
    let results = analysis::Results { budget: budget.clone(), roa, stability, swingup, dp, comparison };
    for (name, text) in results.tables() {
        write_atomic(&data.join(name), text.as_bytes())?;
    }
    let findings = results.findings();
    let summary = results.summary(&findings);
    let report = report::markdown(&results, &findings);
    write_atomic(&out.join("REPORT.md"), report.as_bytes())?;
    let json = serde_json::to_string_pretty(&summary).expect("the summary serializes");
    write_atomic(&out.join("summary.json"), json.as_bytes())?;
    Ok(Reproduction { figures: results.figures(), findings, summary })
}
