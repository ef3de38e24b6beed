//! The on-policy rollout buffer: T steps of N env copies collected by the current policy,
//! with their generalized advantage estimates (Schulman et al. 2016), as SB3's
//! `RolloutBuffer`. It is filled and emptied once per update, unlike the replay buffers
//! beside it, which keep transitions across updates.

/// GAE(γ, λ) over a rollout stored step-major (row `t · n_envs + e` is env copy `e` at step
/// `t`), as SB3's `RolloutBuffer.compute_returns_and_advantage`:
///
/// ```text
/// δ_t = r_t + γ (1 − done_t) V_{t+1} − V_t        (V_{T} = last_values)
/// Â_t = δ_t + γ λ (1 − done_t) Â_{t+1}
/// R̂_t = Â_t + V_t
/// ```
/// `done_t` is 1 where step t ended an episode (terminated *or* truncated); a truncated
/// step's reward already holds the bootstrap `γ V(final observation)`, so that a time limit
/// does not read as a terminal state.
///
/// # Panics
/// If the slices do not all hold `T × n_envs` values (`last_values`: `n_envs`).
#[allow(clippy::too_many_arguments)]
pub fn compute_gae(
    rewards: &[f32],
    values: &[f32],
    dones: &[f32],
    last_values: &[f32],
    n_envs: usize,
    gamma: f32,
    lambda: f32,
    advantages: &mut [f32],
    returns: &mut [f32],
) {
    let n = rewards.len();
    assert!(n_envs > 0 && n.is_multiple_of(n_envs), "compute_gae: the rollout is not T × n_envs");
    assert!(
        values.len() == n && dones.len() == n && advantages.len() == n && returns.len() == n,
        "compute_gae: rewards, values, dones, advantages and returns differ in length"
    );
    assert_eq!(last_values.len(), n_envs, "compute_gae: last_values is not n_envs long");
    let steps = n / n_envs;
    for (e, &last_value) in last_values.iter().enumerate() {
        let mut last_gae = 0.0f32;
        for t in (0..steps).rev() {
            let k = t * n_envs + e;
            let next_value = if t + 1 == steps { last_value } else { values[k + n_envs] };
            let not_done = 1.0 - dones[k];
            let delta = rewards[k] + gamma * next_value * not_done - values[k];
            last_gae = delta + gamma * lambda * not_done * last_gae;
            advantages[k] = last_gae;
            returns[k] = last_gae + values[k];
        }
    }
}

/// One rollout of T steps of N env copies, stored step-major in preallocated arrays; or, for
/// agents that learn from whole episodes, as many steps as the episodes take
/// ([`RolloutBuffer::growable`]).
#[derive(Debug, Clone)]
pub struct RolloutBuffer {
    n_steps: usize,
    /// Whether a push beyond `n_steps` grows the arrays instead of being refused.
    growable: bool,
    n_envs: usize,
    obs_dim: usize,
    act_dim: usize,
    len: usize,
    obs: Vec<f32>,
    actions: Vec<f32>,
    log_probs: Vec<f32>,
    values: Vec<f32>,
    rewards: Vec<f32>,
    dones: Vec<f32>,
    advantages: Vec<f32>,
    returns: Vec<f32>,
    /// The observations after the last step (`n_envs × obs_dim`).
    next_obs: Vec<f32>,
}

impl RolloutBuffer {
    /// A buffer for `n_steps` steps of `n_envs` copies.
    pub fn new(n_steps: usize, n_envs: usize, obs_dim: usize, act_dim: usize) -> Self {
        let n = n_steps * n_envs;
        Self {
            n_steps,
            growable: false,
            n_envs,
            obs_dim,
            act_dim,
            len: 0,
            obs: vec![0.0; n * obs_dim],
            actions: vec![0.0; n * act_dim],
            log_probs: vec![0.0; n],
            values: vec![0.0; n],
            rewards: vec![0.0; n],
            dones: vec![0.0; n],
            advantages: vec![0.0; n],
            returns: vec![0.0; n],
            next_obs: vec![0.0; n_envs * obs_dim],
        }
    }

    /// A buffer that starts with room for `n_steps` steps and grows as steps are pushed: for
    /// rollouts of whole episodes, whose length is not known in advance.
    pub fn growable(n_steps: usize, n_envs: usize, obs_dim: usize, act_dim: usize) -> Self {
        Self { growable: true, ..Self::new(n_steps.max(1), n_envs, obs_dim, act_dim) }
    }

    /// Empties the buffer (nothing is freed).
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Steps stored so far.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no step is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether all `n_steps` steps are stored (a growable buffer is never full).
    pub fn is_full(&self) -> bool {
        !self.growable && self.len == self.n_steps
    }

    /// Env copies per step.
    pub fn n_envs(&self) -> usize {
        self.n_envs
    }

    /// Doubles the room of a growable buffer.
    fn grow(&mut self) {
        let steps = self.n_steps * 2;
        let n = steps * self.n_envs;
        self.obs.resize(n * self.obs_dim, 0.0);
        self.actions.resize(n * self.act_dim, 0.0);
        for v in [
            &mut self.log_probs,
            &mut self.values,
            &mut self.rewards,
            &mut self.dones,
            &mut self.advantages,
            &mut self.returns,
        ] {
            v.resize(n, 0.0);
        }
        self.n_steps = steps;
    }

    /// Stores one step of every copy: the observations the actions were chosen on
    /// (`n_envs × obs_dim`), the unclipped actions and their log-probabilities, the value
    /// estimates, the rewards (with the truncation bootstrap added) and the done flags.
    ///
    /// # Panics
    /// If the buffer is full or a slice has the wrong length.
    pub fn push(
        &mut self,
        obs: &[f32],
        actions: &[f32],
        log_probs: &[f32],
        values: &[f32],
        rewards: &[f32],
        dones: &[bool],
    ) {
        if self.len == self.n_steps && self.growable {
            self.grow();
        }
        assert!(self.len < self.n_steps, "RolloutBuffer::push: the buffer is full");
        let (n, t) = (self.n_envs, self.len);
        let rows = t * n..(t + 1) * n;
        self.obs[t * n * self.obs_dim..(t + 1) * n * self.obs_dim].copy_from_slice(obs);
        self.actions[t * n * self.act_dim..(t + 1) * n * self.act_dim].copy_from_slice(actions);
        self.log_probs[rows.clone()].copy_from_slice(log_probs);
        self.values[rows.clone()].copy_from_slice(values);
        self.rewards[rows.clone()].copy_from_slice(rewards);
        for (d, &done) in self.dones[rows].iter_mut().zip(dones) {
            *d = if done { 1.0 } else { 0.0 };
        }
        self.len += 1;
    }

    /// Computes advantages and returns of the full buffer by [`compute_gae`], with
    /// `last_values` = V of the observations after the last step.
    /// A growable buffer computes them over the steps it holds.
    pub fn compute_returns_and_advantages(&mut self, last_values: &[f32], gamma: f32, lambda: f32) {
        assert!(
            self.is_full() || (self.growable && self.len > 0),
            "RolloutBuffer: compute advantages of a full rollout"
        );
        let rows = self.len * self.n_envs;
        compute_gae(
            &self.rewards[..rows],
            &self.values[..rows],
            &self.dones[..rows],
            last_values,
            self.n_envs,
            gamma,
            lambda,
            &mut self.advantages[..rows],
            &mut self.returns[..rows],
        );
    }

    /// Observations the actions were chosen on, step-major (`obs_dim` values per row), of the
    /// steps stored.
    pub fn obs(&self) -> &[f32] {
        &self.obs[..self.len * self.n_envs * self.obs_dim]
    }
    /// Unclipped actions, step-major (`act_dim` values per row).
    pub fn actions(&self) -> &[f32] {
        &self.actions[..self.len * self.n_envs * self.act_dim]
    }
    /// Log-probabilities of the actions under the collecting policy.
    pub fn log_probs(&self) -> &[f32] {
        &self.log_probs[..self.len * self.n_envs]
    }
    /// Rewards, step-major.
    pub fn rewards(&self) -> &[f32] {
        &self.rewards[..self.len * self.n_envs]
    }
    /// Value estimates at collection time, step-major.
    pub fn values(&self) -> &[f32] {
        &self.values[..self.len * self.n_envs]
    }
    /// Advantages Â (after [`RolloutBuffer::compute_returns_and_advantages`]).
    pub fn advantages(&self) -> &[f32] {
        &self.advantages[..self.len * self.n_envs]
    }
    /// Returns R̂ = Â + V.
    pub fn returns(&self) -> &[f32] {
        &self.returns[..self.len * self.n_envs]
    }

    /// Records the observations after the rollout's last step (what the next one starts
    /// from; after an episode's end, the first of the next episode).
    pub fn set_next_obs(&mut self, obs: &[f32]) {
        self.next_obs.copy_from_slice(obs);
    }

    /// The observations after the rollout's last step, one row per copy.
    pub fn next_obs(&self) -> &[f32] {
        &self.next_obs
    }

    /// Done flags (1 where the step ended an episode), step-major.
    pub fn dones(&self) -> &[f32] {
        &self.dones[..self.len * self.n_envs]
    }

    /// `1 − Var(R̂ − V) / Var(R̂)` over the stored steps (NaN when Var(R̂) = 0), SB3's
    /// explained variance of the collection-time values.
    pub fn explained_variance(&self) -> f64 {
        let (ret, val) = (&self.returns[..self.len * self.n_envs], &self.values[..self.len * self.n_envs]);
        let n = ret.len() as f64;
        let mean = |f: &dyn Fn(usize) -> f64| (0..ret.len()).map(f).sum::<f64>() / n;
        let m_ret = mean(&|i| ret[i] as f64);
        let var_ret = mean(&|i| (ret[i] as f64 - m_ret).powi(2));
        let m_err = mean(&|i| (ret[i] - val[i]) as f64);
        let var_err = mean(&|i| ((ret[i] - val[i]) as f64 - m_err).powi(2));
        if var_ret == 0.0 {
            f64::NAN
        } else {
            1.0 - var_err / var_ret
        }
    }
}
