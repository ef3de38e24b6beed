//! The run directory's metric logs: `episodes.csv`, `updates.csv`, `evaluations.csv`, and
//! `warnings.csv` (diagnostics the loop raised, each once per run).
//!
//! On resume, rows after the checkpoint's step are dropped first, so a resumed run's logs
//! read as if it had never stopped. With `loop.tensorboard` (the default) the same metrics
//! also go to TensorBoard's event files in `tb/` ([`super::board`]).

use super::board::{Board, UpdateTags};
use super::{io_err, QOverestimate, TrainError};
use crate::agent::UpdateStats;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::Path;

/// One finished training episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeRecord {
    /// Env step at the episode's end.
    pub step: u64,
    /// Episode number, from 1.
    pub episode: u64,
    /// Sum of rewards.
    pub episode_return: f64,
    /// Steps.
    pub length: u64,
    /// Ended by termination (else truncation): for the balance tasks, a constraint violated
    /// (the cart off its track, the pole fallen).
    pub terminated: bool,
    /// Steps whose action a safety filter corrected (0 without a shield).
    pub interventions: u64,
}

/// Update metrics, averaged over a window of updates.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct UpdateRecord {
    /// Env step of the last update in the window.
    pub step: u64,
    /// Updates so far.
    pub updates: u64,
    /// Critic loss.
    pub loss: f64,
    /// Actor loss.
    pub actor_loss: f64,
    /// Mean Q of the sampled batches (critic 1's with two critics).
    pub mean_q: f64,
    /// Gradient norm before clipping.
    pub grad_norm: f64,
    /// Mean Q of the sampled batches under the second critic (TD3, SAC); `NaN` in the
    /// `mean_q2` column of `updates.csv` otherwise (every cell stays a number).
    pub mean_q2: Option<f64>,
}

impl UpdateRecord {
    /// The mean of a window (its step and update count are the last one's).
    pub fn mean(window: &[UpdateRecord]) -> UpdateRecord {
        let n = window.len().max(1) as f64;
        let last = window.last().copied().unwrap_or_default();
        let sum = |f: fn(&UpdateRecord) -> f64| window.iter().map(f).sum::<f64>() / n;
        UpdateRecord {
            step: last.step,
            updates: last.updates,
            loss: sum(|r| r.loss),
            actor_loss: sum(|r| r.actor_loss),
            mean_q: sum(|r| r.mean_q),
            grad_norm: sum(|r| r.grad_norm),
            mean_q2: window.iter().map(|r| r.mean_q2).sum::<Option<f64>>().map(|s| s / n),
        }
    }
}

impl From<UpdateStats> for UpdateRecord {
    fn from(s: UpdateStats) -> Self {
        UpdateRecord {
            step: 0,
            updates: 0,
            loss: s.loss,
            actor_loss: s.actor_loss,
            mean_q: s.mean_q,
            grad_norm: s.grad_norm,
            mean_q2: s.mean_q2,
        }
    }
}

/// One evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalRecord {
    /// Env step.
    pub step: u64,
    /// Mean return.
    pub mean_return: f64,
    /// Standard deviation of the returns.
    pub std_return: f64,
    /// The share of episodes that reached the task's goal, on tasks with one.
    pub success_rate: Option<f64>,
    /// Mean episode length in steps (TensorBoard's `eval/mean_ep_length`; not in the CSV).
    pub mean_length: f64,
}

/// The CSV logs of a run, and its TensorBoard events.
pub struct MetricsLog {
    episodes: BufWriter<File>,
    updates: BufWriter<File>,
    evaluations: BufWriter<File>,
    warnings: BufWriter<File>,
    board: Option<Board>,
}

const EPISODES: (&str, &str) = ("episodes.csv", "step,episode,return,length,terminated,interventions");
// New columns go last, so readers by position keep working; rows of a run resumed from before
// a column existed are padded with NaN, so that every cell still parses as a number.
const UPDATES: (&str, &str) = ("updates.csv", "step,updates,loss,actor_loss,mean_q,grad_norm,mean_q2");
const EVALUATIONS: (&str, &str) = ("evaluations.csv", "step,mean_return,std_return,success_rate");
const WARNINGS: (&str, &str) = ("warnings.csv", "step,updates,warning,critic,mean_q,bound");

impl MetricsLog {
    /// Opens the logs in `dir`, keeping rows up to `resume_step` (0 for a new run) and, of
    /// `updates.csv`, the rows of at most `logged_updates` updates (a row of a partial window,
    /// written when the run stopped, is dropped: the resumed run completes that window); with
    /// `board`, the TensorBoard events too, their update rows named as it says.
    pub fn open(
        dir: &Path,
        resume_step: u64,
        logged_updates: u64,
        board: Option<UpdateTags>,
    ) -> Result<Self, TrainError> {
        let open = |(name, header): (&str, &str)| -> Result<BufWriter<File>, TrainError> {
            let path = dir.join(name);
            let mut kept = vec![header.to_string()];
            if resume_step > 0 && path.exists() {
                let file = File::open(&path).map_err(io_err(format!("reading {}", path.display())))?;
                for line in BufReader::new(file).lines().skip(1) {
                    let line = line.map_err(io_err(format!("reading {}", path.display())))?;
                    let mut cells = line.split(',');
                    let step: u64 = cells.next().and_then(|s| s.parse().ok()).unwrap_or(u64::MAX);
                    let updates: u64 = cells.next().and_then(|s| s.parse().ok()).unwrap_or(u64::MAX);
                    if step <= resume_step && (name != UPDATES.0 || updates <= logged_updates) {
                        let missing = header.matches(',').count().saturating_sub(line.matches(',').count());
                        kept.push(line + &",NaN".repeat(missing));
                    }
                }
            }
            let text = kept.join("\n") + "\n";
            crate::train::write_file(&path, text.as_bytes())?;
            let file = OpenOptions::new()
                .append(true)
                .open(&path)
                .map_err(io_err(format!("opening {}", path.display())))?;
            Ok(BufWriter::new(file))
        };
        let episodes = open(EPISODES)?;
        let board = match board {
            Some(tags) => {
                let tb = dir.join("tb");
                let io = io_err(format!("writing the TensorBoard events in {}", tb.display()));
                Some(Board::open(dir, resume_step, tags, kept_episodes(&dir.join(EPISODES.0))?).map_err(io)?)
            }
            None => None,
        };
        Ok(Self {
            episodes,
            updates: open(UPDATES)?,
            evaluations: open(EVALUATIONS)?,
            warnings: open(WARNINGS)?,
            board,
        })
    }

    /// Appends an episode row.
    pub fn episode(&mut self, r: &EpisodeRecord) -> Result<(), TrainError> {
        writeln!(
            self.episodes,
            "{},{},{},{},{},{}",
            r.step, r.episode, r.episode_return, r.length, r.terminated, r.interventions
        )
        .map_err(io_err("writing episodes.csv"))?;
        self.on_board(|b| b.episode(r.step, r.episode_return, r.length))
    }

    /// Appends an update row.
    pub fn update(&mut self, r: &UpdateRecord) -> Result<(), TrainError> {
        self.partial_update(r)?;
        self.on_board(|b| b.update(r.step, r.updates, r.loss, r.actor_loss, r.mean_q))
    }

    /// Appends the row of a window cut short by the run's end: to `updates.csv` only, which a
    /// resumed run drops it from (the events never show it, so they need no such care).
    pub fn partial_update(&mut self, r: &UpdateRecord) -> Result<(), TrainError> {
        let q2 = r.mean_q2.unwrap_or(f64::NAN);
        writeln!(
            self.updates,
            "{},{},{},{},{},{},{q2}",
            r.step, r.updates, r.loss, r.actor_loss, r.mean_q, r.grad_norm
        )
        .map_err(io_err("writing updates.csv"))
    }

    /// The agent's own scalars and the Q bound, at an update row's `step` (TensorBoard only).
    pub fn update_extras(
        &mut self,
        step: u64,
        scalars: &[(&'static str, f64)],
        q_bound: Option<f64>,
    ) -> Result<(), TrainError> {
        self.on_board(|b| {
            b.scalars(step, scalars)?;
            q_bound.map_or(Ok(()), |bound| b.q_bound(step, bound))
        })
    }

    /// Appends an evaluation row.
    pub fn eval(&mut self, r: &EvalRecord) -> Result<(), TrainError> {
        let success = r.success_rate.unwrap_or(f64::NAN);
        writeln!(self.evaluations, "{},{},{},{success}", r.step, r.mean_return, r.std_return)
            .map_err(io_err("writing evaluations.csv"))?;
        self.on_board(|b| b.evaluation(r.step, r.mean_return, r.mean_length))
    }

    fn on_board(&mut self, write: impl FnOnce(&mut Board) -> std::io::Result<()>) -> Result<(), TrainError> {
        match self.board.as_mut() {
            Some(board) => write(board).map_err(io_err("writing the TensorBoard events")),
            None => Ok(()),
        }
    }

    /// Appends the over-estimation warning (`mean_q_above_bound`).
    pub fn q_overestimate(&mut self, w: &QOverestimate) -> Result<(), TrainError> {
        writeln!(
            self.warnings,
            "{},{},mean_q_above_bound,{},{},{}",
            w.step, w.updates, w.critic, w.mean_q, w.bound
        )
        .map_err(io_err("writing warnings.csv"))
    }

    /// Flushes all files.
    pub fn flush(&mut self) -> Result<(), TrainError> {
        self.episodes.flush().map_err(io_err("writing episodes.csv"))?;
        self.updates.flush().map_err(io_err("writing updates.csv"))?;
        self.evaluations.flush().map_err(io_err("writing evaluations.csv"))?;
        self.warnings.flush().map_err(io_err("writing warnings.csv"))?;
        self.on_board(|b| b.flush())
    }
}

/// The (return, length) of the episodes `episodes.csv` holds.
fn kept_episodes(path: &Path) -> Result<Vec<(f64, u64)>, TrainError> {
    let text = std::fs::read_to_string(path).map_err(io_err(format!("reading {}", path.display())))?;
    Ok(text
        .lines()
        .skip(1)
        .filter_map(|line| {
            let mut cells = line.split(',').skip(2);
            Some((cells.next()?.parse().ok()?, cells.next()?.parse().ok()?))
        })
        .collect())
}
