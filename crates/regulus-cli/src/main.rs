//! The `regulus` command: parses flags and config files, calls the library, prints results.

mod bench;
mod compare;
mod env_file;
mod envs;
mod export;
mod lqe;
mod lqr;
mod plot;
mod plot_phase;
mod plot_robot;
mod reproduce;
mod runs;
mod simulate;
mod solve;
mod solve_pomdp;
mod study;
mod train;

use clap::{Parser, Subcommand};

/// regulus — controllers for physical plants: reinforcement learning side by side with
/// optimal control.
#[derive(Parser)]
#[command(name = "regulus", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List every registered env with its spaces, horizon and description.
    Envs(envs::EnvsArgs),
    /// Design an LQR for an env's plant: K, P, closed-loop eigenvalues, residual.
    Lqr(lqr::LqrArgs),
    /// Design a Kalman estimator for an env's plant: L, M, P, Z and the estimator poles.
    Lqe(lqe::LqeArgs),
    /// Solve a finite MDP (the slides' gridworld or a graph MDP) exactly or by learning.
    Solve(solve::SolveArgs),
    /// Reproduce every experiment of the thesis and the survey's comparison, with REPORT.md.
    Reproduce(reproduce::ReproduceArgs),
    /// Run one of the seed documents' studies (dp-vs-dqn, gridworld-noise-gamma) and write its
    /// data and plots.
    Study(study::StudyArgs),
    /// Train an agent (a new run, or --resume one) and write its run directory.
    Train(train::TrainArgs),
    /// Evaluate a trained run's deterministic policy.
    Eval(train::EvalArgs),
    /// List the run directories under a directory: env, agent, steps, last evaluation, status.
    Runs(runs::RunsArgs),
    /// Compare runs: learning curves grouped over seeds with 95 % bands, and a final table.
    Compare(compare::CompareArgs),
    /// Run a policy in an env and write the trajectory as CSV and/or a plot.
    Simulate(simulate::SimulateArgs),
    /// Export a trained policy, the hybrid LQR + RL controller or the LQR as ONNX or as C.
    Export(export::ExportArgs),
    /// Measure this core's FP32 FMA peak and each workload's speed as a share of it.
    Bench(bench::BenchArgs),
}

/// Ctrl-C and SIGTERM ask the training loops to stop after their current step and write
/// their checkpoints (the command then exits with 130); a second one aborts at once.
fn stop_training_on_signals() {
    let result = ctrlc::set_handler(|| {
        if regulus::train::interrupt::stop_requested() {
            eprintln!("\naborted");
            std::process::exit(130);
        }
        regulus::train::interrupt::request_stop();
        eprintln!("\nstopping: finishing this step and writing the checkpoint (Ctrl-C again aborts)");
    });
    if let Err(e) = result {
        eprintln!("warning: Ctrl-C will kill training without a checkpoint ({e})");
    }
}

/// Rust ignores SIGPIPE, so a closed pipe (`regulus solve … | head`) would make every later
/// print panic; the default action ends the process quietly instead, as with other tools.
fn die_quietly_on_closed_pipes() {
    #[cfg(unix)]
    // SAFETY: restoring a signal's default disposition, before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() {
    die_quietly_on_closed_pipes();
    let cli = Cli::parse();
    if matches!(cli.command, Command::Train(_) | Command::Reproduce(_)) {
        stop_training_on_signals();
    }
    // A bad REGULUS_ISA is named before any work, not silently replaced by the widest.
    let result = regulus::nn::isa_from_env().map_err(anyhow::Error::msg).and_then(|_| match &cli.command {
        Command::Envs(args) => envs::run(args),
        Command::Lqr(args) => lqr::run(args),
        Command::Lqe(args) => lqe::run(args),
        Command::Simulate(args) => simulate::run(args),
        Command::Solve(args) => solve::run(args),
        Command::Reproduce(args) => reproduce::run(args),
        Command::Study(args) => study::run_study(args),
        Command::Train(args) => train::run(args),
        Command::Eval(args) => train::eval(args),
        Command::Runs(args) => runs::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Export(args) => export::run(args),
        Command::Bench(args) => bench::run(args),
    });
    if regulus::train::interrupt::stop_requested() {
        // The command has said where it stopped and how to continue.
        if let Err(err) = result {
            eprintln!("{err:#}");
        }
        std::process::exit(130);
    }
    if let Err(err) = result {
        eprintln!("error: {err:#}");
        std::process::exit(2);
    }
}
