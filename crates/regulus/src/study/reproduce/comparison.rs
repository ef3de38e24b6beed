//! The survey's comparison (survey §5): DDPG, DDPG with prioritized replay and TD3 on the same
//! tasks and budgets over seeds — learning curves, final returns, on the robot the share of
//! fresh start/goal pairs reached, and which agent wins where, with intervals.

use super::plan::{job_name, Budget, COMPARISON_AGENTS, COMPARISON_ENVS};
use super::{cell_list, label};
use crate::study::compare::{compare, Comparison, Group, GroupBy, Metric};
use crate::study::figure::{Figure, Panel};
use crate::study::verdict::{welch_difference, Interval};
use crate::study::StudyError;
use crate::train::run::load_policy;
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One agent on one task, over seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeedRuns {
    /// Env id.
    pub env: String,
    /// Agent label.
    pub agent: String,
    /// The seeds.
    pub seeds: Vec<u64>,
    /// The evaluations' mean return over training, one run per seed, as `regulus compare`
    /// groups them.
    pub returns: Group,
    /// The evaluations' success rate over training, on a task with a goal.
    pub success_curves: Option<Group>,
    /// Each seed's success rate on fresh start/goal pairs (robot navigation only).
    pub success: Option<Vec<f64>>,
}

impl SeedRuns {
    /// Each seed's final evaluation.
    pub fn finals(&self) -> &[f64] {
        &self.returns.finals
    }
}

fn is_goal_task(env: &str) -> bool {
    env.starts_with("robot-nav")
}

/// The seeds' runs of one agent as one group of `regulus compare`, labelled by the agent.
fn group(dirs: &[PathBuf], metric: Metric, agent: &str) -> Result<Group, StudyError> {
    let mut c = compare(dirs, metric, &GroupBy::Agent)?;
    let mut g = c.groups.swap_remove(0);
    g.label = label(agent);
    Ok(g)
}

/// Reads every run's curves and, on the robot, measures each trained policy's success rate on
/// `budget.success_episodes` fresh start/goal pairs (in parallel on the current rayon pool).
pub fn run(runs: &Path, budget: &Budget, seeds: &[u64]) -> Result<Vec<SeedRuns>, StudyError> {
    let cases: Vec<(&str, &str)> =
        COMPARISON_ENVS.iter().flat_map(|e| COMPARISON_AGENTS.iter().map(move |a| (*e, *a))).collect();
    cases
        .par_iter()
        .map(|&(env, agent)| {
            let dirs: Vec<PathBuf> =
                seeds.iter().map(|&seed| runs.join(job_name(env, agent, seed))).collect();
            let mut success = Vec::new();
            if is_goal_task(env) {
                for dir in &dirs {
                    let mut t = load_policy(dir)?;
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
            Ok(SeedRuns {
                env: env.into(),
                agent: label(agent),
                seeds: seeds.to_vec(),
                returns: group(&dirs, Metric::EvalMeanReward, agent)?,
                success_curves: if is_goal_task(env) {
                    Some(group(&dirs, Metric::EvalSuccessRate, agent)?)
                } else {
                    None
                },
                success: (!success.is_empty()).then_some(success),
            })
        })
        .collect()
}

/// `comparison_curves.csv`: every seed's evaluations.
pub fn tables(runs: &[SeedRuns]) -> Vec<(String, String)> {
    let mut s = String::from("env,agent,seed,step,mean_return,success_rate\n");
    for r in runs {
        for (k, (seed, curve)) in r.seeds.iter().zip(&r.returns.curves).enumerate() {
            for (step, ret) in curve {
                let success = r
                    .success_curves
                    .as_ref()
                    .and_then(|g| g.curves.get(k))
                    .and_then(|c| c.iter().find(|p| p.0 == *step))
                    .map_or(f64::NAN, |p| p.1);
                let _ = writeln!(s, "{},{},{seed},{step},{ret},{success}", r.env, r.agent);
            }
        }
    }
    vec![("comparison_curves.csv".into(), s)]
}

/// One panel of the agents' groups on one task, drawn as `regulus compare` draws it.
fn panel(metric: Metric, groups: Vec<Group>, y_label: &str) -> Panel {
    let mut p = Comparison { metric, groups }.panel();
    p.y_label = y_label.into();
    p
}

/// Per task: the evaluation return over training (and on the robot, the success rate), mean
/// over seeds with the 95 % band.
pub fn figures(runs: &[SeedRuns]) -> Vec<Figure> {
    let mut figs = Vec::new();
    for env in COMPARISON_ENVS {
        let of_env: Vec<&SeedRuns> = runs.iter().filter(|r| r.env == env).collect();
        let returns = of_env.iter().map(|r| r.returns.clone()).collect();
        let mut panels = vec![panel(Metric::EvalMeanReward, returns, "evaluation return")];
        let success: Vec<Group> = of_env.iter().filter_map(|r| r.success_curves.clone()).collect();
        if success.iter().any(|g| g.curves.iter().any(|c| !c.is_empty())) {
            panels.push(panel(
                Metric::EvalSuccessRate,
                success,
                "goals reached (share of evaluation episodes)",
            ));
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
         evaluation's mean and 95 % interval over seeds and its interquartile mean, and on the robot the share of {} fresh random start/goal \
         pairs reached.\n",
        budget.seeds, budget.success_episodes
    );
    for env in COMPARISON_ENVS {
        let _ = writeln!(s, "![{env}](figures/comparison_{env}.png)\n");
    }
    let _ = writeln!(
        s,
        "| task | agent | final return | IQM | per seed | goals reached | per seed |\n|---|---|---|---|---|---|---|"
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
            "| {} | {} | {} | {:.1} | {} | {success} | {per} |",
            r.env,
            r.agent,
            r.returns.interval.show(1),
            r.returns.iqm,
            cell_list(r.finals(), 1)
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
                row("final return", a.finals(), b.finals(), 1);
                if let (Some(sa), Some(sb)) = (&a.success, &b.success) {
                    let pct = |v: &[f64]| v.iter().map(|x| 100.0 * x).collect::<Vec<f64>>();
                    row("goals reached [%]", &pct(sa), &pct(sb), 0);
                }
            }
        }
    }
    s.push('\n');
}
