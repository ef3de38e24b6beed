//! `REPORT.md`: every table and figure of a reproduction, each next to the thesis's number
//! or statement, and where ours disagrees, a plain "disagrees".

use super::analysis::{label, Finding, Results, FAR_DEG, NEAR_DEG, THESIS_TABLE2};
use super::plan::{BALANCE_AGENTS, COMPARISON_ENVS};
use crate::study::seeds;
use crate::study::swingup::{SwingUpSummary, HELD_FRACTION, HELD_TOLERANCE_RAD};
use std::fmt::Write as _;

fn verdict(agrees: Option<bool>) -> &'static str {
    match agrees {
        Some(true) => "agrees",
        Some(false) => "**disagrees**",
        None => "cannot tell",
    }
}

fn finding_rows(s: &mut String, findings: &[Finding], prefix: &str) {
    let _ = writeln!(s, "| | thesis | ours | |\n|---|---|---|---|");
    // A `|` inside a cell (|θ₀|) would end it.
    let cell = |t: &str| t.replace('|', "\\|");
    for f in findings.iter().filter(|f| f.id.starts_with(prefix)) {
        let _ =
            writeln!(s, "| `{}` | {} | {} | {} |", f.id, cell(&f.thesis), cell(&f.ours), verdict(f.agrees));
    }
    s.push('\n');
}

/// The report's markdown.
pub fn markdown(results: &Results, findings: &[Finding]) -> String {
    let b = &results.budget;
    let mut s = String::new();
    let _ = writeln!(s, "# regulus reproduce: the thesis's experiments and the survey's comparison\n");
    let nets = b.hidden.as_ref().map_or("the presets' (2×128, as the thesis)".to_string(), |h| {
        format!("{} (the thesis used 2×128)", h.iter().map(|n| n.to_string()).collect::<Vec<_>>().join("×"))
    });
    let _ = writeln!(
        s,
        "Scale **{}**: hidden layers {nets}, batch {}, {} seeds in the comparison, {} evaluations of {} \
         deterministic episodes per run. Every run's config, metrics and checkpoint are in `runs/`, the data \
         behind every figure in `data/`. Nothing here is tuned to match the thesis; where a result of ours \
         disagrees with it, the tables say so.\n",
        b.name,
        b.batch_size.map_or("of the presets".to_string(), |n| n.to_string()),
        b.seeds,
        b.evaluations,
        b.eval_episodes
    );
    let agree = findings.iter().filter(|f| f.agrees == Some(true)).count();
    let _ = writeln!(s, "## Findings\n\n{agree} of {} findings agree with the thesis.\n", findings.len());
    finding_rows(&mut s, findings, "");

    let _ = writeln!(s, "## 1. Region of attraction (thesis §3.3, Figs. 14, 15, 17)\n");
    let _ = writeln!(
        s,
        "Total reward over the horizon from θ₀ ∈ [−45°, 45°] in {}° steps, all other states at rest; LQR is the \
         discrete design at Δt = 25 ms (the thesis's pendulum gain K = [−19.3141, 6.2241] is exactly that design). \
         An episode that terminates (cart-pole: track or fall limit) stops collecting reward.\n",
        b.angle_step_deg
    );
    for r in &results.roa {
        let _ = writeln!(s, "### {}\n\n![{}](figures/roa_{}.png)\n", r.env, r.env, r.env);
        let near = r.mean_over(0.0, NEAR_DEG);
        let far = r.mean_over(FAR_DEG, 45.0);
        let _ = writeln!(s, "| controller | mean total, \\|θ₀\\| ≤ {NEAR_DEG}° | mean total, \\|θ₀\\| ≥ {FAR_DEG}° |\n|---|---|---|");
        for ((name, n), (_, f)) in near.iter().zip(&far) {
            let _ = writeln!(s, "| {name} | {n:.1} | {f:.1} |");
        }
        s.push('\n');
        finding_rows(&mut s, findings, &format!("roa-near-{}", r.env));
        finding_rows(&mut s, findings, &format!("roa-far-{}", r.env));
    }

    let _ = writeln!(s, "## 2. Learning stability (thesis §3.2, Figs. 11–13)\n");
    let _ = writeln!(
        s,
        "Mean Q of the sampled batches per training episode, log scale; the flat line is r_max/(1 − γ), the largest \
         discounted return any policy can get (the offset per step over the discount), so a mean Q above it is \
         over-estimation.\n\n![Fig. 11](figures/stability_cartpole_ddpg_td3.png)\n\n![Figs. 12–13](figures/stability_furuta_dqn.png)\n"
    );
    finding_rows(&mut s, findings, "stability");

    let _ = writeln!(s, "## 3. Swing-up and hybrid control (thesis §3.4, Figs. 18–20, Table 2)\n");
    let _ = writeln!(
        s,
        "One deterministic episode from hanging at rest with TD3 alone and with the hybrid u = LF·u_LQR + (1 − LF)·u_TD3, \
         LF = exp(−2.6 θ⁶) (eqs. 2.15–2.16); J is the task's cost summed over the episode. \"Held\" means within \
         {:.2} rad of upright over the last {:.0} % of an episode that ran to its horizon; \"from\" is when the pole \
         entered that band for good. The thesis does not state its episode lengths, so \
         its absolute J are not comparable with ours; the relative reduction is.\n",
        HELD_TOLERANCE_RAD,
        100.0 * HELD_FRACTION
    );
    for c in &results.swingup {
        let _ = writeln!(s, "![{}](figures/swingup_{}.png)\n", c.env, c.env);
    }
    let _ = writeln!(s, "| system | J pure RL | J hybrid | ΔJ/J_RL | TD3 held | hybrid held | thesis: J pure RL | J hybrid | ΔJ/J_RL |\n|---|---|---|---|---|---|---|---|---|");
    for c in &results.swingup {
        let m = SwingUpSummary::from(c);
        let t = THESIS_TABLE2.iter().find(|t| t.0 == c.env);
        let (tp, th, tr) = t.map_or(("–".into(), "–".into(), "–".into()), |t| {
            (format!("{:.2}", t.1), format!("{:.2}", t.2), format!("{:.2} %", t.3))
        });
        let _ = writeln!(
            s,
            "| {} | {:.2} | {:.2} | {:.2} % | {} | {} | {tp} | {th} | {tr} |",
            m.env,
            m.cost_pure,
            m.cost_hybrid,
            100.0 * m.relative_reduction,
            held_cell(m.held_pure, m.settled_pure, m.terminated_pure),
            held_cell(m.held_hybrid, m.settled_hybrid, m.terminated_hybrid)
        );
    }
    s.push('\n');
    finding_rows(&mut s, findings, "swingup");

    let _ = writeln!(s, "## 4. Dynamic programming against DQN (thesis §3.1, Figs. 9–10)\n");
    let _ = writeln!(
        s,
        "Value iteration and a DQN (2×32, one-hot states) on the shipped 16-node layered graph, {} episodes.\n\n![Figs. 9–10](figures/dp_vs_dqn.png)\n",
        b.dp_episodes
    );
    finding_rows(&mut s, findings, "dp-vs-dqn");

    let _ = writeln!(s, "## 5. DDPG, DDPG with prioritized replay and TD3 (survey §5)\n");
    let _ = writeln!(
        s,
        "The survey leaves open a practical comparison of the three on the same tasks. Same presets and budget per \
         task, {} seeds each; curves are the mean evaluation return with its 95 % confidence band (Student's t); \
         the table gives the final evaluation's mean ± standard deviation over seeds{}.\n",
        b.seeds,
        if COMPARISON_ENVS.iter().any(|e| e.starts_with("robot")) {
            format!(", and on the robot the share of {} fresh random start/goal pairs reached", b.success_episodes)
        } else {
            String::new()
        }
    );
    for env in COMPARISON_ENVS {
        let _ = writeln!(s, "![{env}](figures/comparison_{env}.png)\n");
    }
    let _ = writeln!(s, "| task | agent | final return | per seed | success rate |\n|---|---|---|---|---|");
    for r in &results.comparison {
        let (m, sd) = seeds::mean_sd(&r.finals);
        let per = r.finals.iter().map(|v| format!("{v:.1}")).collect::<Vec<_>>().join(", ");
        let success = r.success.as_ref().map_or("–".to_string(), |v| {
            let (ms, _) = seeds::mean_sd(v);
            format!(
                "{:.0} % ({})",
                100.0 * ms,
                v.iter().map(|x| format!("{:.0} %", 100.0 * x)).collect::<Vec<_>>().join(", ")
            )
        });
        let _ = writeln!(s, "| {} | {} | {m:.1} ± {sd:.1} | {per} | {success} |", r.env, r.agent);
    }
    s.push('\n');
    let _ = writeln!(
        s,
        "## Reproducing\n\n`regulus reproduce --{} --out DIR` trains every run above ({} agents on the balance envs, \
         TD3 on the swing-ups, the comparison over seeds) and writes this report; `--resume` reuses the runs in DIR.\n",
        b.name,
        BALANCE_AGENTS.iter().map(|a| label(a)).collect::<Vec<_>>().join(", ")
    );
    s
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
