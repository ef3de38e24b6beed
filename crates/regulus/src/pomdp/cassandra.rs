//! Cassandra's `.POMDP` format (the one `pomdp-solve`, SARSOP and POMDPs.jl read): a reader
//! of the whole format and a writer of the explicit form.
//!
//! The reader takes the preamble (`discount`, `values: reward|cost`, `states`, `actions`,
//! `observations` as counts or names, `start` as a distribution, a state, `uniform`, or
//! `start include:`/`start exclude:` lists) and every form of `T:`, `O:` and `R:` entry:
//! single values, rows, whole matrices, `uniform`, `identity`, and `*` wildcards, later
//! entries overwriting earlier ones. Elements are referred to by name or by 0-based index.
//! R(s, a, s′, o) is folded into the expected R(s, a) the solvers use.

use super::model::Pomdp;
use super::PomdpError;
use std::fmt::Write as _;

/// Parses a `.POMDP` file's text.
pub fn parse(text: &str) -> Result<Pomdp, PomdpError> {
    let mut p = Parser { tokens: tokenize(text), at: 0 };
    p.run()
}

/// The POMDP in the explicit form of the format (names, matrices per action, R per state
/// and action), which [`parse`] reads back to the same model.
pub fn write(pomdp: &Pomdp) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# written by regulus\ndiscount: {}\nvalues: reward", pomdp.discount);
    let names = |v: &[String]| v.join(" ");
    let _ = writeln!(s, "states: {}", names(&pomdp.states));
    let _ = writeln!(s, "actions: {}", names(&pomdp.actions));
    let _ = writeln!(s, "observations: {}", names(&pomdp.observations));
    let row = |r: &[f64]| r.iter().map(|v| format!("{v}")).collect::<Vec<_>>().join(" ");
    let _ = writeln!(s, "start: {}\n", row(&pomdp.initial_belief));
    for (a, name) in pomdp.actions.iter().enumerate() {
        let _ = writeln!(s, "T: {name}");
        for r in &pomdp.transition[a] {
            let _ = writeln!(s, "{}", row(r));
        }
        s.push('\n');
    }
    for (a, name) in pomdp.actions.iter().enumerate() {
        let _ = writeln!(s, "O: {name}");
        for r in &pomdp.observation[a] {
            let _ = writeln!(s, "{}", row(r));
        }
        s.push('\n');
    }
    for (a, name) in pomdp.actions.iter().enumerate() {
        for (st, state) in pomdp.states.iter().enumerate() {
            let _ = writeln!(s, "R: {name} : {state} : * : * {}", pomdp.reward[a][st]);
        }
    }
    s
}

#[derive(Debug, Clone, PartialEq)]
enum Token {
    Word(String),
    Colon,
}

/// Words and colons; `#` starts a comment to the end of the line.
fn tokenize(text: &str) -> Vec<(Token, usize)> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("");
        for piece in line.split_whitespace() {
            let mut word = String::new();
            for ch in piece.chars() {
                if ch == ':' {
                    if !word.is_empty() {
                        out.push((Token::Word(std::mem::take(&mut word)), n + 1));
                    }
                    out.push((Token::Colon, n + 1));
                } else {
                    word.push(ch);
                }
            }
            if !word.is_empty() {
                out.push((Token::Word(word), n + 1));
            }
        }
    }
    out
}

const KEYWORDS: [&str; 9] =
    ["discount", "values", "states", "actions", "observations", "start", "T", "O", "R"];

struct Parser {
    tokens: Vec<(Token, usize)>,
    at: usize,
}

/// Which elements an entry names: one, or every one (`*`).
#[derive(Clone, Copy)]
enum Pick {
    One(usize),
    All,
}

impl Pick {
    fn each(self, n: usize) -> std::ops::Range<usize> {
        match self {
            Pick::One(i) => i..i + 1,
            Pick::All => 0..n,
        }
    }
}

/// One index of a table: its elements' names, and what an element is called in messages.
#[derive(Clone, Copy)]
struct Axis<'n> {
    names: &'n [String],
    what: &'static str,
}

/// A table of T, O or R, filled entry by entry.
struct Table<'n> {
    axes: Vec<Axis<'n>>,
    /// The picks an entry makes before it may give a block of numbers (R names its start
    /// state before its matrix; T and O may give a whole matrix after the action).
    min_picks: usize,
    /// Whether a square block may be written `identity` (T's s × s′).
    identity: bool,
    values: Vec<f64>,
}

impl<'n> Table<'n> {
    fn new(axes: Vec<Axis<'n>>, min_picks: usize, identity: bool) -> Self {
        let len = axes.iter().map(|a| a.names.len()).product();
        Self { axes, min_picks, identity, values: vec![0.0; len] }
    }

    /// Writes `block` (the values over the axes after the picked ones, row-major) at every
    /// combination of the picks.
    fn fill(&mut self, picks: &[Pick], block: &[f64]) {
        let sizes: Vec<usize> = self.axes.iter().map(|a| a.names.len()).collect();
        let ranges: Vec<std::ops::Range<usize>> = picks.iter().zip(&sizes).map(|(p, &n)| p.each(n)).collect();
        let mut index: Vec<usize> = ranges.iter().map(|r| r.start).collect();
        loop {
            let offset = index.iter().zip(&sizes).fold(0, |at, (&i, &n)| at * n + i) * block.len();
            self.values[offset..offset + block.len()].copy_from_slice(block);
            // The next combination, the last pick fastest.
            let mut k = picks.len();
            loop {
                if k == 0 {
                    return;
                }
                k -= 1;
                index[k] += 1;
                if index[k] < ranges[k].end {
                    break;
                }
                index[k] = ranges[k].start;
            }
        }
    }
}

impl Parser {
    fn line(&self) -> usize {
        self.tokens.get(self.at).or(self.tokens.last()).map_or(0, |t| t.1)
    }

    fn fail<T>(&self, message: impl std::fmt::Display) -> Result<T, PomdpError> {
        Err(PomdpError::Parse { line: self.line(), message: message.to_string() })
    }

    fn peek_word(&self) -> Option<&str> {
        match self.tokens.get(self.at) {
            Some((Token::Word(w), _)) => Some(w),
            _ => None,
        }
    }

    fn next_is_colon(&self) -> bool {
        matches!(self.tokens.get(self.at), Some((Token::Colon, _)))
    }

    fn word(&mut self, what: &str) -> Result<String, PomdpError> {
        match self.tokens.get(self.at) {
            Some((Token::Word(w), _)) => {
                self.at += 1;
                Ok(w.clone())
            }
            _ => self.fail(format!("expected {what}")),
        }
    }

    fn colon(&mut self) -> Result<(), PomdpError> {
        if self.next_is_colon() {
            self.at += 1;
            Ok(())
        } else {
            self.fail("expected `:`")
        }
    }

    fn number(&mut self) -> Result<f64, PomdpError> {
        let w = self.word("a number")?;
        match w.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => {
                self.at -= 1;
                self.fail(format!("expected a number, found `{w}`"))
            }
        }
    }

    /// A keyword followed by its colon starts here (the end of a run of numbers).
    fn at_keyword(&self) -> bool {
        let Some(w) = self.peek_word() else { return false };
        KEYWORDS.contains(&w) && matches!(self.tokens.get(self.at + 1), Some((Token::Colon, _)))
            || (w == "start"
                && matches!(self.tokens.get(self.at + 1), Some((Token::Word(x), _)) if x == "include" || x == "exclude"))
    }

    /// `N` (names 0 … N−1) or a list of names, up to the next keyword.
    fn names(&mut self, what: &str) -> Result<Vec<String>, PomdpError> {
        let mut names = Vec::new();
        while self.at < self.tokens.len() && !self.at_keyword() {
            names.push(self.word(what)?);
        }
        if names.len() == 1 {
            if let Ok(n) = names[0].parse::<usize>() {
                return Ok((0..n).map(|i| i.to_string()).collect());
            }
        }
        if names.is_empty() {
            return self.fail(format!("no {what} listed"));
        }
        Ok(names)
    }

    fn pick(&mut self, names: &[String], what: &str) -> Result<Pick, PomdpError> {
        let w = self.word(what)?;
        if w == "*" {
            return Ok(Pick::All);
        }
        if let Some(i) = names.iter().position(|n| *n == w) {
            return Ok(Pick::One(i));
        }
        match w.parse::<usize>() {
            Ok(i) if i < names.len() => Ok(Pick::One(i)),
            _ => {
                self.at -= 1;
                self.fail(format!("unknown {what} `{w}` (there are {}: {})", names.len(), names.join(", ")))
            }
        }
    }

    /// `count` numbers, or `uniform` (and with `identity_of`, `identity` for a square matrix
    /// of that side).
    fn numbers(
        &mut self,
        count: usize,
        row: usize,
        identity_of: Option<usize>,
    ) -> Result<Vec<f64>, PomdpError> {
        match self.peek_word() {
            Some("uniform") => {
                self.at += 1;
                Ok(vec![1.0 / row as f64; count])
            }
            Some("identity") if identity_of.is_some() => {
                self.at += 1;
                let n = identity_of.unwrap_or(0);
                Ok((0..n * n).map(|k| if k / n == k % n { 1.0 } else { 0.0 }).collect())
            }
            _ => (0..count).map(|_| self.number()).collect(),
        }
    }

    fn run(&mut self) -> Result<Pomdp, PomdpError> {
        let mut discount = None;
        let mut cost = false;
        let (mut states, mut actions, mut observations) = (Vec::new(), Vec::new(), Vec::new());
        let mut start: Option<Vec<f64>> = None;
        // Preamble: every entry before the first T, O or R.
        while let Some(w) = self.peek_word().map(str::to_string) {
            if matches!(w.as_str(), "T" | "O" | "R") {
                break;
            }
            self.at += 1;
            match w.as_str() {
                "discount" => {
                    self.colon()?;
                    discount = Some(self.number()?);
                }
                "values" => {
                    self.colon()?;
                    cost = match self.word("reward or cost")?.as_str() {
                        "reward" => false,
                        "cost" => true,
                        other => return self.fail(format!("values is `reward` or `cost`, not `{other}`")),
                    };
                }
                "states" => {
                    self.colon()?;
                    states = self.names("states")?;
                }
                "actions" => {
                    self.colon()?;
                    actions = self.names("actions")?;
                }
                "observations" => {
                    self.colon()?;
                    observations = self.names("observations")?;
                }
                "start" => start = Some(self.start(&states)?),
                other => return self.fail(format!("unknown entry `{other}` in the preamble")),
            }
        }
        let Some(discount) = discount else { return self.fail("the file has no `discount:`") };
        if states.is_empty() || actions.is_empty() || observations.is_empty() {
            return self.fail("the preamble must give states, actions and observations");
        }
        let (ns, na, no) = (states.len(), actions.len(), observations.len());
        let action = Axis { names: &actions, what: "action" };
        let state = Axis { names: &states, what: "state" };
        let observation = Axis { names: &observations, what: "observation" };
        // T(a, s, s′), O(a, s′, o) and R(a, s, s′, o) (folded at the end), flat and row-major.
        let mut t = Table::new(vec![action, state, state], 1, true);
        let mut o = Table::new(vec![action, state, observation], 1, false);
        let mut r = Table::new(vec![action, state, state, observation], 2, false);
        while self.at < self.tokens.len() {
            let w = self.word("T:, O: or R:")?;
            self.colon()?;
            match w.as_str() {
                "T" => self.entry(&mut t)?,
                "O" => self.entry(&mut o)?,
                "R" => self.entry(&mut r)?,
                other => {
                    return self
                        .fail(format!("unknown entry `{other}`: after the preamble come T:, O: and R:"))
                }
            }
        }
        let (t, o, r) = (t.values, o.values, r.values);
        let sign = if cost { -1.0 } else { 1.0 };
        let reward = (0..na)
            .map(|a| {
                (0..ns)
                    .map(|s| {
                        let mut v = 0.0;
                        for s2 in 0..ns {
                            for ob in 0..no {
                                let at = ((a * ns + s) * ns + s2) * no + ob;
                                v += t[(a * ns + s) * ns + s2] * o[(a * ns + s2) * no + ob] * r[at];
                            }
                        }
                        sign * v
                    })
                    .collect()
            })
            .collect();
        let nested = |flat: &[f64], rows: usize, cols: usize| -> Vec<Vec<Vec<f64>>> {
            flat.chunks(rows * cols).map(|m| m.chunks(cols).map(<[f64]>::to_vec).collect()).collect()
        };
        let initial_belief = start.unwrap_or_else(|| vec![1.0 / ns as f64; ns]);
        Pomdp {
            states,
            actions,
            observations,
            discount,
            transition: nested(&t, ns, ns),
            observation: nested(&o, ns, no),
            reward,
            initial_belief,
        }
        .validated()
    }

    /// One `T:`, `O:` or `R:` entry after its colon: a pick (name, index or `*`) on each axis
    /// in turn, each followed by a colon, until the numbers for every remaining axis (from
    /// the table's `min_picks`: a matrix, a row, or after the last axis a single value).
    fn entry(&mut self, table: &mut Table<'_>) -> Result<(), PomdpError> {
        let mut picks = Vec::with_capacity(table.axes.len());
        loop {
            let axis = table.axes[picks.len()];
            picks.push(self.pick(axis.names, axis.what)?);
            let rest = &table.axes[picks.len()..];
            if rest.is_empty() {
                let v = self.number()?;
                table.fill(&picks, &[v]);
                return Ok(());
            }
            if picks.len() >= table.min_picks && !self.next_is_colon() {
                let count = rest.iter().map(|a| a.names.len()).product();
                let row = rest[rest.len() - 1].names.len();
                let identity = (table.identity && rest.len() == 2).then_some(row);
                let values = self.numbers(count, row, identity)?;
                table.fill(&picks, &values);
                return Ok(());
            }
            self.colon()?;
        }
    }

    /// After `start`: `: b₁ … bₙ`, `: state`, `: uniform`, `include: states…`,
    /// `exclude: states…`.
    fn start(&mut self, states: &[String]) -> Result<Vec<f64>, PomdpError> {
        let ns = states.len();
        if ns == 0 {
            return self.fail("`start` must come after `states`");
        }
        if let Some(kind @ ("include" | "exclude")) = self.peek_word().map(str::to_string).as_deref() {
            let include = kind == "include";
            self.at += 1;
            self.colon()?;
            let mut listed = vec![false; ns];
            while self.at < self.tokens.len() && !self.at_keyword() {
                match self.pick(states, "state")? {
                    Pick::One(i) => listed[i] = true,
                    Pick::All => listed.iter_mut().for_each(|l| *l = true),
                }
            }
            let chosen: Vec<bool> = listed.iter().map(|&l| l == include).collect();
            let n = chosen.iter().filter(|c| **c).count();
            if n == 0 {
                return self.fail("the start leaves no state");
            }
            return Ok(chosen.iter().map(|&c| if c { 1.0 / n as f64 } else { 0.0 }).collect());
        }
        self.colon()?;
        if self.peek_word() == Some("uniform") {
            self.at += 1;
            return Ok(vec![1.0 / ns as f64; ns]);
        }
        // A distribution has ns numbers; otherwise one state.
        let all_numbers = (0..ns).all(
            |k| matches!(self.tokens.get(self.at + k), Some((Token::Word(w), _)) if w.parse::<f64>().is_ok()),
        );
        if ns > 1 && all_numbers {
            return (0..ns).map(|_| self.number()).collect();
        }
        match self.pick(states, "state")? {
            Pick::One(i) => Ok((0..ns).map(|k| if k == i { 1.0 } else { 0.0 }).collect()),
            Pick::All => Ok(vec![1.0 / ns as f64; ns]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tiger_reads_as_published() {
        let t = crate::pomdp::tiger();
        assert_eq!((t.n_states(), t.n_actions(), t.n_observations()), (2, 3, 2));
        assert_eq!(t.discount, 0.95);
        assert_eq!(t.reward[0], vec![-1.0, -1.0]);
        assert_eq!(t.reward[1], vec![-100.0, 10.0]);
        assert_eq!(t.reward[2], vec![10.0, -100.0]);
        assert_eq!(t.transition[0], vec![vec![1.0, 0.0], vec![0.0, 1.0]]);
        assert_eq!(t.transition[1], vec![vec![0.5, 0.5], vec![0.5, 0.5]]);
        assert_eq!(t.observation[0], vec![vec![0.85, 0.15], vec![0.15, 0.85]]);
        assert_eq!(t.initial_belief, vec![0.5, 0.5]);
    }

    #[test]
    fn what_is_written_reads_back_the_same() {
        let t = crate::pomdp::tiger();
        assert_eq!(parse(&write(&t)).unwrap(), t);
    }

    #[test]
    fn indices_wildcards_costs_and_start_lists_are_read() {
        let text = "discount: 0.9\nvalues: cost\nstates: 3\nactions: a b\nobservations: 2\n\
                    start exclude: 0\nT: * : * : 0 1.0\nO: * \nuniform\nR: b : 2 : * : * 4\n";
        let p = parse(text).unwrap();
        assert_eq!(p.initial_belief, vec![0.0, 0.5, 0.5]);
        assert_eq!(p.transition[1][2], vec![1.0, 0.0, 0.0]);
        assert_eq!(p.observation[0][1], vec![0.5, 0.5]);
        assert_eq!(p.reward[1][2], -4.0, "a cost is a negative reward");
    }

    #[test]
    fn malformed_files_are_explained_with_their_line() {
        let base = "discount: 0.9\nstates: 2\nactions: 1\nobservations: 1\n";
        let cases = [
            (format!("{base}T: 0\n0.5 0.4\n0 1\nO: 0\nuniform\n"), "sums to 0.9"),
            (format!("{base}T: go\nidentity\n"), "unknown action `go`"),
            (format!("{base}T: 0 : 0\n0.5 x\n"), "expected a number, found `x`"),
            ("states: 2\nactions: 1\nobservations: 1\nT: 0\nidentity\n".to_string(), "no `discount:`"),
            (format!("{base}T: 0\nidentity\nO: 0\nuniform\n").replace("0.9", "1.0"), "outside [0, 1)"),
        ];
        for (text, expected) in cases {
            let err = parse(&text).unwrap_err().to_string();
            assert!(err.contains(expected), "{err} (wanted {expected})");
        }
    }
}
