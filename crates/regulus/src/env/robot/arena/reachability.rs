//! Whether a robot of some radius can drive from one point to another: an occupancy grid of
//! the positions it can take, with connected components.

use super::{Arena, Vec2};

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
        let [x0, y0, x1, y1] = arena.bounds();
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
