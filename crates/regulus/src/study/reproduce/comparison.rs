//! The survey's comparison (survey §5): DDPG, DDPG with prioritized replay and TD3 on the same
//! tasks and budgets over seeds — learning curves, final returns, on the robot the share of
//! fresh start/goal pairs reached, and which agent wins where, with intervals.

use super::plan::{job_name, Budget, COMPARISON_AGENTS, COMPARISON_ENVS};
use super::{cell_list, label};
use crate::study::figure::{Curve, Figure, Panel};
use crate::study::verdict::{welch_difference, Interval};
use crate::study::{logs, StudyError};
use crate::train::run::load_policy;
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// One agent on one task, over seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeedRuns {
    /// Env id.
    pub env: String,
    /// Agent label.
    pub agent: String,
    /// The seeds.
    pub seeds: Vec<u64>,
    /// Each seed's evaluations (env step, mean return).
    pub curves: Vec<Vec<(f64, f64)>>,
    /// Each seed's evaluations' success rate (env step, share), on a task with a goal.
    pub success_curves: Vec<Vec<(f64, f64)>>,
    /// Each seed's final evaluation.
    pub finals: Vec<f64>,
    /// Each seed's success rate on fresh start/goal pairs (robot navigation only).
    pub success: Option<Vec<f64>>,
}

fn is_goal_task(env: &str) -> bool {
    env.starts_with("robot-nav")
}

/// Reads every run's curves and, on the robot, measures each trained policy's success rate on
/// `budget.success_episodes` fresh start/goal pairs (in parallel on the current rayon pool).
pub fn run(runs: &Path, budget: &Budget, seeds: &[u64]) -> Result<Vec<SeedRuns>, StudyError> {
    let cases: Vec<(&str, &str)> =
        COMPARISON_ENVS.iter().flat_map(|e| COMPARISON_AGENTS.iter().map(move |a| (*e, *a))).collect();
    cases
        .par_iter()
        .map(|&(env, agent)| {
            let mut curves = Vec::new();
            let mut success_curves = Vec::new();
            let mut success = Vec::new();
            for &seed in seeds {
                let dir = runs.join(job_name(env, agent, seed));
                curves.push(logs::evaluations(&dir)?);
                if is_goal_task(env) {
                    success_curves.push(logs::evaluation_success(&dir)?);
                    let mut t = load_policy(&dir)?;
                    // Seeds apart from the training and evaluation resets: fresh start/goal pairs.
                    let results = crate::policy::run_episodes(
                        t.env.as_mut(),
                        t.policy.as_mut(),
                        budget.success_episodes,
                        1 << 40,
                    )?;
                    success.push(results.success_rate.unwrap_or(0.0));
                }
            }
            let finals = curves.iter().filter_map(|c| c.last().map(|p| p.1)).collect();
            Ok(SeedRuns {
                env: env.into(),
                agent: label(agent),
                seeds: seeds.to_vec(),
                curves,
                success_curves,
                finals,
                success: (!success.is_empty()).then_some(success),
            })
        })
        .collect()
}

/// `comparison_curves.csv`: every seed's evaluations.
pub fn tables(runs: &[SeedRuns]) -> Vec<(String, String)> {
    let mut s = String::from("env,agent,seed,step,mean_return,success_rate\n");
    for r in runs {
        for (k, (seed, curve)) in r.seeds.iter().zip(&r.curves).enumerate() {
            for (step, ret) in curve {
                let success = r
                    .success_curves
                    .get(k)
                    .and_then(|c| c.iter().find(|p| p.0 == *step))
                    .map_or(f64::NAN, |p| p.1);
                let _ = writeln!(s, "{},{},{seed},{step},{ret},{success}", r.env, r.agent);
            }
        }
    }
    vec![("comparison_curves.csv".into(), s)]
}

fn banded(r: &SeedRuns, curves: &[Vec<(f64, f64)>]) -> Curve {
    Curve::banded(&r.agent, curves)
}

/// Per task: the evaluation return over training (and on the robot, the success rate), mean
/// over seeds with the 95 % band.
pub fn figures(runs: &[SeedRuns]) -> Vec<Figure> {
    let mut figs = Vec::new();
    for env in COMPARISON_ENVS {
        let of_env: Vec<&SeedRuns> = runs.iter().filter(|r| r.env == env).collect();
        let mut panels = vec![Panel {
            y_label: "evaluation return".into(),
            log_y: false,
            curves: of_env.iter().map(|r| banded(r, &r.curves)).collect(),
        }];
        if of_env.iter().any(|r| r.success_curves.iter().any(|c| !c.is_empty())) {
            panels.push(Panel {
                y_label: "goals reached (share of evaluation episodes)".into(),
                log_y: false,
                // A share's band ends at 0 and 1, where the t-interval of three seeds would not.
                curves: of_env
                    .iter()
                    .map(|r| {
                        let mut c = banded(r, &r.success_curves);
                        for b in c.band.iter_mut().flatten() {
                            *b = (b.0.clamp(0.0, 1.0), b.1.clamp(0.0, 1.0));
                        }
                        c
                    })
                    .collect(),
            });
        }
        figs.push(Figure {
            file: format!("figures/comparison_{env}.png"),
            title: format!("{env}: evaluation over training, mean and 95 % confidence band over seeds"),
            x_label: "env steps".into(),
            panels,
        });
    }
    figs
}

/// Which of two agents wins on a measure: the one whose side of 0 the whole 95 % interval of
/// the difference lies on, else neither.
fn winner(a: &str, b: &str, d: &Interval) -> String {
    if d.lo > 0.0 {
        a.to_string()
    } else if d.hi < 0.0 {
        b.to_string()
    } else {
        "neither (the interval holds 0)".into()
    }
}

/// The report's section 5.
pub fn section(s: &mut String, runs: &[SeedRuns], budget: &Budget) {
    let _ = writeln!(s, "## 5. DDPG, DDPG with prioritized replay and TD3 (survey §5)\n");
    let _ = writeln!(
        s,
        "The survey leaves open a practical comparison of the three on the same tasks. Same presets and budget per \
         task, {} seeds each; curves are the mean evaluation (return, and on the robot the share of evaluation \
         episodes that reached the goal) with its 95 % confidence band (Student's t); the table gives the final \
         evaluation's mean and 95 % interval over seeds, and on the robot the share of {} fresh random start/goal \
         pairs reached.\n",
        budget.seeds, budget.success_episodes
    );
    for env in COMPARISON_ENVS {
        let _ = writeln!(s, "![{env}](figures/comparison_{env}.png)\n");
    }
    let _ = writeln!(
        s,
        "| task | agent | final return | per seed | goals reached | per seed |\n|---|---|---|---|---|---|"
    );
    for r in runs {
        let (success, per) = match &r.success {
            Some(v) => {
                let pct: Vec<f64> = v.iter().map(|x| 100.0 * x).collect();
                (format!("{} %", Interval::t95(&pct).show(0)), cell_list(&pct, 0))
            }
            None => ("–".into(), "–".into()),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {success} | {per} |",
            r.env,
            r.agent,
            Interval::t95(&r.finals).show(1),
            cell_list(&r.finals, 1)
        );
    }
    s.push('\n');
    let _ = writeln!(
        s,
        "**Who wins where.** Each row is the difference of two agents' means over seeds (Welch's 95 % interval, \
         seeds independent); an agent wins only where the whole interval lies on its side of 0.\n"
    );
    let _ = writeln!(s, "| task | measure | A − B | difference | winner |\n|---|---|---|---|---|");
    for env in COMPARISON_ENVS {
        let of_env: Vec<&SeedRuns> = runs.iter().filter(|r| r.env == env).collect();
        for (i, a) in of_env.iter().enumerate() {
            for b in &of_env[i + 1..] {
                let mut row = |measure: &str, da: &[f64], db: &[f64], digits: usize| {
                    let d = welch_difference(da, db);
                    let win = winner(&a.agent, &b.agent, &d);
                    let diff = d.show(digits);
                    let _ = writeln!(s, "| {env} | {measure} | {} − {} | {diff} | {win} |", a.agent, b.agent);
                };
                row("final return", &a.finals, &b.finals, 1);
                if let (Some(sa), Some(sb)) = (&a.success, &b.success) {
                    let pct = |v: &[f64]| v.iter().map(|x| 100.0 * x).collect::<Vec<f64>>();
                    row("goals reached [%]", &pct(sa), &pct(sb), 0);
                }
            }
        }
    }
    s.push('\n');
}
