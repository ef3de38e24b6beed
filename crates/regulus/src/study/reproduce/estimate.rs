//! How long a reproduction will take on this machine (`regulus reproduce --plan`): each kind of
//! job (env, agent, network, batch) trains briefly to measure its steps per second once
//! updates run, and acts for an episode to measure the evaluations' pace; a job's CPU time is
//! its steps over the first rate plus its evaluation steps over the second. The wall clock
//! follows from handing the jobs, longest first, to the next free worker, as the runner does.

use super::plan::{Budget, Job};
use super::runner::{job_config, PresetSource};
use crate::study::StudyError;
use crate::train::run::{self, TrainConfig};
use rayon::prelude::*;
use std::ops::ControlFlow;
use std::path::Path;
use std::time::Instant;

/// Env steps of the brief training after its warm-up.
const MEASURED_STEPS: u64 = 1_500;

/// What one kind of job costs per step here.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pace {
    /// Training env steps per second, updates included.
    pub train_steps_per_s: f64,
    /// Evaluation env steps per second (the deterministic policy acting).
    pub eval_steps_per_s: f64,
}

/// One job with its estimated CPU time.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// The job.
    pub job: Job,
    /// Its kind's measured pace.
    pub pace: Pace,
    /// Estimated CPU seconds.
    pub seconds: f64,
}

/// The key that makes jobs of one kind: everything but the seed.
fn kind(job: &Job) -> (String, String, Vec<String>) {
    let overrides = job.overrides.iter().filter(|o| !o.starts_with("seed=")).cloned().collect();
    (job.env.clone(), job.agent.clone(), overrides)
}

fn measure(config: &TrainConfig, scratch: &Path) -> Result<Pace, StudyError> {
    let mut c = config.clone();
    let lc = &mut c.loop_config;
    let warm = lc.learning_starts.min(1_000);
    lc.learning_starts = warm;
    lc.total_steps = warm + MEASURED_STEPS;
    lc.eval_every = 0;
    lc.checkpoint_every = 0;
    let _ = std::fs::remove_dir_all(scratch);
    // The pace once updates run: from the first episode end after the warm-up to the last.
    let mut marks: Vec<(Instant, u64)> = Vec::new();
    let started = Instant::now();
    let mut progress = |p: &crate::train::Progress| {
        if p.step > warm {
            marks.push((Instant::now(), p.step));
        }
        ControlFlow::Continue(())
    };
    run::start(&c, scratch, &mut progress)?;
    let ended = Instant::now();
    let train_steps_per_s = match (marks.first(), marks.last()) {
        (Some(a), Some(b)) if b.1 > a.1 + 100 => (b.1 - a.1) as f64 / (b.0 - a.0).as_secs_f64().max(1e-9),
        _ => c.loop_config.total_steps as f64 / (ended - started).as_secs_f64().max(1e-9),
    };
    let mut trained = run::load_policy(scratch)?;
    let t = Instant::now();
    let r = crate::policy::run_episodes(trained.env.as_mut(), trained.policy.as_mut(), 1, 0)?;
    let steps: usize = r.lengths.iter().sum();
    let eval_steps_per_s = steps.max(1) as f64 / t.elapsed().as_secs_f64().max(1e-9);
    let _ = std::fs::remove_dir_all(scratch);
    Ok(Pace { train_steps_per_s, eval_steps_per_s })
}

fn horizon(config: &TrainConfig) -> Result<f64, StudyError> {
    let env = config.make_env()?;
    Ok(env.task().map_or(500, |t| t.horizon) as f64)
}

/// Measures every kind of job in `jobs` on `workers` threads (as many at once as training
/// would run) and estimates each job's CPU time at `budget`, longest first.
pub fn estimate(
    jobs: &[Job],
    presets: &PresetSource,
    budget: &Budget,
    workers: usize,
) -> Result<Vec<Estimate>, StudyError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(workers.max(1))
        .build()
        .map_err(|e| StudyError::Config(format!("could not start {workers} worker threads: {e}")))?;
    pool.install(|| estimate_here(jobs, presets, budget))
}

fn estimate_here(jobs: &[Job], presets: &PresetSource, budget: &Budget) -> Result<Vec<Estimate>, StudyError> {
    let mut kinds: Vec<(String, String, Vec<String>)> = Vec::new();
    let mut first_of_kind = Vec::new();
    for job in jobs {
        let k = kind(job);
        if !kinds.contains(&k) {
            kinds.push(k);
            first_of_kind.push(job.clone());
        }
    }
    let scratch_root = std::env::temp_dir().join(format!("regulus-plan-{}", std::process::id()));
    let paces = first_of_kind
        .par_iter()
        .enumerate()
        .map(|(i, job)| {
            let config = job_config(job, presets)?;
            let pace = measure(&config, &scratch_root.join(i.to_string()))?;
            Ok((pace, horizon(&config)?))
        })
        .collect::<Result<Vec<_>, StudyError>>();
    let _ = std::fs::remove_dir_all(&scratch_root);
    let paces = paces?;
    let mut out: Vec<Estimate> = jobs
        .iter()
        .map(|job| {
            let k = kinds.iter().position(|x| *x == kind(job)).expect("every job's kind was measured");
            let (pace, horizon) = paces[k];
            let eval_episodes = (budget.evaluations_on(&job.env) * budget.eval_episodes as u64) as f64;
            let seconds =
                job.steps as f64 / pace.train_steps_per_s + eval_episodes * horizon / pace.eval_steps_per_s;
            Estimate { job: job.clone(), pace, seconds }
        })
        .collect();
    out.sort_by(|a, b| b.seconds.total_cmp(&a.seconds));
    Ok(out)
}

/// The wall clock of `seconds` (longest first) handed to `workers` in order, each job to the
/// worker that frees first.
pub fn wall_clock(seconds: &[f64], workers: usize) -> f64 {
    let mut free = vec![0.0f64; workers.max(1)];
    for s in seconds {
        let (i, _) = free.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)).expect("at least one worker");
        free[i] += s;
    }
    free.into_iter().fold(0.0, f64::max)
}
