//! Comparing runs, as a user does after a sweep: the learning curves of several run
//! directories on one figure, runs that differ only by their seed grouped into a mean with its
//! 95 % band (the same [`Curve::banded`] as the report's figures), and the final value of each
//! group as mean, interquartile mean and 95 % interval over its runs.

use super::figure::{Curve, Figure, Panel};
use super::verdict::Interval;
use super::StudyError;
use crate::train::run::{read_config, TrainConfig};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What is compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Metric {
    /// `eval/mean_reward`: the mean return of each evaluation, against the env step.
    EvalMeanReward,
    /// `eval/success_rate`: the share of each evaluation's episodes that reached the goal, on a
    /// task with one.
    EvalSuccessRate,
    /// `rollout/ep_rew_mean`: the mean return of the last 100 training episodes, against the
    /// env step (Stable-Baselines3's).
    EpisodeRewardMean,
    /// `train/mean_q`: the mean Q of each row of update metrics, against the env step.
    MeanQ,
}

impl Metric {
    /// The metric named by its TensorBoard tag.
    pub fn parse(name: &str) -> Result<Self, StudyError> {
        match name {
            "eval/mean_reward" => Ok(Metric::EvalMeanReward),
            "eval/success_rate" => Ok(Metric::EvalSuccessRate),
            "rollout/ep_rew_mean" => Ok(Metric::EpisodeRewardMean),
            "train/mean_q" => Ok(Metric::MeanQ),
            other => Err(StudyError::Config(format!(
                "unknown metric `{other}`; choose eval/mean_reward, eval/success_rate, rollout/ep_rew_mean or \
                 train/mean_q"
            ))),
        }
    }

    /// Its TensorBoard tag.
    pub fn name(self) -> &'static str {
        match self {
            Metric::EvalMeanReward => "eval/mean_reward",
            Metric::EvalSuccessRate => "eval/success_rate",
            Metric::EpisodeRewardMean => "rollout/ep_rew_mean",
            Metric::MeanQ => "train/mean_q",
        }
    }

    /// (env step, value) of a run.
    pub fn curve(self, run: &Path) -> Result<Vec<(f64, f64)>, StudyError> {
        match self {
            Metric::EvalMeanReward => super::logs::evaluations(run),
            Metric::EvalSuccessRate => super::logs::evaluation_success(run),
            Metric::EpisodeRewardMean => {
                let steps = super::logs::episode_ends(run)?;
                let returns = super::logs::episode_returns(run)?;
                let mut out = Vec::with_capacity(returns.len());
                for (i, ((step, _), _)) in steps.iter().zip(&returns).enumerate() {
                    let window = &returns[i.saturating_sub(99)..=i];
                    out.push((*step, window.iter().map(|r| r.1).sum::<f64>() / window.len() as f64));
                }
                Ok(out)
            }
            Metric::MeanQ => super::logs::update_column(run, "mean_q"),
        }
    }
}

/// How runs are grouped.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum GroupBy {
    /// Runs whose configs differ only by their seed form a group.
    Config,
    /// By agent.
    Agent,
    /// By env.
    Env,
    /// By the value of a dotted config key (`td3.learning_rate`, `loop.total_steps`).
    Key(String),
}

impl GroupBy {
    /// `agent`, `env`, or a config key; `None` groups by config.
    pub fn parse(name: Option<&str>) -> Self {
        match name {
            None | Some("config") => GroupBy::Config,
            Some("agent") => GroupBy::Agent,
            Some("env") => GroupBy::Env,
            Some(key) => GroupBy::Key(key.to_string()),
        }
    }
}

/// One group's runs and final values.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Group {
    /// Its label.
    pub label: String,
    /// Its run directories.
    pub runs: Vec<PathBuf>,
    /// Each run's curve.
    pub curves: Vec<Vec<(f64, f64)>>,
    /// Each run's last value.
    pub finals: Vec<f64>,
    /// Their mean with its 95 % Student-t interval.
    pub interval: Interval,
    /// Their interquartile mean (the mean of the middle half, rliable's IQM).
    pub iqm: f64,
}

/// A comparison of runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The metric.
    pub metric: Metric,
    /// The groups, in the order their first run was given.
    pub groups: Vec<Group>,
}

/// The interquartile mean: the mean of the values left after dropping the lowest and the
/// highest quarter (⌊n/4⌋ each).
pub fn iqm(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let cut = v.len() / 4;
    let middle = &v[cut..v.len() - cut];
    middle.iter().sum::<f64>() / middle.len() as f64
}

/// The config as flat `key = value` pairs (dotted keys).
fn flat(config: &TrainConfig) -> BTreeMap<String, String> {
    fn walk(prefix: &str, table: &toml::Table, out: &mut BTreeMap<String, String>) {
        for (k, v) in table {
            let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
            match v {
                toml::Value::Table(t) => walk(&key, t, out),
                other => {
                    out.insert(key, other.to_string());
                }
            }
        }
    }
    let table: toml::Table = toml::from_str(&config.to_toml()).expect("a config's own TOML parses");
    let mut out = BTreeMap::new();
    walk("", &table, &mut out);
    out
}

/// Compares the runs in `dirs` by `metric`, grouped by `group_by`.
pub fn compare(dirs: &[PathBuf], metric: Metric, group_by: &GroupBy) -> Result<Comparison, StudyError> {
    if dirs.is_empty() {
        return Err(StudyError::Config(
            "no runs to compare: give run directories made by `regulus train`".into(),
        ));
    }
    let mut keyed: Vec<(String, PathBuf, BTreeMap<String, String>)> = Vec::new();
    for dir in dirs {
        let config = read_config(dir)?;
        let settings = flat(&config);
        let key = match group_by {
            GroupBy::Config => {
                let mut s = settings.clone();
                s.remove("seed");
                format!("{s:?}")
            }
            GroupBy::Agent => config.agent.name().to_string(),
            GroupBy::Env => config.env.clone(),
            GroupBy::Key(k) => match settings.get(k) {
                Some(v) => format!("{k} = {v}"),
                None => {
                    return Err(StudyError::Config(format!(
                        "{} has no setting `{k}` to group by (its config.toml names every setting)",
                        dir.display()
                    )))
                }
            },
        };
        keyed.push((key, dir.clone(), settings));
    }
    let mut order: Vec<String> = Vec::new();
    for (key, _, _) in &keyed {
        if !order.contains(key) {
            order.push(key.clone());
        }
    }
    // Grouped by config, a group is named by the settings that tell it from the others.
    let labels: Vec<String> = match group_by {
        GroupBy::Config => {
            let firsts: Vec<&BTreeMap<String, String>> = order
                .iter()
                .map(|k| &keyed.iter().find(|(key, _, _)| key == k).expect("a member").2)
                .collect();
            let differing: Vec<&String> = firsts[0]
                .keys()
                .filter(|k| *k != "seed" && firsts.iter().any(|s| s.get(*k) != firsts[0].get(*k)))
                .collect();
            firsts
                .iter()
                .map(|s| {
                    if differing.is_empty() {
                        format!(
                            "{} {}",
                            s.get("agent").map_or("", |v| v.trim_matches('"')),
                            s.get("env").map_or("", |v| v.trim_matches('"'))
                        )
                    } else {
                        differing
                            .iter()
                            .map(|k| format!("{k} = {}", s.get(*k).map_or("–", |v| v)))
                            .collect::<Vec<_>>()
                            .join(", ")
                    }
                })
                .collect()
        }
        _ => order.clone(),
    };
    let mut groups = Vec::new();
    for (key, label) in order.iter().zip(labels) {
        let runs: Vec<PathBuf> =
            keyed.iter().filter(|(k, _, _)| k == key).map(|(_, d, _)| d.clone()).collect();
        let curves = runs.iter().map(|r| metric.curve(r)).collect::<Result<Vec<_>, _>>()?;
        if let Some((run, _)) = runs.iter().zip(&curves).find(|(_, c)| c.is_empty()) {
            return Err(StudyError::Config(format!(
                "{} has no {} values yet (no evaluation, episode or update logged)",
                run.display(),
                metric.name()
            )));
        }
        let finals: Vec<f64> = curves.iter().map(|c| c.last().expect("not empty").1).collect();
        groups.push(Group {
            label,
            interval: Interval::t95(&finals),
            iqm: iqm(&finals),
            runs,
            curves,
            finals,
        });
    }
    Ok(Comparison { metric, groups })
}

impl Group {
    /// Its learning curve: the mean over its runs with the 95 % band, or its one run's curve.
    pub fn curve(&self) -> Curve {
        match self.curves.as_slice() {
            [one] => Curve::new(self.label.clone(), one.clone()),
            many => Curve::banded(&self.label, many),
        }
    }
}

impl Comparison {
    /// The groups' learning curves on one panel. A share's band ends at 0 and 1, where the
    /// t-interval of a few runs would not.
    pub fn panel(&self) -> Panel {
        let curves = self
            .groups
            .iter()
            .map(|g| {
                let mut c = g.curve();
                if self.metric == Metric::EvalSuccessRate {
                    for b in c.band.iter_mut().flatten() {
                        *b = (b.0.clamp(0.0, 1.0), b.1.clamp(0.0, 1.0));
                    }
                }
                c
            })
            .collect();
        Panel { y_label: self.metric.name().into(), log_y: false, curves }
    }

    /// The learning curves as a figure of one panel.
    pub fn figure(&self, file: &str) -> Figure {
        Figure {
            file: file.to_string(),
            title: format!("{}: mean and 95 % band over the runs of each group", self.metric.name()),
            x_label: "env step".into(),
            panels: vec![self.panel()],
        }
    }

    /// The final values as a markdown table.
    pub fn table(&self) -> String {
        let mut out = format!(
            "| group | runs | final {} (mean [95 % interval]) | IQM | per run |\n|---|---|---|---|---|\n",
            self.metric.name()
        );
        for g in &self.groups {
            let per_run: Vec<String> = g.finals.iter().map(|v| format!("{v:.1}")).collect();
            out += &format!(
                "| {} | {} | {} | {:.1} | {} |\n",
                g.label,
                g.runs.len(),
                g.interval.show(1),
                g.iqm,
                per_run.join(", ")
            );
        }
        out
    }

    /// Every run's curve as CSV: `group,run,step,value`.
    pub fn csv(&self) -> String {
        let mut out = String::from("group,run,step,value\n");
        for g in &self.groups {
            for (run, curve) in g.runs.iter().zip(&g.curves) {
                for (step, value) in curve {
                    out +=
                        &format!("\"{}\",\"{}\",{step},{value}\n", g.label.replace('"', "'"), run.display());
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_iqm_drops_a_quarter_at_each_end() {
        assert_eq!(iqm(&[1.0, 2.0, 3.0]), 2.0);
        assert_eq!(iqm(&[100.0, 1.0, 2.0, 3.0]), 2.5);
        assert_eq!(iqm(&[0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 50.0, 60.0]), 2.5);
        assert!(iqm(&[]).is_nan());
    }

    #[test]
    fn every_metric_parses_from_its_tag() {
        for m in [Metric::EvalMeanReward, Metric::EvalSuccessRate, Metric::EpisodeRewardMean, Metric::MeanQ] {
            assert_eq!(Metric::parse(m.name()).unwrap(), m);
        }
        assert!(Metric::parse("eval/reward").is_err());
    }
}
