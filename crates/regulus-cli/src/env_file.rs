//! The env a command runs on: a registered id, with overrides from a TOML file.

use anyhow::{Context, Result};
use regulus::env::{make_with_config, Env};
use std::path::PathBuf;

/// Builds the env of `--env` with the overrides of `--config`.
pub fn build_env(id: &str, config: Option<&PathBuf>) -> Result<Box<dyn Env>> {
    let text = match config {
        Some(path) => std::fs::read_to_string(path)
            .with_context(|| format!("could not read the config file {}", path.display()))?,
        None => String::new(),
    };
    Ok(make_with_config(id, &text)?)
}
