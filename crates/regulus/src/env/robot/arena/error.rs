//! Why a map or a layout is unusable.

use super::NAMED_MAPS;

/// Why a map or a layout is unusable. Every message names the problem and the shape involved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArenaError {
    /// No map has this name.
    #[error("unknown map `{name}`; named maps: {}, or \"random\" for procedural layouts, or an inline [map] table", NAMED_MAPS.join(", "))]
    UnknownMap {
        /// The name asked for.
        name: String,
    },
    /// A map file does not parse.
    #[error("map `{name}` does not parse: {message}")]
    Parse {
        /// The map's name.
        name: String,
        /// The TOML error.
        message: String,
    },
    /// The bounds are not a proper rectangle.
    #[error("map bounds {bounds:?} must be finite with x_min < x_max and y_min < y_max")]
    Bounds {
        /// The bounds given.
        bounds: [f64; 4],
    },
    /// An obstacle has a non-finite or non-positive dimension.
    #[error("obstacle {index} ({shape}) is invalid: {reason}")]
    Shape {
        /// Position in the map's obstacle list, from 0.
        index: usize,
        /// The obstacle.
        shape: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// A fixed start or goal collides with a shape or a wall.
    #[error(
        "the {what} ({x:.3}, {y:.3}) {relation} {feature}: a robot of radius {radius} m does not fit there"
    )]
    Blocked {
        /// `start` or `goal`.
        what: &'static str,
        /// Its x \[m\].
        x: f64,
        /// Its y \[m\].
        y: f64,
        /// `lies inside` or `is too close to`.
        relation: &'static str,
        /// The wall or obstacle in the way.
        feature: String,
        /// The robot's radius \[m\].
        radius: f64,
    },
    /// No point of the arena is free for the robot.
    #[error("{context}: found no free position for a robot of radius {radius} m (with {margin} m margin) in {tries} tries; the obstacles leave no free space — enlarge the arena or remove obstacles")]
    NoFreeSpace {
        /// What was being placed.
        context: String,
        /// The robot's radius \[m\].
        radius: f64,
        /// Extra clearance asked for \[m\].
        margin: f64,
        /// Attempts made.
        tries: usize,
    },
    /// The goal cannot be reached from the start.
    #[error("the goal ({gx:.3}, {gy:.3}) cannot be reached from the start ({sx:.3}, {sy:.3}): obstacles close every passage wide enough for a robot of radius {radius} m")]
    Unreachable {
        /// Start x.
        sx: f64,
        /// Start y.
        sy: f64,
        /// Goal x.
        gx: f64,
        /// Goal y.
        gy: f64,
        /// The robot's radius \[m\].
        radius: f64,
    },
}
