//! Everything the studies of a reproduction measured, and what is made of it: the CSV tables,
//! the figures, the findings and the summary. A study that was not run is `None`.

use super::comparison::{self, SeedRuns};
use super::dp_vs_dqn::{self, DpSeeds};
use super::finding::Finding;
use super::noise_gamma;
use super::plan::{Budget, Study};
use super::policy_gradients::{self, PolicyGradients};
use super::roa::{self, RegionOfAttraction, FAR_DEG, NEAR_DEG};
use super::safety::{self, SafetyStudy};
use super::sensor_noise::{self, SensorNoise};
use super::stability::{self, QTraces};
use super::swingup::{self, SwingUps};
use crate::study::figure::Figure;
use crate::study::seeds;
use crate::study::verdict::Verdict;
use serde_json::json;

/// The measurements of every study that ran.
#[derive(Debug, Clone)]
pub struct Results {
    /// The budget it ran at.
    pub budget: Budget,
    /// The seeds of every study.
    pub seeds: Vec<u64>,
    /// Region of attraction per balance env.
    pub roa: Option<Vec<RegionOfAttraction>>,
    /// Learning-stability traces.
    pub stability: Option<Vec<QTraces>>,
    /// Swing-up comparisons.
    pub swingup: Option<Vec<SwingUps>>,
    /// DP against DQN.
    pub dp: Option<DpSeeds>,
    /// The slides' noise and γ sweep.
    pub noise_gamma: Option<crate::study::noise_gamma::NoiseGamma>,
    /// The comparison over seeds.
    pub comparison: Option<Vec<SeedRuns>>,
    /// The policy-gradient study.
    pub pg: Option<PolicyGradients>,
    /// The sensor-noise study, per plant.
    pub sensor: Option<Vec<SensorNoise>>,
    /// The safe-exploration study, per plant.
    pub safety: Option<Vec<SafetyStudy>>,
}

impl Results {
    /// The studies present, in the report's order.
    pub fn studies(&self) -> Vec<Study> {
        let present = [
            (Study::Roa, self.roa.is_some()),
            (Study::Stability, self.stability.is_some()),
            (Study::Swingup, self.swingup.is_some()),
            (Study::DpVsDqn, self.dp.is_some()),
            (Study::NoiseGamma, self.noise_gamma.is_some()),
            (Study::Comparison, self.comparison.is_some()),
            (Study::PolicyGradients, self.pg.is_some()),
            (Study::SensorNoise, self.sensor.is_some()),
            (Study::Safety, self.safety.is_some()),
        ];
        present.iter().filter(|p| p.1).map(|p| p.0).collect()
    }

    /// The CSV tables: (file name under `data/`, contents).
    pub fn tables(&self) -> Vec<(String, String)> {
        let mut t = Vec::new();
        t.extend(self.roa.as_deref().map(roa::tables).unwrap_or_default());
        t.extend(self.stability.as_deref().map(stability::tables).unwrap_or_default());
        t.extend(self.swingup.as_deref().map(swingup::tables).unwrap_or_default());
        t.extend(self.dp.as_ref().map(dp_vs_dqn::tables).unwrap_or_default());
        t.extend(self.noise_gamma.as_ref().map(noise_gamma::tables).unwrap_or_default());
        t.extend(self.comparison.as_deref().map(comparison::tables).unwrap_or_default());
        t.extend(self.pg.as_ref().map(policy_gradients::tables).unwrap_or_default());
        t.extend(self.sensor.as_deref().map(sensor_noise::tables).unwrap_or_default());
        t.extend(self.safety.as_deref().map(safety::tables).unwrap_or_default());
        t
    }

    /// Every figure of the report.
    pub fn figures(&self) -> Vec<Figure> {
        let mut f = Vec::new();
        f.extend(self.roa.as_deref().map(roa::figures).unwrap_or_default());
        f.extend(self.stability.as_deref().map(stability::figures).unwrap_or_default());
        f.extend(self.swingup.as_deref().map(swingup::figures).unwrap_or_default());
        f.extend(self.dp.as_ref().map(dp_vs_dqn::figures).unwrap_or_default());
        f.extend(self.comparison.as_deref().map(comparison::figures).unwrap_or_default());
        f.extend(self.pg.as_ref().map(policy_gradients::figures).unwrap_or_default());
        f.extend(self.sensor.as_deref().map(sensor_noise::figures).unwrap_or_default());
        f.extend(self.safety.as_deref().map(safety::figures).unwrap_or_default());
        f
    }

    /// The findings, each next to the thesis's statement, with its verdict over seeds.
    pub fn findings(&self) -> Vec<Finding> {
        let mut f = Vec::new();
        let b = &self.budget;
        f.extend(self.roa.as_deref().map(|r| roa::findings(r, b)).unwrap_or_default());
        f.extend(self.stability.as_deref().map(|s| stability::findings(s, b)).unwrap_or_default());
        f.extend(self.swingup.as_deref().map(|s| swingup::findings(s, b)).unwrap_or_default());
        f.extend(self.dp.as_ref().map(dp_vs_dqn::findings).unwrap_or_default());
        f.extend(self.noise_gamma.as_ref().map(noise_gamma::findings).unwrap_or_default());
        f.extend(self.pg.as_ref().map(policy_gradients::findings).unwrap_or_default());
        f.extend(self.sensor.as_deref().map(sensor_noise::findings).unwrap_or_default());
        f.extend(self.safety.as_deref().map(safety::findings).unwrap_or_default());
        f
    }

    /// The headline numbers as JSON.
    pub fn summary(&self, findings: &[Finding]) -> serde_json::Value {
        let count = |v: Verdict| findings.iter().filter(|f| f.verdict == v).count();
        let comparison: Option<Vec<_>> = self.comparison.as_ref().map(|runs| {
            runs.iter()
                .map(|r| {
                    let (m, sd) = seeds::mean_sd(r.finals());
                    json!({ "env": r.env, "agent": r.agent, "seeds": r.seeds, "final_return_mean": m,
                            "final_return_sd": sd, "finals": r.finals(), "success": r.success })
                })
                .collect()
        });
        let swingup: Option<Vec<_>> = self.swingup.as_ref().map(|envs| {
            envs.iter()
                .map(|c| {
                    json!({ "env": c.env, "seeds": c.seeds.iter().map(|s| json!({
                        "seed": s.seed,
                        "center": crate::study::swingup::SwingUpSummary::from(&s.center),
                        "held_rate_pure": s.held_rate_pure(),
                        "held_rate_hybrid": s.held_rate_hybrid(),
                        "relative_reduction": s.relative_reduction(),
                    })).collect::<Vec<_>>() })
                })
                .collect()
        });
        let roa: Option<Vec<_>> = self.roa.as_ref().map(|envs| {
            envs.iter()
                .map(|r| {
                    json!({
                        "env": r.env,
                        "lqr_near": r.mean_over(&r.lqr, 0.0, NEAR_DEG),
                        "lqr_far": r.mean_over(&r.lqr, FAR_DEG, 45.0),
                        "agents": r.agents.iter().map(|a| json!({
                            "agent": a.agent,
                            "near": a.totals.iter().map(|t| r.mean_over(t, 0.0, NEAR_DEG)).collect::<Vec<_>>(),
                            "far": a.totals.iter().map(|t| r.mean_over(t, FAR_DEG, 45.0)).collect::<Vec<_>>(),
                        })).collect::<Vec<_>>(),
                        "crossover_deg": r.crossover_deg(),
                    })
                })
                .collect()
        });
        let pg = self.pg.as_ref().map(|pg| {
            let learners: Vec<_> = pg
                .learners
                .iter()
                .map(|l| {
                    let (m, sd) = seeds::mean_sd(&l.finals);
                    json!({ "learner": l.learner, "seeds": l.seeds, "steps": l.steps, "final_return_mean": m,
                            "final_return_sd": sd, "finals": l.finals })
                })
                .collect();
            json!({ "learners": learners, "gradient_budget": pg.budget, "gradient": pg.gradient })
        });
        let dp = self.dp.as_ref().map(|dp| {
            json!({ "seeds": dp.seeds, "optimal_return": dp.runs.first().map(|r| r.optimal_return),
                    "greedy_returns": dp.runs.iter().map(|r| r.greedy_return).collect::<Vec<_>>(),
                    "final_errors": dp.runs.iter().map(|r| r.mean_abs_errors.last()).collect::<Vec<_>>() })
        });
        json!({
            "budget": self.budget,
            "seeds": self.seeds,
            "studies": self.studies(),
            "verdicts": { "agrees": count(Verdict::Agrees), "disagrees": count(Verdict::Disagrees),
                          "inconclusive": count(Verdict::Inconclusive) },
            "findings": findings,
            "roa": roa,
            "swingup": swingup,
            "dp_vs_dqn": dp,
            "noise_gamma": self.noise_gamma.as_ref().map(|n| &n.rows),
            "comparison": comparison,
            "policy_gradients": pg,
            "sensor_noise": self.sensor,
            "safety": self.safety,
        })
    }
}
