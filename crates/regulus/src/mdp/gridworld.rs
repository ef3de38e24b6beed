//! The slides' gridworld ("Example: MDP"), configurable and read from a text map.
//!
//! The slides' grid is 4 columns × 4 rows, S = {(i, j) | i, j ∈ [0, 3]}, with obstacles at
//! (row 1, col 1) and (row 2, col 1), the +1 exit at (row 3, col 3) and the −1 exit at
//! (row 2, col 3), rows counted from the bottom as the slides draw them ([`SLIDES_MAP`]).
//!
//! | | |
//! |---|---|
//! | states | every non-obstacle cell, row-major from the top-left, then one terminal "done" state |
//! | actions | a free cell: `up`, `down`, `left`, `right`; an exit cell: `exit` only |
//! | transitions | the intended move with probability 1 − noise, each orthogonal move with noise/2; a move into an obstacle or off the grid stays put; `exit` goes to "done" |
//! | reward | `living_reward` (default 0) for every move; an exit's reward for `exit` |
//! | start | the `S` cell (if the map has one) |
//! | termination | on reaching "done", i.e. after taking `exit` |
//! | defaults | noise 0.2, γ = 0.9, living reward 0, `+` pays +1 and `-` pays −1 |
//!
//! Because an exit cell pays its reward through the "exit" action, the exits are worth +1 and
//! −1 after the first sweep of value iteration, exactly as in the slides' tables.
//!
//! ## Map format
//! One text line per grid row, top row first. Cells are single characters: `.` free, `#`
//! obstacle, `S` start (a free cell), `+` / `-` exits paying `positive_exit_reward` /
//! `negative_exit_reward`. If any line contains whitespace the map is read as
//! whitespace-separated tokens instead, and a token that is a number (`+10`, `-0.5`) is an exit
//! paying that number. Blank lines are ignored.

use serde::{Deserialize, Serialize};

use super::model::{ActionSpec, StateSpec, Transition};
use super::{Mdp, MdpError, Solution};

/// The slides' layout, top row first: row 3 of the slides is the first line.
pub const SLIDES_MAP: &str = "\
...+
.#.-
.#..
S...
";

/// A gridworld's parameters; every field has the slides' value as its default, so a TOML preset
/// only names what it changes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GridworldConfig {
    /// The layout (see the module docs). Default: [`SLIDES_MAP`].
    pub map: String,
    /// Probability of not moving as intended, split evenly between the two orthogonal moves;
    /// in `[0, 1]`. Default 0.2.
    pub noise: f64,
    /// Discount factor γ in `[0, 1)`. Default 0.9.
    pub gamma: f64,
    /// Reward of every move (not of `exit`). Default 0.
    pub living_reward: f64,
    /// Reward of a `+` exit. Default +1.
    pub positive_exit_reward: f64,
    /// Reward of a `-` exit. Default −1.
    pub negative_exit_reward: f64,
}

impl Default for GridworldConfig {
    fn default() -> Self {
        Self {
            map: SLIDES_MAP.to_string(),
            noise: 0.2,
            gamma: 0.9,
            living_reward: 0.0,
            positive_exit_reward: 1.0,
            negative_exit_reward: -1.0,
        }
    }
}

/// What a grid cell is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cell {
    /// A free cell (the start cell included).
    Free,
    /// An obstacle: not a state; moving into it stays put.
    Obstacle,
    /// An exit whose only action pays this reward and ends the episode.
    Exit(f64),
}

/// The four moves of a free cell, in the slides' order A = {UP, DOWN, LEFT, RIGHT}.
const MOVES: [(&str, isize, isize); 4] = [("up", -1, 0), ("down", 1, 0), ("left", 0, -1), ("right", 0, 1)];

/// The name of the only action of an exit cell.
pub const EXIT_ACTION: &str = "exit";

/// A gridworld: its layout and the finite MDP built from it.
#[derive(Clone, Debug)]
pub struct Gridworld {
    config: GridworldConfig,
    rows: usize,
    cols: usize,
    cells: Vec<Cell>,
    state_of_cell: Vec<Option<usize>>,
    cell_of_state: Vec<(usize, usize)>,
    done: usize,
    mdp: Mdp,
}

impl Gridworld {
    /// Parses the map and builds the MDP; refuses noise outside `[0, 1]`, γ outside `[0, 1)`,
    /// non-finite rewards and malformed maps.
    pub fn new(config: &GridworldConfig) -> Result<Self, MdpError> {
        if !(config.noise.is_finite() && (0.0..=1.0).contains(&config.noise)) {
            return Err(MdpError::InvalidParameter {
                name: "noise",
                value: config.noise,
                expected: "the noise is a probability: use a number in [0, 1] (the slides use 0.2)",
            });
        }
        for (name, value) in [
            ("living_reward", config.living_reward),
            ("positive_exit_reward", config.positive_exit_reward),
            ("negative_exit_reward", config.negative_exit_reward),
        ] {
            if !value.is_finite() {
                return Err(MdpError::InvalidParameter {
                    name,
                    value,
                    expected: "rewards must be finite numbers",
                });
            }
        }
        let (rows, cols, cells, start_cell) = parse_map(config)?;

        // Number the states: non-obstacle cells row-major, then "done".
        let mut state_of_cell = vec![None; rows * cols];
        let mut cell_of_state = Vec::new();
        for r in 0..rows {
            for c in 0..cols {
                if cells[r * cols + c] != Cell::Obstacle {
                    state_of_cell[r * cols + c] = Some(cell_of_state.len());
                    cell_of_state.push((r, c));
                }
            }
        }
        let done = cell_of_state.len();
        if done == 0 {
            return Err(MdpError::MapShape(
                "the map has no free cell, only obstacles: mark some cells '.', 'S', '+' or '-'".into(),
            ));
        }

        let p_intended = 1.0 - config.noise;
        let p_side = config.noise / 2.0;
        let mut specs = Vec::with_capacity(done + 1);
        for &(r, c) in &cell_of_state {
            let name = cell_name(rows, r, c);
            let actions = match cells[r * cols + c] {
                Cell::Exit(reward) => vec![ActionSpec {
                    name: EXIT_ACTION.to_string(),
                    transitions: vec![Transition::new(done, 1.0, reward)],
                }],
                _ => MOVES
                    .iter()
                    .map(|&(move_name, dr, dc)| {
                        // The orthogonal moves of (dr, dc) are (dc, dr) and (−dc, −dr).
                        let outcomes = [(dr, dc, p_intended), (dc, dr, p_side), (-dc, -dr, p_side)];
                        let mut transitions: Vec<Transition> = Vec::with_capacity(3);
                        for (dr, dc, p) in outcomes {
                            if p == 0.0 {
                                continue;
                            }
                            let (nr, nc) = step(rows, cols, &cells, r, c, dr, dc);
                            let next = state_of_cell[nr * cols + nc].expect("moves land on states");
                            // Bumps can send two outcomes to the same cell; merge them so the
                            // sparse rows stay minimal.
                            match transitions.iter_mut().find(|t| t.next == next) {
                                Some(t) => t.prob += p,
                                None => transitions.push(Transition::new(next, p, config.living_reward)),
                            }
                        }
                        ActionSpec { name: move_name.to_string(), transitions }
                    })
                    .collect(),
            };
            specs.push(StateSpec { name, terminal: false, actions });
        }
        specs.push(StateSpec { name: "done".to_string(), terminal: true, actions: Vec::new() });
        let mut mdp = Mdp::new(specs, config.gamma)?;
        if let Some((r, c)) = start_cell {
            let s = state_of_cell[r * cols + c].expect("the start cell is free");
            mdp = mdp.with_start(s)?;
        }
        Ok(Self { config: config.clone(), rows, cols, cells, state_of_cell, cell_of_state, done, mdp })
    }

    /// The slides' gridworld with the slides' parameters (noise 0.2, γ = 0.9).
    pub fn slides() -> Self {
        Self::new(&GridworldConfig::default()).expect("the default gridworld is valid")
    }

    /// Reads a [`GridworldConfig`] from TOML (fields not given keep their defaults).
    pub fn from_toml_str(text: &str) -> Result<Self, MdpError> {
        let config: GridworldConfig = toml::from_str(text).map_err(|e| {
            MdpError::Toml(format!(
                "{e}\n(a gridworld file has the keys map, noise, gamma, living_reward, positive_exit_reward, negative_exit_reward)"
            ))
        })?;
        Self::new(&config)
    }

    /// The configuration it was built from.
    pub fn config(&self) -> &GridworldConfig {
        &self.config
    }

    /// The MDP.
    pub fn mdp(&self) -> &Mdp {
        &self.mdp
    }

    /// Consumes the gridworld, keeping the MDP.
    pub fn into_mdp(self) -> Mdp {
        self.mdp
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// The cell at `row` (0 = top) and `col` (0 = left).
    pub fn cell(&self, row: usize, col: usize) -> Cell {
        self.cells[row * self.cols + col]
    }

    /// The state of the cell at (`row` from the top, `col`), `None` for an obstacle.
    pub fn state_at(&self, row: usize, col: usize) -> Option<usize> {
        self.state_of_cell[row * self.cols + col]
    }

    /// The (row from the top, col) of a state, `None` for the terminal "done" state.
    pub fn cell_of(&self, state: usize) -> Option<(usize, usize)> {
        self.cell_of_state.get(state).copied()
    }

    /// The terminal state every exit leads to.
    pub fn done_state(&self) -> usize {
        self.done
    }

    /// Lays a per-state quantity out as the grid, top row first, `None` for obstacles.
    pub fn grid<T: Clone>(&self, per_state: &[T]) -> Vec<Vec<Option<T>>> {
        (0..self.rows)
            .map(|r| (0..self.cols).map(|c| self.state_at(r, c).map(|s| per_state[s].clone())).collect())
            .collect()
    }

    /// The values of a solution as a grid, top row first, `None` for obstacles.
    pub fn value_grid(&self, values: &[f64]) -> Vec<Vec<Option<f64>>> {
        self.grid(values)
    }

    /// The policy of a solution as action names on the grid, top row first, `None` for
    /// obstacles.
    pub fn policy_grid(&self, solution: &Solution) -> Vec<Vec<Option<String>>> {
        (0..self.rows)
            .map(|r| {
                (0..self.cols)
                    .map(|c| {
                        self.state_at(r, c)
                            .map(|s| solution.action_name(&self.mdp, s).unwrap_or("none").to_string())
                    })
                    .collect()
            })
            .collect()
    }
}

/// The arrow the slides draw for a move: `up` → ↑, `down` → ↓, `left` → ←, `right` → →.
pub fn arrow(action: &str) -> Option<char> {
    match action {
        "up" => Some('↑'),
        "down" => Some('↓'),
        "left" => Some('←'),
        "right" => Some('→'),
        _ => None,
    }
}

/// Slides' coordinates: (row counted from the bottom, column).
fn cell_name(rows: usize, r: usize, c: usize) -> String {
    format!("({}, {})", rows - 1 - r, c)
}

/// Where a move from (r, c) by (dr, dc) lands: off the grid or into an obstacle stays put.
fn step(
    rows: usize,
    cols: usize,
    cells: &[Cell],
    r: usize,
    c: usize,
    dr: isize,
    dc: isize,
) -> (usize, usize) {
    let nr = r as isize + dr;
    let nc = c as isize + dc;
    if nr < 0 || nc < 0 || nr >= rows as isize || nc >= cols as isize {
        return (r, c);
    }
    let (nr, nc) = (nr as usize, nc as usize);
    if cells[nr * cols + nc] == Cell::Obstacle {
        (r, c)
    } else {
        (nr, nc)
    }
}

type ParsedMap = (usize, usize, Vec<Cell>, Option<(usize, usize)>);

fn parse_map(config: &GridworldConfig) -> Result<ParsedMap, MdpError> {
    let lines: Vec<&str> = config.map.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
    if lines.is_empty() {
        return Err(MdpError::MapShape(
            "the map is empty: give one line per row, e.g. the slides' \"...+\\n.#.-\\n.#..\\nS...\"".into(),
        ));
    }
    let tokens_mode = lines.iter().any(|l| l.contains(char::is_whitespace));
    let rows_tokens: Vec<Vec<String>> = lines
        .iter()
        .map(|l| {
            if tokens_mode {
                l.split_whitespace().map(str::to_string).collect()
            } else {
                l.chars().map(|ch| ch.to_string()).collect()
            }
        })
        .collect();
    let cols = rows_tokens[0].len();
    let mut cells = Vec::with_capacity(rows_tokens.len() * cols);
    let mut start = None;
    for (r, row) in rows_tokens.iter().enumerate() {
        if row.len() != cols {
            return Err(MdpError::Map {
                row: r + 1,
                col: row.len().min(cols) + 1,
                message: format!(
                    "this row has {} cells but the first row has {cols}: every row must have the same number of cells (use '#' to fill)",
                    row.len()
                ),
            });
        }
        for (c, token) in row.iter().enumerate() {
            let cell = match token.as_str() {
                "." => Cell::Free,
                "#" => Cell::Obstacle,
                "+" => Cell::Exit(config.positive_exit_reward),
                "-" => Cell::Exit(config.negative_exit_reward),
                "S" => {
                    if let Some((r0, c0)) = start {
                        return Err(MdpError::Map {
                            row: r + 1,
                            col: c + 1,
                            message: format!(
                                "a second start 'S' (the first is at row {}, column {}): keep one",
                                r0 + 1,
                                c0 + 1
                            ),
                        });
                    }
                    start = Some((r, c));
                    Cell::Free
                }
                t => match t.parse::<f64>() {
                    Ok(x) if tokens_mode && x.is_finite() => Cell::Exit(x),
                    _ => {
                        return Err(MdpError::Map {
                            row: r + 1,
                            col: c + 1,
                            message: format!(
                                "unknown cell {t:?}: use '.' free, '#' obstacle, 'S' start, '+'/'-' exits, or (in a whitespace-separated map) a number such as +10 for an exit paying it"
                            ),
                        })
                    }
                },
            };
            cells.push(cell);
        }
    }
    Ok((rows_tokens.len(), cols, cells, start))
}
