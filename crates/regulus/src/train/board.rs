//! What a run shows in TensorBoard, under Stable-Baselines3's tag names so that a user's
//! dashboards and habits carry over: `rollout/ep_rew_mean` and `rollout/ep_len_mean` (over
//! the last 100 episodes, as SB3's `ep_info_buffer`), `eval/mean_reward`,
//! `eval/mean_ep_length`, the losses, `train/mean_q`, the agent's own scalars
//! (`train/learning_rate`, SAC's `train/entropy_coef`) and `time/fps` over the steps since the
//! last row. The over-estimation bound of `train/mean_q` goes to `tb/q_bound/` under the same
//! tag, which TensorBoard draws as a second line on that chart.
//!
//! The events sit in `DIR/tb/`, beside the CSV logs they mirror (the CSVs stay the record;
//! the events are for watching).

use super::tensorboard::EventWriter;
use std::collections::VecDeque;
use std::io;
use std::path::Path;
use std::time::Instant;

/// The episodes `rollout/ep_rew_mean` averages over (SB3's `stats_window_size`).
pub const EPISODE_WINDOW: usize = 100;

/// How an agent's update row is named.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UpdateTags {
    /// DQN: `train/loss`.
    ValueBased,
    /// DDPG, TD3, SAC: `train/critic_loss` and `train/actor_loss`.
    ActorCritic,
    /// PPO, A2C, REINFORCE: `train/value_loss` and `train/policy_gradient_loss`.
    OnPolicy,
}

/// The TensorBoard side of a run's logs.
pub struct Board {
    events: EventWriter,
    bound: EventWriter,
    tags: UpdateTags,
    recent: VecDeque<(f64, u64)>,
    rate_from: Option<(u64, Instant)>,
}

impl Board {
    /// Opens `DIR/tb` for a run continuing from `resume_step` (0: new), whose last episodes
    /// (return, length) so far are `recent`.
    pub fn open(dir: &Path, resume_step: u64, tags: UpdateTags, recent: Vec<(f64, u64)>) -> io::Result<Self> {
        let tb = dir.join("tb");
        let events = EventWriter::open(&tb, resume_step)?;
        let bound = EventWriter::open(&tb.join("q_bound"), resume_step)?;
        let skip = recent.len().saturating_sub(EPISODE_WINDOW);
        Ok(Self { events, bound, tags, recent: recent.into_iter().skip(skip).collect(), rate_from: None })
    }

    /// An episode ended at `step`.
    pub fn episode(&mut self, step: u64, episode_return: f64, length: u64) -> io::Result<()> {
        if self.recent.len() == EPISODE_WINDOW {
            self.recent.pop_front();
        }
        self.recent.push_back((episode_return, length));
        let n = self.recent.len() as f64;
        let mean_return = self.recent.iter().map(|r| r.0).sum::<f64>() / n;
        let mean_length = self.recent.iter().map(|r| r.1 as f64).sum::<f64>() / n;
        self.events.scalar("rollout/ep_rew_mean", step, mean_return)?;
        self.events.scalar("rollout/ep_len_mean", step, mean_length)
    }

    /// An evaluation ran at `step`.
    pub fn evaluation(&mut self, step: u64, mean_return: f64, mean_length: f64) -> io::Result<()> {
        self.events.scalar("eval/mean_reward", step, mean_return)?;
        self.events.scalar("eval/mean_ep_length", step, mean_length)
    }

    /// A row of update metrics at `step`.
    pub fn update(
        &mut self,
        step: u64,
        updates: u64,
        loss: f64,
        actor_loss: f64,
        mean_q: f64,
    ) -> io::Result<()> {
        let e = &mut self.events;
        match self.tags {
            UpdateTags::ValueBased => e.scalar("train/loss", step, loss)?,
            UpdateTags::ActorCritic => {
                e.scalar("train/critic_loss", step, loss)?;
                e.scalar("train/actor_loss", step, actor_loss)?;
            }
            UpdateTags::OnPolicy => {
                e.scalar("train/value_loss", step, loss)?;
                e.scalar("train/policy_gradient_loss", step, actor_loss)?;
            }
        }
        let q_tag = if self.tags == UpdateTags::OnPolicy { "train/mean_value" } else { "train/mean_q" };
        e.scalar(q_tag, step, mean_q)?;
        e.scalar("train/n_updates", step, updates as f64)?;
        // The rate over the steps since the last row (the first row starts the clock).
        let now = Instant::now();
        if let Some((from, then)) = self.rate_from {
            let seconds = now.duration_since(then).as_secs_f64();
            if step > from && seconds > 0.0 {
                e.scalar("time/fps", step, (step - from) as f64 / seconds)?;
            }
        }
        self.rate_from = Some((step, now));
        Ok(())
    }

    /// The agent's own scalars at `step` ([`crate::agent::Agent::diagnostics`]).
    pub fn scalars(&mut self, step: u64, scalars: &[(&'static str, f64)]) -> io::Result<()> {
        for (tag, value) in scalars {
            self.events.scalar(tag, step, *value)?;
        }
        Ok(())
    }

    /// The over-estimation bound of `train/mean_q` at `step`.
    pub fn q_bound(&mut self, step: u64, bound: f64) -> io::Result<()> {
        self.bound.scalar("train/mean_q", step, bound)
    }

    /// Writes what is buffered.
    pub fn flush(&mut self) -> io::Result<()> {
        self.events.flush()?;
        self.bound.flush()
    }
}
