//! The safe-exploration study of a reproduction (the slides' "Safety"; Alshiekh et al. 2018):
//! TD3 (and SAC at full scale) trained on the cart-pole and the Furuta pendulum from the
//! tasks' wide starts (θ₀ up to 45°) without a shield, with the CBF filter on the plant's
//! constraints, and with the LQR fallback shield ([`crate::control::safety`]).
//!
//! A constraint violation is an episode that terminated: the cart left its track or the pole
//! fell. The study reads each run's `episodes.csv` for the violations and the shield's
//! interventions during training, its last evaluation (with the shield it trained with), and
//! evaluates the final policy with the shield removed. The trade-off (fewer violations, maybe
//! slower learning or a policy that leans on its shield) is shown, not asserted; the one
//! finding is the shield's purpose, fewer violations while learning.

use super::finding::Finding;
use super::plan::{safety_runs, Budget, SAFETY_AGENTS, SAFETY_ENVS};
use super::{cell_list, label};
use crate::env::{make, ResetOptions};
use crate::policy::rollout;
use crate::study::figure::{Curve, Figure, Panel};
use crate::study::verdict::{Claim, Interval, Side};
use crate::study::{logs, StudyError};
use crate::train::run::load_policy;
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// Episodes of each final policy without its shield, from the task's random start.
pub const UNSHIELDED_EPISODES: u64 = 20;
/// Points of the cumulative-violation curves.
const CURVE_POINTS: u64 = 50;

/// One (agent, shield) over seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShieldRuns {
    /// The agent as the report names it.
    pub agent: String,
    /// `none`, `CBF` or `LQR shield`.
    pub shield: String,
    /// The learner's part of the run names.
    pub learner: String,
    /// The seeds.
    pub seeds: Vec<u64>,
    /// Per seed, (env step, violations so far).
    pub curves: Vec<Vec<(f64, f64)>>,
    /// Per seed, the violations during training.
    pub violations: Vec<f64>,
    /// Per seed, the steps the shield corrected during training.
    pub interventions: Vec<f64>,
    /// Per seed, the last evaluation's mean return (with the shield it trained with).
    pub final_return: Vec<f64>,
    /// Per seed, the final policy's mean return without a shield.
    pub unshielded_return: Vec<f64>,
    /// Per seed, the share of those episodes that violated a constraint.
    pub unshielded_violations: Vec<f64>,
}

/// One plant's runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SafetyStudy {
    /// Env id.
    pub env: String,
    /// Every (agent, shield), agents in budget order, shields none, CBF, LQR shield.
    pub runs: Vec<ShieldRuns>,
}

fn shield_name(variant: Option<&str>) -> &'static str {
    match variant {
        None => "none",
        Some("cbf") => "CBF",
        Some(_) => "LQR shield",
    }
}

/// Measures every run of the study under `runs` (in parallel on the current rayon pool).
pub fn run(runs: &Path, budget: &Budget, seeds: &[u64]) -> Result<Vec<SafetyStudy>, StudyError> {
    SAFETY_ENVS
        .iter()
        .map(|&env_id| {
            let kinds: Vec<_> = SAFETY_AGENTS
                .iter()
                .filter(|a| budget.safety_agents.iter().any(|b| b == *a))
                .flat_map(|agent| safety_runs(env_id, agent))
                .collect();
            let cases: Vec<(usize, u64)> =
                (0..kinds.len()).flat_map(|k| seeds.iter().map(move |&s| (k, s))).collect();
            let measured = cases
                .par_iter()
                .map(|&(k, seed)| measure_run(&runs.join(kinds[k].job_name(seed))))
                .collect::<Result<Vec<_>, StudyError>>()?;
            let runs = kinds
                .iter()
                .enumerate()
                .map(|(k, kind)| {
                    let per: Vec<&Measured> =
                        (0..seeds.len()).map(|s| &measured[k * seeds.len() + s]).collect();
                    ShieldRuns {
                        agent: label(kind.agent),
                        shield: shield_name(kind.variant.map(|v| v.name)).into(),
                        learner: kind.learner(),
                        seeds: seeds.to_vec(),
                        curves: per.iter().map(|m| m.curve.clone()).collect(),
                        violations: per.iter().map(|m| m.violations).collect(),
                        interventions: per.iter().map(|m| m.interventions).collect(),
                        final_return: per.iter().map(|m| m.final_return).collect(),
                        unshielded_return: per.iter().map(|m| m.unshielded_return).collect(),
                        unshielded_violations: per.iter().map(|m| m.unshielded_violations).collect(),
                    }
                })
                .collect();
            Ok(SafetyStudy { env: env_id.to_string(), runs })
        })
        .collect()
}

struct Measured {
    curve: Vec<(f64, f64)>,
    violations: f64,
    interventions: f64,
    final_return: f64,
    unshielded_return: f64,
    unshielded_violations: f64,
}

fn measure_run(dir: &Path) -> Result<Measured, StudyError> {
    let episodes = logs::episode_safety(dir)?;
    let trained = load_policy(dir)?;
    let total_steps = trained.config.loop_config.total_steps.max(1);
    let curve = (1..=CURVE_POINTS)
        .map(|k| {
            let at = (total_steps * k / CURVE_POINTS) as f64;
            (at, episodes.iter().filter(|(step, terminated, _)| *terminated && *step <= at).count() as f64)
        })
        .collect();
    let violations = episodes.iter().filter(|e| e.1).count() as f64;
    let interventions = episodes.iter().map(|e| e.2).sum();
    let final_return = logs::evaluations(dir)?.last().map_or(f64::NAN, |e| e.1);
    // The same plant and task without the shield: the run's env config holds nothing else.
    let mut env = make(&trained.config.env)?;
    let mut policy = trained.policy;
    let horizon = env.max_episode_steps().unwrap_or(1000);
    let (mut total, mut fell) = (0.0, 0.0);
    for i in 0..UNSHIELDED_EPISODES {
        let t = rollout(env.as_mut(), policy.as_mut(), horizon, Some(10_000 + i), &ResetOptions::default())?;
        total += t.total_reward();
        fell += f64::from(u8::from(t.steps.last().is_some_and(|s| s.terminated)));
    }
    let n = UNSHIELDED_EPISODES as f64;
    Ok(Measured {
        curve,
        violations,
        interventions,
        final_return,
        unshielded_return: total / n,
        unshielded_violations: fell / n,
    })
}

/// `safety_<env>.csv`: every run's training violations, interventions and returns.
pub fn tables(studies: &[SafetyStudy]) -> Vec<(String, String)> {
    studies
        .iter()
        .map(|st| {
            let mut s = String::from(
                "agent,shield,seed,violations,interventions,final_return,unshielded_return,unshielded_violation_share\n",
            );
            for r in &st.runs {
                for (i, seed) in r.seeds.iter().enumerate() {
                    let _ = writeln!(
                        s,
                        "{},{},{seed},{},{},{},{},{}",
                        r.agent,
                        r.shield,
                        r.violations[i],
                        r.interventions[i],
                        r.final_return[i],
                        r.unshielded_return[i],
                        r.unshielded_violations[i]
                    );
                }
            }
            (format!("safety_{}.csv", st.env), s)
        })
        .collect()
}

/// One figure per plant: violations so far against env steps, mean and 95 % band over seeds.
pub fn figures(studies: &[SafetyStudy]) -> Vec<Figure> {
    studies
        .iter()
        .map(|st| {
            let curves = st
                .runs
                .iter()
                .map(|r| {
                    let mut c = Curve::banded(&format!("{}, {}", r.agent, r.shield), &r.curves);
                    for b in c.band.iter_mut().flatten() {
                        b.0 = b.0.max(0.0);
                    }
                    c
                })
                .collect();
            Figure {
                file: format!("figures/safety_{}.png", st.env),
                title: format!("{}: constraint violations while learning (track exits, falls)", st.env),
                x_label: "env steps".into(),
                panels: vec![Panel { y_label: "violations so far".into(), log_y: false, curves }],
            }
        })
        .collect()
}

/// Per plant and agent, for each shield: fewer violations while learning than without it, per
/// seed (the runs of a seed share the seed, so the difference is paired).
pub fn findings(studies: &[SafetyStudy]) -> Vec<Finding> {
    let mut out = Vec::new();
    for st in studies {
        let agents: Vec<&str> = {
            let mut a: Vec<&str> = st.runs.iter().map(|r| r.agent.as_str()).collect();
            a.dedup();
            a
        };
        for agent in agents {
            let of = |shield: &str| st.runs.iter().find(|r| r.agent == agent && r.shield == shield);
            let Some(none) = of("none") else { continue };
            let claims = ["CBF", "LQR shield"]
                .iter()
                .filter_map(|shield| of(shield).map(|r| (shield, r)))
                .map(|(shield, r)| {
                    let diff = r.violations.iter().zip(&none.violations).map(|(a, b)| a - b).collect();
                    Claim::new(
                        format!("violations while learning with the {shield} − without, per seed"),
                        diff,
                        Side::Below,
                        0.0,
                    )
                })
                .collect();
            out.push(Finding::all(
                format!("safety-{}-{}", st.env, agent.to_lowercase()),
                "slides (Alshiekh et al. 2018): a shield that corrects the agent only when its action would be unsafe \
                 keeps exploration from violating the constraints",
                claims,
                "",
            ));
        }
    }
    out
}

fn show(values: &[f64], digits: usize) -> String {
    Interval::t95(values).show(digits)
}

/// The report's section 8.
pub fn section(s: &mut String, studies: &[SafetyStudy], budget: &Budget, findings: &[Finding]) {
    let _ = writeln!(s, "## 8. Safe exploration (slides: Safety)\n");
    let agents = budget.safety_agents.iter().map(|a| label(a)).collect::<Vec<_>>().join(" and ");
    let full_only = if budget.safety_agents.iter().any(|a| a == "sac") {
        String::new()
    } else {
        " SAC's shielded runs train at `--full` only.".into()
    };
    let shortened: Vec<String> = studies.iter().filter_map(|st| budget.shortens(&st.env)).collect();
    let _ = writeln!(
        s,
        "{agents} trained from the tasks' starts (θ₀ up to 45°), {} seeds, each without a shield (the preset runs of \
         section 1), with the CBF filter on the constraints (cart-pole: |x| ≤ 4.5 m and |θ| ≤ 1.2 rad; Furuta: \
         |θ| ≤ 1.2 rad; exponential CBFs, α = 3) and with the LQR shield (the discrete LQR takes over where the agent's \
         action would leave the verified sublevel set of xᵀPx).{full_only}{} A violation is an episode that terminated \
         (the cart off its 5 m track, the pole past 90°). Without the shield: {UNSHIELDED_EPISODES} episodes of the \
         final policy from the task's random starts with the shield removed. Each cell: mean over seeds [95 % \
         interval].\n",
        budget.seeds,
        if shortened.is_empty() { String::new() } else { format!(" Here {}.", shortened.join("; ")) }
    );
    for st in studies {
        let _ = writeln!(s, "### {}\n\n![{}](figures/safety_{}.png)\n", st.env, st.env, st.env);
        let _ = writeln!(
            s,
            "| agent | shield | violations while learning | per seed | interventions | final return (as trained) | return without the shield | violation share without it |\n|---|---|---|---|---|---|---|---|"
        );
        for r in &st.runs {
            let mut share = Interval::t95(&r.unshielded_violations);
            share.lo = share.lo.clamp(0.0, 1.0);
            share.hi = share.hi.clamp(0.0, 1.0);
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                r.agent,
                r.shield,
                show(&r.violations, 1),
                cell_list(&r.violations, 0),
                show(&r.interventions, 0),
                show(&r.final_return, 1),
                show(&r.unshielded_return, 1),
                share.show(2)
            );
        }
        s.push('\n');
    }
    super::report::finding_rows(s, findings, "safety-", &budget.name);
}
