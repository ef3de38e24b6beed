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

/// Where a run's settings came from ([`resolve_run`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ConfigSource {
    /// The caller's own TOML config.
    Given,
    /// The tuned preset for the env and agent ([`super::presets::find`]).
    Preset(super::presets::Preset),
    /// No preset exists for the env and agent: the agent's defaults.
    Defaults,
}

impl std::fmt::Display for ConfigSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ConfigSource::Given => write!(f, "the given config"),
            ConfigSource::Preset(p) => match &p.origin {
                super::presets::PresetOrigin::File(path) => write!(f, "the preset {}", path.display()),
                super::presets::PresetOrigin::BuiltIn => write!(f, "the built-in preset {}", p.name),
            },
            ConfigSource::Defaults => write!(f, "the agent's defaults (no preset for this env and agent)"),
        }
    }
}

/// What a run is asked for, as `regulus train` and the Python `train` take it.
#[derive(Debug, Clone, Default)]
pub struct RunRequest<'a> {
    /// Env id (may be empty when `config` names it).
    pub env: &'a str,
    /// Agent name (may be empty when `config` names it).
    pub agent: &'a str,
    /// A TOML config, which replaces the preset.
    pub config: Option<&'a str>,
    /// `loop.total_steps`.
    pub steps: Option<u64>,
    /// `seed`.
    pub seed: Option<u64>,
    /// `KEY=VALUE` overrides, applied last, in order.
    pub set: &'a [String],
}

/// A run's config resolved as `regulus train` resolves it: the given config, else the
/// preset for the env and agent, else the agent's defaults; then the steps, the seed and the
/// overrides. Returns it with where its base came from.
pub fn resolve_run(request: &RunRequest<'_>) -> Result<(TrainConfig, ConfigSource), TrainError> {
    let (base, source) = match request.config {
        Some(text) => (Some(text.to_string()), ConfigSource::Given),
        None => match super::presets::find(request.env, request.agent) {
            Some(preset) => (Some(preset.text.clone()), ConfigSource::Preset(preset)),
            None => (None, ConfigSource::Defaults),
        },
    };
    let mut overrides = Vec::new();
    if let Some(steps) = request.steps {
        overrides.push(format!("loop.total_steps={steps}"));
    }
    if let Some(seed) = request.seed {
        overrides.push(format!("seed={seed}"));
    }
    overrides.extend(request.set.iter().cloned());
    let config =
        resolve_config(base.as_deref(), request.env, request.agent, &overrides).map_err(|e| match e {
            TrainError::Config(m) => TrainError::Config(format!("{m} (in {source} with the overrides)")),
            other => other,
        })?;
    Ok((config, source))
}
