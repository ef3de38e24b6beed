//! The slides' "Value Iteration: Effect of noise and γ", swept: which exit the optimal policy
//! of a gridworld prefers from its start, and whether its path risks the negative exits, over
//! a grid of noise ∈ [0, 0.5] and γ ∈ (0, 1).
//!
//! The slides' own 4 × 4 map has one positive exit, so it cannot show a preference between a
//! close and a distant one. The sweep runs on the classic "bridge/cliff" layout instead
//! ([`DISCOUNT_GRID_MAP`], from Berkeley's CS188 gridworld): a close +1 and a distant +10, with
//! two routes to each, one along a row of −10 exits (the cliff) and one around it.
//!
//! The behaviour is read off the optimal policy's *intended* path from the start: follow the
//! greedy action's move (the one it makes with probability 1 − noise) until an exit, a cell
//! seen before (the policy avoids every exit) or a blocked move. The path *risks* the negative
//! exits when a cell of it after the start borders one (a slip there can end in it) or it ends
//! in one.

use super::StudyError;
use crate::mdp::gridworld::{Cell, Gridworld, GridworldConfig};
use crate::mdp::value_iteration::{value_iteration, ValueIterationConfig};
use serde::Serialize;
use std::fmt::Write as _;

/// The bridge/cliff gridworld, top row first: the start `S`, a close `+1`, a distant `+10`
/// and a bottom row of `-10` exits.
pub const DISCOUNT_GRID_MAP: &str = "\
.   .   .   .   .
.   #   .   .   .
.   #   +1  #   +10
S   .   .   .   .
-10 -10 -10 -10 -10
";

/// Which exit the intended path reaches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub enum Exit {
    /// The positive exit nearest the start.
    Close,
    /// A farther positive exit.
    Distant,
    /// A negative exit.
    Negative,
    /// None: the path loops or is blocked (the policy keeps away from every exit).
    None,
}

/// What the optimal policy does from the start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct Behaviour {
    /// The exit its intended path reaches.
    pub exit: Exit,
    /// Whether that path borders (or ends in) a negative exit.
    pub risky: bool,
}

impl Behaviour {
    /// Words for tables and legends, e.g. "distant +, risks −".
    pub fn describe(&self) -> String {
        let exit = match self.exit {
            Exit::Close => "close +",
            Exit::Distant => "distant +",
            Exit::Negative => "a − exit",
            Exit::None => "no exit",
        };
        format!("{exit}, {}", if self.risky { "risks −" } else { "avoids −" })
    }
}

/// A level of the slides' table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Level {
    /// Noise ≤ 0.1, or γ ≤ 0.5.
    Low,
    /// Noise ≥ 0.3, or γ ≥ 0.8.
    High,
}

impl Level {
    /// Whether `value` is at this level, given the low level's largest and the high level's
    /// smallest value.
    fn holds(self, value: f64, low_max: f64, high_min: f64) -> bool {
        match self {
            Level::Low => value <= low_max + 1e-12,
            Level::High => value >= high_min - 1e-12,
        }
    }
}

/// One row of the slides' table, as the slides state it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SlidesRow {
    /// Noise level.
    pub noise: Level,
    /// γ level.
    pub gamma: Level,
    /// The slides' words.
    pub claim: &'static str,
    /// The behaviour the words describe.
    pub behaviour: Behaviour,
}

/// The slides' four rows, in their order.
pub const SLIDES_ROWS: [SlidesRow; 4] = [
    SlidesRow {
        noise: Level::Low,
        gamma: Level::High,
        claim: "Prefer to find the closest positive exit, while avoiding negative exits.",
        behaviour: Behaviour { exit: Exit::Close, risky: false },
    },
    SlidesRow {
        noise: Level::High,
        gamma: Level::High,
        claim: "Prefer distant positive; Risk being close to negative.",
        behaviour: Behaviour { exit: Exit::Distant, risky: true },
    },
    SlidesRow {
        noise: Level::Low,
        gamma: Level::Low,
        claim: "Prefer distant positive; Avoid negative.",
        behaviour: Behaviour { exit: Exit::Distant, risky: false },
    },
    SlidesRow {
        noise: Level::High,
        gamma: Level::Low,
        claim: "Prefer close exit; Risk negative.",
        behaviour: Behaviour { exit: Exit::Close, risky: true },
    },
];

/// The sweep's settings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NoiseGammaConfig {
    /// The gridworld map (its `S` is where the behaviour is read).
    pub map: String,
    /// Reward of every move.
    pub living_reward: f64,
    /// The noise values.
    pub noises: Vec<f64>,
    /// The γ values (each in (0, 1)).
    pub gammas: Vec<f64>,
}

impl Default for NoiseGammaConfig {
    /// [`DISCOUNT_GRID_MAP`], living reward 0, noise 0, 0.025, …, 0.5 and γ 0.05, 0.1, …,
    /// 0.95, 0.99.
    fn default() -> Self {
        let mut gammas: Vec<f64> = (1..=19).map(|k| k as f64 / 20.0).collect();
        gammas.push(0.99);
        Self {
            map: DISCOUNT_GRID_MAP.to_string(),
            living_reward: 0.0,
            noises: (0..=20).map(|k| k as f64 / 40.0).collect(),
            gammas,
        }
    }
}

/// One point of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Point {
    /// Its noise.
    pub noise: f64,
    /// Its γ.
    pub gamma: f64,
    /// What the optimal policy does.
    pub behaviour: Behaviour,
    /// The intended path, (row, column) cells from the start.
    pub path: Vec<(usize, usize)>,
    /// V*(start).
    pub start_value: f64,
}

/// A row of the slides' table next to what the sweep shows in that quadrant.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RowVerdict {
    /// The slides' row.
    pub row: SlidesRow,
    /// The most common behaviour among the sweep's points of the quadrant.
    pub observed: Behaviour,
    /// Its share of those points.
    pub share: f64,
    /// The points in the quadrant.
    pub points: usize,
    /// The observed behaviour is the one the slides state.
    pub agrees: bool,
}

/// The sweep and its verdicts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NoiseGamma {
    /// Every point, noise-major.
    pub points: Vec<Point>,
    /// The slides' rows in their order.
    pub rows: Vec<RowVerdict>,
}

/// Solves the gridworld by value iteration at every (noise, γ) of `config` and reads each
/// optimal policy's behaviour.
pub fn run(config: &NoiseGammaConfig) -> Result<NoiseGamma, StudyError> {
    if config.noises.is_empty() || config.gammas.is_empty() {
        return Err(StudyError::Config("the sweep needs at least one noise and one γ".into()));
    }
    if let Some(g) = config.gammas.iter().find(|g| !(**g > 0.0 && **g < 1.0)) {
        return Err(StudyError::Config(format!("γ = {g} is outside (0, 1); value iteration needs γ < 1")));
    }
    let mut points = Vec::with_capacity(config.noises.len() * config.gammas.len());
    for &noise in &config.noises {
        for &gamma in &config.gammas {
            let grid = Gridworld::new(&GridworldConfig {
                map: config.map.clone(),
                noise,
                gamma,
                living_reward: config.living_reward,
                ..GridworldConfig::default()
            })?;
            let solved = value_iteration(grid.mdp(), &ValueIterationConfig::default())?;
            let (behaviour, path) = behaviour_of(&grid, &solved.solution.policy)?;
            let start = grid.mdp().start().unwrap_or(0);
            points.push(Point { noise, gamma, behaviour, path, start_value: solved.solution.values[start] });
        }
    }
    let rows = SLIDES_ROWS.iter().map(|row| verdict(row, &points)).collect();
    Ok(NoiseGamma { points, rows })
}

/// The behaviour of `policy` from the start, and its intended path.
fn behaviour_of(
    grid: &Gridworld,
    policy: &[Option<usize>],
) -> Result<(Behaviour, Vec<(usize, usize)>), StudyError> {
    let mdp = grid.mdp();
    let start = mdp.start().ok_or_else(|| StudyError::Config("the map has no start cell `S`".into()))?;
    let mut cell = grid.cell_of(start).expect("the start is a cell");
    // The positive exit nearest the start (Manhattan distance) is the close one.
    let positives: Vec<((usize, usize), f64)> = (0..grid.rows())
        .flat_map(|r| (0..grid.cols()).map(move |c| (r, c)))
        .filter_map(|(r, c)| match grid.cell(r, c) {
            Cell::Exit(v) if v > 0.0 => Some(((r, c), v)),
            _ => None,
        })
        .collect();
    let distance = |a: (usize, usize), b: (usize, usize)| a.0.abs_diff(b.0) + a.1.abs_diff(b.1);
    let close = positives.iter().min_by_key(|(p, _)| distance(*p, cell)).map(|(p, _)| *p);
    let borders_negative = |(r, c): (usize, usize)| {
        let near = [(r.wrapping_sub(1), c), (r + 1, c), (r, c.wrapping_sub(1)), (r, c + 1)];
        near.iter().any(|&(nr, nc)| {
            nr < grid.rows() && nc < grid.cols() && matches!(grid.cell(nr, nc), Cell::Exit(v) if v < 0.0)
        })
    };
    let mut path = vec![cell];
    // The start counts for nothing: the route chosen from it is what risks or avoids.
    let mut risky = false;
    loop {
        if let Cell::Exit(v) = grid.cell(cell.0, cell.1) {
            let exit = if v < 0.0 {
                Exit::Negative
            } else if Some(cell) == close {
                Exit::Close
            } else {
                Exit::Distant
            };
            return Ok((Behaviour { exit, risky: risky || v < 0.0 }, path));
        }
        let state = grid.state_at(cell.0, cell.1).expect("a free cell is a state");
        let Some(action) = policy[state] else { break };
        let (dr, dc) = match mdp.action_name(state, action) {
            "up" => (-1, 0),
            "down" => (1, 0),
            "left" => (0, -1),
            "right" => (0, 1),
            _ => break,
        };
        let (nr, nc) = (cell.0 as isize + dr, cell.1 as isize + dc);
        let inside = nr >= 0 && nc >= 0 && (nr as usize) < grid.rows() && (nc as usize) < grid.cols();
        if !inside || grid.cell(nr as usize, nc as usize) == Cell::Obstacle {
            break;
        }
        cell = (nr as usize, nc as usize);
        if path.contains(&cell) {
            break;
        }
        path.push(cell);
        risky |= borders_negative(cell);
    }
    Ok((Behaviour { exit: Exit::None, risky }, path))
}

impl SlidesRow {
    /// Whether `point` is in this row's quadrant: low noise ≤ 0.1, high ≥ 0.3; low γ ≤ 0.5,
    /// high ≥ 0.8.
    pub fn covers(&self, point: &Point) -> bool {
        self.noise.holds(point.noise, 0.1, 0.3) && self.gamma.holds(point.gamma, 0.5, 0.8)
    }
}

/// The most common behaviour in `row`'s quadrant (ties: the first in [`Behaviour`]'s order).
fn verdict(row: &SlidesRow, points: &[Point]) -> RowVerdict {
    let inside: Vec<&Point> = points.iter().filter(|p| row.covers(p)).collect();
    let mut counts: Vec<(Behaviour, usize)> = Vec::new();
    for p in &inside {
        match counts.iter_mut().find(|(b, _)| *b == p.behaviour) {
            Some((_, n)) => *n += 1,
            None => counts.push((p.behaviour, 1)),
        }
    }
    counts.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let (observed, n) = counts.first().copied().unwrap_or((Behaviour { exit: Exit::None, risky: false }, 0));
    RowVerdict {
        row: *row,
        observed,
        share: if inside.is_empty() { 0.0 } else { n as f64 / inside.len() as f64 },
        points: inside.len(),
        agrees: !inside.is_empty() && observed == row.behaviour,
    }
}

impl NoiseGamma {
    /// `noise,gamma,exit,risky,start_value,path` per point.
    pub fn csv(&self) -> String {
        let mut s = String::from("noise,gamma,exit,risky,start_value,path\n");
        for p in &self.points {
            let path: Vec<String> = p.path.iter().map(|(r, c)| format!("{r}:{c}")).collect();
            let _ = writeln!(
                s,
                "{},{},{:?},{},{},{}",
                p.noise,
                p.gamma,
                p.behaviour.exit,
                p.behaviour.risky,
                p.start_value,
                path.join(" ")
            );
        }
        s
    }

    /// The slides' rows next to the sweep, as a markdown table.
    pub fn table(&self) -> String {
        let mut s = String::from(
            "| noise | γ | the slides | the slides' behaviour | the sweep (share of the quadrant) | verdict |\n|---|---|---|---|---|---|\n",
        );
        for v in &self.rows {
            let _ = writeln!(
                s,
                "| {:?} | {:?} | {} | {} | {} ({:.0} % of {}) | {} |",
                v.row.noise,
                v.row.gamma,
                v.row.claim,
                v.row.behaviour.describe(),
                v.observed.describe(),
                100.0 * v.share,
                v.points,
                if v.agrees { "agrees" } else { "disagrees" }
            );
        }
        s
    }

    /// The distinct behaviours of the sweep, in [`Behaviour`]'s order (the phase diagram's
    /// legend).
    pub fn behaviours(&self) -> Vec<Behaviour> {
        let mut all: Vec<Behaviour> = self.points.iter().map(|p| p.behaviour).collect();
        all.sort();
        all.dedup();
        all
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(result: &NoiseGamma, noise: f64, gamma: f64) -> Behaviour {
        let p = result
            .points
            .iter()
            .find(|p| (p.noise - noise).abs() < 1e-9 && (p.gamma - gamma).abs() < 1e-9)
            .expect("a swept point");
        p.behaviour
    }

    /// CS188's answers for this layout (question 3 of its MDP project): low γ without noise
    /// takes the close exit along the cliff, with noise around it; high γ goes for the
    /// distant exit, along the cliff without noise and around it with noise.
    #[test]
    fn the_bridge_layout_shows_the_four_classic_behaviours() {
        let config = NoiseGammaConfig {
            noises: vec![0.0, 0.2],
            gammas: vec![0.3, 0.9],
            ..NoiseGammaConfig::default()
        };
        let r = run(&config).unwrap();
        assert_eq!(at(&r, 0.0, 0.3), Behaviour { exit: Exit::Close, risky: true });
        assert_eq!(at(&r, 0.2, 0.3), Behaviour { exit: Exit::Close, risky: false });
        assert_eq!(at(&r, 0.0, 0.9), Behaviour { exit: Exit::Distant, risky: true });
        assert_eq!(at(&r, 0.2, 0.9), Behaviour { exit: Exit::Distant, risky: false });
    }

    #[test]
    fn a_gamma_of_one_is_refused_with_the_reason() {
        let config = NoiseGammaConfig { gammas: vec![1.0], ..NoiseGammaConfig::default() };
        assert!(run(&config).unwrap_err().to_string().contains("γ < 1"));
    }
}
