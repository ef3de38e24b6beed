//! One workload trained at one thread and at N threads in the same process, the two runs
//! taking turns episode by episode (rollout by rollout on-policy), so that the host's changes
//! of pace fall on both alike: the speed-up of `loop.threads = N` for the whole training run.
//!
//! On a shared host the pace of a core moves by a quarter within seconds, so two runs timed one
//! after the other (even alternated, process by process) give ratios that spread from 1.4× to
//! 2.7× for the same two builds. Here only one run computes at a time, each hands over to the
//! other at every episode's end, and each counts only the time it held the turn. A run's
//! results do not depend on its thread count ([`crate::nn::parallel`]), so both runs do the
//! same episodes: turn i of one is the same work as turn i of the other, and every turn's ratio
//! is a like-for-like comparison.
//!
//! A third side in the rotation measures what N cores of the host give at all: N copies of the
//! one-thread run, computing at the same time, each on its own thread. Cores that share a
//! cache, a memory bus or a physical core with another tenant run slower together than alone,
//! and N × (one alone) ÷ (the copies together) is the ceiling a speed-up is read against, as a
//! run's GFLOP/s is read against the FMA peak. (The copies hold N working sets where a split
//! run holds one, so where a shared cache is what binds, a split may come out above it.)

use super::{peak, Measurement, Peak, Timing, Workload};
use crate::train::run::{train_in_memory, InMemoryRun};
use crate::train::{TrainError, TrainSummary};
use serde::Serialize;
use std::ops::ControlFlow;
use std::sync::{Condvar, Mutex};
use std::time::Instant;

/// The two runs of one workload and how their times compare.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SideBySide {
    /// The run on one thread.
    pub one_thread: Measurement,
    /// The run with its products split over `threads`.
    pub threads: Measurement,
    /// One-thread seconds over N-thread seconds, for the whole runs.
    pub speedup: f64,
    /// The same ratio over each fifth of the run's work, in order (the turns cut where the
    /// one-thread run's time passes a fifth of its total): how steady it was.
    pub speedup_by_fifth: Vec<f64>,
    /// Turns each run took (episodes, or rollouts).
    pub turns: usize,
    /// Whether the two runs ended with the same last return and the same work, as they must.
    pub same_results: bool,
    /// What N one-thread copies computing at the same time reach.
    pub ceiling: Ceiling,
}

/// What N cores of the host give: N copies of the one-thread run, computing at the same time,
/// timed in their own turns of the rotation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ceiling {
    /// Copies (N).
    pub copies: usize,
    /// N × the one-thread run's seconds over the copies' seconds, each turn timed to its
    /// slowest copy: what a split into N equal fixed parts could reach.
    pub speedup: f64,
    /// The same with each turn's work shared by the copies' own paces (one over the sum of
    /// 1/tᵢ): what a split whose parts move to the faster cores could reach.
    pub balanced: f64,
    /// The split run's speed-up as a share of `balanced` (0–1).
    pub share: f64,
    /// Whether every copy ended with the one-thread run's turns, work and last return.
    pub same_results: bool,
}

/// Whose turn it is among the sides, which take it in rotation, and who has finished.
struct Baton {
    state: Mutex<(usize, Vec<bool>)>,
    changed: Condvar,
}

impl Baton {
    fn new(sides: usize) -> Baton {
        Baton { state: Mutex::new((0, vec![false; sides])), changed: Condvar::new() }
    }

    /// Blocks until it is `side`'s turn.
    fn wait_for(&self, side: usize) {
        let mut s = self.state.lock().unwrap_or_else(|e| e.into_inner());
        while s.0 != side {
            s = self.changed.wait(s).unwrap_or_else(|e| e.into_inner());
        }
    }

    /// Gives the turn to the next side that has not finished (back to `side` when it is the
    /// last one left); `finished` marks this side done.
    fn hand_over(&self, side: usize, finished: bool) {
        let mut s = self.state.lock().unwrap_or_else(|e| e.into_inner());
        s.1[side] |= finished;
        let sides = s.1.len();
        if let Some(next) = (1..=sides).map(|k| (side + k) % sides).find(|&i| !s.1[i]) {
            s.0 = next;
        }
        self.changed.notify_all();
    }
}

/// The copies of [`Ceiling`] as one side of the rotation: each copy computes its episode, the
/// last to end one hands the turn over and waits for it to come back, and then all go on.
struct Group<'b> {
    baton: &'b Baton,
    side: usize,
    state: Mutex<Meeting>,
    changed: Condvar,
}

/// Where the copies of a [`Group`] are.
struct Meeting {
    /// Copies still training.
    training: usize,
    /// Copies at the meeting point.
    waiting: usize,
    /// Meetings held: the group has held the turn once one has.
    held: u64,
}

impl<'b> Group<'b> {
    /// The group of `copies` that takes `side`'s turns.
    fn new(baton: &'b Baton, side: usize, copies: usize) -> Self {
        let meeting = Meeting { training: copies, waiting: 0, held: 0 };
        Group { baton, side, state: Mutex::new(meeting), changed: Condvar::new() }
    }

    /// Waits at the meeting point until every copy still training is there.
    fn meet(&self) {
        let mut s = self.state.lock().unwrap_or_else(|e| e.into_inner());
        s.waiting += 1;
        let held = s.held;
        if s.waiting == s.training {
            self.release(&mut s);
        } else {
            while s.held == held {
                s = self.changed.wait(s).unwrap_or_else(|e| e.into_inner());
            }
        }
    }

    /// One copy has ended (or failed): the group no longer waits for it, and when it was the
    /// last, the group is done.
    fn leave(&self) {
        let mut s = self.state.lock().unwrap_or_else(|e| e.into_inner());
        s.training -= 1;
        if s.training == 0 {
            self.baton.hand_over(self.side, true);
        } else if s.waiting == s.training {
            self.release(&mut s);
        }
    }

    fn release(&self, s: &mut Meeting) {
        if s.held > 0 {
            self.baton.hand_over(self.side, false);
        }
        self.baton.wait_for(self.side);
        s.waiting = 0;
        s.held += 1;
        self.changed.notify_all();
    }
}

/// How a side takes its turns: one run holding the baton, or the copies of a [`Group`].
trait Turns: Sync {
    /// Blocks until the side may start.
    fn start(&self);
    /// At the end of one of the side's turns: blocks until its next.
    fn next(&self);
    /// The side (or this copy of it) has ended, however it ended.
    fn end(&self);
}

/// One run's turns, by the baton.
struct Alone<'b>(&'b Baton, usize);

impl Turns for Alone<'_> {
    fn start(&self) {
        self.0.wait_for(self.1);
    }
    fn next(&self) {
        self.0.hand_over(self.1, false);
        self.0.wait_for(self.1);
    }
    fn end(&self) {
        self.0.hand_over(self.1, true);
    }
}

impl Turns for Group<'_> {
    fn start(&self) {
        self.meet();
    }
    fn next(&self) {
        self.meet();
    }
    fn end(&self) {
        self.leave();
    }
}

/// What one side (or one copy) measured: its run, the seconds of each turn, its multiply-adds.
struct Side {
    run: Result<TrainSummary, TrainError>,
    turns: Vec<f64>,
    multiply_adds: u64,
    last_return: Option<f64>,
}

impl Side {
    /// The run's summary, or its error as the workload's at `threads`.
    fn summary(&self, workload: &str, threads: usize) -> Result<&TrainSummary, TrainError> {
        self.run.as_ref().map_err(|e| TrainError::Config(format!("{workload} at {threads} threads: {e}")))
    }

    /// Whether `other` did the same work to the same end.
    fn same_as(&self, other: &Side) -> bool {
        self.turns.len() == other.turns.len()
            && self.multiply_adds == other.multiply_adds
            && self.last_return.map(f64::to_bits) == other.last_return.map(f64::to_bits)
    }
}

/// Trains one side, holding the turn from its start to each episode's end.
fn side(workload: &Workload, quick: bool, threads: usize, taking: &dyn Turns) -> Side {
    /// Ends the side however it ends, a panic included, so the others do not wait for a turn
    /// that never comes.
    struct Finish<'t>(&'t dyn Turns);
    impl Drop for Finish<'_> {
        fn drop(&mut self) {
            self.0.end();
        }
    }
    taking.start();
    let _finish = Finish(taking);
    let mut turns = Vec::new();
    let mut last_return = None;
    let work = crate::nn::flops::multiply_adds();
    let mut started = Instant::now();
    let run = workload.config(quick, threads).and_then(|config| {
        train_in_memory(&config, &mut |p: &crate::train::Progress| {
            if p.episodes > 0 {
                last_return = Some(p.last_return);
            }
            turns.push(started.elapsed().as_secs_f64());
            taking.next();
            started = Instant::now();
            ControlFlow::Continue(())
        })
        .map(|InMemoryRun { summary, .. }| summary)
    });
    turns.push(started.elapsed().as_secs_f64());
    let multiply_adds = crate::nn::flops::multiply_adds() - work;
    Side { run, turns, multiply_adds, last_return }
}

/// Runs `workload` at one thread and at `threads` side by side, with `threads` one-thread
/// copies for the ceiling, measures the peak again after them, and measures both against the
/// higher of `before` and that peak, which is returned for the next workload to start from.
pub fn run(
    workload: &Workload,
    quick: bool,
    threads: usize,
    before: &Peak,
) -> Result<(SideBySide, Peak), TrainError> {
    let baton = Baton::new(3);
    let group = Group::new(&baton, 2, threads);
    let (one, many, copies) = std::thread::scope(|s| {
        let one = s.spawn(|| side(workload, quick, 1, &Alone(&baton, 0)));
        let many = s.spawn(|| side(workload, quick, threads, &Alone(&baton, 1)));
        let copies: Vec<_> = (0..threads).map(|_| s.spawn(|| side(workload, quick, 1, &group))).collect();
        (one.join(), many.join(), copies.into_iter().map(|c| c.join()).collect::<Result<Vec<_>, _>>())
    });
    let (Ok(one), Ok(many), Ok(copies)) = (one, many, copies) else {
        return Err(TrainError::Config(format!("a side of the {} workload panicked", workload.name)));
    };
    let after = peak::measure();
    let peak_gflops = before.gflops.max(after.gflops);
    let measure = |s: &Side, threads: usize| -> Result<Measurement, TrainError> {
        let summary = s.summary(workload.name, threads)?;
        let u = summary.update_time;
        Ok(Measurement {
            name: workload.name,
            what: workload.what,
            steps: summary.steps,
            threads,
            training: Timing::new(s.turns.iter().sum(), s.multiply_adds, peak_gflops, threads),
            // Both runs' threads together: not one run's.
            cpu_seconds: None,
            update_calls: u.calls,
            updates: Timing::new(u.seconds, u.multiply_adds, peak_gflops, threads),
            last_return: s.last_return,
            peak_before_gflops: before.gflops,
            peak_after_gflops: after.gflops,
            peak_gflops,
        })
    };
    let (one_m, many_m) = (measure(&one, 1)?, measure(&many, threads)?);
    for copy in &copies {
        copy.summary(workload.name, 1)?;
    }
    let turns = one.turns.len().min(many.turns.len());
    let fifths = by_fifth_of_work(&one.turns[..turns], &many.turns[..turns]);
    let speedup = one_m.training.seconds / many_m.training.seconds.max(1e-12);
    let ceiling = ceiling(&one, &copies, speedup);
    Ok((
        SideBySide {
            one_thread: one_m,
            threads: many_m,
            speedup,
            speedup_by_fifth: fifths,
            turns,
            same_results: one.same_as(&many),
            ceiling,
        },
        after,
    ))
}

/// The copies' turns against the one-thread run's.
fn ceiling(one: &Side, copies: &[Side], speedup: f64) -> Ceiling {
    let turns: Vec<&[f64]> = copies.iter().map(|c| c.turns.as_slice()).collect();
    let (fixed, balanced) = ceilings(&one.turns, &turns);
    Ceiling {
        copies: copies.len(),
        speedup: fixed,
        balanced,
        share: speedup / balanced.max(1e-12),
        same_results: copies.iter().all(|c| one.same_as(c)),
    }
}

/// The ceilings from the seconds of each turn, alone and of each copy: turn by turn, the
/// slowest copy (fixed parts), and the copies' paces summed (parts that move).
fn ceilings(alone: &[f64], copies: &[&[f64]]) -> (f64, f64) {
    let turns = copies.iter().map(|c| c.len()).min().unwrap_or(0);
    let (mut slowest, mut shared) = (0.0, 0.0);
    for t in 0..turns {
        slowest += copies.iter().map(|c| c[t]).fold(0.0, f64::max);
        // Each copy does a turn's work in tᵢ, so together they do it in 1 / Σ 1/tᵢ when each
        // takes the share its pace allows.
        let pace: f64 = copies.iter().map(|c| 1.0 / c[t].max(1e-12)).sum();
        shared += 1.0 / pace;
    }
    let alone: f64 = alone.iter().sum();
    (copies.len() as f64 * alone / slowest.max(1e-12), alone / shared.max(1e-12))
}

/// The ratio of `one`'s to `many`'s time over each fifth of the work: consecutive turns, cut
/// where `one`'s running total passes k/5 of its whole. The random warm-up of an off-policy run
/// is many turns of almost no time, which fifths of the turns would weigh as much as the rest.
fn by_fifth_of_work(one: &[f64], many: &[f64]) -> Vec<f64> {
    let total: f64 = one.iter().sum();
    let mut out = Vec::new();
    let (mut mine, mut theirs, mut done) = (0.0, 0.0, 0.0);
    for (a, b) in one.iter().zip(many) {
        mine += a;
        theirs += b;
        done += a;
        // A long turn may pass more than one cut: each fifth it ends takes its ratio.
        let mut ended = 0;
        while out.len() + ended < 5 && done >= total * (out.len() + ended + 1) as f64 / 5.0 - 1e-12 {
            ended += 1;
        }
        if ended > 0 && theirs > 0.0 {
            out.extend(std::iter::repeat_n(mine / theirs, ended));
            mine = 0.0;
            theirs = 0.0;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::{by_fifth_of_work, ceilings, Alone, Baton, Group, Turns};
    use std::sync::Mutex;

    #[test]
    fn the_ceilings_are_the_slowest_copy_and_the_paces_summed() {
        assert_eq!(ceilings(&[1.0, 1.0], &[&[1.0, 1.0], &[1.0, 1.0]]), (2.0, 2.0));
        // A copy at half pace: fixed halves wait for it (1×); shared by pace, 1 + ½ (1.5×).
        let (fixed, balanced) = ceilings(&[1.0, 1.0], &[&[1.0, 1.0], &[2.0, 2.0]]);
        assert!((fixed - 1.0).abs() < 1e-12 && (balanced - 1.5).abs() < 1e-12, "{fixed} {balanced}");
    }

    /// Three sides, the third two copies, log their turns: each turn goes 0, 1, then both
    /// copies, then 0 again; a copy that ends early (`short`) does not hold the other up.
    fn rotation(short: usize) -> Vec<(usize, usize)> {
        let baton = Baton::new(3);
        let group = Group::new(&baton, 2, 2);
        let log = Mutex::new(Vec::new());
        let work = |who: usize, turns: usize, taking: &dyn Turns| {
            taking.start();
            for t in 0..turns {
                log.lock().unwrap().push((who, t));
                std::thread::sleep(std::time::Duration::from_millis(2));
                if t + 1 < turns {
                    taking.next();
                }
            }
            taking.end();
        };
        std::thread::scope(|s| {
            s.spawn(|| work(0, 4, &Alone(&baton, 0)));
            s.spawn(|| work(1, 4, &Alone(&baton, 1)));
            s.spawn(|| work(2, 4, &group));
            s.spawn(|| work(3, short, &group));
        });
        log.into_inner().unwrap()
    }

    #[test]
    fn the_sides_take_turns_in_rotation_and_the_copies_compute_together() {
        for short in [4, 1] {
            let log = rotation(short);
            let at = |who: usize, t: usize| log.iter().position(|&e| e == (who, t)).unwrap();
            for t in 0..4 {
                assert!(at(0, t) < at(1, t) && at(1, t) < at(2, t), "{log:?}");
                if t < short {
                    assert!(at(1, t) < at(3, t), "{log:?}");
                }
                if t < 3 {
                    let copies_end = if t < short { at(2, t).max(at(3, t)) } else { at(2, t) };
                    assert!(copies_end < at(0, t + 1), "{log:?}");
                }
            }
            assert_eq!(log.len(), 12 + short, "{log:?}");
        }
    }

    #[test]
    fn fifths_are_cut_by_the_one_thread_time_not_by_the_count_of_turns() {
        // Ten turns of nothing, then five equal ones: each fifth is one of the five.
        let one: Vec<f64> = [vec![1e-6; 10], vec![1.0; 5]].concat();
        let many: Vec<f64> = [vec![1e-6; 10], vec![0.5, 0.5, 0.5, 0.5, 0.25]].concat();
        let fifths = by_fifth_of_work(&one, &many);
        assert_eq!(fifths.len(), 5, "{fifths:?}");
        assert!((fifths[0] - 2.0).abs() < 1e-4 && (fifths[4] - 4.0).abs() < 1e-9, "{fifths:?}");
        // A turn of most of the work ends four fifths at once, with the turn before it.
        assert_eq!(by_fifth_of_work(&[1.0, 8.0, 1.0], &[1.0, 4.0, 1.0]), [1.8, 1.8, 1.8, 1.8, 1.0]);
    }
}
