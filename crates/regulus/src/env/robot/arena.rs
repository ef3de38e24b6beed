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

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt;

/// A point or vector in the plane, metres.
pub type Vec2 = [f64; 2];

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
        "stage" => Some(include_str!("../../../../../configs/maps/stage.toml")),
        "clutter" => Some(include_str!("../../../../../configs/maps/clutter.toml")),
        "rooms" => Some(include_str!("../../../../../configs/maps/rooms.toml")),
        _ => None,
    }
}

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

/// A disc obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    /// Centre \[m\].
    pub center: Vec2,
    /// Radius \[m\].
    pub radius: f64,
    index: usize,
}

/// A rectangle obstacle with its precomputed edges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// Centre \[m\].
    pub center: Vec2,
    /// Half side lengths along the rectangle's own axes \[m\].
    pub half: Vec2,
    /// Counter-clockwise rotation \[rad\].
    pub angle: f64,
    cos: f64,
    sin: f64,
    /// Corners, counter-clockwise.
    corners: [Vec2; 4],
    /// Edge vectors: edge k runs from corners\[k\] to corners\[k\] + edges\[k\].
    edges: [Vec2; 4],
    bound_sq: f64,
    index: usize,
}

impl Rect {
    fn new(center: Vec2, size: Vec2, angle: f64, index: usize) -> Self {
        let half = [0.5 * size[0], 0.5 * size[1]];
        let (sin, cos) = angle.sin_cos();
        let local = [[-half[0], -half[1]], [half[0], -half[1]], [half[0], half[1]], [-half[0], half[1]]];
        let corners =
            local.map(|[lx, ly]| [center[0] + cos * lx - sin * ly, center[1] + sin * lx + cos * ly]);
        let mut edges = [[0.0; 2]; 4];
        for k in 0..4 {
            let next = corners[(k + 1) % 4];
            edges[k] = [next[0] - corners[k][0], next[1] - corners[k][1]];
        }
        let bound_sq = half[0] * half[0] + half[1] * half[1];
        Self { center, half, angle, cos, sin, corners, edges, bound_sq, index }
    }

    /// The four corners, counter-clockwise.
    pub fn corners(&self) -> [Vec2; 4] {
        self.corners
    }

    /// Signed distance from `p` to the rectangle (negative inside).
    #[inline]
    fn signed_distance(&self, p: Vec2) -> f64 {
        let (dx, dy) = (p[0] - self.center[0], p[1] - self.center[1]);
        let qx = (self.cos * dx + self.sin * dy).abs() - self.half[0];
        let qy = (-self.sin * dx + self.cos * dy).abs() - self.half[1];
        let outside = (qx.max(0.0).powi(2) + qy.max(0.0).powi(2)).sqrt();
        outside + qx.max(qy).min(0.0)
    }
}

/// What lies nearest to a point: a wall or an obstacle (by its index in the map).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feature {
    /// One of the four walls.
    Wall,
    /// The obstacle at this index of the map's list.
    Obstacle(usize),
}

/// A loaded arena: walls, obstacles, and the optional fixed start and goal of its map.
#[derive(Debug, Clone, PartialEq)]
pub struct Arena {
    name: String,
    bounds: [f64; 4],
    specs: Vec<ObstacleSpec>,
    circles: Vec<Circle>,
    rects: Vec<Rect>,
    start: Option<[f64; 3]>,
    goal: Option<Vec2>,
}

impl Arena {
    /// Loads a map, checking its bounds and shapes (start and goal are checked by
    /// [`Arena::check_fixed_points`], which needs the robot's radius).
    pub fn new(spec: &MapSpec) -> Result<Self, ArenaError> {
        let [x0, y0, x1, y1] = spec.bounds;
        if !(spec.bounds.iter().all(|b| b.is_finite()) && x0 < x1 && y0 < y1) {
            return Err(ArenaError::Bounds { bounds: spec.bounds });
        }
        let mut circles = Vec::new();
        let mut rects = Vec::new();
        for (index, obstacle) in spec.obstacles.iter().enumerate() {
            let bad = |reason| ArenaError::Shape { index, shape: obstacle.to_string(), reason };
            match *obstacle {
                ObstacleSpec::Circle { center, radius } => {
                    if !center.iter().all(|c| c.is_finite()) {
                        return Err(bad("the centre must be finite"));
                    }
                    if !(radius.is_finite() && radius > 0.0) {
                        return Err(bad("the radius must be finite and > 0"));
                    }
                    circles.push(Circle { center, radius, index });
                }
                ObstacleSpec::Rect { center, size, angle_deg } => {
                    if !center.iter().all(|c| c.is_finite()) || !angle_deg.is_finite() {
                        return Err(bad("the centre and angle must be finite"));
                    }
                    if !size.iter().all(|s| s.is_finite() && *s > 0.0) {
                        return Err(bad("both side lengths must be finite and > 0"));
                    }
                    rects.push(Rect::new(center, size, angle_deg.to_radians(), index));
                }
            }
        }
        let finite = |v: &[f64]| v.iter().all(|c| c.is_finite());
        if spec.start.is_some_and(|s| !finite(&s)) || spec.goal.is_some_and(|g| !finite(&g)) {
            return Err(ArenaError::Bounds { bounds: spec.bounds });
        }
        Ok(Self {
            name: spec.name.clone(),
            bounds: spec.bounds,
            specs: spec.obstacles.clone(),
            circles,
            rects,
            start: spec.start,
            goal: spec.goal,
        })
    }

    /// Loads a named map (one of [`NAMED_MAPS`]).
    pub fn named(name: &str) -> Result<Self, ArenaError> {
        Arena::new(&named_map_spec(name)?)
    }

    /// The map's name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The walls `[x_min, y_min, x_max, y_max]` \[m\].
    pub fn bounds(&self) -> [f64; 4] {
        self.bounds
    }
    /// The length of the bounds' diagonal \[m\] (the largest distance inside the arena).
    pub fn diagonal(&self) -> f64 {
        let [x0, y0, x1, y1] = self.bounds;
        (x1 - x0).hypot(y1 - y0)
    }
    /// The obstacles as written in the map.
    pub fn obstacles(&self) -> &[ObstacleSpec] {
        &self.specs
    }
    /// The disc obstacles.
    pub fn circles(&self) -> &[Circle] {
        &self.circles
    }
    /// The rectangle obstacles.
    pub fn rects(&self) -> &[Rect] {
        &self.rects
    }
    /// The map's fixed start `[x, y, heading_deg]`, if any.
    pub fn fixed_start(&self) -> Option<[f64; 3]> {
        self.start
    }
    /// The map's fixed goal, if any.
    pub fn fixed_goal(&self) -> Option<Vec2> {
        self.goal
    }

    /// Signed distance from `p` to the nearest wall or obstacle surface (negative inside an
    /// obstacle or outside the walls), and which one it is.
    pub fn nearest(&self, p: Vec2) -> (f64, Feature) {
        let [x0, y0, x1, y1] = self.bounds;
        let mut best = (p[0] - x0).min(x1 - p[0]).min(p[1] - y0).min(y1 - p[1]);
        let mut feature = Feature::Wall;
        for c in &self.circles {
            let d = (p[0] - c.center[0]).hypot(p[1] - c.center[1]) - c.radius;
            if d < best {
                best = d;
                feature = Feature::Obstacle(c.index);
            }
        }
        for r in &self.rects {
            let d = r.signed_distance(p);
            if d < best {
                best = d;
                feature = Feature::Obstacle(r.index);
            }
        }
        (best, feature)
    }

    /// Signed clearance at `p` (see [`Arena::nearest`]).
    pub fn clearance(&self, p: Vec2) -> f64 {
        self.nearest(p).0
    }

    /// Whether a disc of `radius` at `p` touches a wall or an obstacle.
    #[inline]
    pub fn collides(&self, p: Vec2, radius: f64) -> bool {
        let [x0, y0, x1, y1] = self.bounds;
        if p[0] - x0 < radius || x1 - p[0] < radius || p[1] - y0 < radius || y1 - p[1] < radius {
            return true;
        }
        for c in &self.circles {
            let reach = c.radius + radius;
            let (dx, dy) = (p[0] - c.center[0], p[1] - c.center[1]);
            if dx * dx + dy * dy < reach * reach {
                return true;
            }
        }
        self.rects.iter().any(|r| r.signed_distance(p) < radius)
    }

    /// Distance along the unit direction `dir` from `origin` to the first wall or obstacle
    /// surface, at most `max_range`. A ray starting inside a shape reports where it leaves it.
    pub fn ray(&self, origin: Vec2, dir: Vec2, max_range: f64) -> f64 {
        let mut out = [0.0];
        self.rays(origin, &[dir], max_range, &mut out);
        out[0]
    }

    /// [`Arena::ray`] for every unit direction in `dirs` from the same `origin`, into `out`.
    ///
    /// Obstacles are the outer loop, so each one's position relative to the origin is worked
    /// out once per scan; an obstacle whose bounding circle lies beyond `max_range` is skipped
    /// for all rays. Edge tests compare numerators against the denominator and divide only
    /// for a hit, and from outside a rectangle only its edges facing the ray can be hit first.
    #[inline]
    pub fn rays(&self, origin: Vec2, dirs: &[Vec2], max_range: f64, out: &mut [f64]) {
        let [px, py] = origin;
        // Walls: the ray leaves the box through the nearer of the x and y slabs.
        let [x0, y0, x1, y1] = self.bounds;
        for (o, &[ux, uy]) in out.iter_mut().zip(dirs) {
            let tx = if ux > 0.0 {
                (x1 - px) / ux
            } else if ux < 0.0 {
                (x0 - px) / ux
            } else {
                f64::INFINITY
            };
            let ty = if uy > 0.0 {
                (y1 - py) / uy
            } else if uy < 0.0 {
                (y0 - py) / uy
            } else {
                f64::INFINITY
            };
            *o = max_range.min(tx).min(ty).max(0.0);
        }
        // Circles: |w + t u|² = r² with w = p − c, i.e. t² + 2bt + cc = 0.
        for c in &self.circles {
            let (wx, wy) = (px - c.center[0], py - c.center[1]);
            let dist_sq = wx * wx + wy * wy;
            let cc = dist_sq - c.radius * c.radius;
            let reach = max_range + c.radius;
            if dist_sq > reach * reach {
                continue;
            }
            if cc <= 0.0 {
                // Inside: every ray leaves at the far root.
                for (o, &[ux, uy]) in out.iter_mut().zip(dirs) {
                    let b = wx * ux + wy * uy;
                    *o = o.min(-b + (b * b - cc).sqrt());
                }
                continue;
            }
            for (o, &[ux, uy]) in out.iter_mut().zip(dirs) {
                let b = wx * ux + wy * uy;
                let disc = b * b - cc;
                // Outside, a hit needs b < 0 and disc ≥ 0; the near root −b − √disc beats the
                // current range o only if √disc > −b − o, decided without the square root.
                let slack = -b - *o;
                if b >= 0.0 || disc < 0.0 || (slack >= 0.0 && disc <= slack * slack) {
                    continue;
                }
                *o = -b - disc.sqrt();
            }
        }
        // Rectangles: bounding-circle rejection, then the edges that can be hit first.
        for r in &self.rects {
            let (wx, wy) = (px - r.center[0], py - r.center[1]);
            let dist_sq = wx * wx + wy * wy;
            let reach = max_range + r.bound_sq.sqrt();
            if dist_sq > reach * reach {
                continue;
            }
            let cc = dist_sq - r.bound_sq;
            // Seen from outside, a ray enters through an edge it meets head-on (u × e < 0 for
            // counter-clockwise edges); from inside it leaves through one with u × e > 0.
            let facing = if r.signed_distance(origin) < 0.0 { 1.0 } else { -1.0 };
            let rel = r.corners.map(|[cx, cy]| [cx - px, cy - py]);
            for (o, &[ux, uy]) in out.iter_mut().zip(dirs) {
                if cc > 0.0 {
                    // The bounding circle must be entered before the current range o.
                    let b = wx * ux + wy * uy;
                    let disc = b * b - cc;
                    let slack = -b - *o;
                    if b >= 0.0 || disc < 0.0 || (slack >= 0.0 && disc <= slack * slack) {
                        continue;
                    }
                }
                for (&[ax, ay], &[ex, ey]) in rel.iter().zip(&r.edges) {
                    // p + t u = a + s e  ⇒  t = (a−p)×e / (u×e),  s = (a−p)×u / (u×e).
                    let denom = (ux * ey - uy * ex) * facing;
                    if denom <= 1e-14 {
                        continue; // facing away, or parallel (caught by the adjacent edges)
                    }
                    let tn = (ax * ey - ay * ex) * facing;
                    let sn = (ax * uy - ay * ux) * facing;
                    if tn >= 0.0 && tn < *o * denom && sn >= 0.0 && sn <= denom {
                        *o = tn / denom;
                    }
                }
            }
        }
    }

    /// Checks the map's fixed start and goal (if any) for a robot of `radius`: each must be
    /// clear of every shape and wall, and the goal reachable from the start.
    pub fn check_fixed_points(&self, radius: f64) -> Result<(), ArenaError> {
        if let Some([x, y, _]) = self.start {
            self.check_point("start", [x, y], radius)?;
        }
        if let Some(g) = self.goal {
            self.check_point("goal", g, radius)?;
        }
        if let (Some([sx, sy, _]), Some(g)) = (self.start, self.goal) {
            let grid = FreeGrid::new(self, radius);
            if !grid.connected([sx, sy], g) {
                return Err(ArenaError::Unreachable { sx, sy, gx: g[0], gy: g[1], radius });
            }
        }
        Ok(())
    }

    /// Checks that a disc of `radius` fits at `p`; the error names what is in the way.
    pub fn check_point(&self, what: &'static str, p: Vec2, radius: f64) -> Result<(), ArenaError> {
        let (d, feature) = self.nearest(p);
        if d >= radius {
            return Ok(());
        }
        let [x0, y0, x1, y1] = self.bounds;
        let outside = p[0] < x0 || p[0] > x1 || p[1] < y0 || p[1] > y1;
        let relation = if d < 0.0 {
            if outside {
                "lies outside"
            } else {
                "lies inside"
            }
        } else {
            "is too close to"
        };
        let feature = match feature {
            Feature::Wall => format!("the walls {:?}", self.bounds),
            Feature::Obstacle(i) => format!("obstacle {i} ({})", self.specs[i]),
        };
        Err(ArenaError::Blocked { what, x: p[0], y: p[1], relation, feature, radius })
    }

    /// Draws a point uniformly among those with clearance ≥ `clearance`, by rejection.
    pub fn sample_free(&self, rng: &mut impl Rng, clearance: f64, tries: usize) -> Option<Vec2> {
        let [x0, y0, x1, y1] = self.bounds;
        let (lo_x, hi_x, lo_y, hi_y) = (x0 + clearance, x1 - clearance, y0 + clearance, y1 - clearance);
        if lo_x >= hi_x || lo_y >= hi_y {
            return None;
        }
        (0..tries).find_map(|_| {
            let p = [rng.random_range(lo_x..hi_x), rng.random_range(lo_y..hi_y)];
            (self.clearance(p) >= clearance).then_some(p)
        })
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

/// An occupancy grid of the positions a robot of some radius can occupy, with connected
/// components, for the reachability check.
///
/// Cells have side h = radius / 2; a cell is free when the clearance at its centre is at least
/// radius + h/√2, which (clearance being 1-Lipschitz) keeps the whole straight move between two
/// 4-adjacent free centres collision-free. The check is therefore conservative: a passage
/// narrower than about 2·radius + 2h may be judged closed.
#[derive(Debug, Clone)]
pub(crate) struct FreeGrid {
    g: GridGeometry,
    /// Component label per cell (0 = blocked).
    label: Vec<u32>,
}

impl FreeGrid {
    pub(crate) fn new(arena: &Arena, radius: f64) -> Self {
        let g = GridGeometry::new(arena, radius);
        let nx = g.nx;
        let mut label: Vec<u32> =
            (0..g.nx * g.ny).map(|k| u32::from(arena.clearance(g.center(k)) >= g.need) * u32::MAX).collect();
        // Flood fill: label free cells (marked u32::MAX) by component, from 1.
        let mut next = 1;
        let mut stack = Vec::new();
        for seed in 0..label.len() {
            if label[seed] != u32::MAX {
                continue;
            }
            label[seed] = next;
            stack.push(seed);
            while let Some(k) = stack.pop() {
                let (i, j) = (k % nx, k / nx);
                let mut visit = |n: usize| {
                    if label[n] == u32::MAX {
                        label[n] = next;
                        stack.push(n);
                    }
                };
                if i > 0 {
                    visit(k - 1);
                }
                if i + 1 < nx {
                    visit(k + 1);
                }
                if j > 0 {
                    visit(k - nx);
                }
                if j + 1 < g.ny {
                    visit(k + nx);
                }
            }
            next += 1;
        }
        Self { g, label }
    }

    /// Number of cells.
    pub(crate) fn cells(&self) -> usize {
        self.label.len()
    }

    /// Whether any cell is free.
    pub(crate) fn any_free(&self) -> bool {
        self.label.iter().any(|&l| l != 0)
    }

    /// Whether `a` and `b` (each clear for the robot) are joined through free cells.
    pub(crate) fn connected(&self, a: Vec2, b: Vec2) -> bool {
        let labels = |p: Vec2| self.g.near(p).map(|k| k.map(|k| self.label[k]).filter(|&l| l != 0));
        let (la, lb) = (labels(a), labels(b));
        la.iter().flatten().any(|l| lb.contains(&Some(*l)))
    }
}

/// Whether `b` can be reached from `a` through the free cells of a [`FreeGrid`] of `arena`,
/// found by a depth-first search that tries the neighbour nearest to `b` first and works out
/// each cell's clearance only when it is visited — a few dozen cells in an open arena, so
/// checking a fresh procedural layout costs microseconds.
pub(crate) fn reachable(arena: &Arena, radius: f64, a: Vec2, b: Vec2) -> bool {
    let g = GridGeometry::new(arena, radius);
    // 0 unseen, 1 free (seen), 2 blocked.
    let mut cell = vec![0u8; g.nx * g.ny];
    // Whether cell k is free and seen for the first time.
    let open = |k: usize, cell: &mut [u8]| {
        if cell[k] != 0 {
            return false;
        }
        let free = arena.clearance(g.center(k)) >= g.need;
        cell[k] = if free { 1 } else { 2 };
        free
    };
    let targets = g.near(b);
    let to_goal = |k: usize| {
        let c = g.center(k);
        (c[0] - b[0]).hypot(c[1] - b[1])
    };
    let mut stack: Vec<usize> = g.near(a).into_iter().flatten().filter(|&k| open(k, &mut cell)).collect();
    while let Some(k) = stack.pop() {
        if targets.contains(&Some(k)) {
            return true;
        }
        let (i, j) = (k % g.nx, k / g.nx);
        let mut next: [Option<usize>; 4] = [
            (i > 0).then(|| k - 1),
            (i + 1 < g.nx).then(|| k + 1),
            (j > 0).then(|| k - g.nx),
            (j + 1 < g.ny).then(|| k + g.nx),
        ];
        // Push the farthest from the goal first, so the nearest is explored next.
        next.sort_by(|p, q| {
            let d = |n: &Option<usize>| n.map_or(f64::INFINITY, to_goal);
            d(q).total_cmp(&d(p))
        });
        for n in next.into_iter().flatten() {
            if open(n, &mut cell) {
                stack.push(n);
            }
        }
    }
    false
}

/// The cell layout shared by [`FreeGrid`] and [`reachable`].
#[derive(Debug, Clone, Copy)]
struct GridGeometry {
    origin: Vec2,
    h: f64,
    nx: usize,
    ny: usize,
    /// Least clearance of a free cell's centre.
    need: f64,
}

impl GridGeometry {
    fn new(arena: &Arena, radius: f64) -> Self {
        let [x0, y0, x1, y1] = arena.bounds;
        // At most ~200 × 200 cells whatever the arena's size.
        let h = (0.5 * radius).max((x1 - x0).max(y1 - y0) / 200.0);
        let nx = (((x1 - x0) / h).floor() as usize).max(1);
        let ny = (((y1 - y0) / h).floor() as usize).max(1);
        let need = radius + h * std::f64::consts::FRAC_1_SQRT_2;
        let origin = [x0 + 0.5 * (x1 - x0 - (nx - 1) as f64 * h), y0 + 0.5 * (y1 - y0 - (ny - 1) as f64 * h)];
        Self { origin, h, nx, ny, need }
    }

    fn center(&self, k: usize) -> Vec2 {
        [self.origin[0] + (k % self.nx) as f64 * self.h, self.origin[1] + (k / self.nx) as f64 * self.h]
    }

    /// The cells whose centres lie within h of `p`.
    fn near(&self, p: Vec2) -> [Option<usize>; 9] {
        let fi = (p[0] - self.origin[0]) / self.h;
        let fj = (p[1] - self.origin[1]) / self.h;
        let (ci, cj) = (fi.round() as i64, fj.round() as i64);
        let mut out = [None; 9];
        let mut n = 0;
        for dj in -1..=1 {
            for di in -1..=1 {
                let (i, j) = (ci + di, cj + dj);
                if i < 0 || j < 0 || i >= self.nx as i64 || j >= self.ny as i64 {
                    continue;
                }
                let (dx, dy) = (i as f64 - fi, j as f64 - fj);
                if dx * dx + dy * dy <= 1.0 {
                    out[n] = Some(j as usize * self.nx + i as usize);
                    n += 1;
                }
            }
        }
        out
    }
}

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
    pub fn validate(&self) -> Result<(), String> {
        let range_ok = |r: Vec2| r.iter().all(|v| v.is_finite() && *v > 0.0) && r[0] <= r[1];
        if !self.size.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(format!("generator.size {:?} must be positive", self.size));
        }
        if !(0.0..=1.0).contains(&self.circle_fraction) {
            return Err(format!("generator.circle_fraction {} must lie in [0, 1]", self.circle_fraction));
        }
        if !range_ok(self.circle_radius) || !range_ok(self.rect_side) {
            return Err(
                "generator.circle_radius and generator.rect_side must be [min, max] with 0 < min ≤ max"
                    .into(),
            );
        }
        if !(self.clearance.is_finite() && self.clearance >= 0.0) {
            return Err(format!("generator.clearance {} must be finite and ≥ 0", self.clearance));
        }
        if self.obstacles > 10_000 {
            return Err(format!("generator.obstacles = {} is too many (at most 10000)", self.obstacles));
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

#[cfg(test)]
mod tests {
    use super::*;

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
