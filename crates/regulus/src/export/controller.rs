//! What an exported controller computes, as data: the observation transform, the network,
//! the LQR and the blend, and the map onto physical actions. The ONNX and C writers translate
//! this description op for op, and [`Controller::act`] evaluates it here, so that every
//! written file can be checked against the same reference.

use crate::nn::Activation;

/// One observation value as a function of the raw plant state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObsPart {
    /// State variable `i` as it is.
    State(usize),
    /// sin of state variable `i` (an angle).
    Sin(usize),
    /// cos of state variable `i` (an angle).
    Cos(usize),
}

/// Observation normalization by fixed statistics (the run's running mean and variance at the
/// end of training): `clip((o − mean) / std, ±clip)`.
#[derive(Debug, Clone, PartialEq)]
pub struct ObsNorm {
    /// The mean of each observation value.
    pub mean: Vec<f64>,
    /// √(variance + 10⁻⁸) of each observation value.
    pub std: Vec<f64>,
    /// Normalized values are clipped to ±this.
    pub clip: f64,
}

impl ObsNorm {
    /// Running statistics frozen as they are (ε = 10⁻⁸ and the clip of SB3's `VecNormalize`).
    pub fn from_stats(stats: &crate::env::RunningMeanStd) -> Self {
        Self {
            mean: stats.mean().to_vec(),
            std: stats.var().iter().map(|v| (v + 1e-8).sqrt()).collect(),
            clip: crate::env::running_mean_std::CLIP_OBS,
        }
    }
}

/// Layer normalization's learned gain and bias, with its ε.
#[derive(Debug, Clone, PartialEq)]
pub struct LayerNorm {
    /// The gain, one per unit.
    pub gain: Vec<f32>,
    /// The bias, one per unit.
    pub bias: Vec<f32>,
    /// ε added to the variance.
    pub eps: f32,
}

/// One linear layer, its optional layer normalization and its activation.
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    /// Input width.
    pub inputs: usize,
    /// Output width.
    pub outputs: usize,
    /// The weights, `outputs × inputs`, row-major.
    pub weight: Vec<f32>,
    /// The bias, `outputs` values.
    pub bias: Vec<f32>,
    /// Layer normalization after the linear map, before the activation.
    pub layer_norm: Option<LayerNorm>,
    /// The activation.
    pub activation: Activation,
}

/// How the network's outputs become actions in the env's action units.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Head {
    /// The first `act_dim` outputs as they are, in [−1, 1] (an actor that ends in tanh:
    /// DDPG, TD3).
    Direct,
    /// tanh of the first `act_dim` outputs (SAC's mean action; the other half is log σ).
    TanhMean,
    /// The first `act_dim` outputs clipped to [−1, 1] (a Gaussian policy's mean: PPO, A2C).
    ClippedMean,
    /// The index of the largest of `n` scores, the first of ties (DQN's Q-values, a
    /// categorical policy's logits).
    Argmax {
        /// Actions to choose from.
        n: usize,
        /// The outputs are a dueling head's `[V, A_1 … A_n]`; Q_j = V + A_j − mean A.
        dueling: bool,
    },
}

/// A trained policy network, from observation to action.
#[derive(Debug, Clone, PartialEq)]
pub struct Network {
    /// Observation normalization, where the run has it.
    pub obs_norm: Option<ObsNorm>,
    /// The layers, input first.
    pub layers: Vec<Dense>,
    /// The outputs' meaning.
    pub head: Head,
}

impl Network {
    /// The description of a trained network with `head` (no observation normalization).
    pub fn from_mlp(mlp: &crate::nn::Mlp, head: Head) -> Self {
        let params = mlp.params();
        let layers = mlp
            .layers()
            .iter()
            .map(|l| Dense {
                inputs: l.input,
                outputs: l.output,
                weight: params[l.weight_offset..l.weight_offset + l.input * l.output].to_vec(),
                bias: params[l.bias_offset..l.bias_offset + l.output].to_vec(),
                layer_norm: l.norm_offset.map(|o| LayerNorm {
                    gain: params[o..o + l.output].to_vec(),
                    bias: params[o + l.output..o + 2 * l.output].to_vec(),
                    eps: crate::nn::norm::EPS,
                }),
                activation: l.activation,
            })
            .collect();
        Self { obs_norm: None, layers, head }
    }

    /// Observation values the network takes.
    pub fn inputs(&self) -> usize {
        self.layers.first().map_or(0, |l| l.inputs)
    }

    /// Multiply-adds per forward pass (the FLOP count is twice this, plus the activations).
    pub fn multiply_adds(&self) -> usize {
        self.layers.iter().map(|l| l.inputs * l.outputs).sum()
    }

    /// The network's raw outputs for one observation, in f32 as the trained policy computes.
    pub fn forward(&self, obs: &[f64]) -> Vec<f32> {
        let mut x: Vec<f32> = match &self.obs_norm {
            Some(n) => obs
                .iter()
                .zip(n.mean.iter().zip(&n.std))
                .map(|(o, (m, s))| ((o - m) / s).clamp(-n.clip, n.clip) as f32)
                .collect(),
            None => obs.iter().map(|&o| o as f32).collect(),
        };
        for layer in &self.layers {
            let mut y: Vec<f32> = (0..layer.outputs)
                .map(|j| {
                    let row = &layer.weight[j * layer.inputs..(j + 1) * layer.inputs];
                    layer.bias[j] + row.iter().zip(&x).map(|(w, v)| w * v).sum::<f32>()
                })
                .collect();
            if let Some(norm) = &layer.layer_norm {
                let n = y.len() as f32;
                let mean = y.iter().sum::<f32>() / n;
                let var = y.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / n;
                let inv = 1.0 / (var + norm.eps).sqrt();
                for ((v, g), b) in y.iter_mut().zip(&norm.gain).zip(&norm.bias) {
                    *v = g * (*v - mean) * inv + b;
                }
            }
            match layer.activation {
                Activation::Relu => y.iter_mut().for_each(|v| *v = v.max(0.0)),
                Activation::Tanh => y.iter_mut().for_each(|v| *v = v.tanh()),
                Activation::Identity => {}
            }
            x = y;
        }
        x
    }

    /// Q-values (or logits) of a discrete head's raw outputs.
    pub fn scores(&self, raw: &[f32]) -> Vec<f32> {
        match self.head {
            Head::Argmax { n, dueling: true } => {
                let mean = raw[1..=n].iter().sum::<f32>() / n as f32;
                raw[1..=n].iter().map(|a| raw[0] + a - mean).collect()
            }
            _ => raw.to_vec(),
        }
    }

    /// The action in the env's action units: the index for a discrete head, else one value
    /// per action in [−1, 1] (before the action box's unscaling).
    pub fn act(&self, obs: &[f64], act_dim: usize) -> Vec<f64> {
        let raw = self.forward(obs);
        match self.head {
            Head::Direct => raw[..act_dim].iter().map(|&v| v as f64).collect(),
            Head::TanhMean => raw[..act_dim].iter().map(|&v| v.tanh() as f64).collect(),
            Head::ClippedMean => raw[..act_dim].iter().map(|&v| v.clamp(-1.0, 1.0) as f64).collect(),
            Head::Argmax { .. } => {
                let scores = self.scores(&raw);
                let best = scores.iter().enumerate().fold((0, f32::NEG_INFINITY), |(bi, bv), (i, &v)| {
                    if v > bv {
                        (i, v)
                    } else {
                        (bi, bv)
                    }
                });
                vec![best.0 as f64]
            }
        }
    }
}

/// The LQR state feedback u = u* − K (x − x*), angles wrapped, saturated at the limits.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearFeedback {
    /// The gain, `act_dim × state_dim`, row-major, in physical units.
    pub k: Vec<f64>,
    /// The equilibrium state x*.
    pub state: Vec<f64>,
    /// The equilibrium action u*.
    pub action: Vec<f64>,
    /// Which state variables are angles (their deviation is wrapped to (−π, π]).
    pub angles: Vec<bool>,
    /// The actuator limits (the plant's physical units).
    pub limits: Vec<f64>,
    /// `LQR` or `LQR (discrete, dt = …)`.
    pub label: String,
}

impl LinearFeedback {
    /// The saturated physical control, from the deviation x − x* (angles already wrapped).
    pub fn control(&self, deviation: &[f64]) -> Vec<f64> {
        let n = deviation.len();
        (0..self.limits.len())
            .map(|j| {
                let feedback: f64 = (0..n).map(|i| self.k[j * n + i] * deviation[i]).sum();
                (self.action[j] - feedback).clamp(-self.limits[j], self.limits[j])
            })
            .collect()
    }
}

/// The thesis's linearity factor LF(θ) = exp(−gain · |θ|^power), θ the wrapped angle of one
/// state variable, with a whole power (so that the C needs no `powf`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blend {
    /// The state variable LF reads.
    pub state_index: usize,
    /// The gain (the thesis's 2.6).
    pub gain: f64,
    /// The power (the thesis's 6).
    pub power: u32,
}

impl Blend {
    /// LF at the wrapped angle `theta`.
    pub fn factor(&self, theta: f64) -> f64 {
        (-self.gain * theta.abs().powi(self.power as i32)).exp()
    }
}

/// What the controller computes, in the env's action units.
#[derive(Debug, Clone, PartialEq)]
pub enum Law {
    /// A trained policy alone.
    Network(Network),
    /// The LQR alone (the baseline controller).
    Lqr(LinearFeedback),
    /// The thesis's hybrid: LF·u_LQR + (1 − LF)·u_RL.
    Hybrid {
        /// The LQR, near the equilibrium.
        lqr: LinearFeedback,
        /// The blend.
        blend: Blend,
        /// The trained policy, far from it.
        network: Network,
    },
}

/// A controller ready to be written out: what it reads, what it computes, and how its
/// output becomes a physical action.
#[derive(Debug, Clone, PartialEq)]
pub struct Controller {
    /// The env the controller was made for.
    pub env_id: String,
    /// The observation's values, with units where known (`sin(theta)`, `x [m]`).
    pub obs_names: Vec<String>,
    /// The raw state's variables, with units (`theta [rad]`).
    pub state_names: Vec<String>,
    /// The physical actions, with units (`force [N]`), or `action index` for a discrete one.
    pub action_names: Vec<String>,
    /// The env's observation as a function of the raw state, where it is one (a plant env
    /// without a sensor model or frame stacking).
    pub observation: Option<Vec<ObsPart>>,
    /// The state recovered from an observation: angles by atan2 of their (sin, cos) pair.
    /// `None` where the observation does not determine the state.
    pub state_from_obs: Option<Vec<StateFrom>>,
    /// The control law.
    pub law: Law,
    /// Env action units to physical units.
    pub action_map: ActionMap,
    /// Key-value metadata (env id, names, version, config hash).
    pub metadata: Vec<(String, String)>,
}

/// How a state variable is read back from an observation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateFrom {
    /// Observation value `k` as it is.
    Value(usize),
    /// atan2(observation `sin`, observation `cos`).
    Angle {
        /// Where sin θ is.
        sin: usize,
        /// Where cos θ is.
        cos: usize,
    },
}

/// From the env's action units to what the actuator receives, per action: the policy's
/// [−1, 1] output unscaled onto the action box `[low, high]`, clipped to it, then
/// `scale · a + offset` (a plant env: the actuator limit and 0; the robot: its speed ranges;
/// 1 and 0 where the box is already physical).
#[derive(Debug, Clone, PartialEq)]
pub struct ActionMap {
    /// The action box's lower bounds.
    pub low: Vec<f64>,
    /// The action box's upper bounds.
    pub high: Vec<f64>,
    /// The physical value of one action unit.
    pub scale: Vec<f64>,
    /// The physical value of the action 0.
    pub offset: Vec<f64>,
    /// `Some(n)` for a discrete action space: the output is the index, unscaled.
    pub discrete: Option<usize>,
}

impl ActionMap {
    /// Action values (1 for a discrete action: the index).
    pub fn dim(&self) -> usize {
        if self.discrete.is_some() {
            1
        } else {
            self.low.len()
        }
    }

    /// A network output in [−1, 1] to the env's action units.
    pub fn unscale(&self, i: usize, u: f64) -> f64 {
        self.low[i] + 0.5 * (u + 1.0) * (self.high[i] - self.low[i])
    }

    /// An env-unit action to physical units.
    pub fn physical(&self, i: usize, a: f64) -> f64 {
        a.clamp(self.low[i], self.high[i]) * self.scale[i] + self.offset[i]
    }
}

impl Controller {
    /// Observation values.
    pub fn obs_dim(&self) -> usize {
        self.obs_names.len()
    }

    /// Raw state values.
    pub fn state_dim(&self) -> usize {
        self.state_names.len()
    }

    /// The observation of a raw state, where the env's observation is a function of it.
    pub fn observe(&self, state: &[f64]) -> Option<Vec<f64>> {
        let parts = self.observation.as_ref()?;
        Some(
            parts
                .iter()
                .map(|p| match *p {
                    ObsPart::State(i) => state[i],
                    ObsPart::Sin(i) => state[i].sin(),
                    ObsPart::Cos(i) => state[i].cos(),
                })
                .collect(),
        )
    }

    /// The state an observation stands for, angles in (−π, π].
    pub fn state_of(&self, obs: &[f64]) -> Option<Vec<f64>> {
        let parts = self.state_from_obs.as_ref()?;
        Some(
            parts
                .iter()
                .map(|p| match *p {
                    StateFrom::Value(k) => obs[k],
                    StateFrom::Angle { sin, cos } => obs[sin].atan2(obs[cos]),
                })
                .collect(),
        )
    }

    /// The physical action for an observation: the reference every written file is checked
    /// against. For a discrete action, the index.
    pub fn act(&self, obs: &[f64]) -> Vec<f64> {
        let m = self.action_map.dim();
        let units: Vec<f64> = match &self.law {
            Law::Network(net) => {
                let a = net.act(obs, m);
                if self.action_map.discrete.is_some() {
                    return a;
                }
                a.iter().enumerate().map(|(i, &u)| self.action_map.unscale(i, u)).collect()
            }
            Law::Lqr(lqr) => self.lqr_units(lqr, obs),
            Law::Hybrid { lqr, blend, network } => {
                let state =
                    self.state_of(obs).expect("a hybrid is only built where the state is recoverable");
                let lf = blend.factor(state[blend.state_index]);
                let near = self.lqr_units(lqr, obs);
                let far = network.act(obs, m);
                near.iter()
                    .zip(&far)
                    .enumerate()
                    .map(|(i, (n, f))| lf * n + (1.0 - lf) * self.action_map.unscale(i, *f))
                    .collect()
            }
        };
        units.iter().enumerate().map(|(i, &a)| self.action_map.physical(i, a)).collect()
    }

    /// The physical action for a raw plant state (through the env's observation transform).
    pub fn act_state(&self, state: &[f64]) -> Option<Vec<f64>> {
        self.observe(state).map(|obs| self.act(&obs))
    }

    /// The LQR's action in env units, from the state the observation stands for.
    fn lqr_units(&self, lqr: &LinearFeedback, obs: &[f64]) -> Vec<f64> {
        let state = self.state_of(obs).expect("an LQR is only built where the state is recoverable");
        let deviation: Vec<f64> = state
            .iter()
            .zip(&lqr.state)
            .zip(&lqr.angles)
            .map(|((x, x0), &angle)| if angle { crate::plant::wrap_angle(x - x0) } else { x - x0 })
            .collect();
        let u = lqr.control(&deviation);
        u.iter().zip(&self.action_map.scale).map(|(u, s)| u / s).collect()
    }
}
