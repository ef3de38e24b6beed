//! The swing-up study of a reproduction (thesis §3.4, Figs. 18–20, Table 2): on each swing-up
//! env and seed, TD3 alone against the hybrid LQR + TD3, from hanging at rest (the figure and
//! Table 2) and from random starts of the task (the "held" rate and the mean cost).

use super::cell_list;
use super::finding::Finding;
use super::plan::{job_name, Budget, SWINGUP_ENVS};
use crate::control::hybrid::LinearityFactor;
use crate::env::make;
use crate::plant::wrap_angle;
use crate::study::figure::{Curve, Figure, Panel};
use crate::study::seeds::mean_curve;
use crate::study::swingup::{self as episode, Start, SwingUpComparison, SwingUpSummary};
use crate::study::swingup::{HELD_FRACTION, HELD_TOLERANCE_RAD};
use crate::study::verdict::{Claim, Interval, Side};
use crate::study::StudyError;
use crate::train::run::load_policy;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// The thesis's Table 2: (env, J pure RL, J hybrid, relative reduction %).
pub const THESIS_TABLE2: [(&str, f64, f64, f64); 3] = [
    ("pendulum-swingup", 744.82, 734.66, 1.36),
    ("cartpole-swingup", 1054.31, 1038.36, 1.51),
    ("furuta-swingup", 4720.66, 4605.70, 2.44),
];

/// One seed's episodes on one env.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedSwingUp {
    /// The seed of the trained run.
    pub seed: u64,
    /// From hanging at rest.
    pub center: SwingUpComparison,
    /// From random starts of the task.
    pub random: Vec<SwingUpSummary>,
}

impl SeedSwingUp {
    /// The share of random-start episodes TD3 alone held upright.
    pub fn held_rate_pure(&self) -> f64 {
        self.random.iter().filter(|r| r.held_pure).count() as f64 / self.random.len().max(1) as f64
    }

    /// The share the hybrid held.
    pub fn held_rate_hybrid(&self) -> f64 {
        self.random.iter().filter(|r| r.held_hybrid).count() as f64 / self.random.len().max(1) as f64
    }

    /// (J_RL − J_hybrid) / J_RL of the mean costs over the random starts.
    pub fn relative_reduction(&self) -> f64 {
        let n = self.random.len().max(1) as f64;
        let pure = self.random.iter().map(|r| r.cost_pure).sum::<f64>() / n;
        let hybrid = self.random.iter().map(|r| r.cost_hybrid).sum::<f64>() / n;
        (pure - hybrid) / pure
    }
}

/// One env's comparisons over seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct SwingUps {
    /// Env id.
    pub env: String,
    /// Every seed's.
    pub seeds: Vec<SeedSwingUp>,
}

impl SwingUps {
    fn centers(&self) -> Vec<SwingUpSummary> {
        self.seeds.iter().map(|s| SwingUpSummary::from(&s.center)).collect()
    }
}

/// Runs every seed's TD3 alone and in the hybrid on every swing-up env (seeds in parallel on
/// the current rayon pool).
pub fn run(runs: &Path, budget: &Budget, seeds: &[u64]) -> Result<Vec<SwingUps>, StudyError> {
    let mut starts = vec![Start::Center];
    starts.extend((0..budget.swingup_episodes as u64).map(Start::Random));
    SWINGUP_ENVS
        .iter()
        .map(|env_id| {
            let seeds = seeds
                .par_iter()
                .map(|&seed| {
                    let dir = runs.join(job_name(env_id, "td3", seed));
                    let alone = load_policy(&dir)?;
                    let in_hybrid = load_policy(&dir)?.policy;
                    let mut env = alone.env;
                    let mut all = episode::compare_at(env.as_mut(), alone.policy, in_hybrid, &starts)?;
                    let random = all.split_off(1).iter().map(SwingUpSummary::from).collect();
                    Ok(SeedSwingUp { seed, center: all.remove(0), random })
                })
                .collect::<Result<Vec<_>, StudyError>>()?;
            Ok(SwingUps { env: env_id.to_string(), seeds })
        })
        .collect()
}

/// `swingup_<env>.csv` (every seed's episode from hanging) and `table2_swingup_cost.csv`.
pub fn tables(swingups: &[SwingUps]) -> Vec<(String, String)> {
    let mut t = Vec::new();
    for c in swingups {
        let dims =
            c.seeds.first().and_then(|s| s.center.pure.trajectory.steps.first()).map_or(0, |s| s.state.len());
        let mut s = String::from("seed,controller,t");
        for i in 0..dims {
            let _ = write!(s, ",x{i}");
        }
        s.push_str(",u,cost\n");
        for seed in &c.seeds {
            for (label, run) in [("rl", &seed.center.pure), ("hybrid", &seed.center.hybrid)] {
                for st in &run.trajectory.steps {
                    let _ = write!(s, "{},{label},{}", seed.seed, st.time);
                    for x in &st.state {
                        let _ = write!(s, ",{x}");
                    }
                    let u = st.action.first().copied().unwrap_or(0.0);
                    let _ = writeln!(s, ",{u},{}", -st.reward);
                }
            }
        }
        t.push((format!("swingup_{}.csv", c.env), s));
    }
    let mut s = String::from(
        "env,seed,pure_rl_cost,hybrid_cost,relative_reduction,held_pure,held_hybrid,held_rate_pure,held_rate_hybrid,random_relative_reduction\n",
    );
    for c in swingups {
        for seed in &c.seeds {
            let m = SwingUpSummary::from(&seed.center);
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{}",
                m.env,
                seed.seed,
                m.cost_pure,
                m.cost_hybrid,
                m.relative_reduction,
                m.held_pure,
                m.held_hybrid,
                seed.held_rate_pure(),
                seed.held_rate_hybrid(),
                seed.relative_reduction()
            );
        }
    }
    t.push(("table2_swingup_cost.csv".into(), s));
    t
}

fn thesis_figure(env: &str) -> &'static str {
    match env {
        "pendulum-swingup" => "Fig. 18",
        "cartpole-swingup" => "Fig. 19",
        _ => "Fig. 20",
    }
}

/// One figure per env: every state and the action over time from hanging, mean over seeds
/// with a 95 % band, TD3 alone against the hybrid. The pole angle is drawn as |θ| wrapped to
/// [0, π], its distance from upright, since seeds that swing up on opposite sides would
/// otherwise average to nonsense.
pub fn figures(swingups: &[SwingUps]) -> Vec<Figure> {
    let mut figs = Vec::new();
    for c in swingups {
        let Ok(env) = make(&c.env) else { continue };
        let Some(plant) = env.plant() else { continue };
        let pole = LinearityFactor::for_plant(plant).state_index;
        let names: Vec<String> = plant
            .states()
            .iter()
            .enumerate()
            .map(|(i, v)| {
                if i == pole {
                    format!("|{}| from upright [{}]", v.name, v.unit)
                } else {
                    format!("{} [{}]", v.name, v.unit)
                }
            })
            .collect();
        let series = |pick: &dyn Fn(&SwingUpComparison) -> &episode::SwingUpRun,
                      f: &dyn Fn(&crate::policy::Transition) -> f64| {
            let curves: Vec<Vec<(f64, f64)>> = c
                .seeds
                .iter()
                .map(|s| pick(&s.center).trajectory.steps.iter().map(|st| (st.time, f(st))).collect())
                .collect();
            let m = mean_curve(&curves);
            (m.points, m.band)
        };
        let both = |f: &dyn Fn(&crate::policy::Transition) -> f64| -> Vec<Curve> {
            let (p, b) = series(&|s: &SwingUpComparison| &s.pure, f);
            let (hp, hb) = series(&|s: &SwingUpComparison| &s.hybrid, f);
            let n = c.seeds.len();
            vec![
                Curve { label: format!("TD3 ({n} seeds)"), points: p, band: Some(b) },
                Curve { label: format!("hybrid ({n} seeds)"), points: hp, band: Some(hb) },
            ]
        };
        let mut panels = Vec::new();
        for (i, name) in names.iter().enumerate() {
            let value = move |st: &crate::policy::Transition| {
                if i == pole {
                    wrap_angle(st.state[i]).abs()
                } else {
                    st.state[i]
                }
            };
            panels.push(Panel { y_label: name.clone(), log_y: false, curves: both(&value) });
        }
        panels.push(Panel {
            y_label: "action u".into(),
            log_y: false,
            curves: both(&|st: &crate::policy::Transition| st.action[0]),
        });
        figs.push(Figure {
            file: format!("figures/swingup_{}.png", c.env),
            title: format!(
                "{}: swing-up by TD3 alone and by the hybrid, mean over seeds (thesis {})",
                c.env,
                thesis_figure(&c.env)
            ),
            x_label: "time [s]".into(),
            panels,
        });
    }
    figs
}

/// Per env: TD3 alone swings up and holds the pole (held rate over random starts above ½), and
/// the hybrid costs less (ΔJ/J_RL above 0).
pub fn findings(swingups: &[SwingUps], budget: &Budget) -> Vec<Finding> {
    let mut f = Vec::new();
    for c in swingups {
        let thesis = THESIS_TABLE2.iter().find(|t| t.0 == c.env);
        let held: Vec<f64> = c.seeds.iter().map(SeedSwingUp::held_rate_pure).collect();
        let centers = c.centers();
        let held_center = centers.iter().filter(|m| m.held_pure).count();
        f.push(
            Finding::all(
                format!("swingup-held-{}", c.env),
                "TD3 alone swung up and held the pole",
                vec![Claim::new(
                    "share of random-start episodes TD3 alone held upright",
                    held,
                    Side::Above,
                    0.5,
                )
                .within(0.0, 1.0)],
                format!("from hanging at rest: held on {held_center} of {} seeds", centers.len()),
            )
            .bounded_by(budget.shortens(&c.env)),
        );
        let reductions: Vec<f64> = c.seeds.iter().map(SeedSwingUp::relative_reduction).collect();
        let center_red: Vec<f64> = centers.iter().map(|m| m.relative_reduction).collect();
        f.push(Finding::all(
            format!("hybrid-{}", c.env),
            match thesis {
                Some((_, p, h, red)) => {
                    format!("the hybrid cost less than TD3 alone: J {p} → {h} ({red} % lower)")
                }
                None => "the hybrid cost less than TD3 alone".into(),
            },
            vec![Claim::new("ΔJ/J_RL of the mean cost over random starts", reductions, Side::Above, 0.0)],
            format!("from hanging at rest, ΔJ/J_RL per seed: {}", cell_list(&center_red, 3)),
        ));
    }
    f
}

/// "yes, from 2.35 s", "no: terminated at step 57" or "no".
fn held_cell(held: bool, settled: Option<f64>, terminated: Option<usize>) -> String {
    match (held, settled, terminated) {
        (true, Some(t), _) => format!("yes, from {t:.2} s"),
        (true, None, _) => "yes".into(),
        (false, _, Some(step)) => format!("no: terminated at step {step}"),
        (false, _, None) => "no".into(),
    }
}

/// The report's section 3.
pub fn section(s: &mut String, swingups: &[SwingUps], budget: &Budget, findings: &[Finding]) {
    let _ = writeln!(s, "## 3. Swing-up and hybrid control (thesis §3.4, Figs. 18–20, Table 2)\n");
    let _ = writeln!(
        s,
        "Deterministic episodes with TD3 alone and with the hybrid u = LF·u_LQR + (1 − LF)·u_TD3, LF = exp(−2.6 θ⁶) \
         (eqs. 2.15–2.16), for every seed: one from hanging at rest (the figures and the J columns) and {} from the \
         task's random start (the held rates and the verdicts). J is the task's cost summed over the episode. \
         \"Held\" means within {:.2} rad of upright over the last {:.0} % of an episode that ran to its horizon. The \
         thesis does not state its episode lengths, so its absolute J are not comparable with ours; the relative \
         reduction is.\n",
        budget.swingup_episodes,
        HELD_TOLERANCE_RAD,
        100.0 * HELD_FRACTION
    );
    for c in swingups {
        let _ = writeln!(s, "![{}](figures/swingup_{}.png)\n", c.env, c.env);
    }
    let _ = writeln!(
        s,
        "| system | J pure RL | J hybrid | ΔJ/J_RL | TD3 held (from rest, per seed) | TD3 held rate | hybrid held rate | thesis: J pure RL | J hybrid | ΔJ/J_RL |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    for c in swingups {
        let centers = c.centers();
        let pure: Vec<f64> = centers.iter().map(|m| m.cost_pure).collect();
        let hybrid: Vec<f64> = centers.iter().map(|m| m.cost_hybrid).collect();
        let red: Vec<f64> = centers.iter().map(|m| 100.0 * m.relative_reduction).collect();
        let held = centers
            .iter()
            .map(|m| held_cell(m.held_pure, m.settled_pure, m.terminated_pure))
            .collect::<Vec<_>>()
            .join("; ");
        let rates_pure: Vec<f64> = c.seeds.iter().map(SeedSwingUp::held_rate_pure).collect();
        let rates_hybrid: Vec<f64> = c.seeds.iter().map(SeedSwingUp::held_rate_hybrid).collect();
        let t = THESIS_TABLE2.iter().find(|t| t.0 == c.env);
        let (tp, th, tr) = t.map_or(("–".into(), "–".into(), "–".into()), |t| {
            (format!("{:.2}", t.1), format!("{:.2}", t.2), format!("{:.2} %", t.3))
        });
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} % | {held} | {} | {} | {tp} | {th} | {tr} |",
            c.env,
            Interval::t95(&pure).show(1),
            Interval::t95(&hybrid).show(1),
            Interval::t95(&red).show(2),
            Interval::t95(&rates_pure).show(2),
            Interval::t95(&rates_hybrid).show(2),
        );
    }
    s.push('\n');
    super::report::finding_rows(s, findings, "swingup", &budget.name);
    super::report::finding_rows(s, findings, "hybrid", &budget.name);
}
