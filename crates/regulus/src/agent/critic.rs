//! The critics of the actor-critic agents (DDPG, TD3, SAC): a Q-network Q_j(s, a) on the rows
//! `[s | a]` (actions in [−1, 1]), with its target network, optimizer and the buffers one
//! update needs, and the writers of those input rows.

use crate::nn::{Adam, AdamConfig, Cache, Mlp, MlpSpec};
use rand_pcg::Pcg64Mcg;

/// One critic Q_j with its target Q′_j, optimizer and preallocated buffers.
pub(crate) struct Critic {
    /// Q_j.
    pub net: Mlp,
    /// Q′_j, a copy of Q_j at the start.
    pub target: Mlp,
    /// Q_j's optimizer.
    pub adam: Adam,
    /// Q_j's forward cache for a batch.
    pub cache: Cache,
    /// dL/dθ_j.
    pub grads: Vec<f32>,
    /// Q values of the batch (Q_j, or Q′_j when the targets are computed).
    pub q: Vec<f32>,
    /// dL/dQ_j of the batch.
    pub grad_q: Vec<f32>,
    /// dL/d[s | a] of the batch, for an actor's step through Q_j.
    pub grad_input: Vec<f32>,
    /// This critic's part of the last update's loss, gradient norm and mean Q, kept here so
    /// the critics can update on their own threads and be summed in their order after.
    pub last: CriticStats,
}

/// One critic's numbers from an update.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct CriticStats {
    /// Its loss.
    pub loss: f64,
    /// Its gradient's norm (or squared norm, as the agent sums them).
    pub norm: f64,
    /// Mean Q over the batch.
    pub mean_q: f64,
}

impl Critic {
    /// A fresh critic of shape `spec` (drawn from `rng`) for batches of `batch` rows.
    pub fn new(spec: &MlpSpec, adam: AdamConfig, batch: usize, rng: &mut Pcg64Mcg) -> Self {
        let net = Mlp::new(spec.clone(), rng);
        Self {
            target: net.clone(),
            adam: Adam::new(net.num_params(), adam),
            cache: Cache::new(spec, batch),
            grads: vec![0.0; net.num_params()],
            q: vec![0.0; batch],
            grad_q: vec![0.0; batch],
            grad_input: vec![0.0; batch * spec.input],
            last: CriticStats::default(),
            net,
        }
    }
}

/// Writes the observation rows `obs` into the first `obs_dim` columns of the critic input
/// rows `sa` (`obs_dim + act_dim` columns).
pub(crate) fn write_observations(sa: &mut [f32], obs: &[f32], obs_dim: usize, act_dim: usize) {
    for (row, o) in sa.chunks_exact_mut(obs_dim + act_dim).zip(obs.chunks_exact(obs_dim)) {
        row[..obs_dim].copy_from_slice(o);
    }
}

/// Writes the action rows `act` (in [−1, 1]) into the last `act_dim` columns of `sa`.
pub(crate) fn write_actions(sa: &mut [f32], act: &[f32], obs_dim: usize, act_dim: usize) {
    for (row, a) in sa.chunks_exact_mut(obs_dim + act_dim).zip(act.chunks_exact(act_dim)) {
        row[obs_dim..].copy_from_slice(a);
    }
}

/// Writes the critic input rows `[o | a]` of `obs` and `act` into `sa`.
pub(crate) fn critic_input(sa: &mut [f32], obs: &[f32], act: &[f32], obs_dim: usize, act_dim: usize) {
    write_observations(sa, obs, obs_dim, act_dim);
    write_actions(sa, act, obs_dim, act_dim);
}
