//! A finite MDP as an [`Env`] with one-hot observations, so function-approximation agents
//! (DQN) can learn it — the setup of thesis §3.1 (a 16-entry one-hot state, two actions).
//!
//! | | |
//! |---|---|
//! | observation | `Box(n_states, [0, 1])`: the one-hot vector of the current state |
//! | action | `Discrete(max_actions)`; in a state with fewer actions, an index past its last action means its last action |
//! | reward | R(s, a, s′) of the sampled transition |
//! | start | the MDP's start state (state 0 if it has none) |
//! | terminated | on reaching a terminal state |
//! | truncated | after `max_steps` steps |

use super::Mdp;
use crate::env::{Action, Env, EnvError, Info, ResetOptions, Space, Step};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

/// An MDP as an environment.
pub struct MdpEnv {
    mdp: Mdp,
    state: usize,
    state_f64: [f64; 1],
    action: [f64; 1],
    obs: Vec<f64>,
    observation_space: Space,
    action_space: Space,
    max_steps: usize,
    elapsed: usize,
    rng: Pcg64Mcg,
    ready: bool,
}

impl MdpEnv {
    /// Wraps `mdp`, truncating episodes after `max_steps` steps.
    pub fn new(mdp: Mdp, max_steps: usize) -> Self {
        let n = mdp.n_states();
        Self {
            observation_space: Space::uniform_box(n, 0.0, 1.0),
            action_space: Space::Discrete { n: mdp.max_actions().max(1) },
            obs: vec![0.0; n],
            state: 0,
            state_f64: [0.0],
            action: [0.0],
            max_steps: max_steps.max(1),
            elapsed: 0,
            rng: Pcg64Mcg::seed_from_u64(0),
            ready: false,
            mdp,
        }
    }

    /// The MDP.
    pub fn mdp(&self) -> &Mdp {
        &self.mdp
    }

    /// The one-hot observation of state `s`.
    pub fn one_hot(&self, s: usize) -> Vec<f64> {
        let mut v = vec![0.0; self.mdp.n_states()];
        v[s] = 1.0;
        v
    }

    fn set_state(&mut self, s: usize) {
        self.obs[self.state] = 0.0;
        self.state = s;
        self.state_f64 = [s as f64];
        self.obs[s] = 1.0;
    }
}

impl Env for MdpEnv {
    fn id(&self) -> &str {
        "mdp"
    }
    fn observation_space(&self) -> &Space {
        &self.observation_space
    }
    fn action_space(&self) -> &Space {
        &self.action_space
    }
    fn reset(&mut self, seed: Option<u64>, options: &ResetOptions) -> Result<(&[f64], Info), EnvError> {
        if let Some(seed) = seed {
            self.rng = Pcg64Mcg::seed_from_u64(seed);
        }
        let start = match &options.state {
            Some(s) if s.len() == 1 && s[0] >= 0.0 && (s[0] as usize) < self.mdp.n_states() => s[0] as usize,
            Some(s) => {
                return Err(EnvError::InvalidReset(format!(
                    "the initial state is one state index in 0..{}, got {s:?}",
                    self.mdp.n_states()
                )))
            }
            None => self.mdp.start().unwrap_or(0),
        };
        self.set_state(start);
        self.elapsed = 0;
        self.ready = true;
        Ok((&self.obs, Info::default()))
    }
    fn step(&mut self, action: Action<'_>) -> Result<Step<'_>, EnvError> {
        if !self.ready {
            return Err(EnvError::NotReset);
        }
        let Action::Discrete(a) = action else {
            return Err(EnvError::InvalidAction("an MDP env takes a discrete action".into()));
        };
        if a >= self.mdp.max_actions() {
            return Err(EnvError::InvalidAction(format!(
                "action {a} is outside Discrete({})",
                self.mdp.max_actions()
            )));
        }
        let available = self.mdp.n_actions(self.state);
        let (next, reward) = if available == 0 {
            (self.state, 0.0)
        } else {
            self.mdp.sample(self.state, a.min(available - 1), &mut self.rng)
        };
        self.action = [a as f64];
        self.set_state(next);
        self.elapsed += 1;
        let terminated = self.mdp.is_terminal(next);
        Ok(Step {
            obs: &self.obs,
            reward,
            terminated,
            truncated: !terminated && self.elapsed >= self.max_steps,
            info: Info { cost: -reward, elapsed_steps: self.elapsed, is_success: None, shield: None },
        })
    }
    fn observation(&self) -> &[f64] {
        &self.obs
    }
    fn state(&self) -> &[f64] {
        &self.state_f64
    }
    fn state_names(&self) -> Vec<&'static str> {
        vec!["state"]
    }
    fn action_names(&self) -> Vec<&'static str> {
        vec!["action"]
    }
    fn applied_action(&self) -> &[f64] {
        &self.action
    }
    fn dt(&self) -> f64 {
        1.0
    }
    fn max_episode_steps(&self) -> Option<usize> {
        Some(self.max_steps)
    }
}
