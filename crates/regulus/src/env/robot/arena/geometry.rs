//! The arena's geometry: obstacles as circles and edge segments, exact ray casting, signed
//! clearance, collision tests and free-space sampling.

use super::{named_map_spec, ArenaError, FreeGrid, MapSpec, ObstacleSpec, Vec2};
use rand::Rng;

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
    pub(super) fn new(center: Vec2, size: Vec2, angle: f64, index: usize) -> Self {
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
    pub(super) fn signed_distance(&self, p: Vec2) -> f64 {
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

    /// Loads a named map (one of [`super::NAMED_MAPS`]).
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
