//! `regulus reproduce`: every experiment of the thesis and the survey's open comparison in one
//! call — train the agents over seeds (in parallel), run the studies on the trained policies,
//! decide each finding over the seeds, and write the data, the figures' data and `REPORT.md`
//! into one directory:
//!
//! ```text
//! DIR/REPORT.md          every table and figure, each finding with its interval and verdict
//! DIR/summary.json       the headline numbers
//! DIR/reproduce.json     the scale, the seeds and the studies this directory holds
//! DIR/data/*.csv         the data behind every figure and table
//! DIR/figures/*.png      drawn by the caller from Reproduction::figures
//! DIR/runs/<env>.<agent>.s<seed>/   the training runs (reused by --resume; a variant of a
//!                                   preset is <env>.<agent>-<variant>.s<seed>)
//! ```
//!
//! One file per study (`roa`, `stability`, `swingup`, `dp_vs_dqn`, `comparison`,
//! `policy_gradients`, `sensor_noise`, `safety`) holds its
//! measurement, tables, figures, findings and report section; `plan` says what to train,
//! `estimate` how long it takes, `runner` trains it.

pub mod comparison;
pub mod dp_vs_dqn;
pub mod estimate;
pub mod finding;
pub mod noise_gamma;
pub mod plan;
pub mod policy_gradients;
pub mod report;
pub mod results;
pub mod roa;
pub mod runner;
pub mod safety;
pub mod sensor_noise;
pub mod stability;
pub mod swingup;

use super::figure::Figure;
use super::StudyError;
use crate::train::write_file;
use finding::Finding;
use plan::{Budget, PresetLoop, Study};
use results::Results;
use runner::{JobEvent, PresetSource};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Settings of a reproduction.
#[derive(Debug, Clone, PartialEq)]
pub struct ReproduceOptions {
    /// The size of every experiment.
    pub budget: Budget,
    /// Training runs (and study evaluations) at once.
    pub workers: usize,
    /// Continue or reuse the runs already in the output directory, and add to its report.
    pub resume: bool,
    /// The first seed; the runs use `first_seed`, `first_seed + 1`, … (`--seed`).
    pub first_seed: u64,
    /// The studies to run (`--only`; all of them by default).
    pub studies: Vec<Study>,
}

impl ReproduceOptions {
    /// Every study at `budget`, seeds from 0.
    pub fn new(budget: Budget, workers: usize) -> Self {
        Self { budget, workers, resume: false, first_seed: 0, studies: Study::ALL.to_vec() }
    }

    /// The seeds every study uses.
    pub fn seeds(&self) -> Vec<u64> {
        self.budget.seed_range(self.first_seed).collect()
    }
}

/// What a reproduction produced.
#[derive(Debug, Clone)]
pub struct Reproduction {
    /// The figures REPORT.md shows, to be drawn into the output directory.
    pub figures: Vec<Figure>,
    /// The findings checked against the thesis.
    pub findings: Vec<Finding>,
    /// The headline numbers (also in `summary.json`).
    pub summary: serde_json::Value,
    /// The studies the report holds (this call's and earlier ones' in the same directory).
    pub studies: Vec<Study>,
    /// How this call's training used the machine.
    pub machine_use: runner::MachineUse,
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

/// What `DIR/reproduce.json` records: a directory holds one scale and one set of seeds, and
/// the studies done in it so far add up to its report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The budget's name (`quick`, `full`).
    pub scale: String,
    /// The first seed.
    pub first_seed: u64,
    /// Seeds per study.
    pub seeds: u64,
    /// The studies done.
    pub studies: Vec<String>,
}

const MANIFEST: &str = "reproduce.json";

/// Records this directory's scale and seeds and the studies its report holds.
fn write_manifest(options: &ReproduceOptions, out: &Path, studies: &[Study]) -> Result<(), StudyError> {
    let manifest = Manifest {
        scale: options.budget.name.clone(),
        first_seed: options.first_seed,
        seeds: options.budget.seeds,
        studies: studies.iter().map(|s| s.name().to_string()).collect(),
    };
    std::fs::create_dir_all(out)
        .map_err(|e| StudyError::Io { context: format!("creating {}", out.display()), source: e })?;
    let json = serde_json::to_string_pretty(&manifest).expect("the manifest serializes");
    Ok(write_file(&out.join(MANIFEST), json.as_bytes())?)
}

fn read_manifest(out: &Path) -> Result<Option<Manifest>, StudyError> {
    let path = out.join(MANIFEST);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(StudyError::Io { context: format!("reading {}", path.display()), source: e }),
    };
    serde_json::from_str(&text).map(Some).map_err(|e| {
        StudyError::Config(format!(
            "{} is not a reproduction manifest ({e}); remove it, or reproduce into a new --out directory",
            path.display()
        ))
    })
}

/// The loop settings of each preset (for the budget's overrides and the plan).
pub fn preset_loops(presets: &PresetSource) -> impl Fn(&str, &str) -> PresetLoop + '_ {
    move |env, agent| {
        let table = presets(env, agent).and_then(|text| text.parse::<toml::Table>().ok());
        let get = |key: &str| {
            table.as_ref().and_then(|t| t.get("loop")?.get(key)?.as_integer()).map_or(0, |n| n.max(0) as u64)
        };
        PresetLoop { total_steps: get("total_steps"), learning_starts: get("learning_starts") }
    }
}

/// The training jobs of a reproduction, longest first.
pub fn jobs(options: &ReproduceOptions, presets: &PresetSource) -> Vec<plan::Job> {
    plan::jobs(&options.budget, &options.studies, options.first_seed, &preset_loops(presets))
}

/// An agent's name as the thesis writes it.
pub fn label(agent: &str) -> String {
    match agent {
        "ddpg-per" => "DDPG-PER".into(),
        a => a.to_uppercase(),
    }
}

/// "1.0, 2.5, 3.1": per-seed values in a table cell.
pub(crate) fn cell_list(values: &[f64], digits: usize) -> String {
    values.iter().map(|v| format!("{v:.digits$}")).collect::<Vec<_>>().join(", ")
}

/// Checks what `out` already holds against this call: a reproduction there is continued only
/// with `resume` and only at the same scale and seeds. Returns the studies done there before.
fn check_directory(options: &ReproduceOptions, out: &Path) -> Result<Vec<Study>, StudyError> {
    let runs = out.join("runs");
    let manifest = read_manifest(out)?;
    let holds_runs = runs.read_dir().is_ok_and(|mut d| d.next().is_some());
    if !options.resume && (manifest.is_some() || holds_runs) {
        return Err(StudyError::Config(format!(
            "{} already holds a reproduction; pass --resume to reuse its runs and add to its report, or choose a new --out directory",
            out.display()
        )));
    }
    let Some(m) = manifest else { return Ok(Vec::new()) };
    let b = &options.budget;
    if m.scale != b.name || m.first_seed != options.first_seed || m.seeds != b.seeds {
        return Err(StudyError::Config(format!(
            "{} holds a reproduction at --{} with {} seeds from --seed {}, not --{} with {} from --seed {}; \
             use those settings to add to it, or choose a new --out directory",
            out.display(),
            m.scale,
            m.seeds,
            m.first_seed,
            b.name,
            b.seeds,
            options.first_seed
        )));
    }
    m.studies.iter().map(|s| s.parse::<Study>().map_err(StudyError::Config)).collect()
}

/// Runs the reproduction's studies into `out`: trains their jobs, then measures every study
/// done in `out` so far (this call's and, with `resume`, earlier ones') and writes the report.
pub fn reproduce(
    options: &ReproduceOptions,
    presets: &PresetSource,
    out: &Path,
    events: &(dyn Fn(&ReproduceEvent) + Sync),
) -> Result<Reproduction, StudyError> {
    if options.studies.is_empty() {
        return Err(StudyError::Config("no study to run".into()));
    }
    if options.budget.seeds == 0 {
        return Err(StudyError::Config("a reproduction needs at least one seed".into()));
    }
    let earlier = check_directory(options, out)?;
    // The scale and seeds are on record before the first run trains, so that a reproduction
    // interrupted before its report can only be resumed as what it is.
    write_manifest(options, out, &earlier)?;
    let jobs = jobs(options, presets);
    events(&ReproduceEvent::Planned { jobs: jobs.len() });
    let (_, machine_use) = runner::train_jobs(&jobs, presets, out, options.workers, options.resume, &|e| {
        events(&ReproduceEvent::Job(e.clone()))
    })?;
    let mut studies = earlier;
    studies.extend(options.studies.iter().copied());
    studies.sort();
    studies.dedup();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(options.workers.max(1)).build().map_err(|e| {
        StudyError::Config(format!("could not start {} worker threads: {e}", options.workers))
    })?;
    let results = pool.install(|| measure(options, &studies, &out.join("runs"), events))?;
    let data = out.join("data");
    std::fs::create_dir_all(&data)
        .map_err(|e| StudyError::Io { context: format!("creating {}", data.display()), source: e })?;
    for (name, text) in results.tables() {
        write_file(&data.join(name), text.as_bytes())?;
    }
    let findings = results.findings();
    let summary = results.summary(&findings);
    write_file(&out.join("REPORT.md"), report::markdown(&results, &findings).as_bytes())?;
    let json = serde_json::to_string_pretty(&summary).expect("the summary serializes");
    write_file(&out.join("summary.json"), json.as_bytes())?;
    // Timings stay out of the report and the summary, which the seeds and budget alone decide.
    let used = serde_json::to_string_pretty(&machine_use).expect("the timings serialize");
    write_file(&out.join("machine_use.json"), used.as_bytes())?;
    write_manifest(options, out, &studies)?;
    Ok(Reproduction { figures: results.figures(), findings, summary, studies, machine_use })
}

fn measure(
    options: &ReproduceOptions,
    studies: &[Study],
    runs: &Path,
    events: &(dyn Fn(&ReproduceEvent) + Sync),
) -> Result<Results, StudyError> {
    let budget = &options.budget;
    let seeds = options.seeds();
    let study = |s: Study| {
        let on = studies.contains(&s);
        if on {
            events(&ReproduceEvent::Study(s.name().to_string()));
        }
        on
    };
    let roa = if study(Study::Roa) { Some(roa::run(runs, budget, &seeds)?) } else { None };
    let stability = if study(Study::Stability) { Some(stability::run(runs, &seeds)?) } else { None };
    let swingup = if study(Study::Swingup) { Some(swingup::run(runs, budget, &seeds)?) } else { None };
    let dp = if study(Study::DpVsDqn) { Some(dp_vs_dqn::run(budget, &seeds)?) } else { None };
    let noise_gamma = if study(Study::NoiseGamma) { Some(noise_gamma::run()?) } else { None };
    let comparison =
        if study(Study::Comparison) { Some(comparison::run(runs, budget, &seeds)?) } else { None };
    let pg =
        if study(Study::PolicyGradients) { Some(policy_gradients::run(runs, budget, &seeds)?) } else { None };
    let sensor =
        if study(Study::SensorNoise) { Some(sensor_noise::run(runs, budget, &seeds)?) } else { None };
    let safety = if study(Study::Safety) { Some(safety::run(runs, budget, &seeds)?) } else { None };
    Ok(Results {
        budget: budget.clone(),
        seeds,
        roa,
        stability,
        swingup,
        dp,
        noise_gamma,
        comparison,
        pg,
        sensor,
        safety,
    })
}
