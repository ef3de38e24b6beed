//! `regulus envs`: the registry as a table or JSON.

use anyhow::Result;
use regulus::env::{make, registered, Space};
use serde_json::{json, Value};

/// Flags of `regulus envs`.
#[derive(clap::Args)]
pub struct EnvsArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

fn space_json(space: &Space) -> Value {
    // JSON has no infinity: unbounded coordinates are written as null.
    let bound = |v: &f64| if v.is_finite() { json!(v) } else { Value::Null };
    match space {
        Space::Box { low, high } => json!({
            "type": "Box",
            "shape": [low.len()],
            "low": low.iter().map(bound).collect::<Vec<_>>(),
            "high": high.iter().map(bound).collect::<Vec<_>>(),
        }),
        Space::Discrete { n } => json!({ "type": "Discrete", "n": n }),
    }
}

/// Runs `regulus envs`.
pub fn run(args: &EnvsArgs) -> Result<()> {
    let mut rows = Vec::new();
    for spec in registered() {
        let env = make(spec.id)?;
        rows.push((spec, env));
    }
    if args.json {
        let list: Vec<Value> = rows
            .iter()
            .map(|(spec, env)| {
                json!({
                    "id": spec.id,
                    "description": spec.description,
                    "horizon": env.max_episode_steps(),
                    "dt": env.dt(),
                    "observation_space": space_json(env.observation_space()),
                    "action_space": space_json(env.action_space()),
                    "state": env.state_names(),
                    "action": env.action_names(),
                })
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&list)?);
    } else {
        println!(
            "{:<18} {:>7} {:>6}  {:<24} {:<16} description",
            "id", "horizon", "dt", "observation", "action"
        );
        for (spec, env) in &rows {
            println!(
                "{:<18} {:>7} {:>6}  {:<24} {:<16} {}",
                spec.id,
                env.max_episode_steps().unwrap_or(0),
                env.dt(),
                env.observation_space().describe(),
                env.action_space().describe(),
                spec.description
            );
        }
    }
    Ok(())
}
