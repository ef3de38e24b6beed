//! The hybrid LQR + RL controller of thesis §2.9 (eqs. 2.15–2.16):
//!
//! ```text
//! u = LF(x) · u_LQR + (1 − LF(x)) · u_RL,     LF(θ) = exp(−2.6 θ⁶)
//! ```
//!
//! The linearity factor LF is ≈ 1 near the equilibrium, where the linear model holds, and
//! falls to ≈ 0 beyond about 0.8 rad (45°), where the learned policy takes over. Both
//! policies act in the env's [-1, 1] units, so the blend is the same in physical units. The
//! RL agent is trained on its own, without the blend (thesis §2.9).

use crate::env::EnvError;
use crate::plant::{wrap_angle, Plant, VarKind};
use crate::policy::{act_maybe_sampled, Policy};

/// LF(θ) = exp(−gain · |θ|^power), with θ wrapped to (−π, π]; the thesis uses gain 2.6 and
/// power 6.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinearityFactor {
    /// The gain (default 2.6).
    pub gain: f64,
    /// The power (default 6).
    pub power: f64,
    /// Index of the raw state variable LF reads (default: the pole angle θ, set per plant).
    pub state_index: usize,
}

impl Default for LinearityFactor {
    fn default() -> Self {
        Self { gain: 2.6, power: 6.0, state_index: 0 }
    }
}

impl LinearityFactor {
    /// The thesis's LF reading the state variable `state_index`.
    pub fn thesis(state_index: usize) -> Self {
        Self { state_index, ..Self::default() }
    }

    /// The thesis's LF reading the plant's pole angle (its last angle state: θ for the
    /// pendulum, the cart-pole and the Furuta pendulum).
    pub fn for_plant(plant: &dyn Plant) -> Self {
        let index = plant.states().iter().rposition(|v| v.kind == VarKind::Angle).unwrap_or(0);
        Self::thesis(index)
    }

    /// LF(x).
    pub fn eval(&self, state: &[f64]) -> f64 {
        let theta = wrap_angle(state[self.state_index]);
        (-self.gain * theta.abs().powf(self.power)).exp()
    }
}

/// A blend function of the raw state, for blends other than [`LinearityFactor`].
pub type Blend = Box<dyn Fn(&[f64]) -> f64 + Send>;

/// u = LF·u_LQR + (1 − LF)·u_RL for any two policies.
pub struct HybridPolicy {
    near: Box<dyn Policy>,
    far: Box<dyn Policy>,
    blend: Blend,
    buffer: Vec<f64>,
    last_factor: f64,
}

impl HybridPolicy {
    /// Blends `near` (used where LF ≈ 1, the LQR) and `far` (the RL agent) with `factor`.
    pub fn new(near: Box<dyn Policy>, far: Box<dyn Policy>, factor: LinearityFactor) -> Self {
        Self::with_blend(near, far, Box::new(move |x: &[f64]| factor.eval(x)))
    }

    /// Blends with any function of the raw state, clamped to [0, 1].
    pub fn with_blend(near: Box<dyn Policy>, far: Box<dyn Policy>, blend: Blend) -> Self {
        Self { near, far, blend, buffer: Vec::new(), last_factor: 0.0 }
    }

    /// `LF · near + (1 − LF) · far`, each sampled when `rng` is given.
    fn blended(
        &mut self,
        obs: &[f64],
        state: &[f64],
        action: &mut [f64],
        mut rng: Option<&mut rand_pcg::Pcg64Mcg>,
    ) -> Result<(), EnvError> {
        let lf = (self.blend)(state).clamp(0.0, 1.0);
        self.last_factor = lf;
        self.buffer.resize(action.len(), 0.0);
        act_maybe_sampled(self.near.as_mut(), obs, state, action, rng.as_deref_mut())?;
        act_maybe_sampled(self.far.as_mut(), obs, state, &mut self.buffer, rng)?;
        for (a, far) in action.iter_mut().zip(&self.buffer) {
            *a = lf * *a + (1.0 - lf) * far;
        }
        Ok(())
    }

    /// LF of the last action.
    pub fn last_factor(&self) -> f64 {
        self.last_factor
    }
}

impl Policy for HybridPolicy {
    fn name(&self) -> String {
        format!("hybrid({} + {})", self.near.name(), self.far.name())
    }
    fn act(&mut self, obs: &[f64], state: &[f64], action: &mut [f64]) -> Result<(), EnvError> {
        self.blended(obs, state, action, None)
    }
    fn act_sampled(
        &mut self,
        obs: &[f64],
        state: &[f64],
        action: &mut [f64],
        rng: &mut rand_pcg::Pcg64Mcg,
    ) -> Result<(), EnvError> {
        self.blended(obs, state, action, Some(rng))
    }
    fn reset(&mut self, seed: Option<u64>) {
        self.near.reset(seed);
        self.far.reset(seed);
    }
}
