//! `regulus solve --pomdp tiger|FILE`: a finite POMDP solved by QMDP, exact value iteration,
//! PBVI or Perseus, printed as its value at the initial belief and its α-vectors.
//!
//! With `--json`: `value` (at the initial belief), `alpha_vectors` (one list of values per
//! vector, in the file's state order), `actions` (each vector's action name), `bound` (how far
//! the last iteration may leave the value from the solver's fixed point), `iterations`,
//! `states` and `method`.

use crate::solve::{Method, SolveArgs};
use anyhow::{bail, Context, Result};
use regulus::pomdp::alpha::AlphaVectors;
use regulus::pomdp::exact::{self, ExactConfig};
use regulus::pomdp::point_based::{pbvi, perseus, PointBasedConfig};
use regulus::pomdp::{cassandra, qmdp, Pomdp};
use serde_json::json;

/// Loads `source` (`tiger` or a `.POMDP` file), solves it by `--method` and prints the result.
pub fn run(source: &str, args: &SolveArgs) -> Result<()> {
    let pomdp = load(source)?;
    let method = args.method.unwrap_or(Method::Exact);
    if args.gamma.is_some() || args.noise.is_some() || args.living_reward.is_some() {
        bail!("--gamma, --noise and --living-reward set up the gridworld MDP; a POMDP file gives its own discount");
    }
    let solution = solve(&pomdp, method, args).with_context(|| format!("--pomdp {source}"))?;
    let names: Vec<&str> = solution.actions.iter().map(|&a| pomdp.actions[a].as_str()).collect();
    let method_name =
        clap::ValueEnum::to_possible_value(&method).map(|v| v.get_name().to_string()).unwrap_or_default();
    if args.json {
        let out = json!({
            "method": method_name,
            "value": solution.value,
            "alpha_vectors": solution.vectors,
            "actions": names,
            "bound": solution.bound,
            "iterations": solution.iterations,
            "states": pomdp.states,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!(
        "{method_name}: V(b0) = {:.4} after {} iterations (bound {:.2e}), {} α-vectors; at b0: {}",
        solution.value,
        solution.iterations,
        solution.bound,
        solution.vectors.len(),
        pomdp.actions[solution.action_at(&pomdp.initial_belief)]
    );
    let width = pomdp.states.iter().map(|s| s.len()).max().unwrap_or(0).max(10);
    println!(
        "{:<14} {}",
        "action",
        pomdp.states.iter().map(|s| format!("{s:>width$}")).collect::<Vec<_>>().join(" ")
    );
    for (alpha, name) in solution.vectors.iter().zip(&names) {
        println!(
            "{name:<14} {}",
            alpha.iter().map(|v| format!("{v:>width$.4}")).collect::<Vec<_>>().join(" ")
        );
    }
    Ok(())
}

/// `tiger`, or a `.POMDP` file read and checked.
fn load(source: &str) -> Result<Pomdp> {
    if source == "tiger" {
        return Ok(regulus::pomdp::tiger());
    }
    let text = std::fs::read_to_string(source)
        .with_context(|| format!("--pomdp {source}: could not read it (give `tiger` or a .POMDP file)"))?;
    cassandra::parse(&text).with_context(|| format!("--pomdp {source}"))
}

fn solve(pomdp: &Pomdp, method: Method, args: &SolveArgs) -> Result<AlphaVectors> {
    let point_based = |defaults: PointBasedConfig| PointBasedConfig {
        beliefs: args.beliefs.unwrap_or(defaults.beliefs),
        iterations: args.iterations.unwrap_or(defaults.iterations),
        seed: args.seed,
        ..defaults
    };
    if args.beliefs.is_some() && !matches!(method, Method::Pbvi | Method::Perseus) {
        bail!("--beliefs is for --method pbvi or perseus");
    }
    Ok(match method {
        Method::Qmdp => qmdp::solve(pomdp, args.epsilon, args.iterations.unwrap_or(100_000))?,
        Method::Exact => {
            let defaults = ExactConfig::default();
            let config =
                ExactConfig { iterations: args.iterations.unwrap_or(defaults.iterations), ..defaults };
            exact::solve(pomdp, &config)?
        }
        Method::Pbvi => pbvi(pomdp, &point_based(PointBasedConfig::default()))?,
        Method::Perseus => perseus(pomdp, &point_based(PointBasedConfig::default()))?,
        other => bail!(
            "--method {} solves MDPs: for a POMDP use qmdp, exact, pbvi or perseus",
            clap::ValueEnum::to_possible_value(&other).map(|v| v.get_name().to_string()).unwrap_or_default()
        ),
    })
}
