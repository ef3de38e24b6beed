//! The training loop for on-policy agents ([`OnPolicyAgent`]: PPO, Schulman et al. 2017,
//! Algorithm 1) on a [`VecEnv`], SB3's `OnPolicyAlgorithm`, with the evaluation, metrics and
//! checkpoints of the off-policy loop ([`super::off_policy`]):
//!
//! 1. **rollout**: run the current policy for `n_steps` steps in each of the `n_envs` copies
//!    (or, for an agent that learns from whole episodes, until the one copy has ended
//!    [`RolloutSpec::episodes`] episodes);
//!    the env receives the clipped, scaled action, the buffer keeps the unclipped one, and the
//!    reward the agent learns from ([`OnPolicyAgent::learning_rewards`]: the raw one, or scaled
//!    where the agent normalizes rewards). When a
//!    copy's episode is *truncated* (and not terminated), `γ · V(final observation)` is added
//!    to that step's reward (SB3's bootstrap), so the time limit does not read as a terminal
//!    state; the vector env has already reset that copy (same-step autoreset);
//! 2. **advantages**: GAE(γ, λ) with `V(o_T)` of the observations after the last step;
//! 3. **update**: [`OnPolicyAgent::train_on_rollout`] (PPO: K epochs of minibatch steps on
//!    the clipped objective);
//! 4. **evaluate** every `eval_every` env steps (at the first rollout boundary after each
//!    multiple), `eval_episodes` deterministic episodes on a separate env, and stop when
//!    their mean return reaches `stop_return`;
//! 5. **checkpoint** every `checkpoint_every` env steps, at the rollout boundary after the
//!    update, and after every evaluation with `checkpoint_at_eval`.
//!
//! Of [`LoopConfig`] this loop reads `total_steps`, `eval_every`, `eval_episodes`,
//! `stop_return` and `checkpoint_every`; one `updates.csv` row is written per rollout (the
//! means over its minibatch steps; `updates` counts gradient steps). The rollout settings
//! (`n_envs`, `n_steps`, γ, λ) are the agent's ([`OnPolicyAgent::rollout_spec`]). Env steps are
//! counted over all copies (as SB3's `num_timesteps`), so a run ends at the first rollout
//! boundary at or after `total_steps`.
//!
//! **Bit-exact resume.** A rollout boundary falls in the middle of episodes, and an env's
//! mid-episode state cannot be saved through the [`Env`] trait. So at every periodic
//! checkpoint — whether or not a run directory is given, so that runs with and without one
//! are the same — every copy starts a new episode from a reset seeded by the loop's
//! generator (drawn right after the checkpoint is written; the cut episodes are bootstrapped
//! with `V(o_T)` in step 2 exactly like a time limit, and are not logged as episodes). A run
//! resumed from a periodic checkpoint therefore continues bit-identically. An interrupted run
//! (the progress callback answered `Break`) keeps the last checkpoint it has, so `resume`
//! redoes the steps since and stays bit-exact; only a run with no checkpoint yet writes one
//! where it stopped (its resume starts new episodes there). Likewise the final checkpoint:
//! continuing a finished run with more steps restarts the episodes at that point.

use super::board::UpdateTags;
use super::interrupt;
use super::metrics::{EpisodeRecord, MetricsLog, UpdateRecord};
use super::shared::{self, Evaluations, Reporter};
use super::{LoopConfig, LoopState, Progress, ProgressEvent, RunDir, TrainError, TrainSummary, UpdateTime};
use crate::agent::{OnPolicyAgent, RolloutSpec};
use crate::env::{Action, Env, Space, VecEnv};
use rand::Rng;
use std::ops::ControlFlow;

/// Runs (or continues, from `state`) the on-policy loop on the copies of `envs`; see the
/// module docs.
///
/// `envs` must have the agent's `n_envs` copies with the observation width and action
/// dimension the agent was built for. Writes `episodes.csv`, `updates.csv`,
/// `evaluations.csv` and `checkpoint.bin` into `run` when given.
#[allow(clippy::too_many_arguments)]
pub fn train(
    config: &LoopConfig,
    envs: &mut VecEnv,
    eval_env: &mut dyn Env,
    agent: &mut dyn OnPolicyAgent,
    state: &mut LoopState,
    run: Option<&RunDir>,
    progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
) -> Result<TrainSummary, TrainError> {
    config.validate()?;
    if config.normalize_observations {
        return Err(TrainError::Config(format!(
            "loop.normalize_observations is for off-policy agents; {} normalizes with its own normalize_observations (e.g. [ppo] normalize_observations = true)",
            agent.name()
        )));
    }
    let started = std::time::Instant::now();
    let start_step = state.step;
    if state.is_done(config) {
        // Nothing to train: the run, and its checkpoint's generator, stay as they are.
        return Ok(shared::summary(state, start_step, false, started, UpdateTime::default()));
    }
    let spec = agent.rollout_spec();
    check_shapes(envs, agent, &spec)?;
    let mut log = shared::open_log(run, state, config, UpdateTags::OnPolicy)?;
    let mut collector =
        Collector::new(&spec, agent.obs_dim(), agent.act_dim(), agent.discrete_actions().is_some());
    collector.restart(envs, agent, state)?;
    let mut update_time = UpdateTime::default();
    let mut since_checkpoint = 0u64;
    let mut has_checkpoint = run.is_some_and(|d| d.checkpoint().exists());
    let mut evaluations = Evaluations::new(config, state);
    let mut interrupted = false;
    let mut reporter = Reporter::new(config, state, run, started);
    let mut final_evaluation = false;
    agent.rollout_mut().clear();
    while !state.is_done(config) {
        // 1. Run π_θold for T steps in each of the N copies.
        let before = state.step;
        collector.collect(envs, agent, state, log.as_mut())?;
        since_checkpoint += state.step - before;
        // 2. Advantage estimates Â_1 … Â_T, bootstrapped with V(o_T).
        collector.compute_advantages(agent);
        // 3. Optimize the surrogate for K epochs; θ_old ← θ.
        let update = update_time.time(|| agent.train_on_rollout());
        state.updates += update.gradient_steps;
        let record =
            UpdateRecord { step: state.step, updates: state.updates, ..UpdateRecord::from(update.stats) };
        let row = if spec.rollouts_per_row <= 1 {
            log.as_mut().map(|l| l.update(&record)).transpose()?;
            Some(record)
        } else {
            // A window of rollouts makes a row; the open window travels in the checkpoint.
            state.pending_updates.push(record);
            (state.pending_updates.len() >= spec.rollouts_per_row)
                .then(|| close_window(state, log.as_mut()))
                .transpose()?
        };
        if let Some(row) = row {
            reporter.update = Some(row);
            log.as_mut()
                .map(|l| l.update_extras(row.step, &agent.diagnostics(row.step), None))
                .transpose()?;
        }
        // 4. Evaluate.
        let evaluated = evaluations.run_if_due(config, eval_env, agent, state, log.as_mut())?;
        if evaluated.is_some() {
            reporter.evaluation = evaluated;
        }
        if progress(&reporter.report(ProgressEvent::Rollout, state, collector.last_return)).is_break()
            || interrupt::stop_requested()
        {
            interrupted = true;
            break;
        }
        // 5. Periodic checkpoint, and new episodes from the loop's generator (not at the
        //    end of the run: the final checkpoint below covers it).
        let ending = state.is_done(config);
        let periodic = config.checkpoint_every > 0 && since_checkpoint >= config.checkpoint_every;
        if (periodic || (config.checkpoint_at_eval && evaluated.is_some())) && !ending {
            if let Some(dir) = run {
                shared::save_checkpoint(dir, log.as_mut(), agent, None, state)?;
                has_checkpoint = true;
                reporter.checkpoint_step = Some(state.step);
            }
            since_checkpoint = 0;
            collector.restart(envs, agent, state)?;
            if run.is_some()
                && progress(&reporter.report(ProgressEvent::Checkpoint, state, collector.last_return))
                    .is_break()
            {
                interrupted = true;
                break;
            }
        }
        // 6. Report the evaluation (the run's last one once its final checkpoint is written).
        if evaluated.is_some() {
            if ending {
                final_evaluation = true;
            } else if progress(&reporter.report(ProgressEvent::Evaluation, state, collector.last_return))
                .is_break()
            {
                interrupted = true;
                break;
            }
        }
    }
    if let Some(dir) = run {
        // On an interruption the last checkpoint stays (resume redoes the steps since it,
        // bit-exactly); otherwise this is what `eval` loads and `--resume` continues from.
        if interrupted && has_checkpoint {
            log.as_mut().map(|l| l.flush()).transpose()?;
        } else {
            if !state.pending_updates.is_empty() {
                // The run's last, partial window of rollouts is a row of its own.
                close_window(state, log.as_mut())?;
            }
            shared::save_checkpoint(dir, log.as_mut(), agent, None, state)?;
            reporter.checkpoint_step = Some(state.step);
        }
    }
    if final_evaluation {
        // The run is over: the answer cannot stop anything.
        let _ = progress(&reporter.report(ProgressEvent::Evaluation, state, collector.last_return));
    }
    Ok(shared::summary(state, start_step, interrupted, started, update_time))
}

/// Writes the mean of the open window of rollouts as a row of `updates.csv`, empties it,
/// and returns the row.
fn close_window(state: &mut LoopState, log: Option<&mut MetricsLog>) -> Result<UpdateRecord, TrainError> {
    let row = UpdateRecord::mean(&state.pending_updates);
    state.pending_updates.clear();
    log.map(|l| l.update(&row)).transpose()?;
    Ok(row)
}

fn check_shapes(envs: &VecEnv, agent: &dyn OnPolicyAgent, spec: &RolloutSpec) -> Result<(), TrainError> {
    let (n, od, ad) = (spec.n_envs, agent.obs_dim(), agent.act_dim());
    if spec.episodes.is_some_and(|k| k == 0 || n != 1) {
        return Err(TrainError::Config(format!(
            "{} collects whole episodes: it needs one env copy and at least one episode per rollout",
            agent.name()
        )));
    }
    if envs.num_envs() != n {
        return Err(TrainError::Config(format!(
            "the vector env has {} copies but the agent collects from n_envs = {n}",
            envs.num_envs()
        )));
    }
    match (envs.action_space(), agent.discrete_actions()) {
        (Space::Box { low, .. }, None) if low.len() == ad => {}
        (Space::Discrete { n }, Some(k)) if *n == k => {}
        (other, None) => {
            return Err(TrainError::Config(format!(
                "{} was built for a {ad}-dimensional action box, the env has {}",
                agent.name(),
                other.describe()
            )))
        }
        (other, Some(k)) => {
            return Err(TrainError::Config(format!(
                "{} was built for {k} discrete actions, the env has {}",
                agent.name(),
                other.describe()
            )))
        }
    }
    if envs.observation_space().dim() != od {
        return Err(TrainError::Config(format!(
            "{} was built for {od} observation values, the env gives {}",
            agent.name(),
            envs.observation_space().dim()
        )));
    }
    Ok(())
}

/// The buffers of one rollout, allocated once, and the episodes in progress in each copy.
struct Collector {
    n: usize,
    /// Whole episodes per rollout, when the agent learns from episodes (else `n_steps` steps).
    episodes: Option<usize>,
    /// Whether the env takes action indices (`Action::Discrete`).
    discrete: bool,
    n_steps: usize,
    ad: usize,
    gamma: f32,
    gae_lambda: f32,
    raw_obs: Vec<f64>,
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    actions: Vec<f32>,
    env_actions: Vec<f64>,
    log_probs: Vec<f32>,
    values: Vec<f32>,
    last_values: Vec<f32>,
    rewards: Vec<f32>,
    raw_rewards: Vec<f64>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    dones: Vec<bool>,
    final_obs: Vec<f32>,
    episode_returns: Vec<f64>,
    episode_lens: Vec<u64>,
    episode_interventions: Vec<u64>,
    spare_actions: Vec<Action<'static>>,
    /// Return of the last episode that ended (NaN before the first).
    last_return: f64,
}

impl Collector {
    fn new(spec: &RolloutSpec, od: usize, ad: usize, discrete: bool) -> Self {
        let n = spec.n_envs;
        Self {
            n,
            episodes: spec.episodes,
            discrete,
            n_steps: spec.n_steps,
            ad,
            gamma: spec.gamma as f32,
            gae_lambda: spec.gae_lambda as f32,
            raw_obs: vec![0.0; n * od],
            obs: vec![0.0; n * od],
            next_obs: vec![0.0; n * od],
            actions: vec![0.0; n * ad],
            env_actions: vec![0.0; n * ad],
            log_probs: vec![0.0; n],
            values: vec![0.0; n],
            last_values: vec![0.0; n],
            rewards: vec![0.0; n],
            raw_rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            dones: vec![false; n],
            final_obs: vec![0.0; od],
            episode_returns: vec![0.0; n],
            episode_lens: vec![0; n],
            episode_interventions: vec![0; n],
            spare_actions: Vec::with_capacity(n),
            last_return: f64::NAN,
        }
    }

    /// Starts a new episode in every copy, seeded from the loop's generator.
    fn restart(
        &mut self,
        envs: &mut VecEnv,
        agent: &mut dyn OnPolicyAgent,
        state: &mut LoopState,
    ) -> Result<(), TrainError> {
        self.raw_obs.copy_from_slice(envs.reset(Some(state.rng.random()))?);
        agent.prepare_observations(&self.raw_obs, &mut self.obs, true);
        agent.on_restart();
        self.episode_returns.fill(0.0);
        self.episode_lens.fill(0);
        self.episode_interventions.fill(0);
        Ok(())
    }

    /// Steps every copy `n_steps` times (or until the episodes of a whole-episode rollout have
    /// ended) with the agent's policy into its rollout buffer,
    /// logging the episodes that end.
    fn collect(
        &mut self,
        envs: &mut VecEnv,
        agent: &mut dyn OnPolicyAgent,
        state: &mut LoopState,
        mut log: Option<&mut MetricsLog>,
    ) -> Result<(), TrainError> {
        let (n, ad) = (self.n, self.ad);
        let mut ended = 0usize;
        for t in 0.. {
            let enough = match self.episodes {
                Some(k) => ended >= k,
                None => t == self.n_steps,
            };
            if enough {
                break;
            }
            agent.act(&self.obs, &mut self.actions, &mut self.log_probs, &mut self.values);
            agent.to_env_actions(&self.actions, &mut self.env_actions);
            let mut refs = recycle(std::mem::take(&mut self.spare_actions));
            if self.discrete {
                refs.extend(self.env_actions.iter().map(|&a| Action::Discrete(a as usize)));
            } else {
                refs.extend(self.env_actions.chunks_exact(ad).map(Action::Continuous));
            }
            let step = envs.step(&refs)?;
            self.raw_obs.copy_from_slice(step.observations);
            self.raw_rewards.copy_from_slice(step.rewards);
            self.terminated.copy_from_slice(step.terminated);
            self.truncated.copy_from_slice(step.truncated);
            for (count, corrected) in self.episode_interventions.iter_mut().zip(step.corrected) {
                *count += u64::from(*corrected);
            }
            self.spare_actions = recycle(refs);
            // The observation statistics see the new observations before anything is
            // normalized with them (SB3's VecNormalize).
            agent.prepare_observations(&self.raw_obs, &mut self.next_obs, true);
            for i in 0..n {
                self.dones[i] = self.terminated[i] || self.truncated[i];
            }
            agent.learning_rewards(&self.raw_rewards, &self.dones, &mut self.rewards);
            for i in 0..n {
                if self.truncated[i] && !self.terminated[i] {
                    // Bootstrap through the time limit: r ← r + γ V(final observation).
                    let fin = envs.final_observation(i).expect("a truncated copy has a final observation");
                    let mut final_value = [0.0f32; 1];
                    agent.prepare_observations(fin, &mut self.final_obs, false);
                    agent.predict_values(&self.final_obs, &mut final_value);
                    self.rewards[i] += self.gamma * final_value[0];
                }
            }
            let rollout = agent.rollout_mut();
            rollout.push(&self.obs, &self.actions, &self.log_probs, &self.values, &self.rewards, &self.dones);
            std::mem::swap(&mut self.obs, &mut self.next_obs);
            state.step += n as u64;
            for i in 0..n {
                self.episode_returns[i] += self.raw_rewards[i];
                self.episode_lens[i] += 1;
                if self.dones[i] {
                    ended += 1;
                    state.episodes += 1;
                    self.last_return = self.episode_returns[i];
                    let record = EpisodeRecord {
                        // The step count at the end of this vector step.
                        step: state.step,
                        episode: state.episodes,
                        episode_return: self.episode_returns[i],
                        length: self.episode_lens[i],
                        terminated: self.terminated[i],
                        interventions: self.episode_interventions[i],
                    };
                    log.as_deref_mut().map(|l| l.episode(&record)).transpose()?;
                    self.episode_returns[i] = 0.0;
                    self.episode_lens[i] = 0;
                    self.episode_interventions[i] = 0;
                }
            }
        }
        Ok(())
    }

    /// GAE over the full rollout, bootstrapped with V of the observations after its last step.
    fn compute_advantages(&mut self, agent: &mut dyn OnPolicyAgent) {
        agent.predict_values(&self.obs, &mut self.last_values);
        agent.rollout_mut().set_next_obs(&self.obs);
        agent.rollout_mut().compute_returns_and_advantages(&self.last_values, self.gamma, self.gae_lambda);
    }
}

/// Re-types an emptied vector of actions so that its allocation is reused for actions that
/// borrow another buffer (in-place `collect` of a vector of the same layout).
fn recycle<'b>(mut v: Vec<Action<'_>>) -> Vec<Action<'b>> {
    v.clear();
    v.into_iter().map(|_| unreachable!("the vector is empty")).collect()
}
