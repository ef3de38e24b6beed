//! The region-of-attraction study (thesis §3.3, Figs. 14, 15, 17): the total reward over the
//! horizon against the initial angle for the LQR and every balance agent, over seeds.

use super::finding::Finding;
use super::plan::{job_name, Budget, BALANCE_AGENTS, BALANCE_ENVS};
use super::{cell_list, label};
use crate::control::lqr::{Design, LqrPolicy};
use crate::env::make;
use crate::study::figure::{Curve, Figure, Panel};
use crate::study::seeds::mean_curve;
use crate::study::verdict::{Claim, Side};
use crate::study::{sweep, StudyError};
use crate::train::run::load_policy;
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// Initial angles within this of upright count as "near" (the linear region).
pub const NEAR_DEG: f64 = 5.0;
/// Initial angles at least this far from upright count as "far".
pub const FAR_DEG: f64 = 30.0;

/// One agent's sweeps, one per seed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AgentSweep {
    /// The agent as the thesis names it.
    pub agent: String,
    /// The seeds.
    pub seeds: Vec<u64>,
    /// Total reward per angle, per seed.
    pub totals: Vec<Vec<f64>>,
}

/// One balance env's sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RegionOfAttraction {
    /// Env id.
    pub env: String,
    /// Steps per episode.
    pub horizon: usize,
    /// θ₀ in degrees.
    pub angles_deg: Vec<f64>,
    /// The LQR's total reward per angle (deterministic: no seed).
    pub lqr: Vec<f64>,
    /// Every agent's, per seed.
    pub agents: Vec<AgentSweep>,
}

impl RegionOfAttraction {
    /// The mean of `totals` over the angles with |θ₀| in `[lo, hi]` degrees.
    pub fn mean_over(&self, totals: &[f64], lo: f64, hi: f64) -> f64 {
        let picked: Vec<f64> = (0..self.angles_deg.len())
            .filter(|&i| (lo..=hi).contains(&self.angles_deg[i].abs()))
            .map(|i| totals[i])
            .collect();
        picked.iter().sum::<f64>() / picked.len().max(1) as f64
    }

    /// Each seed's mean total over `[lo, hi]` minus the LQR's, for one agent.
    pub fn margins(&self, agent: &AgentSweep, lo: f64, hi: f64) -> Vec<f64> {
        let lqr = self.mean_over(&self.lqr, lo, hi);
        agent.totals.iter().map(|t| self.mean_over(t, lo, hi) - lqr).collect()
    }

    /// The smallest |θ₀| from which on some agent's mean over seeds beats the LQR at every
    /// larger sampled angle (on both sides), if there is one.
    pub fn crossover_deg(&self) -> Option<f64> {
        let means: Vec<Vec<f64>> = self
            .agents
            .iter()
            .map(|a| mean_curve(&self.curves(a)).points.iter().map(|p| p.1).collect())
            .collect();
        let rl_beats = |i: usize| means.iter().any(|m| m.get(i).is_some_and(|v| *v > self.lqr[i]));
        let mut magnitudes: Vec<f64> = self.angles_deg.iter().map(|a| a.abs()).collect();
        magnitudes.sort_by(f64::total_cmp);
        magnitudes.dedup();
        let beats_from =
            |m: f64| (0..self.angles_deg.len()).filter(|&i| self.angles_deg[i].abs() >= m).all(rl_beats);
        magnitudes.into_iter().find(|&m| beats_from(m))
    }

    fn curves(&self, agent: &AgentSweep) -> Vec<Vec<(f64, f64)>> {
        agent
            .totals
            .iter()
            .map(|t| self.angles_deg.iter().copied().zip(t.iter().copied()).collect())
            .collect()
    }
}

/// Sweeps the LQR and every balance agent of every seed over the initial angle on each
/// balance env (the sweeps run in parallel on the current rayon pool).
pub fn run(runs: &Path, budget: &Budget, seeds: &[u64]) -> Result<Vec<RegionOfAttraction>, StudyError> {
    let angles = sweep::angle_grid(45.0, budget.angle_step_deg);
    BALANCE_ENVS
        .iter()
        .map(|env_id| {
            let mut env = make(env_id)?;
            let horizon = env.task().map_or(300, |t| t.horizon);
            let mut lqr = LqrPolicy::for_env(env.as_ref(), None, None, Design::Discrete { dt: env.dt() })
                .map_err(|e| StudyError::Config(format!("LQR for {env_id}: {e}")))?;
            let lqr = sweep::total_rewards(env.as_mut(), &mut lqr, &angles, horizon)?;
            let cases: Vec<(&str, u64)> =
                BALANCE_AGENTS.iter().flat_map(|a| seeds.iter().map(move |s| (*a, *s))).collect();
            let totals = cases
                .par_iter()
                .map(|(agent, seed)| {
                    let mut trained = load_policy(&runs.join(job_name(env_id, agent, *seed)))?;
                    Ok(sweep::total_rewards(trained.env.as_mut(), trained.policy.as_mut(), &angles, horizon)?)
                })
                .collect::<Result<Vec<Vec<f64>>, StudyError>>()?;
            let agents = BALANCE_AGENTS
                .iter()
                .enumerate()
                .map(|(k, agent)| AgentSweep {
                    agent: label(agent),
                    seeds: seeds.to_vec(),
                    totals: totals[k * seeds.len()..(k + 1) * seeds.len()].to_vec(),
                })
                .collect();
            Ok(RegionOfAttraction {
                env: env_id.to_string(),
                horizon,
                angles_deg: angles.clone(),
                lqr,
                agents,
            })
        })
        .collect()
}

/// `roa_<env>.csv` (the LQR and each agent's mean over seeds per angle) and
/// `roa_<env>_seeds.csv` (every seed's).
pub fn tables(roa: &[RegionOfAttraction]) -> Vec<(String, String)> {
    let mut t = Vec::new();
    for r in roa {
        let means: Vec<Vec<(f64, f64)>> = r.agents.iter().map(|a| mean_curve(&r.curves(a)).points).collect();
        let mut s = String::from("theta0_deg,LQR");
        for a in &r.agents {
            let _ = write!(s, ",{}", a.agent);
        }
        s.push('\n');
        for (i, angle) in r.angles_deg.iter().enumerate() {
            let _ = write!(s, "{angle},{}", r.lqr[i]);
            for m in &means {
                let _ = write!(s, ",{}", m.get(i).map_or(f64::NAN, |p| p.1));
            }
            s.push('\n');
        }
        t.push((format!("roa_{}.csv", r.env), s));
        let mut s = String::from("theta0_deg,controller,seed,total\n");
        for a in &r.agents {
            for (seed, totals) in a.seeds.iter().zip(&a.totals) {
                for (angle, v) in r.angles_deg.iter().zip(totals) {
                    let _ = writeln!(s, "{angle},{},{seed},{v}", a.agent);
                }
            }
        }
        t.push((format!("roa_{}_seeds.csv", r.env), s));
    }
    t
}

fn thesis_figure(env: &str) -> &'static str {
    match env {
        "pendulum-balance" => "Fig. 14",
        "cartpole-balance" => "Fig. 15",
        _ => "Fig. 17",
    }
}

/// One figure per env: the LQR, and each agent's mean over seeds with its 95 % band.
pub fn figures(roa: &[RegionOfAttraction]) -> Vec<Figure> {
    roa.iter()
        .map(|r| {
            let mut curves =
                vec![Curve::new("LQR", r.angles_deg.iter().copied().zip(r.lqr.iter().copied()).collect())];
            curves.extend(r.agents.iter().map(|a| Curve::banded(&a.agent, &r.curves(a))));
            Figure {
                file: format!("figures/roa_{}.png", r.env),
                title: format!(
                    "{}: total reward over {} steps against θ₀, mean and 95 % band over seeds (thesis {})",
                    r.env,
                    r.horizon,
                    thesis_figure(&r.env)
                ),
                x_label: "initial angle θ₀ [deg]".into(),
                panels: vec![Panel { y_label: "total reward".into(), log_y: false, curves }],
            }
        })
        .collect()
}

/// The agents a finding's claim is about, and the side of the LQR the thesis puts them on.
fn claimed(env: &str, far: bool) -> (&'static str, Vec<&'static str>, Side) {
    let all = BALANCE_AGENTS.to_vec();
    match (env, far) {
        ("pendulum-balance", false) => {
            ("no RL agent outperformed the LQR at any angle (Fig. 14)", all, Side::Below)
        }
        ("pendulum-balance", true) => (
            "the LQR stayed best far from upright too; no agent balanced above ~25° (Fig. 14)",
            all,
            Side::Below,
        ),
        ("cartpole-balance", false) => {
            ("the LQR is best near upright; TD3 balances from large angles (Fig. 15)", all, Side::Below)
        }
        ("cartpole-balance", true) => {
            ("TD3 balanced from high angles, with lower reward in 22–39° (Fig. 15)", vec!["td3"], Side::Above)
        }
        (_, false) => {
            ("TD3 matched the LQR in the linear region, the others were below it (Fig. 17)", all, Side::Below)
        }
        (_, true) => ("every RL agent beat the LQR from about 18° on (Fig. 17)", all, Side::Above),
    }
}

/// Near upright and far from it, per env: each claimed agent's mean total reward minus the
/// LQR's, per seed, against 0.
pub fn findings(roa: &[RegionOfAttraction], budget: &Budget) -> Vec<Finding> {
    let mut f = Vec::new();
    for r in roa {
        for far in [false, true] {
            let (lo, hi) = if far { (FAR_DEG, 45.0) } else { (0.0, NEAR_DEG) };
            let (thesis, agents, side) = claimed(&r.env, far);
            let range =
                if far { format!("|θ₀| ≥ {FAR_DEG}°") } else { format!("|θ₀| ≤ {NEAR_DEG}°") };
            let claims = r
                .agents
                .iter()
                .filter(|a| agents.iter().any(|x| label(x) == a.agent))
                .map(|a| {
                    Claim::new(
                        format!("{} − LQR, mean total reward for {range}", a.agent),
                        r.margins(a, lo, hi),
                        side,
                        0.0,
                    )
                })
                .collect();
            let note = if far {
                let cross = r.crossover_deg().map_or("none".to_string(), |d| format!("{d}°"));
                format!(
                    "LQR {:.1}; the agents' means beat the LQR at every angle from: {cross}",
                    r.mean_over(&r.lqr, lo, hi)
                )
            } else {
                format!("LQR {:.1}", r.mean_over(&r.lqr, lo, hi))
            };
            let id = format!("roa-{}-{}", if far { "far" } else { "near" }, r.env);
            // That an agent balances from far out is what training achieves; that none beats the
            // LQR is not (a short budget only makes it easier).
            let limit = if side == Side::Above { budget.shortens(&r.env) } else { None };
            f.push(Finding::all(id, thesis, claims, note).bounded_by(limit));
        }
    }
    f
}

/// The report's section 1.
pub fn section(s: &mut String, roa: &[RegionOfAttraction], budget: &Budget, findings: &[Finding]) {
    let _ = writeln!(s, "## 1. Region of attraction (thesis §3.3, Figs. 14, 15, 17)\n");
    let _ = writeln!(
        s,
        "Total reward over the horizon from θ₀ ∈ [−45°, 45°] in {}° steps, all other states at rest; LQR is the \
         discrete design at Δt = 25 ms (the thesis's pendulum gain K = [−19.3141, 6.2241] is exactly that design). \
         An episode that terminates (cart-pole: track or fall limit) stops collecting reward. Each agent's curve is \
         the mean over its seeds with the 95 % band of that mean.\n",
        budget.angle_step_deg
    );
    for r in roa {
        let _ = writeln!(s, "### {}\n\n![{}](figures/roa_{}.png)\n", r.env, r.env, r.env);
        let _ = writeln!(
            s,
            "| controller | mean total, \\|θ₀\\| ≤ {NEAR_DEG}° | per seed | mean total, \\|θ₀\\| ≥ {FAR_DEG}° | per seed |\n|---|---|---|---|---|"
        );
        let _ = writeln!(
            s,
            "| LQR | {:.1} | – | {:.1} | – |",
            r.mean_over(&r.lqr, 0.0, NEAR_DEG),
            r.mean_over(&r.lqr, FAR_DEG, 45.0)
        );
        for a in &r.agents {
            let near: Vec<f64> = a.totals.iter().map(|t| r.mean_over(t, 0.0, NEAR_DEG)).collect();
            let far: Vec<f64> = a.totals.iter().map(|t| r.mean_over(t, FAR_DEG, 45.0)).collect();
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
            let _ = writeln!(
                s,
                "| {} | {:.1} | {} | {:.1} | {} |",
                a.agent,
                mean(&near),
                cell_list(&near, 1),
                mean(&far),
                cell_list(&far, 1)
            );
        }
        s.push('\n');
        super::report::finding_rows(s, findings, &format!("roa-near-{}", r.env), &budget.name);
        super::report::finding_rows(s, findings, &format!("roa-far-{}", r.env), &budget.name);
    }
}
