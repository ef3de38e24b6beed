//! The policy-gradient study of a reproduction, "policy gradients (slides)": the slides'
//! learners on CartPole-v1 — REINFORCE with a value baseline and without one, the simple
//! actor-critic (QAC), A2C and PPO — as learning curves over seeds, and the variance of the
//! gradient estimate for the slides' six choices of Ψ on the same batches
//! ([`crate::study::gradient_variance`]), with the findings that the reward-to-go and then a
//! baseline lower it.
//!
//! The measured policy is made the same way for every seed and scale: the library's REINFORCE
//! with the CartPole-v1 preset's settings (the agent's defaults with `baseline = "value"`),
//! trained in-process for [`GradientBudget::policy_steps`] env steps with the run seeds that
//! `regulus train --seed S` derives (the loop's S, the agent's S ^ 0xA6E7), so that it is bit
//! for bit the actor of `regulus train --env CartPole-v1 --agent reinforce --seed S --steps
//! 20000` (`tests/gradient_variance.rs` checks it). It is partly trained, so that its returns
//! (about 90–140 at 20 000 steps for seeds 0–2) leave the gradient something to point at.

use super::finding::Finding;
use super::plan::{Budget, GradientBudget, PG_ENV, PG_RUNS};
use super::{cell_list, label};
use crate::agent::reinforce::{Baseline, Reinforce, ReinforceConfig};
use crate::env::{make, VecEnv};
use crate::nn::Mlp;
use crate::study::figure::{Curve, Figure, Panel};
use crate::study::gradient_variance::{self, GradientVariance, GradientVarianceConfig, Psi};
use crate::study::verdict::{Claim, Interval, Side};
use crate::study::{logs, StudyError};
use crate::train::run::read_config;
use crate::train::{on_policy, LoopConfig, LoopState};
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::path::Path;

/// The most a CartPole-v1 episode returns (its time limit).
const MAX_RETURN: f64 = 500.0;

/// One learner's runs over seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LearnerRuns {
    /// The learner's part of the run names (`reinforce-nobaseline`).
    pub learner: String,
    /// How the report names it.
    pub label: String,
    /// The seeds.
    pub seeds: Vec<u64>,
    /// The env steps each seed's run trained.
    pub steps: Vec<u64>,
    /// Each seed's evaluations (env step, mean return), where they were due: at the multiple
    /// of `eval_every` that the evaluation at the next rollout boundary answers, so that the
    /// seeds of an agent whose rollouts end with episodes (REINFORCE) share their x values.
    pub curves: Vec<Vec<(f64, f64)>>,
    /// Each seed's final evaluation.
    pub finals: Vec<f64>,
}

/// One seed's measurement of the gradient's variance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeedGradient {
    /// The seed of the policy and of the measurement.
    pub seed: u64,
    /// What was measured.
    pub measured: GradientVariance,
}

/// The study's measurements.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PolicyGradients {
    /// The learners' curves, in [`PG_RUNS`]'s order.
    pub learners: Vec<LearnerRuns>,
    /// The size of the gradient measurement.
    pub budget: GradientBudget,
    /// Its settings (the seed is each seed's).
    pub config: GradientVarianceConfig,
    /// Every seed's measurement.
    pub gradient: Vec<SeedGradient>,
}

fn learner_label(learner: &str) -> String {
    match learner {
        "reinforce" => "REINFORCE, value baseline".into(),
        "reinforce-nobaseline" => "REINFORCE, no baseline".into(),
        "qac" => "QAC (simple actor-critic)".into(),
        other => label(other),
    }
}

/// The measurement's settings at `budget` for `seed`: γ = 1, for which Ψ 1–3 estimate the same
/// gradient (see [`crate::study::gradient_variance`]), and Q̂ a 2×64 tanh network.
pub fn gradient_config(budget: &GradientBudget, seed: u64) -> GradientVarianceConfig {
    GradientVarianceConfig {
        gamma: 1.0,
        fit_episodes: budget.fit_episodes,
        fit_steps: budget.fit_steps,
        batches: budget.batches,
        episodes_per_batch: budget.episodes_per_batch,
        seed,
        ..GradientVarianceConfig::default()
    }
}

/// The policy network of REINFORCE (the CartPole-v1 preset's settings) after `steps` env
/// steps of training with `seed`: the same network for the same seed and steps.
pub fn partly_trained_actor(seed: u64, steps: u64) -> Result<Mlp, StudyError> {
    let config = ReinforceConfig { baseline: Baseline::Value, ..ReinforceConfig::default() };
    let mut eval_env = make(PG_ENV)?;
    let mut envs = VecEnv::new(vec![make(PG_ENV)?])?;
    let mut agent =
        Reinforce::new(config, eval_env.observation_space().dim(), eval_env.action_space(), seed ^ 0xA6E7)
            .map_err(|e| StudyError::Config(format!("REINFORCE on {PG_ENV}: {e}")))?;
    let loop_config =
        LoopConfig { total_steps: steps.max(1), eval_every: 0, checkpoint_every: 0, ..LoopConfig::default() };
    let mut state = LoopState::new(seed);
    let mut quiet = |_: &crate::train::Progress| ControlFlow::Continue(());
    let summary = on_policy::train(
        &loop_config,
        &mut envs,
        eval_env.as_mut(),
        &mut agent,
        &mut state,
        None,
        &mut quiet,
    )?;
    if summary.interrupted {
        return Err(StudyError::Interrupted);
    }
    Ok(agent.actor().clone())
}

/// Reads every learner's evaluations and, per seed (in parallel on the current rayon pool),
/// trains the partly trained policy and measures its gradient's variance.
pub fn run(runs: &Path, budget: &Budget, seeds: &[u64]) -> Result<PolicyGradients, StudyError> {
    let learners = PG_RUNS
        .iter()
        .map(|run| {
            let mut steps = Vec::new();
            let mut curves = Vec::new();
            for &seed in seeds {
                let dir = runs.join(run.job_name(seed));
                let config = read_config(&dir)?;
                let every = config.loop_config.eval_every.max(1) as f64;
                let due = |(step, ret): (f64, f64)| (step - step % every, ret);
                curves.push(logs::evaluations(&dir)?.into_iter().map(due).collect::<Vec<_>>());
                steps.push(config.loop_config.total_steps);
            }
            let finals = curves.iter().filter_map(|c: &Vec<(f64, f64)>| c.last().map(|p| p.1)).collect();
            Ok(LearnerRuns {
                learner: run.learner(),
                label: learner_label(&run.learner()),
                seeds: seeds.to_vec(),
                steps,
                curves,
                finals,
            })
        })
        .collect::<Result<Vec<_>, StudyError>>()?;
    let g = &budget.gradient;
    let gradient = seeds
        .par_iter()
        .map(|&seed| {
            let actor = partly_trained_actor(seed, g.policy_steps)?;
            let mut env = make(PG_ENV)?;
            let measured = gradient_variance::measure(env.as_mut(), &actor, &gradient_config(g, seed))?;
            Ok(SeedGradient { seed, measured })
        })
        .collect::<Result<Vec<_>, StudyError>>()?;
    Ok(PolicyGradients { learners, budget: g.clone(), config: gradient_config(g, 0), gradient })
}

/// `pg_cartpole_curves.csv` (every seed's evaluations) and `pg_gradient_variance.csv` (every
/// seed's statistics per Ψ, with its policy and its Q̂ fit).
pub fn tables(pg: &PolicyGradients) -> Vec<(String, String)> {
    let mut curves = String::from("learner,seed,due_step,mean_return\n");
    for l in &pg.learners {
        for (seed, curve) in l.seeds.iter().zip(&l.curves) {
            for (step, ret) in curve {
                let _ = writeln!(curves, "{},{seed},{step},{ret}", l.learner);
            }
        }
    }
    let mut s = String::from(
        "seed,psi,name,trace_cov,log10_trace_cov,mean_sq_norm,relative_variance,cosine_to_reward_to_go,batches,\
         episodes_per_batch,parameters,policy_steps,mean_return,mean_length,q_fit_samples,q_heldout_samples,\
         q_heldout_r2,q_heldout_mse,q_fit_r2\n",
    );
    for sg in &pg.gradient {
        let m = &sg.measured;
        for p in &m.psi {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                sg.seed,
                p.psi.number(),
                p.psi.name(),
                p.trace_cov,
                p.trace_cov.log10(),
                p.mean_sq_norm,
                p.relative_variance,
                p.cosine_to_reward_to_go,
                m.batches,
                m.episodes_per_batch,
                m.parameters,
                pg.budget.policy_steps,
                m.mean_return,
                m.mean_length,
                m.fit.fit_samples,
                m.fit.heldout_samples,
                m.fit.heldout_r2,
                m.fit.heldout_mse,
                m.fit.fit_r2
            );
        }
    }
    vec![("pg_cartpole_curves.csv".into(), curves), ("pg_gradient_variance.csv".into(), s)]
}

/// The learning curves: every learner's mean evaluation return over seeds with its 95 % band.
pub fn figures(pg: &PolicyGradients) -> Vec<Figure> {
    let curves = pg
        .learners
        .iter()
        .map(|l| {
            let mut c = Curve::banded(&l.label, &l.curves);
            // A return lies in [0, 500], where the t-interval of three seeds need not.
            for b in c.band.iter_mut().flatten() {
                *b = (b.0.clamp(0.0, MAX_RETURN), b.1.clamp(0.0, MAX_RETURN));
            }
            c
        })
        .collect();
    vec![Figure {
        file: "figures/pg_cartpole.png".into(),
        title: format!("{PG_ENV}: evaluation return over training, mean and 95 % confidence band over seeds"),
        x_label: "env steps".into(),
        panels: vec![Panel { y_label: "evaluation return".into(), log_y: false, curves }],
    }]
}

/// Per seed, log₁₀ of the ratio of two Ψ's tr Cov(ĝ).
fn log_ratio(pg: &PolicyGradients, a: Psi, b: Psi) -> Vec<f64> {
    pg.gradient
        .iter()
        .map(|s| match (s.measured.of(a), s.measured.of(b)) {
            (Some(x), Some(y)) => (x.trace_cov / y.trace_cov).log10(),
            _ => f64::NAN,
        })
        .collect()
}

fn cosines(pg: &PolicyGradients, psi: Psi) -> Vec<f64> {
    pg.gradient.iter().map(|s| s.measured.of(psi).map_or(f64::NAN, |p| p.cosine_to_reward_to_go)).collect()
}

/// A return's mean over seeds with its 95 % interval, cut to [0, 500].
fn return_interval(values: &[f64]) -> Interval {
    let mut i = Interval::t95(values);
    i.lo = i.lo.clamp(0.0, MAX_RETURN);
    i.hi = i.hi.clamp(0.0, MAX_RETURN);
    i
}

/// A cosine's mean over seeds with its 95 % interval, cut to [−1, 1] (where the t-interval of
/// three seeds need not lie).
fn cosine_interval(values: &[f64]) -> Interval {
    let mut i = Interval::t95(values);
    i.lo = i.lo.clamp(-1.0, 1.0);
    i.hi = i.hi.clamp(-1.0, 1.0);
    i
}

/// The slides' two claims about variance, each a per-seed log₁₀ ratio of tr Cov(ĝ) against 0.
pub fn findings(pg: &PolicyGradients) -> Vec<Finding> {
    let cos = |psi: Psi| cosine_interval(&cosines(pg, psi)).show(3);
    vec![
        Finding::all(
            "pg-reward-to-go",
            "slides: weighting ∇ log π(a_t|s_t) by the reward following a_t (Ψ 2) instead of the episode's total reward \
             (Ψ 1) lowers the variance of the policy-gradient estimate",
            vec![Claim::new(
                "log₁₀(tr Cov ĝ of Ψ 2 / of Ψ 1), same batches",
                log_ratio(pg, Psi::RewardToGo, Psi::TotalReward),
                Side::Below,
                0.0,
            )],
            format!("cos(mean ĝ of Ψ 1, of Ψ 2) {} (both unbiased for the same gradient)", cos(Psi::TotalReward)),
        ),
        Finding::all(
            "pg-baseline",
            "slides: subtracting a baseline b(s_t) = V̂(s_t) from the reward-to-go (Ψ 3) lowers it further",
            vec![Claim::new(
                "log₁₀(tr Cov ĝ of Ψ 3 / of Ψ 2), same batches",
                log_ratio(pg, Psi::Baselined, Psi::RewardToGo),
                Side::Below,
                0.0,
            )],
            format!("cos(mean ĝ of Ψ 3, of Ψ 2) {}", cos(Psi::Baselined)),
        ),
    ]
}

fn per_seed(pg: &PolicyGradients, f: impl Fn(&GradientVariance) -> f64) -> Vec<f64> {
    pg.gradient.iter().map(|s| f(&s.measured)).collect()
}

/// The report's section 6.
pub fn section(s: &mut String, pg: &PolicyGradients, budget: &Budget, findings: &[Finding]) {
    let _ = writeln!(s, "## 6. Policy gradients (slides)\n");
    let shortened = budget.shortens(PG_ENV).map_or(String::new(), |r| format!(" Here {r}."));
    let _ = writeln!(
        s,
        "The slides' learners on {PG_ENV}, each from its preset of `configs/`, over {} seeds: REINFORCE with a value \
         baseline (`CartPole-v1.reinforce.toml`), REINFORCE without one (the same preset with \
         `reinforce.baseline=\"none\"`, runs `{PG_ENV}.reinforce-nobaseline.s*`), the simple actor-critic QAC, A2C \
         and PPO (rl-baselines3-zoo's hyperparameters, without its linear schedules).{shortened} Curves are the mean \
         evaluation return ({} evaluations of {} deterministic episodes per run, each plotted at the step it was due) \
         with its 95 % confidence band (Student's t); the table gives the final evaluation's mean and 95 % interval \
         over seeds. Both are cut to [0, 500], where every return lies and the t-interval of a few seeds need not.\n\n\
         ![{PG_ENV}](figures/pg_cartpole.png)\n",
        budget.seeds,
        budget.evaluations_on(PG_ENV),
        budget.eval_episodes
    );
    let _ = writeln!(s, "| learner | steps | final return | per seed |\n|---|---|---|---|");
    for l in &pg.learners {
        let steps = l.steps.first().copied().unwrap_or(0);
        let _ = writeln!(
            s,
            "| {} | {steps} | {} | {} |",
            l.label,
            return_interval(&l.finals).show(1),
            cell_list(&l.finals, 1)
        );
    }
    s.push('\n');
    let g = &pg.budget;
    let c = &pg.config;
    let _ = writeln!(
        s,
        "### The variance of the gradient estimate for the six choices of Ψ\n\n\
         The slides' generalized policy gradient g = E[Σ_t Ψ_t ∇_θ log π_θ(a_t|s_t)], estimated per batch of M = {m} \
         episodes as ĝ = (1/M) Σ_episodes Σ_t Ψ_t ∇_θ log π_θ(a_t|s_t), on the same B = {b} batches for every Ψ. \
         Per seed S, the policy π_θ is REINFORCE's after {steps} env steps, frozen: the actor of `regulus train --env \
         CartPole-v1 --agent reinforce --seed S --steps {steps}` (the preset, with its value baseline), trained \
         in-process (a categorical 64×64 tanh policy, {params} parameters). Q̂(s, a) \
         is a {q_net} tanh network with one output per action, fitted by least squares ({fit} Adam steps, minibatch {batch}) \
         to the Monte-Carlo returns G_t of {fit_eps} further episodes of the same policy (independent of the batches; \
         the last fifth held out), and V̂(s) = Σ_a π(a|s) Q̂(s, a). γ = {gamma}: Ψ 1–3 are then unbiased estimates of \
         the same gradient (with γ < 1, Ψ 1 = Σ γ^t' r_t' and Ψ 2 = Σ γ^(t'−t) r_t' weight the steps differently); \
         Ψ 4–6 are biased by Q̂'s error. tr Cov(ĝ) is the sum of the parameters' variances over the B batches; \
         relative variance = tr Cov(ĝ) / ‖mean ĝ‖²; the cosine compares each Ψ's mean ĝ with Ψ 2's. Each column is the \
         mean over seeds [95 % interval].\n",
        m = g.episodes_per_batch,
        b = g.batches,
        steps = g.policy_steps,
        params = pg.gradient.first().map_or(0, |s| s.measured.parameters),
        fit = c.fit_steps,
        batch = c.fit_batch,
        q_net = c.q_hidden.iter().map(|n| n.to_string()).collect::<Vec<_>>().join("×"),
        fit_eps = g.fit_episodes,
        gamma = c.gamma,
    );
    let _ = writeln!(
        s,
        "| Ψ | log₁₀ tr Cov(ĝ) | per seed | log₁₀ ‖mean ĝ‖² | log₁₀ relative variance | cos(mean ĝ, Ψ 2's) |\n\
         |---|---|---|---|---|---|"
    );
    for psi in Psi::ALL {
        let stat = |f: &dyn Fn(&gradient_variance::PsiStats) -> f64| -> Vec<f64> {
            per_seed(pg, |m| m.of(psi).map_or(f64::NAN, f))
        };
        let trace = stat(&|p| p.trace_cov.log10());
        let norm = stat(&|p| p.mean_sq_norm.log10());
        let rel = stat(&|p| p.relative_variance.log10());
        let cos = stat(&|p| p.cosine_to_reward_to_go);
        let _ = writeln!(
            s,
            "| {}. {} | {} | {} | {} | {} | {} |",
            psi.number(),
            psi.formula(),
            Interval::t95(&trace).show(2),
            cell_list(&trace, 2),
            Interval::t95(&norm).show(2),
            Interval::t95(&rel).show(2),
            cosine_interval(&cos).show(3)
        );
    }
    s.push('\n');
    let _ = writeln!(
        s,
        "The measured policy and Q̂ per seed (mean return: over the B × M measured episodes, also their mean length at \
         CartPole's reward of 1 per step; R² and \
         MSE: Q̂(s_t, a_t) against the return G_t that followed, on the held-out episodes' steps — a single return's \
         own spread about its expectation keeps R² below 1 even for the true Q).\n\n\
         | seed | mean return | Q̂ fitted on (steps) | held out (steps) | held-out R² | held-out MSE | R² on the fitted steps |\n\
         |---|---|---|---|---|---|---|"
    );
    for sg in &pg.gradient {
        let m = &sg.measured;
        let _ = writeln!(
            s,
            "| {} | {:.1} | {} | {} | {:.3} | {:.1} | {:.3} |",
            sg.seed,
            m.mean_return,
            m.fit.fit_samples,
            m.fit.heldout_samples,
            m.fit.heldout_r2,
            m.fit.heldout_mse,
            m.fit.fit_r2
        );
    }
    s.push('\n');
    super::report::finding_rows(s, findings, "pg-", &budget.name);
}
