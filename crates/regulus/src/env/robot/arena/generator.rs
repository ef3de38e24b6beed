//! The procedural layout generator (`map = "random"`).

use super::{reachable, Arena, ArenaError, MapSpec, ObstacleSpec, Rect, Vec2};
use crate::env::EnvError;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Settings of the procedural layout generator (`map = "random"`): each layout is a walled
/// rectangle centred on the origin with obstacles placed uniformly at random, none of them
/// within `clearance` of the start or the goal, and the goal reachable from the start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GeneratorParams {
    /// Width and height of the arena \[m\] (default \[5, 5\]).
    pub size: Vec2,
    /// Number of obstacles (default 8).
    pub obstacles: usize,
    /// Probability that an obstacle is a circle rather than a rectangle (default 0.5).
    pub circle_fraction: f64,
    /// Range of circle radii \[m\] (default \[0.15, 0.4\]).
    pub circle_radius: Vec2,
    /// Range of rectangle side lengths \[m\] (default \[0.2, 1.0\]).
    pub rect_side: Vec2,
    /// Rotate rectangles by a uniform angle (default true); else axis-aligned.
    pub rotated: bool,
    /// Free margin kept around the start and the goal beyond the robot's radius \[m\]
    /// (default 0.25).
    pub clearance: f64,
}

impl Default for GeneratorParams {
    fn default() -> Self {
        Self {
            size: [5.0, 5.0],
            obstacles: 8,
            circle_fraction: 0.5,
            circle_radius: [0.15, 0.4],
            rect_side: [0.2, 1.0],
            rotated: true,
            clearance: 0.25,
        }
    }
}

/// One generated layout: the arena, a start pose `[x, y, heading_rad]` and a goal.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// The arena.
    pub arena: Arena,
    /// Start `[x, y, heading]`, heading in radians.
    pub start: [f64; 3],
    /// Goal `[x, y]`.
    pub goal: Vec2,
}

impl GeneratorParams {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), EnvError> {
        let range_ok = |r: Vec2| r.iter().all(|v| v.is_finite() && *v > 0.0) && r[0] <= r[1];
        if !self.size.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(EnvError::InvalidConfig(format!("generator.size {:?} must be positive", self.size)));
        }
        if !(0.0..=1.0).contains(&self.circle_fraction) {
            return Err(EnvError::InvalidConfig(format!(
                "generator.circle_fraction {} must lie in [0, 1]",
                self.circle_fraction
            )));
        }
        if !range_ok(self.circle_radius) || !range_ok(self.rect_side) {
            return Err(EnvError::InvalidConfig(
                "generator.circle_radius and generator.rect_side must be [min, max] with 0 < min ≤ max"
                    .into(),
            ));
        }
        if !(self.clearance.is_finite() && self.clearance >= 0.0) {
            return Err(EnvError::InvalidConfig(format!(
                "generator.clearance {} must be finite and ≥ 0",
                self.clearance
            )));
        }
        if self.obstacles > 10_000 {
            return Err(EnvError::InvalidConfig(format!(
                "generator.obstacles = {} is too many (at most 10000)",
                self.obstacles
            )));
        }
        Ok(())
    }

    /// The layout of `seed`: the same seed always gives the same layout. Tries up to 100
    /// candidate layouts until the goal is reachable from the start.
    pub fn layout(&self, seed: u64, radius: f64, min_distance: f64) -> Result<Layout, ArenaError> {
        let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x6C61_796F_7574_2D31);
        let [w, h] = self.size;
        let bounds = [-0.5 * w, -0.5 * h, 0.5 * w, 0.5 * h];
        let keep = radius + self.clearance;
        let mut empty =
            MapSpec { name: format!("random #{seed}"), bounds, obstacles: vec![], start: None, goal: None };
        let no_space = |context: &str| ArenaError::NoFreeSpace {
            context: context.to_string(),
            radius,
            margin: self.clearance,
            tries: 100,
        };
        let open = Arena::new(&empty)?;
        for _ in 0..100 {
            let start = open.sample_free(&mut rng, keep, 100).ok_or_else(|| no_space("generator start"))?;
            let Some(goal) = (0..100).find_map(|_| {
                open.sample_free(&mut rng, keep, 1)
                    .filter(|g| (g[0] - start[0]).hypot(g[1] - start[1]) >= min_distance)
            }) else {
                continue;
            };
            let heading = rng.random_range(-PI..PI);
            empty.obstacles.clear();
            for _ in 0..self.obstacles {
                // Up to 50 tries per obstacle to keep it clear of the start and the goal.
                let placed = (0..50).find_map(|_| {
                    let center =
                        [rng.random_range(bounds[0]..bounds[2]), rng.random_range(bounds[1]..bounds[3])];
                    let spec = if rng.random::<f64>() < self.circle_fraction {
                        let r = uniform(&mut rng, self.circle_radius);
                        ObstacleSpec::Circle { center, radius: r }
                    } else {
                        let size = [uniform(&mut rng, self.rect_side), uniform(&mut rng, self.rect_side)];
                        let angle_deg = if self.rotated { rng.random_range(0.0..180.0) } else { 0.0 };
                        ObstacleSpec::Rect { center, size, angle_deg }
                    };
                    (spec_distance(&spec, start) >= keep && spec_distance(&spec, goal) >= keep)
                        .then_some(spec)
                });
                empty.obstacles.extend(placed);
            }
            let arena = Arena::new(&empty)?;
            if reachable(&arena, radius, start, goal) {
                return Ok(Layout { arena, start: [start[0], start[1], heading], goal });
            }
        }
        Err(no_space(&format!(
            "generator layout {seed} (no start–goal pair {min_distance} m apart was connected)"
        )))
    }
}

/// Signed distance from `p` to one obstacle as specified.
fn spec_distance(spec: &ObstacleSpec, p: Vec2) -> f64 {
    match *spec {
        ObstacleSpec::Circle { center, radius } => (p[0] - center[0]).hypot(p[1] - center[1]) - radius,
        ObstacleSpec::Rect { center, size, angle_deg } => {
            Rect::new(center, size, angle_deg.to_radians(), 0).signed_distance(p)
        }
    }
}

fn uniform(rng: &mut impl Rng, range: Vec2) -> f64 {
    if range[1] > range[0] {
        rng.random_range(range[0]..range[1])
    } else {
        range[0]
    }
}
