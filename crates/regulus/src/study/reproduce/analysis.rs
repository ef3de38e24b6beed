//! The studies of a reproduction, run on the trained policies: their data, the tables and
//! figures made of it, and the findings checked against what the thesis reports.

use super::plan::{
    job_name, Budget, BALANCE_AGENTS, BALANCE_ENVS, COMPARISON_AGENTS, COMPARISON_ENVS, SWINGUP_ENVS,
};
use crate::control::lqr::{Design, LqrPolicy};
use crate::env::{make, Env};
use crate::mdp::graph::GraphMdp;
use crate::study::dp_vs_dqn::{self, DpVsDqn, DpVsDqnConfig};
use crate::study::figure::{Curve, Figure, Panel};
use crate::study::swingup::{self, SwingUpComparison, SwingUpSummary};
use crate::study::{logs, seeds, sweep, StudyError};
use crate::train::run::{load_policy, read_config};
use serde::Serialize;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

/// Initial angles within this of upright count as "near" (the linear region).
pub const NEAR_DEG: f64 = 5.0;
/// Initial angles at least this far from upright count as "far".
pub const FAR_DEG: f64 = 30.0;

/// An agent's name as the thesis writes it.
pub fn label(agent: &str) -> String {
    match agent {
        "ddpg-per" => "DDPG-PER".into(),
        a => a.to_uppercase(),
    }
}

/// One balance env's sweep: total reward per initial angle for the LQR and each agent.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RegionOfAttraction {
    /// Env id.
    pub env: String,
    /// Steps per episode.
    pub horizon: usize,
    /// θ₀ in degrees.
    pub angles_deg: Vec<f64>,
    /// (controller, total reward per angle); the LQR first.
    pub totals: Vec<(String, Vec<f64>)>,
}

impl RegionOfAttraction {
    /// Mean total reward of each controller over the angles with |θ₀| in `[lo, hi]` degrees.
    pub fn mean_over(&self, lo: f64, hi: f64) -> Vec<(String, f64)> {
        let idx: Vec<usize> =
            (0..self.angles_deg.len()).filter(|&i| (lo..=hi).contains(&self.angles_deg[i].abs())).collect();
        self.totals
            .iter()
            .map(|(name, t)| (name.clone(), idx.iter().map(|&i| t[i]).sum::<f64>() / idx.len().max(1) as f64))
            .collect()
    }

    /// The smallest |θ₀| from which on the best RL agent beats the LQR at every larger
    /// sampled angle (on both sides), if there is one.
    pub fn crossover_deg(&self) -> Option<f64> {
        let lqr = &self.totals[0].1;
        let rl_beats = |i: usize| self.totals[1..].iter().any(|(_, t)| t[i] > lqr[i]);
        let mut magnitudes: Vec<f64> = self.angles_deg.iter().map(|a| a.abs()).collect();
        magnitudes.sort_by(f64::total_cmp);
        magnitudes.dedup();
        let beats_from =
            |m: f64| (0..self.angles_deg.len()).filter(|&i| self.angles_deg[i].abs() >= m).all(rl_beats);
        magnitudes.into_iter().find(|&m| beats_from(m))
    }
}

/// Sweeps the LQR and every balance agent over the initial angle on each balance env.
pub fn regions_of_attraction(runs: &Path, budget: &Budget) -> Result<Vec<RegionOfAttraction>, StudyError> {
    let angles = sweep::angle_grid(45.0, budget.angle_step_deg);
    BALANCE_ENVS
        .iter()
        .map(|env_id| {
            let mut env = make(env_id)?;
            let horizon = env.task().map_or(300, |t| t.horizon);
            let mut lqr = LqrPolicy::for_env(env.as_ref(), None, None, Design::Discrete { dt: env.dt() })
                .map_err(|e| StudyError::Config(format!("LQR for {env_id}: {e}")))?;
            let mut totals =
                vec![("LQR".to_string(), sweep::total_rewards(env.as_mut(), &mut lqr, &angles, horizon)?)];
            for agent in BALANCE_AGENTS {
                let mut trained = load_policy(&runs.join(job_name(env_id, agent, 0)))?;
                let t =
                    sweep::total_rewards(trained.env.as_mut(), trained.policy.as_mut(), &angles, horizon)?;
                totals.push((label(agent), t));
            }
            Ok(RegionOfAttraction { env: env_id.to_string(), horizon, angles_deg: angles.clone(), totals })
        })
        .collect()
}

/// Mean Q per episode of one run, with the bound it should stay under.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QTrace {
    /// Env id.
    pub env: String,
    /// Agent label.
    pub agent: String,
    /// (episode, mean Q of the sampled batches).
    pub mean_q: Vec<(f64, f64)>,
    /// (episode, training return).
    pub returns: Vec<(f64, f64)>,
    /// (env step, evaluation mean return).
    pub evaluations: Vec<(f64, f64)>,
    /// r_max / (1 − γ): no true discounted return exceeds it.
    pub q_bound: Option<f64>,
}

impl QTrace {
    /// The largest per-episode mean Q.
    pub fn max_q(&self) -> f64 {
        self.mean_q.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max)
    }

    /// The mean Q exceeded the bound at some episode.
    pub fn overestimated(&self) -> Option<bool> {
        self.q_bound.map(|b| self.max_q() > b)
    }

    /// The best evaluation and the last.
    pub fn best_and_last_eval(&self) -> Option<(f64, f64)> {
        let last = self.evaluations.last()?.1;
        let best = self.evaluations.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
        Some((best, last))
    }
}

fn q_trace(runs: &Path, env_id: &str, agent: &str) -> Result<QTrace, StudyError> {
    let dir = runs.join(job_name(env_id, agent, 0));
    let config = read_config(&dir)?;
    let gamma = match agent {
        "dqn" => config.dqn.as_ref().map(|c| c.gamma),
        "ddpg" | "ddpg-per" => config.ddpg.as_ref().map(|c| c.gamma),
        "td3" => config.td3.as_ref().map(|c| c.gamma),
        "sac" => config.sac.as_ref().map(|c| c.gamma),
        _ => None,
    };
    let r_max = config.make_env()?.reward_bound();
    let q_bound = match (r_max, gamma) {
        (Some(r), Some(g)) if g < 1.0 => Some(r / (1.0 - g)),
        _ => None,
    };
    Ok(QTrace {
        env: env_id.into(),
        agent: label(agent),
        mean_q: logs::mean_q_per_episode(&dir)?,
        returns: logs::episode_returns(&dir)?,
        evaluations: logs::evaluations(&dir)?,
        q_bound,
    })
}

/// The thesis's learning-stability traces: DDPG and TD3 on cartpole-balance (Fig. 11) and
/// DQN on furuta-balance (Figs. 12–13).
pub fn stability(runs: &Path) -> Result<Vec<QTrace>, StudyError> {
    [("cartpole-balance", "ddpg"), ("cartpole-balance", "td3"), ("furuta-balance", "dqn")]
        .iter()
        .map(|(env, agent)| q_trace(runs, env, agent))
        .collect()
}

/// TD3 alone against the hybrid on each swing-up env.
pub fn swing_ups(runs: &Path) -> Result<Vec<SwingUpComparison>, StudyError> {
    SWINGUP_ENVS
        .iter()
        .map(|env_id| {
            let dir = runs.join(job_name(env_id, "td3", 0));
            let alone = load_policy(&dir)?;
            let in_hybrid = load_policy(&dir)?.policy;
            let mut env = alone.env;
            swingup::compare(env.as_mut(), alone.policy, in_hybrid)
        })
        .collect()
}

/// The DP-vs-DQN study on the shipped 16-node graph.
pub fn dp_vs_dqn(budget: &Budget) -> Result<DpVsDqn, StudyError> {
    let graph = GraphMdp::from_csv_str(dp_vs_dqn::LAYERED16_CSV)?;
    let config = DpVsDqnConfig { episodes: budget.dp_episodes, ..DpVsDqnConfig::default() };
    dp_vs_dqn::run(graph.mdp(), &config)
}

/// One agent on one task of the comparison, over seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeedRuns {
    /// Env id.
    pub env: String,
    /// Agent label.
    pub agent: String,
    /// Each seed's evaluations (env step, mean return).
    pub curves: Vec<Vec<(f64, f64)>>,
    /// Each seed's final evaluation.
    pub finals: Vec<f64>,
    /// Each seed's success rate (robot navigation only).
    pub success: Option<Vec<f64>>,
}

fn success_rate(
    env: &mut dyn Env,
    policy: &mut dyn crate::agent::Policy,
    episodes: usize,
) -> Result<f64, StudyError> {
    // Seeds apart from the training and evaluation resets: fresh start/goal pairs.
    let results = crate::agent::run_episodes(env, policy, episodes, 1_000_000)?;
    Ok(results.success_rate.unwrap_or(0.0))
}

/// Learning curves, final returns and (on the robot) success rates of DDPG, DDPG-PER and TD3.
pub fn comparison(runs: &Path, budget: &Budget) -> Result<Vec<SeedRuns>, StudyError> {
    let mut out = Vec::new();
    for env in COMPARISON_ENVS {
        for agent in COMPARISON_AGENTS {
            let mut curves = Vec::new();
            let mut success = Vec::new();
            for seed in 0..budget.seeds {
                let dir = runs.join(job_name(env, agent, seed));
                curves.push(logs::evaluations(&dir)?);
                if env.starts_with("robot-nav") {
                    let mut t = load_policy(&dir)?;
                    success.push(success_rate(t.env.as_mut(), t.policy.as_mut(), budget.success_episodes)?);
                }
            }
            let finals = curves.iter().filter_map(|c| c.last().map(|p| p.1)).collect();
            let success = (!success.is_empty()).then_some(success);
            out.push(SeedRuns { env: env.into(), agent: label(agent), curves, finals, success });
        }
    }
    Ok(out)
}

/// A statement of the thesis (or the issue), and whether our run shows it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Finding {
    /// Short id.
    pub id: String,
    /// What the thesis reports.
    pub thesis: String,
    /// What we measured.
    pub ours: String,
    /// Whether the measurement agrees (None where it cannot tell).
    pub agrees: Option<bool>,
}

/// Everything the studies measured.
#[derive(Debug, Clone)]
pub struct Results {
    /// The budget it ran at.
    pub budget: Budget,
    /// Region of attraction per balance env.
    pub roa: Vec<RegionOfAttraction>,
    /// Learning-stability traces.
    pub stability: Vec<QTrace>,
    /// Swing-up comparisons.
    pub swingup: Vec<SwingUpComparison>,
    /// DP against DQN.
    pub dp: DpVsDqn,
    /// The comparison over seeds.
    pub comparison: Vec<SeedRuns>,
}

/// The thesis's Table 2: (env, J pure RL, J hybrid, relative reduction %).
pub const THESIS_TABLE2: [(&str, f64, f64, f64); 3] = [
    ("pendulum-swingup", 744.82, 734.66, 1.36),
    ("cartpole-swingup", 1054.31, 1038.36, 1.51),
    ("furuta-swingup", 4720.66, 4605.70, 2.44),
];

fn fmt_list(items: &[(String, f64)]) -> String {
    items.iter().map(|(n, v)| format!("{n} {v:.1}")).collect::<Vec<_>>().join(", ")
}

impl Results {
    /// The CSV tables: (file name under `data/`, contents).
    pub fn tables(&self) -> Vec<(String, String)> {
        let mut t = Vec::new();
        for r in &self.roa {
            let mut s = String::from("theta0_deg");
            for (name, _) in &r.totals {
                let _ = write!(s, ",{name}");
            }
            s.push('\n');
            for (i, a) in r.angles_deg.iter().enumerate() {
                let _ = write!(s, "{a}");
                for (_, v) in &r.totals {
                    let _ = write!(s, ",{}", v[i]);
                }
                s.push('\n');
            }
            t.push((format!("roa_{}.csv", r.env), s));
        }
        for q in &self.stability {
            let mut s = String::from("episode,mean_q,return\n");
            for (e, v) in &q.mean_q {
                let ret = q.returns.iter().find(|p| p.0 == *e).map_or(f64::NAN, |p| p.1);
                let _ = writeln!(s, "{e},{v},{ret}");
            }
            t.push((format!("mean_q_{}_{}.csv", q.env, q.agent.to_lowercase()), s));
        }
        for c in &self.swingup {
            let names = c.pure.trajectory.steps.first().map_or(0, |s| s.state.len());
            let mut s = String::from("controller,t");
            for i in 0..names {
                let _ = write!(s, ",x{i}");
            }
            s.push_str(",u,cost\n");
            for (label, run) in [("rl", &c.pure), ("hybrid", &c.hybrid)] {
                for st in &run.trajectory.steps {
                    let _ = write!(s, "{label},{}", st.time);
                    for x in &st.state {
                        let _ = write!(s, ",{x}");
                    }
                    let u = st.action.first().copied().unwrap_or(0.0);
                    let _ = writeln!(s, ",{u},{}", -st.reward);
                }
            }
            t.push((format!("swingup_{}.csv", c.env), s));
        }
        let mut s = String::from("env,pure_rl_cost,hybrid_cost,relative_reduction,held_pure,held_hybrid\n");
        for c in &self.swingup {
            let m = SwingUpSummary::from(c);
            let _ = writeln!(
                s,
                "{},{},{},{},{},{}",
                m.env, m.cost_pure, m.cost_hybrid, m.relative_reduction, m.held_pure, m.held_hybrid
            );
        }
        t.push(("table2_swingup_cost.csv".into(), s));
        t.push(("dp_vs_dqn.csv".into(), self.dp.episodes_csv()));
        let mut s = String::from("env,agent,seed,step,mean_return\n");
        for r in &self.comparison {
            for (seed, curve) in r.curves.iter().enumerate() {
                for (step, ret) in curve {
                    let _ = writeln!(s, "{},{},{seed},{step},{ret}", r.env, r.agent);
                }
            }
        }
        t.push(("comparison_curves.csv".into(), s));
        t
    }

    /// The findings, each next to the thesis's statement.
    pub fn findings(&self) -> Vec<Finding> {
        let mut f = Vec::new();
        for r in &self.roa {
            let near = r.mean_over(0.0, NEAR_DEG);
            let far = r.mean_over(FAR_DEG, 45.0);
            let lqr_near = near[0].1;
            let best_rl_near = near[1..].iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
            let lqr_far = far[0].1;
            let best_rl_far = far[1..].iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
            let thesis_near = match r.env.as_str() {
                "pendulum-balance" => "no RL agent outperformed the LQR at any angle (Fig. 14)",
                "cartpole-balance" => {
                    "the LQR is best near upright; TD3 balances from large angles (Fig. 15)"
                }
                _ => "TD3 matched the LQR in the linear region, the others were below it (Fig. 17)",
            };
            f.push(Finding {
                id: format!("roa-near-{}", r.env),
                thesis: thesis_near.into(),
                ours: format!(
                    "mean total reward for |θ₀| ≤ {NEAR_DEG}°: LQR {lqr_near:.1}; {}",
                    fmt_list(&near[1..])
                ),
                agrees: Some(lqr_near >= best_rl_near),
            });
            let thesis_far = match r.env.as_str() {
                "pendulum-balance" => {
                    "the LQR stayed best far from upright too; no agent balanced above ~25° (Fig. 14)"
                }
                "cartpole-balance" => "TD3 balanced from high angles, with lower reward in 22–39° (Fig. 15)",
                _ => "every RL agent beat the LQR from about 18° on (Fig. 17)",
            };
            let cross = r.crossover_deg().map_or("none".to_string(), |d| format!("{d}°"));
            f.push(Finding {
                id: format!("roa-far-{}", r.env),
                thesis: thesis_far.into(),
                ours: format!(
                    "mean total reward for |θ₀| ≥ {FAR_DEG}°: LQR {lqr_far:.1}; {}; RL beats the LQR at every angle from: {cross}",
                    fmt_list(&far[1..])
                ),
                // The pendulum is where the thesis found the LQR best everywhere.
                agrees: Some(if r.env == "pendulum-balance" { lqr_far >= best_rl_far } else { best_rl_far > lqr_far }),
            });
        }
        let q = |env: &str, agent: &str| self.stability.iter().find(|t| t.env == env && t.agent == agent);
        if let (Some(ddpg), Some(td3)) = (q("cartpole-balance", "DDPG"), q("cartpole-balance", "TD3")) {
            let bound = ddpg.q_bound.map_or("unknown".into(), |b| format!("{b:.0}"));
            f.push(Finding {
                id: "stability-ddpg-td3".into(),
                thesis: "DDPG's mean Q diverged on the cart-pole while TD3's stayed bounded (Fig. 11)".into(),
                ours: format!(
                    "largest per-episode mean Q: DDPG {:.1}, TD3 {:.1}; largest attainable discounted return {bound}",
                    ddpg.max_q(),
                    td3.max_q()
                ),
                agrees: match (ddpg.overestimated(), td3.overestimated()) {
                    (Some(d), Some(t)) => Some(d && !t),
                    _ => None,
                },
            });
        }
        if let Some(dqn) = q("furuta-balance", "DQN") {
            let ours = match dqn.best_and_last_eval() {
                Some((best, last)) => format!(
                    "evaluation return best {best:.1}, last {last:.1}; largest per-episode mean Q {:.1}",
                    dqn.max_q()
                ),
                None => "no evaluation".into(),
            };
            f.push(Finding {
                id: "stability-dqn-furuta".into(),
                thesis: "DQN on the rotary pendulum 'unlearned' (returns fell after rising) with τ = 0.005 (Figs. 12–13)".into(),
                ours,
                agrees: dqn.best_and_last_eval().map(|(best, last)| last < best - 0.05 * best.abs()),
            });
        }
        for c in &self.swingup {
            let m = SwingUpSummary::from(c);
            let thesis = THESIS_TABLE2.iter().find(|t| t.0 == c.env);
            f.push(Finding {
                id: format!("swingup-{}", c.env),
                thesis: match thesis {
                    Some((_, p, h, red)) => format!(
                        "TD3 swung up and held the pole; the hybrid cost less: J {p} → {h} ({red} % lower)"
                    ),
                    None => "TD3 swung up and held the pole".into(),
                },
                ours: format!(
                    "TD3 {} the pole upright at the end; J {:.2} → {:.2} with the hybrid ({:.2} % lower)",
                    if m.held_pure { "held" } else { "did not hold" },
                    m.cost_pure,
                    m.cost_hybrid,
                    100.0 * m.relative_reduction
                ),
                agrees: Some(m.held_pure && m.relative_reduction > 0.0),
            });
        }
        let dp = &self.dp;
        f.push(Finding {
            id: "dp-vs-dqn".into(),
            thesis: "the DQN's greedy path is the optimal path and its error to V* falls over training (Figs. 9–10)".into(),
            ours: format!(
                "greedy return {} vs optimal {}; mean |max Q − V*| {:.3} → {:.3}",
                dp.greedy_return,
                dp.optimal_return,
                dp.mean_abs_errors.first().copied().unwrap_or(f64::NAN),
                dp.mean_abs_errors.last().copied().unwrap_or(f64::NAN)
            ),
            agrees: Some(
                (dp.greedy_return - dp.optimal_return).abs() < 1e-9
                    && dp.mean_abs_errors.last() < dp.mean_abs_errors.first(),
            ),
        });
        f
    }

    /// The headline numbers as JSON.
    pub fn summary(&self, findings: &[Finding]) -> serde_json::Value {
        let comparison: Vec<_> = self
            .comparison
            .iter()
            .map(|r| {
                let (m, sd) = seeds::mean_sd(&r.finals);
                json!({ "env": r.env, "agent": r.agent, "final_return_mean": m, "final_return_sd": sd,
                        "finals": r.finals, "success": r.success })
            })
            .collect();
        json!({
            "budget": self.budget,
            "findings": findings,
            "swingup": self.swingup.iter().map(SwingUpSummary::from).collect::<Vec<_>>(),
            "roa": self.roa.iter().map(|r| json!({
                "env": r.env,
                "near_mean": r.mean_over(0.0, NEAR_DEG),
                "far_mean": r.mean_over(FAR_DEG, 45.0),
                "crossover_deg": r.crossover_deg(),
            })).collect::<Vec<_>>(),
            "dp_vs_dqn": { "optimal_return": self.dp.optimal_return, "greedy_return": self.dp.greedy_return,
                           "final_error": self.dp.mean_abs_errors.last() },
            "comparison": comparison,
        })
    }

    /// Every figure of the report.
    pub fn figures(&self) -> Vec<Figure> {
        let mut figs = Vec::new();
        let thesis_fig = |env: &str| match env {
            "pendulum-balance" => "Fig. 14",
            "cartpole-balance" => "Fig. 15",
            _ => "Fig. 17",
        };
        for r in &self.roa {
            let curves = r
                .totals
                .iter()
                .map(|(name, t)| {
                    Curve::new(name.clone(), r.angles_deg.iter().copied().zip(t.iter().copied()).collect())
                })
                .collect();
            figs.push(Figure {
                file: format!("figures/roa_{}.png", r.env),
                title: format!(
                    "{}: total reward over {} steps against θ₀ (thesis {})",
                    r.env,
                    r.horizon,
                    thesis_fig(&r.env)
                ),
                x_label: "initial angle θ₀ [deg]".into(),
                panels: vec![Panel { y_label: "total reward".into(), log_y: false, curves }],
            });
        }
        // The bound drawn across every episode of the traces it is compared with.
        let bound_curve = |traces: &[&QTrace]| -> Option<Curve> {
            let last = traces.iter().filter_map(|q| q.mean_q.last().map(|p| p.0)).fold(1.0, f64::max);
            traces[0].q_bound.map(|b| Curve::new("r_max / (1 − γ)", vec![(1.0, b), (last, b)]))
        };
        let cart: Vec<&QTrace> = self.stability.iter().filter(|q| q.env == "cartpole-balance").collect();
        if !cart.is_empty() {
            let mut curves: Vec<Curve> =
                cart.iter().map(|q| Curve::new(q.agent.clone(), q.mean_q.clone())).collect();
            curves.extend(bound_curve(&cart));
            figs.push(Figure {
                file: "figures/stability_cartpole_ddpg_td3.png".into(),
                title: "cartpole-balance: mean Q of the sampled batches per episode (thesis Fig. 11)".into(),
                x_label: "training episode".into(),
                panels: vec![Panel { y_label: "mean Q".into(), log_y: true, curves }],
            });
        }
        if let Some(q) = self.stability.iter().find(|q| q.agent == "DQN") {
            let mut qc = vec![Curve::new("DQN", q.mean_q.clone())];
            qc.extend(bound_curve(&[q]));
            figs.push(Figure {
                file: "figures/stability_furuta_dqn.png".into(),
                title: "furuta-balance, DQN: return and mean Q per episode (thesis Figs. 12–13)".into(),
                x_label: "training episode".into(),
                panels: vec![
                    Panel {
                        y_label: "episode return".into(),
                        log_y: false,
                        curves: vec![Curve::new("DQN", q.returns.clone())],
                    },
                    Panel { y_label: "mean Q".into(), log_y: true, curves: qc },
                ],
            });
        }
        let thesis_swing = |env: &str| match env {
            "pendulum-swingup" => "Fig. 18",
            "cartpole-swingup" => "Fig. 19",
            _ => "Fig. 20",
        };
        for c in &self.swingup {
            let plant = make(&c.env).ok();
            let names: Vec<String> = plant
                .as_ref()
                .and_then(|e| {
                    e.plant().map(|p| p.states().iter().map(|v| format!("{} [{}]", v.name, v.unit)).collect())
                })
                .unwrap_or_default();
            let mut panels = Vec::new();
            for (i, name) in names.iter().enumerate() {
                let series = |run: &swingup::SwingUpRun| -> Vec<(f64, f64)> {
                    run.trajectory.steps.iter().map(|s| (s.time, s.state[i])).collect()
                };
                panels.push(Panel {
                    y_label: name.clone(),
                    log_y: false,
                    curves: vec![Curve::new("TD3", series(&c.pure)), Curve::new("hybrid", series(&c.hybrid))],
                });
            }
            let action = |run: &swingup::SwingUpRun| -> Vec<(f64, f64)> {
                run.trajectory.steps.iter().map(|s| (s.time, s.action[0])).collect()
            };
            panels.push(Panel {
                y_label: "action u".into(),
                log_y: false,
                curves: vec![Curve::new("TD3", action(&c.pure)), Curve::new("hybrid", action(&c.hybrid))],
            });
            figs.push(Figure {
                file: format!("figures/swingup_{}.png", c.env),
                title: format!(
                    "{}: swing-up by TD3 alone and by the hybrid (thesis {})",
                    c.env,
                    thesis_swing(&c.env)
                ),
                x_label: "time [s]".into(),
                panels,
            });
        }
        figs.push(self.dp.figure("figures/dp_vs_dqn.png"));
        for env in COMPARISON_ENVS {
            let curves = self
                .comparison
                .iter()
                .filter(|r| r.env == env)
                .map(|r| {
                    let mean = seeds::mean_curve(&r.curves);
                    let label = format!("{} ({} seeds)", r.agent, r.curves.len());
                    Curve { label, points: mean.points, band: Some(mean.band) }
                })
                .collect();
            figs.push(Figure {
                file: format!("figures/comparison_{env}.png"),
                title: format!("{env}: evaluation return, mean and 95 % confidence band over seeds"),
                x_label: "env steps".into(),
                panels: vec![Panel { y_label: "evaluation return".into(), log_y: false, curves }],
            });
        }
        figs
    }
}
