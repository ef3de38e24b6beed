//! The learning-stability study (thesis §3.2, Figs. 11–13): the mean Q of the sampled batches
//! per training episode against the largest attainable discounted return, and the evaluation
//! returns, over seeds.

use super::finding::Finding;
use super::plan::{job_name, Budget, STABILITY_RUNS};
use super::{cell_list, label};
use crate::study::figure::{Curve, Figure, Panel};
use crate::study::verdict::{Claim, Side};
use crate::study::{logs, StudyError};
use crate::train::run::read_config;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// One seed's traces.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeedTrace {
    /// The seed.
    pub seed: u64,
    /// (episode, mean Q of the sampled batches).
    pub mean_q: Vec<(f64, f64)>,
    /// (episode, training return).
    pub returns: Vec<(f64, f64)>,
    /// (env step, evaluation mean return).
    pub evaluations: Vec<(f64, f64)>,
}

impl SeedTrace {
    /// The largest per-episode mean Q.
    pub fn max_q(&self) -> f64 {
        self.mean_q.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max)
    }

    /// The last evaluation's relative drop from the best one, (last − best) / |best|.
    pub fn relative_drop(&self) -> Option<f64> {
        let last = self.evaluations.last()?.1;
        let best = self.evaluations.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
        Some((last - best) / best.abs().max(1e-9))
    }
}

/// One (env, agent) of the study over seeds, with the bound its mean Q should stay under.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QTraces {
    /// Env id.
    pub env: String,
    /// Agent label.
    pub agent: String,
    /// r_max / (1 − γ): no true discounted return exceeds it.
    pub q_bound: Option<f64>,
    /// Every seed's traces.
    pub seeds: Vec<SeedTrace>,
}

impl QTraces {
    /// log₁₀(max mean Q / bound) per seed: above 0 is over-estimation (a non-positive mean Q
    /// counts as 10⁻³ of the bound).
    pub fn log_overestimation(&self) -> Option<Vec<f64>> {
        let b = self.q_bound.filter(|b| *b > 0.0)?;
        Some(self.seeds.iter().map(|t| (t.max_q().max(1e-3 * b) / b).log10()).collect())
    }
}

/// Reads the traces of every run of the study.
pub fn run(runs: &Path, seeds: &[u64]) -> Result<Vec<QTraces>, StudyError> {
    STABILITY_RUNS
        .iter()
        .map(|(env, agent)| {
            let first = runs.join(job_name(env, agent, seeds[0]));
            let config = read_config(&first)?;
            let q_bound = match (config.make_env()?.reward_bound(), config.agent.gamma()) {
                (Some(r), g) if g < 1.0 => Some(r / (1.0 - g)),
                _ => None,
            };
            let seeds = seeds
                .iter()
                .map(|&seed| {
                    let dir = runs.join(job_name(env, agent, seed));
                    Ok(SeedTrace {
                        seed,
                        mean_q: logs::mean_q_per_episode(&dir)?,
                        returns: logs::episode_returns(&dir)?,
                        evaluations: logs::evaluations(&dir)?,
                    })
                })
                .collect::<Result<Vec<_>, StudyError>>()?;
            Ok(QTraces { env: env.to_string(), agent: label(agent), q_bound, seeds })
        })
        .collect()
}

/// `mean_q_<env>_<agent>.csv`: every seed's mean Q and return per episode.
pub fn tables(traces: &[QTraces]) -> Vec<(String, String)> {
    traces
        .iter()
        .map(|q| {
            let mut s = String::from("seed,episode,mean_q,return\n");
            for t in &q.seeds {
                for (e, v) in &t.mean_q {
                    let ret = t.returns.iter().find(|p| p.0 == *e).map_or(f64::NAN, |p| p.1);
                    let _ = writeln!(s, "{},{e},{v},{ret}", t.seed);
                }
            }
            (format!("mean_q_{}_{}.csv", q.env, q.agent.to_lowercase()), s)
        })
        .collect()
}

fn banded(label: String, curves: Vec<Vec<(f64, f64)>>) -> Curve {
    Curve::banded(&label, &curves)
}

/// The bound drawn across every episode of the traces it is compared with.
fn bound_curve(traces: &[&QTraces]) -> Option<Curve> {
    let last = traces
        .iter()
        .flat_map(|q| q.seeds.iter().filter_map(|t| t.mean_q.last().map(|p| p.0)))
        .fold(1.0, f64::max);
    traces.first()?.q_bound.map(|b| Curve::new("r_max / (1 − γ)", vec![(1.0, b), (last, b)]))
}

/// Fig. 11 (DDPG and TD3 on the cart-pole) and Figs. 12–13 (DQN on the Furuta pendulum), as
/// means over seeds with 95 % bands.
pub fn figures(traces: &[QTraces]) -> Vec<Figure> {
    let mut figs = Vec::new();
    let cart: Vec<&QTraces> = traces.iter().filter(|q| q.env == "cartpole-balance").collect();
    if !cart.is_empty() {
        let mut curves: Vec<Curve> = cart
            .iter()
            .map(|q| banded(q.agent.clone(), q.seeds.iter().map(|t| t.mean_q.clone()).collect()))
            .collect();
        curves.extend(bound_curve(&cart));
        figs.push(Figure {
            file: "figures/stability_cartpole_ddpg_td3.png".into(),
            title: "cartpole-balance: mean Q of the sampled batches per episode, mean over seeds (thesis Fig. 11)"
                .into(),
            x_label: "training episode".into(),
            panels: vec![Panel { y_label: "mean Q".into(), log_y: true, curves }],
        });
    }
    if let Some(q) = traces.iter().find(|q| q.agent == "DQN") {
        let mut qc = vec![banded("DQN".into(), q.seeds.iter().map(|t| t.mean_q.clone()).collect())];
        qc.extend(bound_curve(&[q]));
        figs.push(Figure {
            file: "figures/stability_furuta_dqn.png".into(),
            title: "furuta-balance, DQN: return and mean Q per episode, mean over seeds (thesis Figs. 12–13)"
                .into(),
            x_label: "training episode".into(),
            panels: vec![
                Panel {
                    y_label: "episode return".into(),
                    log_y: false,
                    curves: vec![banded("DQN".into(), q.seeds.iter().map(|t| t.returns.clone()).collect())],
                },
                Panel { y_label: "mean Q".into(), log_y: true, curves: qc },
            ],
        });
    }
    figs
}

/// DDPG over-estimates where TD3 does not (Fig. 11); DQN "unlearns" on the Furuta pendulum
/// (Figs. 12–13).
pub fn findings(traces: &[QTraces], budget: &Budget) -> Vec<Finding> {
    let mut f = Vec::new();
    let q = |env: &str, agent: &str| traces.iter().find(|t| t.env == env && t.agent == agent);
    if let (Some(ddpg), Some(td3)) = (q("cartpole-balance", "DDPG"), q("cartpole-balance", "TD3")) {
        let mut claims = Vec::new();
        for (t, side) in [(ddpg, Side::Above), (td3, Side::Below)] {
            if let Some(v) = t.log_overestimation() {
                claims.push(Claim::new(format!("{}: log₁₀(largest mean Q / bound)", t.agent), v, side, 0.0));
            }
        }
        let maxes = |t: &QTraces| t.seeds.iter().map(SeedTrace::max_q).collect::<Vec<_>>();
        f.push(
            Finding::all(
                "stability-ddpg-td3",
                "DDPG's mean Q diverged on the cart-pole while TD3's stayed bounded (Fig. 11)",
                claims,
                format!(
                    "largest per-episode mean Q per seed: DDPG {}, TD3 {}; bound r_max/(1 − γ) {}",
                    cell_list(&maxes(ddpg), 1),
                    cell_list(&maxes(td3), 1),
                    ddpg.q_bound.map_or("unknown".into(), |b| format!("{b:.0}"))
                ),
            )
            .bounded_by(budget.shortens("cartpole-balance")),
        );
    }
    if let Some(dqn) = q("furuta-balance", "DQN") {
        let drops: Vec<f64> = dqn.seeds.iter().filter_map(SeedTrace::relative_drop).collect();
        f.push(Finding::all(
            "stability-dqn-furuta",
            "DQN on the rotary pendulum 'unlearned' (returns fell after rising) with τ = 0.005 (Figs. 12–13)",
            vec![Claim::new("DQN: (last − best evaluation) / |best|", drops, Side::Below, -0.05)],
            String::new(),
        )
        .bounded_by(budget.shortens("furuta-balance")));
    }
    f
}

/// The report's section 2.
pub fn section(s: &mut String, budget: &Budget, findings: &[Finding]) {
    let _ = writeln!(s, "## 2. Learning stability (thesis §3.2, Figs. 11–13)\n");
    let _ = writeln!(
        s,
        "Mean Q of the sampled batches per training episode, log scale, mean over seeds with its 95 % band; the flat \
         line is r_max/(1 − γ), the largest discounted return any policy can get (the offset per step over the \
         discount), so a mean Q above it is over-estimation.\n\n![Fig. 11](figures/stability_cartpole_ddpg_td3.png)\n\n\
         ![Figs. 12–13](figures/stability_furuta_dqn.png)\n"
    );
    super::report::finding_rows(s, findings, "stability", &budget.name);
}
