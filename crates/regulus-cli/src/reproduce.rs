//! `regulus reproduce`: every experiment of the thesis and the survey's comparison, trained in
//! parallel, with `REPORT.md`, the data and the figures in one directory.

use crate::plot;
use anyhow::{bail, Context, Result};
use regulus::study::reproduce::estimate::{self, Estimate};
use regulus::study::reproduce::plan::{Budget, Study};
use regulus::study::reproduce::runner::{JobEvent, PresetSource};
use regulus::study::reproduce::{jobs, reproduce, ReproduceEvent, ReproduceOptions};
use regulus::study::verdict::Verdict;
use regulus::train::presets;
use std::path::PathBuf;
use std::time::Instant;

/// Flags of `regulus reproduce`.
#[derive(clap::Args)]
#[command(after_help = "Example: regulus reproduce --only roa,stability --out out/reproduce")]
pub struct ReproduceArgs {
    /// Three seeds per study on budgets that fit about fifteen minutes of two cores (the default).
    #[arg(long, conflicts_with = "full")]
    quick: bool,
    /// The thesis's scale: the presets' 2×128 networks and budgets, five seeds (hours; see
    /// --plan, and --only to run it a study at a time).
    #[arg(long)]
    full: bool,
    /// A few hundred steps per run, two seeds: every study, the report and the figures in
    /// about a minute, to check a setup end to end (a cluster, your own scheduler); its
    /// findings mean nothing.
    #[arg(long, conflicts_with_all = ["quick", "full"])]
    smoke: bool,
    /// The first seed: the runs of every study use SEED, SEED+1, … [default: 0].
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Run only these studies (comma-separated: roa, stability, swingup, dp-vs-dqn, noise-gamma,
    /// comparison, pg, sensor-noise, safety); with --resume into one directory, the studies add up to the whole report
    /// [default: all].
    #[arg(long, value_name = "STUDY[,STUDY]")]
    only: Option<String>,
    /// Print the jobs and their estimated CPU time here (measured by a brief training of each
    /// kind of job), then stop without training.
    #[arg(long)]
    plan: bool,
    /// With --plan: print the job list as JSON instead (each job's name, env, agent, seed,
    /// studies, steps, overrides, the resolved config as TOML and its run directory), without
    /// measuring anything: what a scheduler of your own (Ray, a batch system) would submit.
    #[arg(long, requires = "plan")]
    json: bool,
    /// Training runs at once [default: the number of cores].
    #[arg(long)]
    jobs: Option<usize>,
    /// Reuse (or continue) the trained runs already in --out.
    #[arg(long)]
    resume: bool,
    /// Output directory.
    #[arg(long, default_value = "out/reproduce")]
    out: PathBuf,
}

/// Runs `regulus reproduce`.
pub fn run(args: &ReproduceArgs) -> Result<()> {
    let budget = match (args.full, args.smoke) {
        (true, _) => Budget::full(),
        (_, true) => Budget::smoke(),
        _ => Budget::quick(),
    };
    let workers = match args.jobs {
        Some(0) => bail!("--jobs must be at least 1"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let studies = match &args.only {
        Some(list) => Study::parse_list(list).map_err(|e| anyhow::anyhow!("--only {list}: {e}"))?,
        None => Study::ALL.to_vec(),
    };
    let options = ReproduceOptions { budget, workers, resume: args.resume, first_seed: args.seed, studies };
    let presets = |env: &str, agent: &str| presets::find(env, agent).map(|p| p.text);
    if args.plan && args.json {
        return print_plan_json(&options, &presets, &args.out);
    }
    if args.plan {
        return print_plan(&options, &presets);
    }
    let started = Instant::now();
    let elapsed = move || started.elapsed().as_secs_f64();
    let events = |e: &ReproduceEvent| match e {
        ReproduceEvent::Planned { jobs } => {
            eprintln!("{jobs} training runs on {workers} worker(s) into {}", args.out.join("runs").display())
        }
        ReproduceEvent::Job(JobEvent::Started { name, resumed: true }) => {
            eprintln!("[{:>6.0} s] continuing {name}", elapsed())
        }
        ReproduceEvent::Job(JobEvent::Started { .. }) => {}
        ReproduceEvent::Job(JobEvent::Finished { name, seconds, last_eval, done, total }) => eprintln!(
            "[{:>6.0} s] {done:>2}/{total} {name} in {seconds:.0} s{}",
            elapsed(),
            last_eval.map(|e| format!(", last evaluation {e:.1}")).unwrap_or_default()
        ),
        ReproduceEvent::Study(name) => eprintln!("[{:>6.0} s] study: {name}", elapsed()),
    };
    let result = reproduce(&options, &presets, &args.out, &events)
        .with_context(|| format!("reproducing into {}", args.out.display()))?;
    std::fs::create_dir_all(args.out.join("figures"))
        .with_context(|| format!("could not create {}", args.out.join("figures").display()))?;
    for fig in &result.figures {
        plot::draw_figure(&args.out.join(&fig.file), fig)?;
    }
    let count = |v: Verdict| result.findings.iter().filter(|f| f.verdict == v).count();
    let scale = &options.budget.name;
    for f in &result.findings {
        println!("{:<32} {}: {}", f.verdict_text(scale), f.id, f.ours(2));
    }
    println!(
        "{} of {} findings agree with the thesis, {} disagree, {} inconclusive; report {} ({:.0} s)",
        count(Verdict::Agrees),
        result.findings.len(),
        count(Verdict::Disagrees),
        count(Verdict::Inconclusive),
        args.out.join("REPORT.md").display(),
        elapsed()
    );
    let used = &result.machine_use;
    let cpu = used.busy_cores().map(|c| format!(", {c:.2} cores by CPU time")).unwrap_or_default();
    eprintln!(
        "training: {:.0} s of wall clock, the runs' seconds summed {:.0} s: {:.2} of {} workers busy{cpu}",
        used.wall_seconds,
        used.job_seconds,
        used.busy_workers(),
        used.workers
    );
    Ok(())
}

fn print_plan_json(options: &ReproduceOptions, presets: &PresetSource, out: &std::path::Path) -> Result<()> {
    let mut list = Vec::new();
    // The runner's order (longest budget first).
    for job in jobs(options, presets) {
        let config = regulus::study::reproduce::runner::job_config(&job, presets)
            .with_context(|| format!("resolving the config of {}", job.name))?;
        list.push(serde_json::json!({
            "name": job.name,
            "env": job.env,
            "agent": job.agent,
            "variant": job.variant,
            "seed": job.seed,
            "studies": job.studies.iter().map(|s| s.name()).collect::<Vec<_>>(),
            "steps": job.steps,
            "overrides": job.overrides,
            "config": config.to_toml(),
            "run_dir": out.join("runs").join(&job.name),
        }));
    }
    let plan = serde_json::json!({
        "budget": options.budget.name,
        "first_seed": options.first_seed,
        "studies": options.studies.iter().map(|s| s.name()).collect::<Vec<_>>(),
        "out": out,
        "jobs": list,
    });
    println!("{}", serde_json::to_string_pretty(&plan)?);
    Ok(())
}

fn print_plan(options: &ReproduceOptions, presets: &PresetSource) -> Result<()> {
    let jobs = jobs(options, presets);
    let studies = options.studies.iter().map(|s| s.name()).collect::<Vec<_>>().join(", ");
    eprintln!(
        "measuring the pace of each kind of job ({} jobs, studies {studies}) on {} worker(s) ...",
        jobs.len(),
        options.workers
    );
    let estimates: Vec<Estimate> = estimate::estimate(&jobs, presets, &options.budget, options.workers)
        .context("measuring the jobs' pace")?;
    println!("{:<38} {:>9} {:>12} {:>11}", "job", "steps", "steps/s", "est. CPU s");
    // The runner's order (longest budget first) decides the wall clock.
    for job in &jobs {
        let e = estimates.iter().find(|e| e.job.name == job.name).expect("every job was estimated");
        println!("{:<38} {:>9} {:>12.0} {:>11.0}", job.name, job.steps, e.pace.train_steps_per_s, e.seconds);
    }
    let in_order: Vec<f64> = jobs
        .iter()
        .filter_map(|j| estimates.iter().find(|e| e.job.name == j.name).map(|e| e.seconds))
        .collect();
    let total: f64 = in_order.iter().sum();
    let wall = estimate::wall_clock(&in_order, options.workers);
    println!(
        "{} jobs at --{} from --seed {}: {:.0} CPU s ({:.1} min) in all, about {:.0} s ({:.1} min) of wall clock on {} worker(s), \
         training only (the studies after it add a little)",
        jobs.len(),
        options.budget.name,
        options.first_seed,
        total,
        total / 60.0,
        wall,
        wall / 60.0,
        options.workers
    );
    Ok(())
}
