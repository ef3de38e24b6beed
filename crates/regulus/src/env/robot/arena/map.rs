//! The map format: obstacles and maps as written in TOML, and the named maps of
//! `configs/maps/`.

use super::{ArenaError, Vec2};
use serde::{Deserialize, Serialize};
use std::fmt;

/// One obstacle as written in a map file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObstacleSpec {
    /// A disc.
    Circle {
        /// Centre \[m\].
        center: Vec2,
        /// Radius \[m\], > 0.
        radius: f64,
    },
    /// A rectangle, rotated by `angle_deg` about its centre.
    Rect {
        /// Centre \[m\].
        center: Vec2,
        /// Full side lengths along the rectangle's own x and y axes \[m\], > 0.
        size: Vec2,
        /// Counter-clockwise rotation \[deg\] (default 0: axis-aligned).
        #[serde(default)]
        angle_deg: f64,
    },
}

impl fmt::Display for ObstacleSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ObstacleSpec::Circle { center, radius } => {
                write!(f, "circle at ({:.3}, {:.3}) of radius {radius:.3} m", center[0], center[1])
            }
            ObstacleSpec::Rect { center, size, angle_deg } => write!(
                f,
                "{:.3} × {:.3} m rectangle at ({:.3}, {:.3}) rotated {angle_deg:.1}°",
                size[0], size[1], center[0], center[1]
            ),
        }
    }
}

/// A map as written in TOML (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapSpec {
    /// A name for plots and messages (default empty).
    #[serde(default)]
    pub name: String,
    /// The walls: `[x_min, y_min, x_max, y_max]` \[m\].
    pub bounds: [f64; 4],
    /// The obstacles (default none).
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// A fixed start `[x, y, heading_deg]`; `None` (default) draws one in free space per reset.
    #[serde(default)]
    pub start: Option<[f64; 3]>,
    /// A fixed goal `[x, y]`; `None` (default) draws one in free space per reset.
    #[serde(default)]
    pub goal: Option<Vec2>,
}

/// The names of the maps shipped in `configs/maps/`.
pub const NAMED_MAPS: [&str; 3] = ["stage", "clutter", "rooms"];

/// The TOML text of a named map (one of [`NAMED_MAPS`]).
pub fn named_map_toml(name: &str) -> Option<&'static str> {
    match name {
        "stage" => Some(include_str!("../../../../../../configs/maps/stage.toml")),
        "clutter" => Some(include_str!("../../../../../../configs/maps/clutter.toml")),
        "rooms" => Some(include_str!("../../../../../../configs/maps/rooms.toml")),
        _ => None,
    }
}

/// Parses a named map's `[map]` table.
pub fn named_map_spec(name: &str) -> Result<MapSpec, ArenaError> {
    let text = named_map_toml(name).ok_or_else(|| ArenaError::UnknownMap { name: name.to_string() })?;
    parse_map_file(name, text)
}

/// Parses the `[map]` table of a map file (an env config holding only a `[map]` table).
pub fn parse_map_file(name: &str, text: &str) -> Result<MapSpec, ArenaError> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct File {
        map: MapSpec,
    }
    toml::from_str::<File>(text)
        .map(|f| f.map)
        .map_err(|e| ArenaError::Parse { name: name.to_string(), message: e.message().to_string() })
}
