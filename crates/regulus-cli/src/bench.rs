//! `regulus bench [WORKLOAD...]`: this core's FP32 FMA peak, then each workload's training run
//! and updates alone as time, GFLOP/s of its matrix products and share of the peak (the
//! higher of those measured just before and just after the run).

use anyhow::{bail, Result};
use regulus::bench::{self, Machine, Measurement};
use serde_json::json;

/// Flags of `regulus bench`.
#[derive(clap::Args)]
#[command(after_help = "Example: regulus bench td3-rltools dqn-zoo --json > bench.json")]
pub struct BenchArgs {
    /// Workloads to run [default: all]: dqn-zoo, td3-rltools, td3-64, td3-400-300, sac-256, ppo.
    workloads: Vec<String>,
    /// A tenth of each workload's steps (and warm-up): a check that it runs, not a figure.
    #[arg(long)]
    quick: bool,
    /// Skip the workloads (the peak, and the products with --kernels).
    #[arg(long)]
    peak_only: bool,
    /// Also time the engine's matrix products alone at the workloads' layer shapes.
    #[arg(long)]
    kernels: bool,
    /// Split each large product over this many threads (`loop.threads`; the results are the
    /// same bits).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// With --threads N above 1: train each workload at one thread and at N side by side in
    /// one process, taking turns episode by episode, and report the speed-up (the host's
    /// changes of pace then fall on both alike), against the ceiling of N one-thread copies
    /// computing at the same time in a third turn.
    #[arg(long)]
    speedup: bool,
    /// Print JSON alone on stdout (progress on stderr).
    #[arg(long)]
    json: bool,
}

/// Runs `regulus bench`.
pub fn run(args: &BenchArgs) -> Result<()> {
    let all = bench::workloads();
    let chosen: Vec<_> = if args.workloads.is_empty() {
        all
    } else {
        let mut chosen = Vec::new();
        for name in &args.workloads {
            match all.iter().find(|w| w.name == name) {
                Some(w) => chosen.push(w.clone()),
                None => {
                    bail!("unknown workload `{name}`; choose from {}", bench::workload_names().join(", "))
                }
            }
        }
        chosen
    };
    if args.speedup && args.threads < 2 {
        bail!("--speedup compares one thread with --threads N: give N of 2 or more (--threads 2)");
    }
    if args.speedup && args.peak_only {
        bail!("--speedup times the workloads, which --peak-only skips: drop one of the two");
    }
    let machine = Machine::detect();
    eprintln!("machine: {}", machine.describe());
    eprintln!("measuring the FP32 FMA peak (about a second) ...");
    let peak = bench::peak::measure();
    let mut latest = peak.clone();
    let clock = match (peak.clock_ghz, peak.fma_per_cycle) {
        (Some(ghz), Some(per)) => format!(", clock {ghz:.2} GHz, {per:.2} vector FMAs per cycle"),
        _ => String::new(),
    };
    let isa = regulus::nn::isa();
    let peak_line = format!(
        "FP32 peak {:.1} GFLOP/s ({}, {} lanes, {} independent chains{clock}); products on {isa}{}",
        peak.gflops,
        peak.isa,
        peak.lanes,
        peak.chains,
        if isa == regulus::nn::Isa::widest() { "" } else { " (narrowed by REGULUS_ISA)" }
    );
    if !args.json {
        println!("machine: {}\n{peak_line}\n", machine.describe());
    } else {
        eprintln!("{peak_line}");
    }
    let mut kernels = Vec::new();
    if args.kernels {
        eprintln!("timing the matrix products alone ...");
        kernels = bench::kernels::run(&peak, args.threads);
        latest = bench::peak::measure();
        if !args.json {
            println!("| layer | batch | product | m × n × k | GFLOP/s | share of peak |\n|---|---|---|---|---|---|");
            for k in &kernels {
                println!(
                    "| {} | {} | {:?} | {} × {} × {} | {:.1} | {:.0} % |",
                    k.layer,
                    k.batch,
                    k.product,
                    k.shape.0,
                    k.shape.1,
                    k.shape.2,
                    k.gflops,
                    100.0 * k.share_of_peak
                );
            }
            println!();
        }
    }
    let mut results: Vec<Measurement> = Vec::new();
    let mut speedups = Vec::new();
    if args.speedup {
        if !args.json {
            println!(
                "| workload | steps | 1 thread s | {n} threads s | speed-up | by fifth of the run | {n} copies: ceiling | balanced | share of it | turns | same results |",
                n = args.threads
            );
            println!("|---|---|---|---|---|---|---|---|---|---|---|");
        }
        for w in &chosen {
            eprintln!("running {} ({}) at 1 and {} threads, taking turns ...", w.name, w.what, args.threads);
            let (pair, after) = bench::side_by_side::run(w, args.quick, args.threads, &latest)?;
            latest = after;
            if pair.threads.unsteady() {
                eprintln!(
                    "note: the peak moved from {:.1} to {:.1} GFLOP/s during {}; the runs took turns, so the \
                     speed-up holds, but the shares of the peak are less certain",
                    pair.threads.peak_before_gflops, pair.threads.peak_after_gflops, w.name
                );
            }
            if !pair.same_results || !pair.ceiling.same_results {
                bail!(
                    "{}: the runs at 1 and {} threads (and the one-thread copies) did not end alike (turns, \
                     work or last return); a run's results must not depend on its thread count",
                    w.name,
                    args.threads
                );
            }
            if !args.json {
                let fifths: Vec<String> = pair.speedup_by_fifth.iter().map(|r| format!("{r:.2}")).collect();
                println!(
                    "| {} | {} | {:.2} | {:.2} | {:.2}× | {} | {:.2}× | {:.2}× | {:.0} % | {} | {} |",
                    w.name,
                    pair.threads.steps,
                    pair.one_thread.training.seconds,
                    pair.threads.training.seconds,
                    pair.speedup,
                    fifths.join(", "),
                    pair.ceiling.speedup,
                    pair.ceiling.balanced,
                    100.0 * pair.ceiling.share,
                    pair.turns,
                    if pair.same_results { "yes" } else { "no" }
                );
            }
            speedups.push(pair);
        }
    } else if !args.peak_only {
        if !args.json {
            println!(
                "| workload | steps | run s | GFLOP | GFLOP/s | peak GFLOP/s | share of peak | update calls | their s | GFLOP/s | share |"
            );
            println!("|---|---|---|---|---|---|---|---|---|---|---|");
        }
        for w in &chosen {
            eprintln!("running {} ({}) ...", w.name, w.what);
            let (m, after) = bench::run(w, args.quick, args.threads, &latest)?;
            latest = after;
            if m.unsteady() {
                eprintln!(
                    "note: the peak moved from {:.1} to {:.1} GFLOP/s during {}: the host changed pace, so its \
                     shares (of the higher) are less certain; run it again on a quieter machine",
                    m.peak_before_gflops, m.peak_after_gflops, m.name
                );
            }
            if !args.json {
                println!(
                    "| {} | {} | {:.2} | {:.1} | {:.1} | {:.1} | {:.0} % | {} | {:.2} | {:.1} | {:.0} % |",
                    m.name,
                    m.steps,
                    m.training.seconds,
                    m.training.flops as f64 * 1e-9,
                    m.training.gflops,
                    m.peak_gflops,
                    100.0 * m.training.share_of_peak,
                    m.update_calls,
                    m.updates.seconds,
                    m.updates.gflops,
                    100.0 * m.updates.share_of_peak
                );
            }
            results.push(m);
        }
    }
    if args.json {
        let out = json!({ "machine": machine, "peak": peak, "products_isa": isa.name(), "quick": args.quick, "kernels": kernels, "workloads": results, "speedups": speedups });
        println!("{}", serde_json::to_string_pretty(&out)?);
    }
    Ok(())
}
