//! The sensor-noise study of a reproduction, "control under sensor noise" (thesis §2.1, the
//! slides' POMDPs): a sensor reads only the positions, with Gaussian noise σ in their units,
//! and four controllers balance the cart-pole and the Furuta pendulum from θ₀ ∈ {±5°, ±15°,
//! ±25°}:
//! - the discrete LQR on the true state, the unattainable reference;
//! - the same LQR on the raw readings, velocities by finite differences ([`FiniteDifferenceLqr`]);
//! - the LQG: a Kalman filter on the readings, then the LQR ([`LqgPolicy`], default settings);
//! - the same with an extended Kalman filter, which predicts with the nonlinear plant;
//! - TD3 trained on the readings with [`SENSOR_FRAMES`] frames stacked (the preset's settings,
//!   one run per σ and seed).
//!
//! Every controller of a seed sees the same noise: the sensor's generator is re-seeded from
//! the reset seed and draws once per step, whatever was done. The cost of an episode is
//! J = offset · horizon − total reward, which is Σ L(x, u) for an episode that runs its horizon
//! and charges a fallen pole the task's offset for every step it lost (the offset exceeds the
//! cost of a 45° tilt, so falling never pays). "Balanced" is the swing-up study's "held": the
//! whole horizon ran and the pole stayed within 0.2 rad of upright over its last tenth.

use super::cell_list;
use super::finding::Finding;
use super::plan::{Budget, Study, SENSOR_ENVS, SENSOR_FRAMES, SENSOR_NOISE, SENSOR_RUNS};
use crate::control::hybrid::LinearityFactor;
use crate::control::lqr::{Design, LqrPolicy};
use crate::control::{FiniteDifferenceLqr, LqgPolicy, LqgSettings};
use crate::env::{make_with_config, Env, ResetOptions};
use crate::plant::wrap_angle;
use crate::policy::{rollout, Policy};
use crate::study::figure::{Curve, Figure, Panel};
use crate::study::swingup::{HELD_FRACTION, HELD_TOLERANCE_RAD};
use crate::study::verdict::{welch_difference, Claim, Interval, Side};
use crate::study::StudyError;
use crate::train::run::load_policy;
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// The initial pole angles, degrees.
pub const STARTS_DEG: [f64; 6] = [-25.0, -15.0, -5.0, 5.0, 15.0, 25.0];

/// The controllers, in the report's order.
pub const CONTROLLERS: [&str; 5] =
    ["LQR (true state)", "LQR (raw readings)", "LQG", "LQG (extended KF)", "TD3 (stacked readings)"];
const LQG: usize = 2;
const TD3: usize = 4;

/// One controller's scores at every noise level: per σ, one value per seed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerScores {
    /// How the report names it.
    pub label: String,
    /// Mean cost J over the starts, per σ, per seed.
    pub cost: Vec<Vec<f64>>,
    /// Share of the starts balanced, per σ, per seed.
    pub balanced: Vec<Vec<f64>>,
}

/// One plant's measurement.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorNoise {
    /// Env id.
    pub env: String,
    /// The measured states.
    pub measured: Vec<String>,
    /// The noise levels σ.
    pub sigmas: Vec<f64>,
    /// The seeds.
    pub seeds: Vec<u64>,
    /// Steps per episode.
    pub horizon: usize,
    /// The controllers' scores, in [`CONTROLLERS`] order.
    pub controllers: Vec<ControllerScores>,
}

/// The env config of a sensor reading `measure` with noise `sigma` (no frames stacked).
pub fn sensor_config(measure: &[&str], sigma: f64) -> String {
    let names = measure.iter().map(|m| format!("\"{m}\"")).collect::<Vec<_>>().join(", ");
    format!("[measurement]\nmeasure = [{names}]\nnoise_std = [{sigma:?}]\n")
}

/// One episode's cost J and whether it balanced.
fn episode(
    env: &mut dyn Env,
    policy: &mut dyn Policy,
    theta0: f64,
    reset_seed: u64,
) -> Result<(f64, bool), StudyError> {
    let (plant, task) = match (env.plant(), env.task()) {
        (Some(p), Some(t)) => (p, t.clone()),
        _ => return Err(StudyError::Config(format!("{} is not built on a regulus plant", env.id()))),
    };
    let pole = LinearityFactor::for_plant(plant).state_index;
    let mut x0 = task.init_center.clone();
    x0[pole] = theta0;
    let t = rollout(env, policy, task.horizon, Some(reset_seed), &ResetOptions::from_state(x0))?;
    let total: f64 = t.steps.iter().map(|s| s.reward).sum();
    let cost = task.offset * task.horizon as f64 - total;
    let n = t.steps.len();
    let tail = ((n as f64 * HELD_FRACTION).ceil() as usize).max(1);
    let balanced = n == task.horizon
        && t.steps[n - tail..].iter().all(|s| wrap_angle(s.state[pole]).abs() <= HELD_TOLERANCE_RAD);
    Ok((cost, balanced))
}

/// A controller's mean J and balanced share over the starts, for one seed's noise.
fn score(env: &mut dyn Env, policy: &mut dyn Policy, seed: u64) -> Result<(f64, f64), StudyError> {
    let (mut cost, mut balanced) = (0.0, 0.0);
    for (i, deg) in STARTS_DEG.iter().enumerate() {
        let (j, b) = episode(env, policy, deg.to_radians(), seed * 1000 + i as u64)?;
        cost += j;
        balanced += f64::from(u8::from(b));
    }
    let n = STARTS_DEG.len() as f64;
    Ok((cost / n, balanced / n))
}

/// Scores every controller on both plants at every σ for every seed (in parallel on the
/// current rayon pool); TD3 from the runs `<env>.td3-sensor-<σ>.s<seed>` under `runs`.
pub fn run(runs: &Path, budget: &Budget, seeds: &[u64]) -> Result<Vec<SensorNoise>, StudyError> {
    SENSOR_ENVS
        .iter()
        .enumerate()
        .map(|(p, (env_id, measure))| {
            let cases: Vec<(usize, u64)> =
                (0..SENSOR_NOISE.len()).flat_map(|k| seeds.iter().map(move |&s| (k, s))).collect();
            let scores = cases
                .par_iter()
                .map(|&(k, seed)| {
                    let mut env = make_with_config(env_id, &sensor_config(measure, SENSOR_NOISE[k]))?;
                    let design = Design::Discrete { dt: env.dt() };
                    let config_error =
                        |e: &dyn std::fmt::Display| StudyError::Config(format!("{env_id}: {e}"));
                    let mut lqr =
                        LqrPolicy::for_env(env.as_ref(), None, None, design).map_err(|e| config_error(&e))?;
                    let mut raw = FiniteDifferenceLqr::for_env(env.as_ref()).map_err(|e| config_error(&e))?;
                    let mut lqg = LqgPolicy::for_env(env.as_ref(), &LqgSettings::default())
                        .map_err(|e| config_error(&e))?;
                    let extended = LqgSettings { extended: true, ..LqgSettings::default() };
                    let mut ekf =
                        LqgPolicy::for_env(env.as_ref(), &extended).map_err(|e| config_error(&e))?;
                    let mut out = Vec::with_capacity(CONTROLLERS.len());
                    for policy in [&mut lqr as &mut dyn Policy, &mut raw, &mut lqg, &mut ekf] {
                        out.push(score(env.as_mut(), policy, seed)?);
                    }
                    let run = SENSOR_RUNS[p * SENSOR_NOISE.len() + k];
                    if budget.trains(Study::SensorNoise, &run) {
                        let mut trained = load_policy(&runs.join(run.job_name(seed)))?;
                        out.push(score(trained.env.as_mut(), trained.policy.as_mut(), seed)?);
                    } else {
                        out.push((f64::NAN, f64::NAN));
                    }
                    Ok(out)
                })
                .collect::<Result<Vec<Vec<(f64, f64)>>, StudyError>>()?;
            let controllers = CONTROLLERS
                .iter()
                .enumerate()
                .map(|(c, label)| {
                    let per = |f: fn(&(f64, f64)) -> f64| -> Vec<Vec<f64>> {
                        (0..SENSOR_NOISE.len())
                            .map(|k| (0..seeds.len()).map(|s| f(&scores[k * seeds.len() + s][c])).collect())
                            .collect()
                    };
                    ControllerScores { label: label.to_string(), cost: per(|v| v.0), balanced: per(|v| v.1) }
                })
                .collect();
            let horizon = make_with_config(env_id, "")?.task().map_or(0, |t| t.horizon);
            Ok(SensorNoise {
                env: env_id.to_string(),
                measured: measure.iter().map(|m| m.to_string()).collect(),
                sigmas: SENSOR_NOISE.to_vec(),
                seeds: seeds.to_vec(),
                horizon,
                controllers,
            })
        })
        .collect()
}

/// `sensor_<env>.csv`: every controller's J and balanced share per σ and seed.
pub fn tables(studies: &[SensorNoise]) -> Vec<(String, String)> {
    studies
        .iter()
        .map(|st| {
            let mut s = String::from("sigma,controller,seed,cost,balanced\n");
            for c in &st.controllers {
                for (k, sigma) in st.sigmas.iter().enumerate() {
                    for (i, seed) in st.seeds.iter().enumerate() {
                        if c.cost[k][i].is_nan() {
                            continue; // not trained at this scale
                        }
                        let _ =
                            writeln!(s, "{sigma},{},{seed},{},{}", c.label, c.cost[k][i], c.balanced[k][i]);
                    }
                }
            }
            (format!("sensor_{}.csv", st.env), s)
        })
        .collect()
}

fn curves_of(st: &SensorNoise, values: impl Fn(&ControllerScores) -> &Vec<Vec<f64>>) -> Vec<Curve> {
    st.controllers
        .iter()
        .map(|c| {
            let per_seed: Vec<Vec<(f64, f64)>> = (0..st.seeds.len())
                .map(|i| {
                    let points = st.sigmas.iter().enumerate().map(|(k, s)| (*s, values(c)[k][i]));
                    points.filter(|p| !p.1.is_nan()).collect()
                })
                .collect();
            Curve::banded(&c.label, &per_seed)
        })
        .collect()
}

/// One figure per plant: J (log scale) and the balanced share against σ, mean and 95 % band
/// over seeds.
pub fn figures(studies: &[SensorNoise]) -> Vec<Figure> {
    studies
        .iter()
        .map(|st| {
            let mut balanced = curves_of(st, |c| &c.balanced);
            for b in balanced.iter_mut().flat_map(|c| c.band.iter_mut().flatten()) {
                *b = (b.0.clamp(0.0, 1.0), b.1.clamp(0.0, 1.0));
            }
            Figure {
                file: format!("figures/sensor_{}.png", st.env),
                title: format!(
                    "{}: control from noisy readings of {} (θ₀ = ±5°, ±15°, ±25°)",
                    st.env,
                    st.measured.join(" and ")
                ),
                x_label: "sensor noise σ (measured units)".into(),
                panels: vec![
                    Panel { y_label: "cost J".into(), log_y: true, curves: curves_of(st, |c| &c.cost) },
                    Panel { y_label: "balanced share".into(), log_y: false, curves: balanced },
                ],
            }
        })
        .collect()
}

/// Per seed, log₁₀ of controller `a`'s J over controller `b`'s at noise level `k`.
fn log_cost_ratio(st: &SensorNoise, a: usize, b: usize, k: usize) -> Vec<f64> {
    st.controllers[a].cost[k].iter().zip(&st.controllers[b].cost[k]).map(|(x, y)| (x / y).log10()).collect()
}

/// The separation principle's practical claim: at every σ > 0, the LQG costs less than the
/// LQR on raw readings, on each plant.
pub fn findings(studies: &[SensorNoise]) -> Vec<Finding> {
    studies
        .iter()
        .map(|st| {
            let claims = (0..st.sigmas.len())
                .filter(|&k| st.sigmas[k] > 0.0)
                .map(|k| {
                    Claim::new(
                        format!("log₁₀(J of the LQR on raw readings / J of the LQG), σ = {}", st.sigmas[k]),
                        log_cost_ratio(st, 1, LQG, k),
                        Side::Above,
                        0.0,
                    )
                })
                .collect();
            Finding::all(
                format!("sensor-lqg-{}", st.env),
                "thesis §2.1: a controller sees measurements, not the state; a state estimate from a Kalman filter \
                 with the LQR gain (LQG, optimal for the linear-Gaussian case) controls better than the LQR fed \
                 the raw readings with finite-difference velocities",
                claims,
                "",
            )
        })
        .collect()
}

/// "TD3 − LQG: J … [lo, hi]; balanced … [lo, hi]", and who is ahead where the interval says so.
fn rl_against_lqg(st: &SensorNoise, k: usize) -> (Interval, Interval, &'static str) {
    let cost = welch_difference(&st.controllers[TD3].cost[k], &st.controllers[LQG].cost[k]);
    let mut balanced = welch_difference(&st.controllers[TD3].balanced[k], &st.controllers[LQG].balanced[k]);
    balanced.lo = balanced.lo.max(-1.0);
    balanced.hi = balanced.hi.min(1.0);
    let verdict = if cost.hi < 0.0 {
        "TD3 costs less"
    } else if cost.lo > 0.0 {
        "LQG costs less"
    } else {
        "not resolved by these seeds"
    };
    (cost, balanced, verdict)
}

/// The report's section 7. The finding is about the LQG as python-control and MATLAB design
/// it, on the linear model; the extended filter is shown beside it.
pub fn section(s: &mut String, studies: &[SensorNoise], budget: &Budget, findings: &[Finding]) {
    let _ = writeln!(s, "## 7. Control under sensor noise (thesis §2.1)\n");
    let shortened: Vec<String> = studies.iter().filter_map(|st| budget.shortens(&st.env)).collect();
    let _ = writeln!(
        s,
        "A sensor reads the positions only (the cart's x and the pole's θ; the Furuta arm's φ and θ), in their units, \
         with Gaussian noise σ, and four controllers balance from θ₀ ∈ {{±5°, ±15°, ±25°}}, {} seeds (each seed its own \
         noise, the same for every controller): the discrete LQR on the true state (the unattainable reference), the \
         same LQR on the raw readings with finite-difference velocities, the LQG (a time-varying Kalman filter on the \
         readings with the env's own linear model, Rn = σ² and an input disturbance of 5 % of the actuator's limit, \
         then the LQR on its estimate), the same with an extended Kalman filter (it predicts with the nonlinear \
         plant and its Jacobian at the estimate; the regulator is still the LQR), and TD3 trained on the readings with {SENSOR_FRAMES} frames stacked (runs \
         `<env>.td3-sensor-<σ>.s*`, the TD3 preset{}; at σ ∈ {{{}}}). J = offset · horizon − total reward: Σ L(x, u) for an episode that \
         runs its horizon, with the offset charged for every step a fallen pole lost; balanced: the whole horizon ran \
         and |θ| ≤ 0.2 rad over its last tenth. Each cell is the mean over seeds [95 % interval] of the per-seed mean \
         over the six starts.\n",
        budget.seeds,
        if shortened.is_empty() { String::new() } else { format!("; {}", shortened.join("; ")) },
        budget.sensor_rl_noise.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", ")
    );
    for st in studies {
        let _ = writeln!(s, "### {}\n\n![{}](figures/sensor_{}.png)\n", st.env, st.env, st.env);
        let _ = writeln!(s, "| σ | controller | J | balanced | J per seed |\n|---|---|---|---|---|");
        for (k, sigma) in st.sigmas.iter().enumerate() {
            for c in st.controllers.iter().filter(|c| c.cost[k].iter().all(|v| !v.is_nan())) {
                let mut b = Interval::t95(&c.balanced[k]);
                b.lo = b.lo.clamp(0.0, 1.0);
                b.hi = b.hi.clamp(0.0, 1.0);
                let _ = writeln!(
                    s,
                    "| {sigma} | {} | {} | {} | {} |",
                    c.label,
                    Interval::t95(&c.cost[k]).show(1),
                    b.show(2),
                    cell_list(&c.cost[k], 1)
                );
            }
        }
        let _ = writeln!(
            s,
            "\nTD3 against the LQG (TD3 − LQG, Welch's 95 % interval over seeds):\n\n| σ | ΔJ | Δ balanced | |\n|---|---|---|---|"
        );
        for (k, sigma) in st.sigmas.iter().enumerate() {
            if st.controllers[TD3].cost[k].iter().any(|v| v.is_nan()) {
                let _ =
                    writeln!(s, "| {sigma} | — | — | TD3 not trained at this σ at --{} scale |", budget.name);
                continue;
            }
            let (cost, balanced, verdict) = rl_against_lqg(st, k);
            let _ = writeln!(s, "| {sigma} | {} | {} | {verdict} |", cost.show(1), balanced.show(2));
        }
        s.push('\n');
    }
    super::report::finding_rows(s, findings, "sensor-", &budget.name);
}
