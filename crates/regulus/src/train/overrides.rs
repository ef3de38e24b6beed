//! `KEY=VALUE` overrides of a TOML training config (`--set dqn.learning_rate=1e-3`), shared by
//! `regulus train`, the studies and the Python bindings so that all three read them alike.

use super::run::TrainConfig;
use super::TrainError;

/// Applies `key=value` to `table`: dotted keys walk into (or create) sub-tables, and the value
/// is read as TOML when it parses (`1e-3`, `[64, 64]`, `true`), else as a string.
pub fn apply_override(table: &mut toml::Table, assignment: &str) -> Result<(), TrainError> {
    let bad = |m: String| Err(TrainError::Config(m));
    let Some((key, value)) = assignment.split_once('=') else {
        return bad(format!("`{assignment}`: write KEY=VALUE, e.g. dqn.learning_rate=1e-3"));
    };
    let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {value}")) {
        Ok(mut t) => t.remove("v").expect("parsed one key"),
        Err(_) => toml::Value::String(value.to_string()),
    };
    let parts: Vec<&str> = key.trim().split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return bad(format!("`{assignment}`: the key `{key}` has an empty part"));
    }
    let mut node = table;
    for part in &parts[..parts.len() - 1] {
        let entry = node.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        node = match entry.as_table_mut() {
            Some(t) => t,
            None => return bad(format!("`{assignment}`: `{part}` is a value, not a table")),
        };
    }
    node.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

/// A config from an optional preset's TOML text, the env and agent (which replace the
/// preset's when not empty) and overrides applied in order, validated.
pub fn resolve_config(
    preset: Option<&str>,
    env: &str,
    agent: &str,
    overrides: &[String],
) -> Result<TrainConfig, TrainError> {
    let mut table = match preset {
        Some(text) => toml::from_str::<toml::Table>(text)
            .map_err(|e| TrainError::Config(format!("the preset is not valid TOML: {}", e.message())))?,
        None => toml::Table::new(),
    };
    if !env.is_empty() {
        table.insert("env".into(), toml::Value::String(env.into()));
    }
    if !agent.is_empty() {
        table.insert("agent".into(), toml::Value::String(agent.into()));
    }
    for o in overrides {
        apply_override(&mut table, o)?;
    }
    TrainConfig::from_toml(&toml::to_string(&table).expect("a table serializes"))
}
