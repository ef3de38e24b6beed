//! `regulus reproduce`: every experiment of the thesis and the survey's comparison, trained in
//! parallel, with `REPORT.md`, the data and the figures in one directory.

use crate::{plot, train::preset_path};
use anyhow::{bail, Context, Result};
use regulus::study::reproduce::plan::Budget;
use regulus::study::reproduce::runner::JobEvent;
use regulus::study::reproduce::{reproduce, ReproduceEvent, ReproduceOptions};
use std::path::PathBuf;
use std::time::Instant;

/// Flags of `regulus reproduce`.
#[derive(clap::Args)]
pub struct ReproduceArgs {
    /// Small networks and budgets: about ten minutes on two cores (the default).
    #[arg(long, conflicts_with = "full")]
    quick: bool,
    /// The thesis's scale: the presets' 2×128 networks and budgets, five seeds (hours).
    #[arg(long)]
    full: bool,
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
    let budget = if args.full { Budget::full() } else { Budget::quick() };
    let workers = match args.jobs {
        Some(0) => bail!("--jobs must be at least 1"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let options = ReproduceOptions { budget, workers, resume: args.resume };
    let presets =
        |env: &str, agent: &str| preset_path(env, agent).and_then(|p| std::fs::read_to_string(p).ok());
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
    let agree = result.findings.iter().filter(|f| f.agrees == Some(true)).count();
    for f in &result.findings {
        let mark = match f.agrees {
            Some(true) => "agrees    ",
            Some(false) => "DISAGREES ",
            None => "?         ",
        };
        println!("{mark} {}: {}", f.id, f.ours);
    }
    println!(
        "{agree} of {} findings agree with the thesis; report {} ({:.0} s)",
        result.findings.len(),
        args.out.join("REPORT.md").display(),
        elapsed()
    );
    Ok(())
}
