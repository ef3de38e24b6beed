//! Building a [`Controller`] from an env and a policy (a trained run's, the LQR, or the
//! hybrid of both). What the env does to observations and actions is read off the env itself,
//! by probing it, so that an export never assumes a layout the env does not have.

use super::controller::{ActionMap, Blend, Controller, Law, LinearFeedback, Network, ObsPart, StateFrom};
use super::ExportError;
use crate::control::{Design, LinearityFactor, Lqr};
use crate::env::{Action, Env, ResetOptions, Space};
use crate::policy::Policy;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

/// Two observation values agree when they differ by less than this (both are f64
/// computations of the same sin, cos or copy).
const SAME: f64 = 1e-12;

/// The controller of a trained policy in `env`.
pub fn for_policy(env: &mut dyn Env, policy: &dyn Policy) -> Result<Controller, ExportError> {
    let network = network_of(policy)?;
    let mut controller = base(env)?;
    check_network_fits(&controller, &network)?;
    controller.law = Law::Network(network);
    Ok(controller)
}

/// The controller of the env's LQR (its task's Q and R, `design` continuous or discrete).
pub fn for_lqr(env: &mut dyn Env, design: Design) -> Result<Controller, ExportError> {
    let mut controller = base(env)?;
    let lqr = linear_feedback(env, &controller, design)?;
    controller.law = Law::Lqr(lqr);
    Ok(controller)
}

/// The thesis's hybrid of the env's LQR and a trained policy, blended by LF(θ) of the
/// pole angle.
pub fn for_hybrid(env: &mut dyn Env, policy: &dyn Policy, design: Design) -> Result<Controller, ExportError> {
    let network = network_of(policy)?;
    let mut controller = base(env)?;
    check_network_fits(&controller, &network)?;
    let lqr = linear_feedback(env, &controller, design)?;
    let plant = env.plant().expect("linear_feedback checked the plant");
    let factor = LinearityFactor::for_plant(plant);
    controller.law = Law::Hybrid { lqr, blend: blend_of(&factor)?, network };
    Ok(controller)
}

/// The blend, with the whole power the writers need.
pub(super) fn blend_of(factor: &LinearityFactor) -> Result<Blend, ExportError> {
    let power = factor.power;
    if !(power.fract() == 0.0 && (1.0..=32.0).contains(&power)) {
        return Err(ExportError::Unsupported(format!(
            "the linearity factor's power is {power}; export writes |θ|^p as p multiplications, so p must be a whole number from 1 to 32"
        )));
    }
    Ok(Blend { state_index: factor.state_index, gain: factor.gain, power: power as u32 })
}

fn network_of(policy: &dyn Policy) -> Result<Network, ExportError> {
    policy.network().ok_or_else(|| {
        ExportError::Unsupported(format!(
            "the {} policy has no network to export; export takes runs of dqn, ddpg, td3, sac, ppo, a2c and reinforce",
            policy.name()
        ))
    })
}

fn check_network_fits(controller: &Controller, network: &Network) -> Result<(), ExportError> {
    if network.inputs() != controller.obs_dim() {
        return Err(ExportError::Unsupported(format!(
            "the network takes {} observation values but the env gives {}",
            network.inputs(),
            controller.obs_dim()
        )));
    }
    Ok(())
}

fn linear_feedback(
    env: &dyn Env,
    controller: &Controller,
    design: Design,
) -> Result<LinearFeedback, ExportError> {
    if controller.action_map.discrete.is_some() {
        return Err(ExportError::Unsupported(format!(
            "{} has discrete actions; the LQR needs continuous ones",
            env.id()
        )));
    }
    if controller.state_from_obs.is_none() {
        return Err(ExportError::Unsupported(format!(
            "the observation of {} does not determine the plant state (a sensor model or frame stacking?), so the LQR cannot run on it",
            env.id()
        )));
    }
    if controller.action_map.offset.iter().any(|&o| o != 0.0) {
        return Err(ExportError::Unsupported(format!(
            "{} maps the action 0 to a nonzero physical action; the LQR export takes actions symmetric about 0",
            env.id()
        )));
    }
    let lqr = Lqr::for_env(env, None, None, design).map_err(|e| ExportError::Unsupported(e.to_string()))?;
    let plant = env.plant().expect("Lqr::for_env checked the plant");
    let upright = plant.upright();
    // The name the LQR policy goes by in tables and legends.
    let label = crate::control::LqrPolicy::new(&lqr, plant).name();
    Ok(LinearFeedback {
        k: lqr.k.transpose().iter().copied().collect(),
        state: upright.state,
        action: upright.action,
        angles: plant.states().iter().map(|v| v.kind == crate::plant::VarKind::Angle).collect(),
        limits: plant.action_limits(),
        label,
    })
}

/// Everything but the law: names, the observation transform and the action map.
fn base(env: &mut dyn Env) -> Result<Controller, ExportError> {
    let observation = infer_observation(env)?;
    let state_from_obs = observation.as_ref().and_then(|parts| invert(parts, env.state().len()));
    let action_map = probe_actions(env)?;
    let (state_names, action_names) = match env.plant() {
        Some(plant) => (
            plant.states().iter().map(|v| format!("{} [{}]", v.name, v.unit)).collect::<Vec<String>>(),
            plant.actions().iter().map(|v| format!("{} [{}]", v.name, v.unit)).collect(),
        ),
        None => (
            env.state_names().iter().map(|s| s.to_string()).collect(),
            env.action_names().iter().map(|s| s.to_string()).collect::<Vec<_>>(),
        ),
    };
    let action_names =
        if action_map.discrete.is_some() { vec!["action index".to_string()] } else { action_names };
    let obs_dim = env.observation_space().dim();
    let obs_names = match &observation {
        Some(parts) => parts
            .iter()
            .map(|p| match *p {
                ObsPart::State(i) => state_names[i].clone(),
                ObsPart::Sin(i) => format!("sin({})", bare(&state_names[i])),
                ObsPart::Cos(i) => format!("cos({})", bare(&state_names[i])),
            })
            .collect(),
        None => (0..obs_dim).map(|k| format!("obs[{k}]")).collect(),
    };
    Ok(Controller {
        env_id: env.id().to_string(),
        obs_names,
        state_names,
        action_names,
        observation,
        state_from_obs,
        law: Law::Network(Network {
            obs_norm: None,
            layers: Vec::new(),
            head: super::controller::Head::Direct,
        }),
        action_map,
        metadata: Vec::new(),
    })
}

/// `theta [rad]` → `theta`.
fn bare(name: &str) -> &str {
    name.split(" [").next().unwrap_or(name)
}

/// The observation as a function of the raw state, found by resetting the env to random
/// states and stepping it: each observation value must be one state variable, or the sin or
/// cos of one, at every probe. `None` where no such function fits (sensor noise, stacked
/// frames, a goal in the observation).
fn infer_observation(env: &mut dyn Env) -> Result<Option<Vec<ObsPart>>, ExportError> {
    if env.measurement().is_some() || !matches!(env.observation_space(), Space::Box { .. }) {
        return Ok(None);
    }
    let n = env.state().len();
    let dim = env.observation_space().dim();
    let mut rng = Pcg64Mcg::seed_from_u64(0xE7_0127);
    let zero = vec![0.0; env.action_space().dim()];
    let mut probes: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
    for _ in 0..8 {
        // Angles beyond ±π tell a raw angle from its wrapped reading.
        let x0: Vec<f64> = (0..n).map(|_| rng.random_range(-4.0..4.0)).collect();
        let options = ResetOptions { state: Some(x0) };
        let Ok((obs, _)) = env.reset(Some(0), &options) else { return Ok(None) };
        probes.push((obs.to_vec(), env.state().to_vec()));
        for _ in 0..3 {
            let action = match env.action_space() {
                Space::Discrete { .. } => Action::Discrete(0),
                Space::Box { .. } => Action::Continuous(&zero),
            };
            let Ok(step) = env.step(action) else { break };
            let (obs, done) = (step.obs.to_vec(), step.terminated || step.truncated);
            probes.push((obs, env.state().to_vec()));
            if done {
                break;
            }
        }
    }
    let fits = |part: ObsPart, k: usize| {
        probes.iter().all(|(obs, x)| {
            let value = match part {
                ObsPart::State(i) => x[i],
                ObsPart::Sin(i) => x[i].sin(),
                ObsPart::Cos(i) => x[i].cos(),
            };
            (obs[k] - value).abs() <= SAME
        })
    };
    let mut parts = Vec::with_capacity(dim);
    for k in 0..dim {
        let candidates = (0..n).flat_map(|i| [ObsPart::State(i), ObsPart::Sin(i), ObsPart::Cos(i)]);
        match candidates.into_iter().find(|&p| fits(p, k)) {
            Some(p) => parts.push(p),
            None => return Ok(None),
        }
    }
    Ok(Some(parts))
}

/// The state from an observation: every variable either appears as itself or as a (sin, cos)
/// pair.
fn invert(parts: &[ObsPart], n: usize) -> Option<Vec<StateFrom>> {
    (0..n)
        .map(|i| {
            let find = |want: ObsPart| parts.iter().position(|&p| p == want);
            find(ObsPart::State(i)).map(StateFrom::Value).or_else(|| {
                Some(StateFrom::Angle { sin: find(ObsPart::Sin(i))?, cos: find(ObsPart::Cos(i))? })
            })
        })
        .collect()
}

/// The action map, checked against what the env applies: one step with actions inside and
/// beyond the box must apply `clip(a)·scale`, else something between the policy and the
/// plant (a shield, a discretization) would make the export act differently from the run.
fn probe_actions(env: &mut dyn Env) -> Result<ActionMap, ExportError> {
    let (low, high) = match env.action_space().clone() {
        Space::Discrete { n } => {
            return Ok(ActionMap {
                low: Vec::new(),
                high: Vec::new(),
                scale: Vec::new(),
                offset: Vec::new(),
                discrete: Some(n),
            })
        }
        Space::Box { low, high } => (low, high),
    };
    if low.iter().chain(&high).any(|v| !v.is_finite()) {
        return Err(ExportError::Unsupported(format!(
            "{} has an unbounded action box; export maps [-1, 1] onto a bounded one",
            env.id()
        )));
    }
    let m = low.len();
    let mut map = ActionMap { low, high, scale: vec![1.0; m], offset: vec![0.0; m], discrete: None };
    // Two actions inside the box fix the affine map of each action; two beyond it check the clip.
    let at = |map: &ActionMap, u: f64| -> Vec<f64> { (0..m).map(|i| map.unscale(i, u)).collect() };
    let (a, b) = (at(&map, -0.5), at(&map, 0.3));
    let (pa, pb) = (apply(env, &a)?, apply(env, &b)?);
    for i in 0..m {
        map.scale[i] = (pb[i] - pa[i]) / (b[i] - a[i]);
        map.offset[i] = pa[i] - map.scale[i] * a[i];
    }
    for u in [-0.5, 0.3, 1.7, -1.9, 0.9] {
        let action = at(&map, u);
        let applied = apply(env, &action)?;
        let expected: Vec<f64> = action.iter().enumerate().map(|(i, &a)| map.physical(i, a)).collect();
        if applied.iter().zip(&expected).any(|(a, e)| (a - e).abs() > 1e-9 * e.abs().max(1.0)) {
            return Err(ExportError::Unsupported(format!(
                "{} applied {applied:?} for the action {action:?}, not the clipped and affinely mapped {expected:?}; export cannot reproduce what changes actions on their way to the plant",
                env.id()
            )));
        }
    }
    Ok(map)
}

/// The physical action the env applies for `action`, from a fresh reset.
fn apply(env: &mut dyn Env, action: &[f64]) -> Result<Vec<f64>, ExportError> {
    env.reset(Some(0), &ResetOptions::default())?;
    let step = env.step(Action::Continuous(action))?;
    if step.info.shield.is_some() {
        return Err(ExportError::Unsupported(format!(
            "{} runs behind a safety shield, which export does not carry: export the run's policy on the env without `shield`",
            env.id()
        )));
    }
    let applied = env.applied_action().to_vec();
    if applied.len() != action.len() {
        return Err(ExportError::Unsupported(format!(
            "{} applies {} action values for {} given; export needs one physical value per action",
            env.id(),
            applied.len(),
            action.len()
        )));
    }
    Ok(applied)
}
