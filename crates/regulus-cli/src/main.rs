//! The `regulus` command: parses flags and config files, calls the library, prints results.

mod env_file;
mod envs;
mod lqr;
mod plot;
mod plot_robot;
mod reproduce;
mod simulate;
mod solve;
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
    /// Solve a finite MDP (the slides' gridworld or a graph MDP) exactly or by learning.
    Solve(solve::SolveArgs),
    /// Reproduce every experiment of the thesis and the survey's comparison, with REPORT.md.
    Reproduce(reproduce::ReproduceArgs),
    /// Run one of the seed documents' studies (dp-vs-dqn) and write its data and plots.
    Study(study::StudyArgs),
    /// Train an agent (a new run, or --resume one) and write its run directory.
    Train(train::TrainArgs),
    /// Evaluate a trained run's deterministic policy.
    Eval(train::EvalArgs),
    /// Run a policy in an env and write the trajectory as CSV and/or a plot.
    Simulate(simulate::SimulateArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Envs(args) => envs::run(args),
        Command::Lqr(args) => lqr::run(args),
        Command::Simulate(args) => simulate::run(args),
        Command::Solve(args) => solve::run(args),
        Command::Reproduce(args) => reproduce::run(args),
        Command::Study(args) => study::run_study(args),
        Command::Train(args) => train::run(args),
        Command::Eval(args) => train::eval(args),
    };
    if let Err(err) = result {
        eprintln!("error: {err:#}");
        std::process::exit(2);
    }
}
