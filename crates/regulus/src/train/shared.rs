//! The pieces both training loops share: the periodic evaluation with its stop criterion,
//! the progress report, the final checkpoint and the summary.

use super::board::UpdateTags;
use super::checkpoint;
use super::metrics::UpdateRecord;
use super::metrics::{EvalRecord, MetricsLog};
use super::{
    mean_std, EvalSummary, LoopConfig, LoopState, Progress, ProgressEvent, RunDir, TrainError, TrainSummary,
};
use crate::agent::Agent;
use crate::env::Env;
use crate::replay::ReplayBuffer;

/// Opens the run directory's logs (none without a run directory), keeping the rows up to
/// the step the run continues from.
pub(super) fn open_log(
    run: Option<&RunDir>,
    state: &LoopState,
    config: &LoopConfig,
    tags: UpdateTags,
) -> Result<Option<MetricsLog>, TrainError> {
    let logged_updates = state.updates - state.pending_updates.len() as u64;
    let board = config.tensorboard.then_some(tags);
    run.map(|dir| MetricsLog::open(&dir.path, state.step, logged_updates, board)).transpose()
}

/// Evaluations every `eval_every` env steps: `eval_episodes` deterministic episodes of the
/// agent's current policy on a separate env, each from a reset seeded `1 000 000 + step + k`,
/// so that evaluations never share a start with training.
pub(super) struct Evaluations {
    /// The multiple of `eval_every` at which the last evaluation was due.
    last_due: u64,
}

impl Evaluations {
    /// The schedule for a run at `state.step` (a resumed run keeps its rhythm).
    pub fn new(config: &LoopConfig, state: &LoopState) -> Self {
        Self { last_due: state.step - state.step % config.eval_every.max(1) }
    }

    /// Evaluates when one is due, logs it, and sets `state.stopped` when the mean return
    /// reaches `stop_return` (the thesis stops there, §3.2); returns the result when it ran.
    pub fn run_if_due(
        &mut self,
        config: &LoopConfig,
        eval_env: &mut dyn Env,
        agent: &dyn Agent,
        state: &mut LoopState,
        log: Option<&mut MetricsLog>,
    ) -> Result<Option<EvalSummary>, TrainError> {
        if config.eval_every == 0 || state.step < self.last_due + config.eval_every {
            return Ok(None);
        }
        self.last_due = state.step - state.step % config.eval_every;
        let mut policy = policy_of(agent, state);
        let results = crate::policy::run_episodes(
            eval_env,
            policy.as_mut(),
            config.eval_episodes,
            1_000_000 + state.step,
        )?;
        let (mean, std) = mean_std(&results.returns);
        state.last_eval = Some(mean);
        let success_rate = results.success_rate;
        let lengths = &results.lengths;
        let mean_length = lengths.iter().sum::<usize>() as f64 / lengths.len().max(1) as f64;
        if let Some(log) = log {
            let record = EvalRecord {
                step: state.step,
                mean_return: mean,
                std_return: std,
                success_rate,
                mean_length,
            };
            log.eval(&record)?;
        }
        if config.stop_return.is_some_and(|t| mean >= t) {
            state.stopped = true;
        }
        Ok(Some(EvalSummary {
            step: state.step,
            mean_return: mean,
            std_return: std,
            mean_length,
            success_rate,
        }))
    }
}

/// The agent's deterministic policy as the run acts: behind the loop's observation
/// statistics when it normalizes (evaluations, and a run loaded back from its checkpoint).
pub(super) fn policy_of(agent: &dyn Agent, state: &LoopState) -> Box<dyn crate::policy::Policy> {
    let policy = agent.policy();
    match &state.obs_rms {
        Some(stats) => Box::new(crate::policy::NormalizedPolicy::new(policy, stats.clone())),
        None => policy,
    }
}

/// What the loop tells its caller: the counters of the state with what this call has seen
/// (the last evaluation and update row, the newest checkpoint).
pub(super) struct Reporter {
    start_step: u64,
    started: std::time::Instant,
    total_steps: u64,
    /// The last evaluation of this call.
    pub evaluation: Option<EvalSummary>,
    /// The last row of update metrics of this call.
    pub update: Option<UpdateRecord>,
    /// The step of the run directory's checkpoint.
    pub checkpoint_step: Option<u64>,
}

impl Reporter {
    /// The reporter of a call continuing `state` (a checkpoint found in `run` is the one the
    /// state was loaded from).
    pub fn new(
        config: &LoopConfig,
        state: &LoopState,
        run: Option<&RunDir>,
        started: std::time::Instant,
    ) -> Self {
        Self {
            start_step: state.step,
            started,
            total_steps: config.total_steps,
            evaluation: None,
            update: None,
            checkpoint_step: run.filter(|d| d.checkpoint().exists()).map(|_| state.step),
        }
    }

    /// The report of `event` at the state's step.
    pub fn report(&self, event: ProgressEvent, state: &LoopState, last_return: f64) -> Progress {
        Progress {
            event,
            step: state.step,
            start_step: self.start_step,
            total_steps: self.total_steps,
            episodes: state.episodes,
            last_return,
            last_eval: state.last_eval,
            evaluation: self.evaluation,
            update: self.update,
            checkpoint_step: self.checkpoint_step,
            seconds: self.started.elapsed().as_secs_f64(),
            q_overestimate: state.q_overestimate,
        }
    }
}

/// A checkpoint of the run: the logs are flushed first, so that they never lag behind it.
pub(super) fn save_checkpoint(
    dir: &RunDir,
    log: Option<&mut MetricsLog>,
    agent: &dyn Agent,
    replay: Option<&dyn ReplayBuffer>,
    state: &LoopState,
) -> Result<(), TrainError> {
    if let Some(log) = log {
        log.flush()?;
    }
    checkpoint::save(&dir.checkpoint(), agent, replay, state)
}

/// The summary of a call that started at `started`.
pub(super) fn summary(
    state: &LoopState,
    start_step: u64,
    interrupted: bool,
    started: std::time::Instant,
    update_time: super::UpdateTime,
) -> TrainSummary {
    TrainSummary {
        steps: state.step,
        start_step,
        episodes: state.episodes,
        last_eval: state.last_eval,
        stopped_early: state.stopped,
        interrupted,
        seconds: started.elapsed().as_secs_f64(),
        q_overestimate: state.q_overestimate,
        update_time,
    }
}
