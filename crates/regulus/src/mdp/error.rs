//! The one error type of the finite-MDP module.
//!
//! Every message names what is wrong and how to fix it, because these errors reach a person
//! through the CLI (`regulus solve`) with nothing else around them.

use std::path::PathBuf;

/// Everything that can go wrong while building, reading or solving a finite MDP.
#[derive(Debug, thiserror::Error)]
pub enum MdpError {
    /// A problem or solver request that cannot be served (an unknown file type or method, a
    /// setting that does not apply); the message says what to give instead.
    #[error("{0}")]
    Problem(String),

    /// The discount factor is outside `[0, 1)` or not a number.
    #[error("discount factor γ = {gamma} is invalid: it must be a finite number in [0, 1) (e.g. 0.9); γ = 1 is refused because the solvers' convergence guarantees need γ < 1")]
    InvalidGamma {
        /// The offending value.
        gamma: f64,
    },

    /// The MDP has no states at all.
    #[error("the MDP has no states: give at least one state")]
    NoStates,

    /// A non-terminal state has no action to take.
    #[error(
        "state {state} is not terminal but has no actions: give it at least one action or mark it terminal"
    )]
    NoActions {
        /// The state's name.
        state: String,
    },

    /// A terminal state was given actions.
    #[error("state {state} is terminal but has {count} action(s): a terminal state ends the episode, so remove its actions or do not mark it terminal")]
    TerminalWithActions {
        /// The state's name.
        state: String,
        /// How many actions it was given.
        count: usize,
    },

    /// An action has an empty list of transitions.
    #[error("action {action} of state {state} has no transitions: give it at least one (next state, probability, reward)")]
    EmptyAction {
        /// The state's name.
        state: String,
        /// The action's name.
        action: String,
    },

    /// A transition points at a state that does not exist.
    #[error("action {action} of state {state} leads to state index {next}, but the MDP has only {n_states} states (indices 0..{n_states})")]
    NextStateOutOfRange {
        /// The state's name.
        state: String,
        /// The action's name.
        action: String,
        /// The offending index.
        next: usize,
        /// The number of states.
        n_states: usize,
    },

    /// A transition probability is not a number in `[0, 1]`.
    #[error("action {action} of state {state} has transition probability {prob}: every probability must be a finite number in [0, 1]")]
    InvalidProbability {
        /// The state's name.
        state: String,
        /// The action's name.
        action: String,
        /// The offending probability.
        prob: f64,
    },

    /// The probabilities of one action do not sum to one.
    #[error("the transition probabilities of action {action} of state {state} sum to {sum}, not 1: P(·|s,a) must be a distribution (tolerance 1e-9)")]
    ProbabilitySum {
        /// The state's name.
        state: String,
        /// The action's name.
        action: String,
        /// The sum found.
        sum: f64,
    },

    /// A reward is infinite or NaN.
    #[error("action {action} of state {state} has reward {reward}: rewards must be finite numbers")]
    NonFiniteReward {
        /// The state's name.
        state: String,
        /// The action's name.
        action: String,
        /// The offending reward.
        reward: f64,
    },

    /// The start state index is out of range or terminal.
    #[error("start state {start} is invalid: {reason}")]
    InvalidStart {
        /// The offending index.
        start: usize,
        /// Why it is refused.
        reason: String,
    },

    /// A learner was asked to start episodes at the MDP's start state, but it has none.
    #[error("the MDP has no start state: give it one (an 'S' cell in a gridworld map, `start` for a graph) or turn on exploring_starts")]
    NoStart,

    /// A numeric parameter is outside its allowed range.
    #[error("{name} = {value} is invalid: {expected}")]
    InvalidParameter {
        /// The parameter's name, as in the config or on the command line.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What is allowed.
        expected: &'static str,
    },

    /// A gridworld text map could not be read.
    #[error("gridworld map, row {row} (counting from 1 at the top), column {col}: {message}")]
    Map {
        /// 1-based row in the map text.
        row: usize,
        /// 1-based column (cell) in that row.
        col: usize,
        /// What is wrong and how to fix it.
        message: String,
    },

    /// A gridworld map as a whole is unusable (empty, no exit, several starts, …).
    #[error("gridworld map: {0}")]
    MapShape(String),

    /// An adjacency matrix could not be read or is inconsistent.
    #[error("graph MDP: {0}")]
    Graph(String),

    /// A CSV adjacency matrix has a cell that is not a number.
    #[error("graph CSV, line {line}, column {col}: {message}")]
    Csv {
        /// 1-based line in the file.
        line: usize,
        /// 1-based column (field).
        col: usize,
        /// What is wrong and how to fix it.
        message: String,
    },

    /// A TOML file could not be parsed into the expected structure.
    #[error("TOML: {0}")]
    Toml(String),

    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },

    /// The linear system of policy evaluation is singular (cannot happen for γ < 1 and a
    /// valid model; reported rather than panicking).
    #[error("policy evaluation: the linear system (I − γ P_π) V = r_π is singular")]
    SingularSystem,

    /// The LP solver failed.
    #[error("linear program: {0}")]
    Lp(String),
}
