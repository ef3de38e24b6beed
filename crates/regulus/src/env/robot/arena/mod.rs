//! The arena: a walled rectangle with circular and (rotated) rectangular obstacles, exact ray
//! casting, signed clearance, collision tests, free-space sampling and a reachability check —
//! plus the TOML map format, the named maps in `configs/maps/` and the procedural generator.
//!
//! Map format (a `[map]` table of an env config; the named maps are such files):
//! ```toml
//! [map]
//! name = "stage"
//! bounds = [-2.0, -2.0, 2.0, 2.0]        # x_min, y_min, x_max, y_max [m]: the walls
//! start = [-1.5, -1.5, 45.0]             # optional x, y [m], heading [deg]; else random
//! goal = [1.5, 1.5]                      # optional x, y [m]; else random in free space
//! [[map.obstacles]]
//! shape = "circle"
//! center = [0.6, 0.6]
//! radius = 0.15
//! [[map.obstacles]]
//! shape = "rect"
//! center = [0.0, 1.0]
//! size = [1.0, 0.1]                      # full side lengths along the rectangle's own axes
//! angle_deg = 30.0                       # optional rotation, counter-clockwise (default 0)
//! ```
//!
//! Rectangles are stored as their four edges (segments, precomputed when the map is loaded);
//! circles as centre and radius. A ray is intersected analytically with every circle and
//! segment and with the four walls; a bounding-circle test skips rectangles the ray misses.

mod error;
mod generator;
mod geometry;
mod map;
mod reachability;

pub use error::ArenaError;
pub use generator::{GeneratorParams, Layout};
pub use geometry::{Arena, Circle, Feature, Rect};
pub use map::{named_map_spec, named_map_toml, parse_map_file, MapSpec, ObstacleSpec, NAMED_MAPS};
pub(crate) use reachability::{reachable, FreeGrid};

/// A point or vector in the plane, metres.
pub type Vec2 = [f64; 2];

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64Mcg;

    #[test]
    fn lazy_search_agrees_with_the_labelled_grid() {
        let mut rng = Pcg64Mcg::seed_from_u64(7);
        let (mut joined, mut split) = (0, 0);
        for _ in 0..30 {
            let obstacles = (0..25)
                .map(|_| {
                    let center = [rng.random_range(-2.5..2.5), rng.random_range(-2.5..2.5)];
                    if rng.random::<bool>() {
                        ObstacleSpec::Circle { center, radius: rng.random_range(0.1..0.6) }
                    } else {
                        let size = [rng.random_range(0.1..2.0), rng.random_range(0.1..0.4)];
                        ObstacleSpec::Rect { center, size, angle_deg: rng.random_range(0.0..180.0) }
                    }
                })
                .collect();
            let spec = MapSpec {
                name: String::new(),
                bounds: [-2.5, -2.5, 2.5, 2.5],
                obstacles,
                start: None,
                goal: None,
            };
            let arena = Arena::new(&spec).unwrap();
            let grid = FreeGrid::new(&arena, 0.105);
            for _ in 0..20 {
                let (Some(a), Some(b)) =
                    (arena.sample_free(&mut rng, 0.105, 1000), arena.sample_free(&mut rng, 0.105, 1000))
                else {
                    continue;
                };
                let lazy = reachable(&arena, 0.105, a, b);
                assert_eq!(lazy, grid.connected(a, b), "{a:?} → {b:?}");
                if lazy {
                    joined += 1;
                } else {
                    split += 1;
                }
            }
        }
        assert!(joined > 50 && split > 50, "both cases exercised: {joined} joined, {split} split");
    }
}
