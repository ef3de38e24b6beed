//! Deterministic graph MDPs from an adjacency matrix (thesis §3.1).
//!
//! "Each entry m_ij is the reward for transitioning from state i to state j, and if the entry is
//! 0, then there is no connection between node i and node j." Node i's actions are its outgoing
//! edges in column order: action k of node i follows the k-th non-zero entry of row i, with
//! probability 1, paying that entry. (So an edge cannot pay exactly 0; use a tiny reward.)
//!
//! | | |
//! |---|---|
//! | states | the nodes 0..n |
//! | actions | one per outgoing edge, named `to j` (or `to NAME` with node names) |
//! | transitions | deterministic: the edge's head |
//! | reward | m_ij |
//! | start | `start` (default node 0) |
//! | termination | on reaching a terminal node; default: every node without outgoing edges. A terminal node's own edges are ignored |
//!
//! ## Files
//! * CSV: one row of the matrix per line, comma-separated. Lines starting with `#` are comments,
//!   except directives `# start = 0`, `# terminal = 15` (a comma-separated list), and
//!   `# gamma = 0.9`.
//! * TOML: `matrix = [[...], ...]`, optional `start`, `terminal`, `gamma`, `names`
//!   ([`GraphConfig`]).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::model::{ActionSpec, StateSpec, Transition};
use super::{Mdp, MdpError, Solution};

/// A graph MDP's description, as read from TOML.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraphConfig {
    /// The square adjacency matrix: `matrix[i][j]` is the reward of edge i → j, 0 = no edge.
    pub matrix: Vec<Vec<f64>>,
    /// The start node. Default 0.
    #[serde(default)]
    pub start: Option<usize>,
    /// The terminal nodes. Default: the nodes with no outgoing edge.
    #[serde(default)]
    pub terminal: Option<Vec<usize>>,
    /// Discount factor γ in `[0, 1)`. Default 0.9.
    #[serde(default = "default_gamma")]
    pub gamma: f64,
    /// Optional node names (one per node), used in action names and output.
    #[serde(default)]
    pub names: Option<Vec<String>>,
}

fn default_gamma() -> f64 {
    0.9
}

/// A graph MDP: the matrix, its nodes' roles and the MDP built from it.
#[derive(Clone, Debug)]
pub struct GraphMdp {
    matrix: Vec<Vec<f64>>,
    names: Vec<String>,
    successors: Vec<Vec<usize>>,
    terminal: Vec<bool>,
    mdp: Mdp,
}

impl GraphMdp {
    /// Validates the description and builds the MDP.
    pub fn new(config: &GraphConfig) -> Result<Self, MdpError> {
        let n = config.matrix.len();
        if n == 0 {
            return Err(MdpError::Graph("the adjacency matrix is empty: give one row per node".into()));
        }
        for (i, row) in config.matrix.iter().enumerate() {
            if row.len() != n {
                return Err(MdpError::Graph(format!(
                    "row {i} of the adjacency matrix has {} entries but there are {n} rows: the matrix must be square (n × n for n nodes)",
                    row.len()
                )));
            }
            if let Some(j) = row.iter().position(|x| !x.is_finite()) {
                return Err(MdpError::Graph(format!(
                    "entry ({i}, {j}) of the adjacency matrix is {}: rewards must be finite numbers",
                    row[j]
                )));
            }
        }
        let names: Vec<String> = match &config.names {
            Some(names) if names.len() != n => {
                return Err(MdpError::Graph(format!(
                    "{} names for {n} nodes: give one name per node or none",
                    names.len()
                )))
            }
            Some(names) => names.clone(),
            None => (0..n).map(|i| i.to_string()).collect(),
        };
        let out_edges: Vec<Vec<usize>> =
            config.matrix.iter().map(|row| (0..n).filter(|&j| row[j] != 0.0).collect()).collect();

        let mut terminal = vec![false; n];
        match &config.terminal {
            Some(list) => {
                for &t in list {
                    if t >= n {
                        return Err(MdpError::Graph(format!(
                            "terminal node {t} does not exist: nodes are 0..{}",
                            n - 1
                        )));
                    }
                    terminal[t] = true;
                }
            }
            None => {
                for i in 0..n {
                    terminal[i] = out_edges[i].is_empty();
                }
            }
        }
        if let Some(i) = (0..n).find(|&i| !terminal[i] && out_edges[i].is_empty()) {
            return Err(MdpError::Graph(format!(
                "node {i} has no outgoing edge but is not terminal: add it to the terminal nodes or give it an edge"
            )));
        }
        if !terminal.iter().any(|&t| t) {
            return Err(MdpError::Graph(
                "no terminal node: name one with `terminal` (every episode must be able to end)".into(),
            ));
        }

        let specs = (0..n)
            .map(|i| StateSpec {
                name: names[i].clone(),
                terminal: terminal[i],
                actions: if terminal[i] {
                    Vec::new()
                } else {
                    out_edges[i]
                        .iter()
                        .map(|&j| ActionSpec {
                            name: format!("to {}", names[j]),
                            transitions: vec![Transition::new(j, 1.0, config.matrix[i][j])],
                        })
                        .collect()
                },
            })
            .collect();
        let start = config.start.unwrap_or(0);
        let mdp = Mdp::new(specs, config.gamma)?.with_start(start)?;
        let successors =
            (0..n).map(|i| if terminal[i] { Vec::new() } else { out_edges[i].clone() }).collect();
        Ok(Self { matrix: config.matrix.clone(), names, successors, terminal, mdp })
    }

    /// Reads a CSV matrix with optional `# start = …`, `# terminal = …`, `# gamma = …`
    /// directives (see the module docs).
    pub fn from_csv_str(text: &str) -> Result<Self, MdpError> {
        let mut config = GraphConfig {
            matrix: Vec::new(),
            start: None,
            terminal: None,
            gamma: default_gamma(),
            names: None,
        };
        for (ln, line) in text.lines().enumerate() {
            let line_no = ln + 1;
            let line = line.trim();
            if line.is_empty() {
                continue;
            }
            if let Some(comment) = line.strip_prefix('#') {
                parse_directive(comment, line_no, &mut config)?;
                continue;
            }
            let mut fields: Vec<&str> = line.split(',').map(str::trim).collect();
            if fields.len() > 1 && fields.last() == Some(&"") {
                fields.pop(); // a trailing comma
            }
            let row = fields
                .iter()
                .enumerate()
                .map(|(c, f)| {
                    f.parse::<f64>().map_err(|_| MdpError::Csv {
                        line: line_no,
                        col: c + 1,
                        message: format!(
                            "{f:?} is not a number: every cell is the reward of an edge, or 0 for no edge"
                        ),
                    })
                })
                .collect::<Result<Vec<f64>, _>>()?;
            config.matrix.push(row);
        }
        Self::new(&config)
    }

    /// Reads a [`GraphConfig`] from TOML.
    pub fn from_toml_str(text: &str) -> Result<Self, MdpError> {
        let config: GraphConfig = toml::from_str(text).map_err(|e| {
            MdpError::Toml(format!("{e}\n(a graph file has the keys matrix, start, terminal, gamma, names)"))
        })?;
        Self::new(&config)
    }

    /// Reads a `.csv` or `.toml` file.
    pub fn from_path(path: &Path) -> Result<Self, MdpError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| MdpError::Io { path: path.to_path_buf(), source })?;
        match path.extension().and_then(|e| e.to_str()) {
            Some("csv") => Self::from_csv_str(&text),
            Some("toml") => Self::from_toml_str(&text),
            _ => Err(MdpError::Graph(format!(
                "{}: unknown file type; a graph MDP is a .csv or .toml file",
                path.display()
            ))),
        }
    }

    /// The MDP.
    pub fn mdp(&self) -> &Mdp {
        &self.mdp
    }

    /// Consumes the graph, keeping the MDP.
    pub fn into_mdp(self) -> Mdp {
        self.mdp
    }

    /// The same graph with another discount factor.
    pub fn with_gamma(mut self, gamma: f64) -> Result<Self, MdpError> {
        self.mdp = self.mdp.with_gamma(gamma)?;
        Ok(self)
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.matrix.len()
    }

    /// The adjacency matrix.
    pub fn matrix(&self) -> &[Vec<f64>] {
        &self.matrix
    }

    /// The start node.
    pub fn start(&self) -> usize {
        self.mdp.start().expect("a graph MDP always has a start")
    }

    /// Whether a node is terminal.
    pub fn is_terminal(&self, node: usize) -> bool {
        self.terminal[node]
    }

    /// The heads of node's edges in action order (empty for a terminal node).
    pub fn successors(&self, node: usize) -> &[usize] {
        &self.successors[node]
    }

    /// A node's name.
    pub fn name(&self, node: usize) -> &str {
        &self.names[node]
    }

    /// The path π traces from the start until a terminal node (at most n steps, so a policy
    /// that cycles returns a path that ends where the cycle closes).
    pub fn greedy_path(&self, solution: &Solution) -> Vec<usize> {
        let mut path = vec![self.start()];
        let mut node = self.start();
        for _ in 0..self.n_nodes() {
            let Some(a) = solution.policy[node] else {
                break;
            };
            node = self.successors[node][a];
            let seen = path.contains(&node);
            path.push(node);
            if seen {
                break;
            }
        }
        path
    }
}

fn parse_directive(comment: &str, line: usize, config: &mut GraphConfig) -> Result<(), MdpError> {
    let Some((key, value)) = comment.split_once(['=', ':']) else {
        return Ok(());
    };
    let bad =
        |what: &str| MdpError::Csv { line, col: 1, message: format!("cannot read {value:?} as {what}") };
    let value = value.trim();
    match key.trim() {
        "start" => config.start = Some(value.parse().map_err(|_| bad("a node index"))?),
        "terminal" => {
            config.terminal = Some(
                value
                    .split(',')
                    .map(|t| t.trim().parse().map_err(|_| bad("a comma-separated list of node indices")))
                    .collect::<Result<_, _>>()?,
            )
        }
        "gamma" => config.gamma = value.parse().map_err(|_| bad("a number"))?,
        _ => {}
    }
    Ok(())
}
