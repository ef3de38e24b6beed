//! `regulus envs`: the registry as a table or JSON.

use anyhow::Result;
use regulus::env::{make, registered, Space};
use serde_json::{json, Value};

/// Flags of `regulus envs`.
#[derive(clap::Args)]
#[command(after_help = "Example: regulus envs --json")]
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
/// A space's kind and size: the table stays readable; `--json` has every bound.
fn shape(space: &Space) -> String {
    match space {
        Space::Box { low, .. } => format!("Box({})", low.len()),
        Space::Discrete { n } => format!("Discrete({n})"),
    }
}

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
        let table: Vec<[String; 6]> = rows
            .iter()
            .map(|(spec, env)| {
                [
                    spec.id.to_string(),
                    env.max_episode_steps().map_or("-".into(), |h| h.to_string()),
                    env.dt().to_string(),
                    shape(env.observation_space()),
                    env.action_space().describe(),
                    spec.description.to_string(),
                ]
            })
            .collect();
        let header = ["id", "horizon", "dt", "observation", "action", "description"].map(String::from);
        // Each column as wide as its widest cell, so that the columns line up whatever the
        // spaces' descriptions hold.
        let mut width = [0usize; 6];
        for row in std::iter::once(&header).chain(&table) {
            for (w, cell) in width.iter_mut().zip(row) {
                *w = (*w).max(cell.chars().count());
            }
        }
        for row in std::iter::once(&header).chain(&table) {
            let [id, horizon, dt, obs, act, description] = row;
            println!(
                "{id:<w0$}  {horizon:>w1$}  {dt:>w2$}  {obs:<w3$}  {act:<w4$}  {description}",
                w0 = width[0],
                w1 = width[1],
                w2 = width[2],
                w3 = width[3],
                w4 = width[4]
            );
        }
    }
    Ok(())
}
