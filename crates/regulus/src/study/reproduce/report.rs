//! `REPORT.md`: every table and figure of a reproduction, each finding next to the thesis's
//! statement with the statistic, its 95 % interval over seeds and the verdict.

use super::finding::Finding;
use super::plan::{Study, BALANCE_AGENTS};
use super::results::Results;
use super::{
    comparison, dp_vs_dqn, label, noise_gamma, policy_gradients, roa, safety, sensor_noise, stability,
    swingup,
};
use crate::study::verdict::Verdict;
use std::fmt::Write as _;

/// The rows of the findings whose id starts with `prefix`, as a markdown table.
pub fn finding_rows(s: &mut String, findings: &[Finding], prefix: &str, scale: &str) {
    let rows: Vec<&Finding> = findings.iter().filter(|f| f.id.starts_with(prefix)).collect();
    if rows.is_empty() {
        return;
    }
    let _ =
        writeln!(s, "| | thesis | statistic: mean [95 % interval] over seeds | verdict |\n|---|---|---|---|");
    // A `|` inside a cell (|θ₀|) would end it.
    let cell = |t: &str| t.replace('|', "\\|");
    for f in rows {
        let verdict = match f.verdict {
            Verdict::Disagrees => format!("**{}**", f.verdict_text(scale)),
            _ => f.verdict_text(scale),
        };
        let _ = writeln!(s, "| `{}` | {} | {} | {verdict} |", f.id, cell(&f.thesis), cell(&f.ours(2)));
    }
    s.push('\n');
}

/// The report's markdown.
pub fn markdown(results: &Results, findings: &[Finding]) -> String {
    let b = &results.budget;
    let mut s = String::new();
    let _ = writeln!(s, "# regulus reproduce: the thesis's experiments and the survey's comparison\n");
    let changed: Vec<String> = b
        .envs
        .iter()
        .map(|e| {
            let nets = e.hidden.as_ref().map_or("preset networks".to_string(), |h| {
                h.iter().map(|n| n.to_string()).collect::<Vec<_>>().join("×")
            });
            let steps = e.steps.map_or("preset steps".to_string(), |n| format!("{n} steps"));
            let batch = e.batch_size.map_or(String::new(), |n| format!(", batch {n}"));
            let evals = e.evaluations.map_or(String::new(), |n| format!(", {n} evaluations"));
            format!("{} {steps}, {nets}{batch}{evals}", e.env)
        })
        .collect();
    let seeds = results.seeds.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", ");
    let _ = writeln!(
        s,
        "Scale **{}**, seeds {seeds} (every study that trains runs each seed as its own run); {} evaluations of {} \
         deterministic episodes per run; {}. Every run's config, metrics and checkpoint are in `runs/`, the data \
         behind every figure in `data/`. Nothing here is tuned to match the thesis.\n",
        b.name,
        b.evaluations,
        b.eval_episodes,
        if changed.is_empty() {
            "every run trains its preset of `configs/` as it is (the thesis's 2×128 networks)".to_string()
        } else {
            format!("the presets of `configs/` with these changes: {}; every other setting as the preset", changed.join("; "))
        }
    );
    let count = |v: Verdict| findings.iter().filter(|f| f.verdict == v).count();
    let _ = writeln!(s, "## Findings\n");
    let _ = writeln!(
        s,
        "Each finding's verdict comes from a stated per-seed statistic: its mean over the seeds and that mean's 95 % \
         Student-t interval. **agrees** means the whole interval lies on the side the thesis claims, **disagrees** the \
         other side, **inconclusive** that the interval holds the thesis's threshold (or that fewer than two seeds \
         ran). A finding with several claims agrees only if each does.\n"
    );
    let _ = writeln!(
        s,
        "{} of {} findings agree with the thesis, {} disagree, {} are inconclusive.\n",
        count(Verdict::Agrees),
        findings.len(),
        count(Verdict::Disagrees),
        count(Verdict::Inconclusive)
    );
    finding_rows(&mut s, findings, "", &b.name);
    let missing: Vec<&str> =
        Study::ALL.iter().filter(|st| !results.studies().contains(st)).map(|st| st.name()).collect();
    if !missing.is_empty() {
        let _ = writeln!(
            s,
            "Not run in this directory yet: {}. `regulus reproduce --{} --only {} --resume --out DIR` adds them to this report.\n",
            missing.join(", "),
            b.name,
            missing.join(",")
        );
    }
    if let Some(r) = &results.roa {
        roa::section(&mut s, r, b, findings);
    }
    if results.stability.is_some() {
        stability::section(&mut s, b, findings);
    }
    if let Some(c) = &results.swingup {
        swingup::section(&mut s, c, b, findings);
    }
    if results.dp.is_some() {
        dp_vs_dqn::section(&mut s, b, findings);
    }
    if let Some(n) = &results.noise_gamma {
        noise_gamma::section(&mut s, n, b, findings);
    }
    if let Some(c) = &results.comparison {
        comparison::section(&mut s, c, b);
    }
    if let Some(pg) = &results.pg {
        policy_gradients::section(&mut s, pg, b, findings);
    }
    if let Some(sensor) = &results.sensor {
        sensor_noise::section(&mut s, sensor, b, findings);
    }
    if let Some(st) = &results.safety {
        safety::section(&mut s, st, b, findings);
    }
    let _ = writeln!(
        s,
        "## Reproducing\n\n`regulus reproduce --{} --seed {} --out DIR` trains every run above ({} on the balance envs, \
         TD3 on the swing-ups, the comparison's agents, the policy-gradient study's CartPole-v1 learners, the \
         sensor-noise study's TD3 on noisy readings, the safe-exploration study's shielded runs, each over the seeds) and writes this report; `--only \
         STUDY[,STUDY]` runs a subset, `--resume` reuses the runs in DIR, and `--plan` prints the jobs and their \
         estimated time without running them.\n",
        b.name,
        results.seeds.first().copied().unwrap_or(0),
        BALANCE_AGENTS.iter().map(|a| label(a)).collect::<Vec<_>>().join(", ")
    );
    s
}
