//! `regulus reproduce` on a tiny budget: the outputs' structure, determinism across worker
//! counts, and reuse of trained runs.

use regulus::study::reproduce::plan::{self, Budget};
use regulus::study::reproduce::{reproduce, ReproduceOptions};
use std::path::{Path, PathBuf};

fn presets(env: &str, agent: &str) -> Option<String> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../configs/{env}.{agent}.toml"));
    std::fs::read_to_string(path).ok()
}

fn tiny() -> Budget {
    let steps = [
        "pendulum-balance",
        "cartpole-balance",
        "furuta-balance",
        "pendulum-swingup",
        "cartpole-swingup",
        "furuta-swingup",
        "robot-nav",
    ];
    Budget {
        name: "tiny".into(),
        hidden: Some(vec![8, 8]),
        batch_size: Some(16),
        steps: steps.iter().map(|e| (e.to_string(), 300)).collect(),
        seeds: 2,
        evaluations: 2,
        eval_episodes: 1,
        angle_step_deg: 15.0,
        dp_episodes: 20,
        success_episodes: 2,
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("regulus-reproduce-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn run(out: &Path, workers: usize, resume: bool) -> Result<regulus::study::reproduce::Reproduction, String> {
    let options = ReproduceOptions { budget: tiny(), workers, resume };
    reproduce(&options, &presets, out, &|_| {}).map_err(|e| e.to_string())
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn every_preset_the_plan_needs_exists() {
    for job in plan::jobs(&Budget::full(), &|_, _| 0) {
        assert!(presets(&job.env, &job.agent).is_some(), "no preset configs/{}.{}.toml", job.env, job.agent);
    }
}

#[test]
fn plan_covers_every_study_without_duplicates() {
    let jobs = plan::jobs(&tiny(), &|_, _| 0);
    let mut names: Vec<&str> = jobs.iter().map(|j| j.name.as_str()).collect();
    names.sort();
    let n = names.len();
    names.dedup();
    assert_eq!(n, names.len(), "duplicate jobs");
    // 12 balance runs, 3 swing-ups, 3 tasks × 3 agents × 2 seeds, less the shared ones.
    assert!(names.contains(&"furuta-swingup.td3.s0"));
    assert!(names.contains(&"robot-nav.ddpg-per.s1"));
    assert!(names.contains(&"cartpole-balance.sac.s0"));
    assert_eq!(n, 12 + 3 + 18 - 2 - 1);
}

#[test]
fn tiny_reproduction_is_complete_and_deterministic() {
    let a = scratch("a");
    let b = scratch("b");
    let ra = run(&a, 2, false).expect("reproduce");
    let rb = run(&b, 1, false).expect("reproduce");
    let report = read(&a.join("REPORT.md"));
    for heading in [
        "## Findings",
        "## 1. Region of attraction",
        "## 2. Learning stability",
        "## 3. Swing-up",
        "## 4. Dynamic programming",
        "## 5. DDPG",
    ] {
        assert!(report.contains(heading), "REPORT.md lacks {heading}");
    }
    assert!(report.contains("744.82"), "Table 2 shows the thesis's numbers");
    for fig in &ra.figures {
        assert!(report.contains(&fig.file), "REPORT.md does not show {}", fig.file);
        assert!(fig.panels.iter().all(|p| !p.curves.is_empty()), "{} has an empty panel", fig.file);
    }
    assert_eq!(ra.figures.len(), 3 + 2 + 3 + 1 + 3);
    let roa = read(&a.join("data/roa_cartpole-balance.csv"));
    assert_eq!(roa.lines().next(), Some("theta0_deg,LQR,DQN,DDPG,TD3,SAC"));
    assert_eq!(roa.lines().count(), 1 + 7, "−45° to 45° in 15° steps");
    assert!(!ra.findings.is_empty());
    // Same seeds and budget, one worker or two: the same numbers.
    for name in [
        "roa_furuta-balance.csv",
        "table2_swingup_cost.csv",
        "comparison_curves.csv",
        "dp_vs_dqn.csv",
        "mean_q_cartpole-balance_ddpg.csv",
    ] {
        assert_eq!(read(&a.join("data").join(name)), read(&b.join("data").join(name)), "{name} differs");
    }
    assert_eq!(ra.summary, rb.summary);
    // A second call without --resume refuses to touch the runs; with it, reuses them.
    let err = run(&a, 2, false).unwrap_err();
    assert!(err.contains("--resume"), "{err}");
    let again = run(&a, 2, true).expect("resume");
    assert_eq!(again.summary, ra.summary);
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}
