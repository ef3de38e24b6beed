//! Training the jobs of a reproduction on a pool of worker threads (rayon), each job in its
//! own run directory, reusing runs that are already there when asked to.
//!
//! Every run is seeded on its own, so the results do not depend on the number of workers or
//! on the order in which they finish.

use super::plan::Job;
use crate::study::StudyError;
use crate::train::overrides::resolve_config;
use crate::train::run::{self, TrainConfig};
use serde::Serialize;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// A preset's TOML text for (env, agent), if there is one.
pub type PresetSource = dyn Fn(&str, &str) -> Option<String> + Sync;

/// What happened to one job.
#[derive(Debug, Clone, PartialEq)]
pub enum JobEvent {
    /// Training started (or resumed from a checkpoint).
    Started {
        /// The job's name.
        name: String,
        /// It continues an earlier run.
        resumed: bool,
    },
    /// The job is done.
    Finished {
        /// The job's name.
        name: String,
        /// Seconds spent training in this call (0 when the run was complete already).
        seconds: f64,
        /// The last evaluation's mean return.
        last_eval: Option<f64>,
        /// Jobs finished so far, and in all.
        done: usize,
        /// Jobs in all.
        total: usize,
    },
}

/// How the training of a reproduction used the machine: its wall clock next to the runs'
/// own seconds and the workers' CPU seconds, whose ratios to it are the cores kept busy.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MachineUse {
    /// Training runs, and worker threads.
    pub jobs: usize,
    /// Worker threads.
    pub workers: usize,
    /// Wall-clock seconds from the first run's start to the last one's end.
    pub wall_seconds: f64,
    /// The runs' own seconds, summed.
    pub job_seconds: f64,
    /// The CPU seconds the workers ran (Linux's per-thread `schedstat`; `None` elsewhere).
    pub cpu_seconds: Option<f64>,
}

impl MachineUse {
    /// The runs' seconds per wall-clock second: the workers kept busy, on average.
    pub fn busy_workers(&self) -> f64 {
        self.job_seconds / self.wall_seconds.max(1e-9)
    }

    /// CPU seconds per wall-clock second: the cores kept busy, on average.
    pub fn busy_cores(&self) -> Option<f64> {
        self.cpu_seconds.map(|c| c / self.wall_seconds.max(1e-9))
    }
}

/// The CPU nanoseconds the calling thread has run (Linux), from `/proc/thread-self/schedstat`.
fn thread_cpu_ns() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    text.split_whitespace().next()?.parse().ok()
}

/// The resolved config of a job: its preset with the job's overrides.
pub fn job_config(job: &Job, presets: &PresetSource) -> Result<TrainConfig, StudyError> {
    let preset = presets(&job.env, &job.agent);
    resolve_config(preset.as_deref(), &job.env, &job.agent, &job.overrides).map_err(|e| {
        StudyError::Config(format!("job {} (preset for {} with {}): {e}", job.name, job.env, job.agent))
    })
}

fn train_one(config: &TrainConfig, dir: &Path, resume: bool) -> Result<(bool, Option<f64>), StudyError> {
    let mut quiet = |_: &crate::train::Progress| ControlFlow::Continue(());
    if dir.join("checkpoint.bin").exists() {
        let existing = run::read_config(dir)?;
        if &existing != config {
            return Err(StudyError::Config(format!(
                "{} holds a run with another config (another scale or preset); reproduce into a new --out directory",
                dir.display()
            )));
        }
        if !resume {
            return Err(StudyError::Config(format!(
                "{} already holds a trained run; pass --resume to reuse it or choose a new --out directory",
                dir.display()
            )));
        }
        let summary = run::resume(dir, None, &mut quiet)?;
        if summary.interrupted {
            return Err(StudyError::Interrupted);
        }
        return Ok((true, summary.last_eval));
    }
    if dir.exists() {
        // A run stopped before its first checkpoint holds nothing worth keeping.
        std::fs::remove_dir_all(dir).map_err(|e| StudyError::Io {
            context: format!("removing the unfinished {}", dir.display()),
            source: e,
        })?;
    }
    let summary = run::start(config, dir, &mut quiet)?;
    if summary.interrupted {
        return Err(StudyError::Interrupted);
    }
    Ok((false, summary.last_eval))
}

/// Trains every job into `runs/<name>` under `out` with `workers` threads and returns the
/// run directories in the jobs' order (the first error, in that order, if any failed), and
/// how the training used the machine. With `resume`, runs already in `out` are continued
/// or reused; without it, they are an error.
pub fn train_jobs(
    jobs: &[Job],
    presets: &PresetSource,
    out: &Path,
    workers: usize,
    resume: bool,
    events: &(dyn Fn(&JobEvent) + Sync),
) -> Result<(Vec<PathBuf>, MachineUse), StudyError> {
    let configs = jobs.iter().map(|j| job_config(j, presets)).collect::<Result<Vec<_>, _>>()?;
    let runs = out.join("runs");
    std::fs::create_dir_all(&runs)
        .map_err(|e| StudyError::Io { context: format!("creating {}", runs.display()), source: e })?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(workers.max(1))
        .build()
        .map_err(|e| StudyError::Config(format!("could not start {workers} worker threads: {e}")))?;
    // Workers take the jobs in the plan's order (longest first) from a shared counter, so
    // the long runs start at once and the short ones fill in at the end.
    let queue = Queue {
        jobs,
        configs: &configs,
        runs: &runs,
        resume,
        events,
        next: AtomicUsize::new(0),
        failed: AtomicBool::new(false),
        done: AtomicUsize::new(0),
        job_ns: AtomicU64::new(0),
        results: jobs.iter().map(|_| Mutex::new(None)).collect(),
    };
    let (cpu_ns, cpu_known) = (AtomicU64::new(0), AtomicBool::new(true));
    let wall = Instant::now();
    pool.scope(|scope| {
        for _ in 0..workers.max(1) {
            scope.spawn(|_| {
                let cpu_start = thread_cpu_ns();
                queue.work();
                match (cpu_start, thread_cpu_ns()) {
                    (Some(a), Some(b)) => _ = cpu_ns.fetch_add(b.saturating_sub(a), Ordering::SeqCst),
                    _ => cpu_known.store(false, Ordering::SeqCst),
                }
            });
        }
    });
    let total = jobs.len();
    let machine = MachineUse {
        jobs: total,
        workers: workers.max(1),
        wall_seconds: wall.elapsed().as_secs_f64(),
        job_seconds: queue.job_ns.into_inner() as f64 * 1e-9,
        cpu_seconds: cpu_known.into_inner().then(|| cpu_ns.into_inner() as f64 * 1e-9),
    };
    let results: Vec<Option<Result<PathBuf, StudyError>>> =
        queue.results.into_iter().map(|m| m.into_inner().expect("no worker panicked")).collect();
    if crate::train::interrupt::stop_requested() {
        return Err(StudyError::Interrupted);
    }
    let mut dirs = Vec::with_capacity(total);
    for r in results {
        match r {
            Some(Ok(dir)) => dirs.push(dir),
            Some(Err(e)) => return Err(e),
            None => {}
        }
    }
    if dirs.len() < total {
        return Err(StudyError::Config("a training run failed; see above".into()));
    }
    Ok((dirs, machine))
}

/// What the workers share: the jobs, their configs, the next one to take, and the outcomes.
struct Queue<'a> {
    jobs: &'a [Job],
    configs: &'a [TrainConfig],
    runs: &'a Path,
    resume: bool,
    events: &'a (dyn Fn(&JobEvent) + Sync),
    next: AtomicUsize,
    failed: AtomicBool,
    done: AtomicUsize,
    job_ns: AtomicU64,
    results: Vec<Mutex<Option<Result<PathBuf, StudyError>>>>,
}

impl Queue<'_> {
    /// One worker: takes the next job until none is left (or one failed, or a stop was asked
    /// for), trains it, and records its outcome and seconds.
    fn work(&self) {
        let total = self.jobs.len();
        loop {
            if self.failed.load(Ordering::SeqCst) || crate::train::interrupt::stop_requested() {
                break;
            }
            let k = self.next.fetch_add(1, Ordering::SeqCst);
            let (Some(job), Some(config)) = (self.jobs.get(k), self.configs.get(k)) else { break };
            let dir = self.runs.join(&job.name);
            let resumed = dir.join("checkpoint.bin").exists();
            (self.events)(&JobEvent::Started { name: job.name.clone(), resumed });
            let started = Instant::now();
            let outcome = train_one(config, &dir, self.resume);
            let seconds = started.elapsed().as_secs_f64();
            self.job_ns.fetch_add((seconds * 1e9) as u64, Ordering::SeqCst);
            let finished = self.done.fetch_add(1, Ordering::SeqCst) + 1;
            // After a failure the others finish their runs but start no new ones.
            self.failed.fetch_or(outcome.is_err(), Ordering::SeqCst);
            if let Ok((_, last_eval)) = &outcome {
                (self.events)(&JobEvent::Finished {
                    name: job.name.clone(),
                    seconds,
                    last_eval: *last_eval,
                    done: finished,
                    total,
                });
            }
            *self.results[k].lock().expect("no worker panics while holding it") = Some(outcome.map(|_| dir));
        }
    }
}
