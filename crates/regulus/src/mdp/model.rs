//! A finite Markov decision process (S, A(s), P(s′|s,a), R(s,a,s′), γ, terminal states).
//!
//! The model follows the slides' definitions ("Definitions", eq. 3–4): the expected reward of
//! an action is R(s,a) = Σ_{s′} P(s′|s,a) R(s,a,s′), and a terminal state has value 0 and no
//! actions. Each state has its own action set, because the gridworld's exit cells only have
//! "exit" and a graph node has one action per outgoing edge.
//!
//! Transitions are stored sparsely in compressed rows (one slice of (s′, p, r) per action), so
//! a Bellman sweep over a 100×100 gridworld touches only the ≤ 3 successors of each action and
//! allocates nothing.

use std::ops::Range;

use rand::Rng;

use super::MdpError;

/// One outcome of an action: the next state, its probability and the reward R(s,a,s′).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// Index of the next state s′.
    pub next: usize,
    /// P(s′|s,a).
    pub prob: f64,
    /// R(s,a,s′).
    pub reward: f64,
}

impl Transition {
    /// A transition to `next` with probability `prob` paying `reward`.
    pub fn new(next: usize, prob: f64, reward: f64) -> Self {
        Self { next, prob, reward }
    }
}

/// An action of a state as given to [`Mdp::new`]: a name and its outcomes.
#[derive(Clone, Debug, PartialEq)]
pub struct ActionSpec {
    /// The action's name ("up", "exit", "to 5", …), used by the CLI and the JSON output.
    pub name: String,
    /// The outcomes; probabilities must sum to 1. The same next state may appear twice.
    pub transitions: Vec<Transition>,
}

/// A state as given to [`Mdp::new`].
#[derive(Clone, Debug, PartialEq)]
pub struct StateSpec {
    /// The state's name, used in error messages and output.
    pub name: String,
    /// Whether the episode ends on entering this state (its value is 0, it has no actions).
    pub terminal: bool,
    /// The actions available in this state (empty for a terminal state).
    pub actions: Vec<ActionSpec>,
}

/// A validated finite MDP with sparse transitions.
///
/// Actions are numbered per state: action `a` of state `s` is `0..mdp.n_actions(s)`.
#[derive(Clone, Debug)]
pub struct Mdp {
    gamma: f64,
    start: Option<usize>,
    state_names: Vec<String>,
    terminal: Vec<bool>,
    /// Actions of state s are the global ids `action_start[s]..action_start[s+1]`.
    action_start: Vec<usize>,
    action_names: Vec<String>,
    /// Outcomes of global action g are `trans_start[g]..trans_start[g+1]`.
    trans_start: Vec<usize>,
    next: Vec<usize>,
    prob: Vec<f64>,
    reward: Vec<f64>,
    /// R(s,a) = Σ p r per global action, precomputed because every sweep needs it.
    expected_reward: Vec<f64>,
}

/// Tolerance on Σ_{s′} P(s′|s,a) = 1.
pub const PROBABILITY_TOLERANCE: f64 = 1e-9;

impl Mdp {
    /// Validates and builds an MDP.
    ///
    /// Checks: at least one state; γ finite in `[0, 1)`; terminal states have no actions and
    /// every other state has at least one; every action has outcomes with next states in range,
    /// probabilities in `[0, 1]` summing to 1 (within [`PROBABILITY_TOLERANCE`]) and finite
    /// rewards.
    pub fn new(states: Vec<StateSpec>, gamma: f64) -> Result<Self, MdpError> {
        check_gamma(gamma)?;
        if states.is_empty() {
            return Err(MdpError::NoStates);
        }
        let n = states.len();
        let mut mdp = Mdp {
            gamma,
            start: None,
            state_names: Vec::with_capacity(n),
            terminal: Vec::with_capacity(n),
            action_start: Vec::with_capacity(n + 1),
            action_names: Vec::new(),
            trans_start: vec![0],
            next: Vec::new(),
            prob: Vec::new(),
            reward: Vec::new(),
            expected_reward: Vec::new(),
        };
        mdp.action_start.push(0);
        for spec in states {
            if spec.terminal && !spec.actions.is_empty() {
                return Err(MdpError::TerminalWithActions { state: spec.name, count: spec.actions.len() });
            }
            if !spec.terminal && spec.actions.is_empty() {
                return Err(MdpError::NoActions { state: spec.name });
            }
            for action in &spec.actions {
                validate_action(&spec.name, action, n)?;
                let mut r_bar = 0.0;
                for t in &action.transitions {
                    mdp.next.push(t.next);
                    mdp.prob.push(t.prob);
                    mdp.reward.push(t.reward);
                    r_bar += t.prob * t.reward;
                }
                mdp.trans_start.push(mdp.next.len());
                mdp.expected_reward.push(r_bar);
                mdp.action_names.push(action.name.clone());
            }
            mdp.action_start.push(mdp.action_names.len());
            mdp.state_names.push(spec.name);
            mdp.terminal.push(spec.terminal);
        }
        mdp.check_value_range()?;
        Ok(mdp)
    }

    /// The same MDP with another discount factor (validated like [`Mdp::new`]).
    pub fn with_gamma(mut self, gamma: f64) -> Result<Self, MdpError> {
        check_gamma(gamma)?;
        self.gamma = gamma;
        self.check_value_range()?;
        Ok(self)
    }

    /// Refuses rewards whose values |V| ≤ max|r| / (1 − γ) could overflow f64: the solvers
    /// would report ±∞ (or, summing ∞ − ∞, NaN) as a converged answer. The margin of 2⁻¹⁰
    /// below f64's largest value leaves room for the sums inside a Bellman backup.
    fn check_value_range(&self) -> Result<(), MdpError> {
        let largest = self.reward.iter().fold(0.0f64, |m, r| m.max(r.abs()));
        let bound = largest / (1.0 - self.gamma);
        if bound.is_finite() && bound <= f64::MAX / 1024.0 {
            return Ok(());
        }
        Err(MdpError::Problem(format!(
            "rewards as large as {largest:e} with γ = {} allow values up to {bound:e}, beyond what a \
             64-bit float holds (about 1.8e308); scale the rewards down",
            self.gamma
        )))
    }

    /// The same MDP with a start state, used by the tabular learners (without exploring
    /// starts) and reported by the CLI. It must exist and not be terminal.
    pub fn with_start(mut self, start: usize) -> Result<Self, MdpError> {
        if start >= self.n_states() {
            return Err(MdpError::InvalidStart {
                start,
                reason: format!(
                    "the MDP has only {} states (indices 0..{})",
                    self.n_states(),
                    self.n_states()
                ),
            });
        }
        if self.terminal[start] {
            return Err(MdpError::InvalidStart {
                start,
                reason: format!(
                    "state {} is terminal; an episode cannot start where it ends",
                    self.state_names[start]
                ),
            });
        }
        self.start = Some(start);
        Ok(self)
    }

    /// The discount factor γ.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// The start state, if one was set.
    pub fn start(&self) -> Option<usize> {
        self.start
    }

    /// Number of states |S|.
    pub fn n_states(&self) -> usize {
        self.state_names.len()
    }

    /// Total number of (state, action) pairs.
    pub fn n_state_actions(&self) -> usize {
        self.action_names.len()
    }

    /// Number of actions of state `s` (0 for a terminal state).
    pub fn n_actions(&self, s: usize) -> usize {
        self.action_start[s + 1] - self.action_start[s]
    }

    /// The largest action count of any state.
    pub fn max_actions(&self) -> usize {
        (0..self.n_states()).map(|s| self.n_actions(s)).max().unwrap_or(0)
    }

    /// Whether `s` is terminal.
    pub fn is_terminal(&self, s: usize) -> bool {
        self.terminal[s]
    }

    /// The name of state `s`.
    pub fn state_name(&self, s: usize) -> &str {
        &self.state_names[s]
    }

    /// The name of action `a` of state `s`.
    pub fn action_name(&self, s: usize, a: usize) -> &str {
        &self.action_names[self.action_start[s] + a]
    }

    /// The global ids of the actions of `s` (indices into per-(s,a) arrays such as
    /// [`QTable::as_slice`]).
    pub fn action_ids(&self, s: usize) -> Range<usize> {
        self.action_start[s]..self.action_start[s + 1]
    }

    /// The outcomes of action `a` of state `s`.
    pub fn transitions(&self, s: usize, a: usize) -> impl Iterator<Item = Transition> + '_ {
        let g = self.action_start[s] + a;
        (self.trans_start[g]..self.trans_start[g + 1])
            .map(move |k| Transition::new(self.next[k], self.prob[k], self.reward[k]))
    }

    /// R(s,a) = Σ_{s′} P(s′|s,a) R(s,a,s′).
    pub fn expected_reward(&self, s: usize, a: usize) -> f64 {
        self.expected_reward[self.action_start[s] + a]
    }

    /// Q(s,a) = R(s,a) + γ Σ_{s′} P(s′|s,a) V(s′) — slides eq. (3).
    #[inline]
    pub fn backup(&self, s: usize, a: usize, v: &[f64]) -> f64 {
        self.backup_global(self.action_start[s] + a, v)
    }

    /// [`Mdp::backup`] by global action id.
    #[inline]
    pub(crate) fn backup_global(&self, g: usize, v: &[f64]) -> f64 {
        let range = self.trans_start[g]..self.trans_start[g + 1];
        let mut ev = 0.0;
        for (&p, &n) in self.prob[range.clone()].iter().zip(&self.next[range]) {
            ev += p * v[n];
        }
        self.expected_reward[g] + self.gamma * ev
    }

    /// Samples (s′, r) for action `a` in state `s`: the only access a model-free learner has.
    pub fn sample<R: Rng + ?Sized>(&self, s: usize, a: usize, rng: &mut R) -> (usize, f64) {
        let g = self.action_start[s] + a;
        let range = self.trans_start[g]..self.trans_start[g + 1];
        let u: f64 = rng.random();
        let mut acc = 0.0;
        for k in range.clone() {
            acc += self.prob[k];
            if u < acc {
                return (self.next[k], self.reward[k]);
            }
        }
        // Rounding can leave Σp a hair below 1; the last positive outcome takes the rest.
        let k = range.clone().rev().find(|&k| self.prob[k] > 0.0).unwrap_or(range.end - 1);
        (self.next[k], self.reward[k])
    }

    /// Q(s,a) for every pair from state values, by one backup each.
    pub fn q_from_values(&self, v: &[f64]) -> QTable {
        let mut q = QTable::zeros(self);
        for g in 0..self.n_state_actions() {
            q.values[g] = self.backup_global(g, v);
        }
        q
    }
}

/// Q(s,a) for every state-action pair of one MDP, in the MDP's compressed layout.
#[derive(Clone, Debug, PartialEq)]
pub struct QTable {
    offsets: Vec<usize>,
    values: Vec<f64>,
}

impl QTable {
    /// A table of zeros shaped like `mdp`'s action sets.
    pub fn zeros(mdp: &Mdp) -> Self {
        Self::filled(mdp, 0.0)
    }

    /// A table with every entry `value`.
    pub fn filled(mdp: &Mdp, value: f64) -> Self {
        Self { offsets: mdp.action_start.clone(), values: vec![value; mdp.n_state_actions()] }
    }

    /// Q(s, ·) as a slice (empty for a terminal state).
    pub fn row(&self, s: usize) -> &[f64] {
        &self.values[self.offsets[s]..self.offsets[s + 1]]
    }

    /// Q(s, ·) as a mutable slice.
    pub fn row_mut(&mut self, s: usize) -> &mut [f64] {
        &mut self.values[self.offsets[s]..self.offsets[s + 1]]
    }

    /// Q(s, a).
    pub fn get(&self, s: usize, a: usize) -> f64 {
        self.values[self.offsets[s] + a]
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.offsets.len() - 1
    }

    /// All entries, indexed by global action id (see [`Mdp::action_ids`]).
    pub fn as_slice(&self) -> &[f64] {
        &self.values
    }

    /// max_a Q(s,a) per state, 0 for terminal states (slides: V*(s) = max_a Q*(s,a)).
    pub fn state_values(&self) -> Vec<f64> {
        (0..self.n_states())
            .map(|s| {
                let row = self.row(s);
                if row.is_empty() {
                    0.0
                } else {
                    row.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                }
            })
            .collect()
    }

    /// π(s) = argmax_a Q(s,a) per state (`None` for terminal states), ties to the lowest
    /// action index (see [`greedy_action`]).
    pub fn greedy_policy(&self) -> Vec<Option<usize>> {
        (0..self.n_states()).map(|s| greedy_action(self.row(s))).collect()
    }
}

/// Relative tolerance under which two Q values count as tied when picking π(s).
///
/// Without it the three exact solvers, whose values differ in the last bits, could print
/// different arrows for the same MDP at a state with two equally good actions.
pub const TIE_TOLERANCE: f64 = 1e-9;

/// The index of the best entry of `q`, taking the lowest index among entries within
/// [`TIE_TOLERANCE`] (relative to max(1, |max|)) of the maximum; `None` for an empty slice.
pub fn greedy_action(q: &[f64]) -> Option<usize> {
    let max = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if q.is_empty() {
        return None;
    }
    let tol = TIE_TOLERANCE * max.abs().max(1.0);
    q.iter().position(|&x| x >= max - tol)
}

/// What every solver returns: V*, Q* and π*.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// V(s) per state (0 for terminal states).
    pub values: Vec<f64>,
    /// Q(s,a) per state-action pair.
    pub q: QTable,
    /// π(s): an action index per state, `None` for terminal states.
    pub policy: Vec<Option<usize>>,
}

impl Solution {
    /// Q from `values` by one backup, and the greedy policy of that Q. The exact solvers all
    /// finish through here, so that they report Q and π the same way.
    pub fn from_values(mdp: &Mdp, values: Vec<f64>) -> Self {
        let q = mdp.q_from_values(&values);
        let policy = q.greedy_policy();
        Self { values, q, policy }
    }

    /// V = max_a Q and π = greedy(Q) from a Q table (the tabular learners' result).
    pub fn from_q(q: QTable) -> Self {
        Self { values: q.state_values(), policy: q.greedy_policy(), q }
    }

    /// The name of π(s) in `mdp`, `None` for terminal states.
    pub fn action_name<'a>(&self, mdp: &'a Mdp, s: usize) -> Option<&'a str> {
        self.policy[s].map(|a| mdp.action_name(s, a))
    }
}

pub(crate) fn check_gamma(gamma: f64) -> Result<(), MdpError> {
    if gamma.is_finite() && (0.0..1.0).contains(&gamma) {
        Ok(())
    } else {
        Err(MdpError::InvalidGamma { gamma })
    }
}

fn validate_action(state: &str, action: &ActionSpec, n: usize) -> Result<(), MdpError> {
    let err_ctx = || (state.to_string(), action.name.clone());
    if action.transitions.is_empty() {
        let (state, action) = err_ctx();
        return Err(MdpError::EmptyAction { state, action });
    }
    let mut sum = 0.0;
    for t in &action.transitions {
        if t.next >= n {
            let (state, action) = err_ctx();
            return Err(MdpError::NextStateOutOfRange { state, action, next: t.next, n_states: n });
        }
        if !(t.prob.is_finite() && (0.0..=1.0).contains(&t.prob)) {
            let (state, action) = err_ctx();
            return Err(MdpError::InvalidProbability { state, action, prob: t.prob });
        }
        if !t.reward.is_finite() {
            let (state, action) = err_ctx();
            return Err(MdpError::NonFiniteReward { state, action, reward: t.reward });
        }
        sum += t.prob;
    }
    if (sum - 1.0).abs() > PROBABILITY_TOLERANCE {
        let (state, action) = err_ctx();
        return Err(MdpError::ProbabilitySum { state, action, sum });
    }
    Ok(())
}
