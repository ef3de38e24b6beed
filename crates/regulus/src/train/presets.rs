//! The tuned configs of `configs/` (one per env and agent, `ENV.AGENT.toml`, as
//! rl-baselines3-zoo keeps them), found where a user would look first:
//!
//! 1. `configs/` in the working directory (a checkout, or a user's own edited copies);
//! 2. `configs/` next to the executable (an unpacked release);
//! 3. the copies built into the library, so that an installed `regulus` finds them from any
//!    directory.

use std::path::PathBuf;

include!(concat!(env!("OUT_DIR"), "/presets.rs"));

/// Where a preset was found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PresetOrigin {
    /// A file.
    File(PathBuf),
    /// The copy built into regulus.
    BuiltIn,
}

impl std::fmt::Display for PresetOrigin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PresetOrigin::File(path) => write!(f, "{}", path.display()),
            PresetOrigin::BuiltIn => write!(f, "the built-in copy"),
        }
    }
}

/// A preset's TOML text and where it came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Preset {
    /// `ENV.AGENT`.
    pub name: String,
    /// The TOML text.
    pub text: String,
    /// Where it was found.
    pub origin: PresetOrigin,
}

/// The preset for `env` and `agent`, from the first place that has one (see the module docs);
/// `None` when there is none (the agent's defaults apply). A file that exists but cannot be
/// read is skipped for the next place.
pub fn find(env: &str, agent: &str) -> Option<Preset> {
    let name = format!("{env}.{agent}");
    let file = format!("{name}.toml");
    let beside_exe = std::env::current_exe().ok().and_then(|exe| exe.parent().map(|d| d.join("configs")));
    let from_file = [Some(PathBuf::from("configs")), beside_exe].into_iter().flatten().find_map(|dir| {
        let path = dir.join(&file);
        let text = std::fs::read_to_string(&path).ok()?;
        Some(Preset { name: name.clone(), text, origin: PresetOrigin::File(path) })
    });
    from_file.or_else(|| {
        built_in(&name).map(|text| Preset { name, text: text.to_string(), origin: PresetOrigin::BuiltIn })
    })
}

/// The built-in copy of the preset `ENV.AGENT`.
pub fn built_in(name: &str) -> Option<&'static str> {
    EMBEDDED.iter().find(|(n, _)| *n == name).map(|(_, text)| *text)
}

/// The names (`ENV.AGENT`) of every built-in preset, sorted.
pub fn built_in_names() -> impl Iterator<Item = &'static str> {
    EMBEDDED.iter().map(|(n, _)| *n)
}
