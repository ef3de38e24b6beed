//! `regulus reproduce` on a tiny budget: the plan over seeds, the outputs' structure,
//! determinism across worker counts, reuse of trained runs, and studies that add up to one
//! report.

use regulus::agent::reinforce::Baseline;
use regulus::study::reproduce::plan::{self, Budget, PresetLoop, Study};
use regulus::study::reproduce::runner::job_config;
use regulus::study::reproduce::{estimate, reproduce, ReproduceOptions, Reproduction};
use regulus::study::verdict::Verdict;
use regulus::train::run::AgentConfig;
use std::path::{Path, PathBuf};

fn presets(env: &str, agent: &str) -> Option<String> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../configs/{env}.{agent}.toml"));
    std::fs::read_to_string(path).ok()
}

fn tiny() -> Budget {
    Budget::smoke()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("regulus-reproduce-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn options(workers: usize, resume: bool, studies: &[Study]) -> ReproduceOptions {
    ReproduceOptions { budget: tiny(), workers, resume, first_seed: 0, studies: studies.to_vec() }
}

fn run(out: &Path, options: &ReproduceOptions) -> Result<Reproduction, String> {
    reproduce(options, &presets, out, &|_| {}).map_err(|e| e.to_string())
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn no_preset(_: &str, _: &str) -> PresetLoop {
    PresetLoop::default()
}

#[test]
fn every_preset_the_plan_needs_exists() {
    for job in plan::jobs(&Budget::full(), &Study::ALL, 0, &no_preset) {
        assert!(presets(&job.env, &job.agent).is_some(), "no preset configs/{}.{}.toml", job.env, job.agent);
    }
}

#[test]
fn every_study_that_trains_runs_every_seed() {
    let jobs = plan::jobs(&tiny(), &Study::ALL, 0, &no_preset);
    let mut names: Vec<&str> = jobs.iter().map(|j| j.name.as_str()).collect();
    names.sort();
    let n = names.len();
    names.dedup();
    assert_eq!(n, names.len(), "duplicate jobs");
    for seed in 0..2 {
        for name in
            ["furuta-swingup.td3", "robot-nav.ddpg-per", "cartpole-balance.sac", "pendulum-balance.dqn"]
        {
            assert!(names.contains(&format!("{name}.s{seed}").as_str()), "{name}.s{seed} missing");
        }
    }
    // 12 balance pairs, 3 swing-ups, 9 comparison pairs, less the 3 pairs they share, the
    // policy-gradient study's 5 learners, the sensor-noise study's 2 plants × 4 noise levels and
    // the safety study's 2 plants × 2 shields for TD3 (its unshielded runs are the balance
    // pairs'), 2 seeds.
    assert_eq!(n, 2 * (12 + 3 + 9 - 3 + 5 + 8 + 4));
    // --full uses five seeds, and the safety study also shields SAC.
    assert_eq!(plan::jobs(&Budget::full(), &Study::ALL, 0, &no_preset).len(), 5 * (34 + 8));
    let only = plan::jobs(&tiny(), &[Study::Swingup], 0, &no_preset);
    assert_eq!(only.len(), 6, "the swing-ups alone: 3 envs × 2 seeds");
    assert!(plan::jobs(&tiny(), &[Study::DpVsDqn], 0, &no_preset).is_empty());
}

#[test]
fn the_policy_gradient_study_trains_reinforce_without_its_baseline_as_a_variant() {
    let jobs = plan::jobs(&tiny(), &[Study::PolicyGradients], 0, &|_: &str, _: &str| PresetLoop::default());
    let mut names: Vec<&str> = jobs.iter().map(|j| j.name.as_str()).collect();
    names.sort();
    let mut want: Vec<String> = ["a2c", "ppo", "qac", "reinforce", "reinforce-nobaseline"]
        .iter()
        .flat_map(|l| (0..2).map(move |s| format!("CartPole-v1.{l}.s{s}")))
        .collect();
    want.sort();
    assert_eq!(names, want.iter().map(String::as_str).collect::<Vec<_>>());
    let variant = jobs.iter().find(|j| j.name == "CartPole-v1.reinforce-nobaseline.s1").unwrap();
    assert_eq!((variant.agent.as_str(), variant.variant.as_deref()), ("reinforce", Some("nobaseline")));
    assert!(
        variant.overrides.contains(&"reinforce.baseline=\"none\"".to_string()),
        "{:?}",
        variant.overrides
    );
    assert!(variant.overrides.contains(&"seed=1".to_string()), "{:?}", variant.overrides);
    let plain = jobs.iter().find(|j| j.name == "CartPole-v1.reinforce.s1").unwrap();
    assert_eq!(plain.variant, None);
    assert!(plain.overrides.iter().all(|o| !o.starts_with("reinforce.baseline")), "{:?}", plain.overrides);
    // Both start from the reinforce preset, which has a baseline; the variant switches it off.
    let baseline = |job: &plan::Job| match job_config(job, &presets).unwrap().agent {
        AgentConfig::Reinforce(c) => c.baseline,
        other => panic!("{} is not REINFORCE: {other:?}", job.name),
    };
    assert_eq!((baseline(plain), baseline(variant)), (Baseline::Value, Baseline::None));
    // --quick: 100k steps, evaluated every 5 000; --full: the presets' steps.
    let loops = regulus::study::reproduce::preset_loops(&presets);
    for job in plan::jobs(&Budget::quick(), &[Study::PolicyGradients], 0, &loops) {
        assert_eq!(job.steps, 100_000, "{}", job.name);
        assert!(job.overrides.contains(&"loop.eval_every=5000".to_string()), "{:?}", job.overrides);
    }
    let full = plan::jobs(&Budget::full(), &[Study::PolicyGradients], 0, &loops);
    assert_eq!(full.len(), 5 * 5);
    let steps = |name: &str| full.iter().find(|j| j.name == name).unwrap().steps;
    assert_eq!(
        (steps("CartPole-v1.reinforce-nobaseline.s4"), steps("CartPole-v1.ppo.s4")),
        (500_000, 100_000)
    );
    assert!(Budget::quick().shortens("CartPole-v1").is_some_and(|r| r.contains("100000 steps")));
    // --full changes only how often CartPole-v1's runs are evaluated: every 10 000 steps.
    assert_eq!(Budget::full().shortens("CartPole-v1"), None);
    let plain = full.iter().find(|j| j.name == "CartPole-v1.reinforce.s0").unwrap();
    assert!(plain.overrides.contains(&"loop.eval_every=10000".to_string()), "{:?}", plain.overrides);
}

#[test]
fn the_plan_estimates_a_variant_as_its_own_kind_of_job() {
    let jobs =
        plan::jobs(&tiny(), &[Study::PolicyGradients], 0, &regulus::study::reproduce::preset_loops(&presets));
    let estimates = estimate::estimate(&jobs, &presets, &tiny(), 2).expect("estimate");
    assert_eq!(estimates.len(), jobs.len());
    for job in &jobs {
        let e = estimates.iter().find(|e| e.job.name == job.name).expect("every job estimated");
        assert!(e.seconds > 0.0 && e.pace.train_steps_per_s > 0.0, "{}: {e:?}", job.name);
    }
}

#[test]
fn the_first_seed_shifts_every_run() {
    let jobs = plan::jobs(&tiny(), &Study::ALL, 100, &no_preset);
    for job in &jobs {
        assert!(job.seed == 100 || job.seed == 101, "{} has seed {}", job.name, job.seed);
        assert!(job.name.ends_with(&format!(".s{}", job.seed)), "{}", job.name);
        assert!(job.overrides.contains(&format!("seed={}", job.seed)), "{:?}", job.overrides);
    }
    assert_eq!(jobs.len(), plan::jobs(&tiny(), &Study::ALL, 0, &no_preset).len());
    assert_eq!(
        ReproduceOptions { first_seed: 7, ..options(1, false, &Study::ALL) }.seeds(),
        vec![7, 8],
        "the seeds the studies read"
    );
}

#[test]
fn quick_trains_the_sensor_noise_studys_td3_at_two_noise_levels_and_full_at_all() {
    let names = |b: &Budget| -> Vec<String> {
        plan::jobs(b, &[Study::SensorNoise], 0, &no_preset)
            .into_iter()
            .filter(|j| j.seed == 0)
            .map(|j| j.name)
            .collect()
    };
    let quick = names(&Budget::quick());
    assert_eq!(quick.len(), 4, "{quick:?}");
    assert!(quick.contains(&"furuta-balance.td3-sensor-0.05.s0".to_string()), "{quick:?}");
    assert!(!quick.contains(&"cartpole-balance.td3-sensor-0.01.s0".to_string()), "{quick:?}");
    assert_eq!(names(&Budget::full()).len(), 8);
}

#[test]
fn the_sensor_noise_runs_train_on_the_readings_the_study_scores_the_controllers_on() {
    use regulus::study::reproduce::plan::{SENSOR_ENVS, SENSOR_FRAMES, SENSOR_NOISE, SENSOR_RUNS};
    let jobs = plan::jobs(&tiny(), &[Study::SensorNoise], 0, &no_preset);
    assert_eq!(jobs.len(), 8 * 2);
    for (i, run) in SENSOR_RUNS.iter().enumerate() {
        let (env_id, measure) = SENSOR_ENVS[i / SENSOR_NOISE.len()];
        let sigma = SENSOR_NOISE[i % SENSOR_NOISE.len()];
        assert_eq!((run.env, run.agent), (env_id, "td3"));
        let job = jobs.iter().find(|j| j.name == run.job_name(1)).expect("every seed's job");
        let config = regulus::train::overrides::resolve_config(
            presets(env_id, "td3").as_deref(),
            "",
            "",
            &job.overrides,
        )
        .expect("the variant's config resolves");
        let env = config.make_env().expect("its env builds");
        let model = env.measurement().expect("TD3 sees the sensor");
        assert_eq!(model.names, measure.iter().map(|m| m.to_string()).collect::<Vec<_>>(), "{}", job.name);
        assert!(model.noise_std.iter().all(|s| *s == sigma), "{}: {:?}", job.name, model.noise_std);
        assert_eq!(env.observation_space().dim(), SENSOR_FRAMES * measure.len(), "{}", job.name);
    }
}

#[test]
fn study_names_parse_and_unknown_ones_are_named() {
    assert_eq!(Study::parse_list("swingup,roa,roa").unwrap(), vec![Study::Roa, Study::Swingup]);
    assert_eq!(Study::parse_list("dp-vs-dqn").unwrap(), vec![Study::DpVsDqn]);
    assert_eq!(Study::parse_list("pg").unwrap(), vec![Study::PolicyGradients]);
    assert_eq!(Study::parse_list("pg,roa").unwrap(), vec![Study::Roa, Study::PolicyGradients]);
    assert_eq!(Study::ALL.last(), Some(&Study::Safety), "the report's last section");
    assert_eq!(Study::parse_list("safety").unwrap(), vec![Study::Safety]);
    assert_eq!(Study::parse_list("sensor-noise").unwrap(), vec![Study::SensorNoise]);
    let err = Study::parse_list("roa,hybrid").unwrap_err();
    assert!(err.contains("`hybrid`") && err.contains("comparison") && err.contains("pg"), "{err}");
    assert!(Study::parse_list(",").is_err());
}

#[test]
fn tiny_reproduction_is_complete_and_deterministic() {
    let a = scratch("a");
    let b = scratch("b");
    let ra = run(&a, &options(2, false, &Study::ALL)).expect("reproduce");
    let rb = run(&b, &options(1, false, &Study::ALL)).expect("reproduce");
    let report = read(&a.join("REPORT.md"));
    for heading in [
        "## Findings",
        "## 1. Region of attraction",
        "## 2. Learning stability",
        "## 3. Swing-up",
        "## 4. Dynamic programming",
        "## 5. DDPG",
        "**Who wins where.**",
        "## 6. Policy gradients (slides)",
        "### The variance of the gradient estimate for the six choices of Ψ",
        "## 7. Control under sensor noise",
        "TD3 against the LQG",
        "## 8. Safe exploration",
    ] {
        assert!(report.contains(heading), "REPORT.md lacks {heading}");
    }
    assert!(report.contains("744.82"), "Table 2 shows the thesis's numbers");
    assert!(report.contains("seeds 0, 1"), "the report names its seeds");
    assert!(!report.contains("Not run in this directory yet"), "every study ran");
    for fig in &ra.figures {
        assert!(report.contains(&fig.file), "REPORT.md does not show {}", fig.file);
        assert!(fig.panels.iter().all(|p| !p.curves.is_empty()), "{} has an empty panel", fig.file);
    }
    assert_eq!(ra.figures.len(), 3 + 2 + 3 + 1 + 3 + 1 + 2 + 2);
    // The safety study: TD3 without a shield, with the CBF and with the LQR shield, per plant.
    let safety = read(&a.join("data/safety_cartpole-balance.csv"));
    assert_eq!(safety.lines().count(), 1 + 3 * 2, "{safety}");
    assert!(safety.lines().any(|l| l.starts_with("TD3,LQR shield,1,")), "{safety}");
    for id in ["safety-cartpole-balance-td3", "safety-furuta-balance-td3"] {
        let f = ra.findings.iter().find(|f| f.id == id).unwrap_or_else(|| panic!("no finding {id}"));
        assert_eq!(f.claims.len(), 2, "one claim per shield");
    }
    // The sensor-noise study: five controllers at four noise levels over both seeds, per plant.
    let sensor = read(&a.join("data/sensor_furuta-balance.csv"));
    assert_eq!(sensor.lines().count(), 1 + 5 * 4 * 2, "{sensor}");
    for id in ["sensor-lqg-cartpole-balance", "sensor-lqg-furuta-balance"] {
        let f = ra.findings.iter().find(|f| f.id == id).unwrap_or_else(|| panic!("no finding {id}"));
        assert_eq!(f.claims.len(), 3, "one claim per σ > 0");
    }
    // The policy-gradient study: five learners' curves, every Ψ per seed, both findings.
    let pg_fig = ra.figures.iter().find(|f| f.file == "figures/pg_cartpole.png").expect("the pg figure");
    let labels: Vec<&str> = pg_fig.panels[0].curves.iter().map(|c| c.label.as_str()).collect();
    assert_eq!(labels.len(), 5, "{labels:?}");
    assert!(labels[1].starts_with("REINFORCE, no baseline") && labels[4].starts_with("PPO"), "{labels:?}");
    for curve in &pg_fig.panels[0].curves {
        assert!(!curve.points.is_empty(), "{}: the seeds share no evaluation step", curve.label);
    }
    let variance = read(&a.join("data/pg_gradient_variance.csv"));
    assert!(variance.starts_with("seed,psi,name,trace_cov,"), "{variance}");
    assert_eq!(variance.lines().count(), 1 + 6 * 2, "6 Ψ × 2 seeds");
    for id in ["pg-reward-to-go", "pg-baseline"] {
        assert!(ra.findings.iter().any(|f| f.id == id), "no finding {id}");
    }
    assert!(ra.summary["policy_gradients"]["gradient"].as_array().is_some_and(|g| g.len() == 2));
    // Every curve of the seeds' studies is a mean over both seeds, with its band.
    let roa_fig = ra.figures.iter().find(|f| f.file == "figures/roa_furuta-balance.png").unwrap();
    for curve in &roa_fig.panels[0].curves[1..] {
        assert!(curve.label.contains("(2 seeds)"), "{}", curve.label);
        assert_eq!(curve.band.as_ref().map(Vec::len), Some(curve.points.len()), "{}", curve.label);
    }
    let roa = read(&a.join("data/roa_cartpole-balance.csv"));
    assert_eq!(roa.lines().next(), Some("theta0_deg,LQR,DQN,DDPG,TD3,SAC"));
    assert_eq!(roa.lines().count(), 1 + 7, "−45° to 45° in 15° steps");
    let seeds = read(&a.join("data/roa_cartpole-balance_seeds.csv"));
    assert_eq!(seeds.lines().count(), 1 + 4 * 2 * 7, "4 agents × 2 seeds × 7 angles");
    // Every finding states claims over both seeds, and its verdict follows from them.
    assert!(ra.findings.len() >= 12, "{} findings", ra.findings.len());
    for f in &ra.findings {
        assert!(!f.claims.is_empty(), "{} has no claim", f.id);
        for c in &f.claims {
            // The noise and γ sweep is computed exactly, once: its claims have one value.
            let expected = if c.exact { 1 } else { 2 };
            assert_eq!(c.values.len(), expected, "{}: {} values", f.id, c.statistic);
        }
        assert!(report.contains(&format!("`{}`", f.id)), "REPORT.md lacks {}", f.id);
        let expected = Verdict::all(f.claims.iter().map(|c| c.verdict()));
        assert_eq!(f.claims_verdict, expected, "{}", f.id);
        // The tiny budget shortens every env, so no finding about training disagrees.
        if f.budget_limit.is_some() {
            assert_ne!(f.verdict, Verdict::Disagrees, "{}", f.id);
        } else {
            assert_eq!(f.verdict, expected, "{}", f.id);
        }
    }
    // Same seeds and budget, one worker or two: the same numbers.
    for name in [
        "roa_furuta-balance.csv",
        "table2_swingup_cost.csv",
        "comparison_curves.csv",
        "dp_vs_dqn.csv",
        "noise_gamma.csv",
        "mean_q_cartpole-balance_ddpg.csv",
        "pg_cartpole_curves.csv",
        "pg_gradient_variance.csv",
        "sensor_cartpole-balance.csv",
        "safety_furuta-balance.csv",
    ] {
        assert_eq!(read(&a.join("data").join(name)), read(&b.join("data").join(name)), "{name} differs");
    }
    assert_eq!(ra.summary, rb.summary);
    // How the training used the machine (wall clock, the runs' own seconds, the workers' CPU
    // seconds) is in machine_use.json, apart from the report.
    let used = &ra.machine_use;
    assert!(used.jobs > 0 && used.wall_seconds > 0.0 && used.job_seconds > 0.0, "{used:?}");
    assert!(used.busy_workers() <= used.workers as f64 * 1.05, "{used:?}");
    let file: serde_json::Value = serde_json::from_str(&read(&a.join("machine_use.json"))).unwrap();
    assert_eq!(file["jobs"], used.jobs, "{file}");
    // A second call without --resume refuses to touch the runs; with it, reuses them.
    let err = run(&a, &options(2, false, &Study::ALL)).unwrap_err();
    assert!(err.contains("--resume"), "{err}");
    let again = run(&a, &options(2, true, &Study::ALL)).expect("resume");
    assert_eq!(again.summary, ra.summary);
    // Another first seed cannot continue this directory.
    let other = ReproduceOptions { first_seed: 5, ..options(2, true, &Study::ALL) };
    let err = run(&a, &other).unwrap_err();
    assert!(err.contains("--seed 0") && err.contains("--seed 5"), "{err}");
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn studies_run_one_at_a_time_add_up_to_one_report() {
    let dir = scratch("only");
    let first = run(&dir, &options(2, false, &[Study::DpVsDqn])).expect("dp-vs-dqn alone");
    assert_eq!(first.studies, vec![Study::DpVsDqn]);
    let report = read(&dir.join("REPORT.md"));
    assert!(report.contains("## 4. Dynamic programming"));
    assert!(!report.contains("## 2. Learning stability"));
    assert!(
        report
            .contains("Not run in this directory yet: roa, stability, swingup, noise-gamma, comparison, pg, sensor-noise"),
        "{report}"
    );
    assert!(first.findings.iter().all(|f| f.id == "dp-vs-dqn"));
    // Without --resume the directory is not touched; with it, the next study joins the report.
    assert!(run(&dir, &options(2, false, &[Study::Stability])).unwrap_err().contains("--resume"));
    let second = run(&dir, &options(2, true, &[Study::Stability])).expect("stability added");
    assert_eq!(second.studies, vec![Study::Stability, Study::DpVsDqn]);
    let report = read(&dir.join("REPORT.md"));
    assert!(report.contains("## 4. Dynamic programming") && report.contains("## 2. Learning stability"));
    assert!(second.findings.iter().any(|f| f.id == "stability-ddpg-td3"));
    assert!(second.findings.iter().any(|f| f.id == "dp-vs-dqn"));
    // Only the stability study's runs were trained.
    let runs: Vec<String> = std::fs::read_dir(dir.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(runs.len(), 3 * 2, "{runs:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_interrupted_reproduction_is_resumed_only_at_its_own_scale() {
    // A reproduction whose training fails (here: a preset that does not parse) stops before
    // its report, but its scale and seeds are on record: resuming it at other settings is
    // refused, and at its own settings it goes on.
    let dir = scratch("interrupted");
    let broken = |env: &str, agent: &str| {
        if agent == "ddpg" {
            Some("this is not TOML".to_string())
        } else {
            presets(env, agent)
        }
    };
    let opts = options(1, false, &[Study::Stability]);
    assert!(reproduce(&opts, &broken, &dir, &|_| {}).is_err());
    assert!(!dir.join("REPORT.md").exists());
    let manifest = read(&dir.join("reproduce.json"));
    assert!(manifest.contains("\"smoke\"") && manifest.contains("\"studies\": []"), "{manifest}");
    let other_seed = ReproduceOptions { first_seed: 9, ..options(1, true, &[Study::Stability]) };
    let err = run(&dir, &other_seed).unwrap_err();
    assert!(err.contains("--seed 0"), "{err}");
    let done = run(&dir, &options(1, true, &[Study::Stability])).expect("resumed at its own settings");
    assert_eq!(done.studies, vec![Study::Stability]);
    let _ = std::fs::remove_dir_all(&dir);
}
