//! The `regulus` binary as a user runs it: outputs, files and error messages.

mod common;

use common::{regulus, stderr, stdout, temp_dir, train_tiny};
use std::process::Command;

#[test]
fn envs_lists_every_id_as_json() {
    let o = regulus(&["envs", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let ids: Vec<&str> = v.as_array().unwrap().iter().map(|e| e["id"].as_str().unwrap()).collect();
    for id in ["pendulum-balance", "cartpole-swingup", "furuta-balance", "Pendulum-v1", "CartPole-v1"] {
        assert!(ids.contains(&id), "{ids:?}");
    }
    let cartpole = v.as_array().unwrap().iter().find(|e| e["id"] == "CartPole-v1").unwrap();
    assert_eq!(cartpole["action_space"]["n"], 2);
    assert_eq!(cartpole["horizon"], 500);
}

#[test]
fn simulate_writes_the_documented_csv_and_a_plot() {
    let dir = temp_dir("simulate");
    let csv = dir.join("traj.csv");
    let png = dir.join("traj.png");
    let o = regulus(&[
        "simulate",
        "--env",
        "cartpole-balance",
        "--policy",
        "zero",
        "--steps",
        "20",
        "--seed",
        "3",
        "--init",
        "0,0,-0.1,0",
        "--out",
        csv.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "step,t,x,x_dot,theta,theta_dot,force,reward,terminated,truncated");
    assert_eq!(lines.len(), 21);
    assert!(lines[1].starts_with("1,0.025,"));
    let row: Vec<&str> = lines[1].split(',').collect();
    assert_eq!(row[6], "0", "zero policy applies no force");
    assert!(row[4].parse::<f64>().unwrap() < -0.1, "the pole keeps falling from −0.1 rad");
    let png_bytes = std::fs::read(&png).unwrap();
    assert_eq!(&png_bytes[1..4], b"PNG");
    // No temporary files are left behind.
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2);
}

#[test]
fn simulate_lqr_balances_and_gym_ids_use_gymnasium_state_names() {
    let dir = temp_dir("gym");
    let lqr_csv = dir.join("lqr.csv");
    let o = regulus(&[
        "simulate",
        "--env",
        "pendulum-balance",
        "--policy",
        "lqr",
        "--discrete",
        "--init",
        "0.3,0",
        "--out",
        lqr_csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("truncated"), "{}", stdout(&o));
    // The LQR brings the pole from 0.3 rad to within 0.01 rad of upright in the 2.5 s horizon
    // (a pole left alone falls).
    let text = std::fs::read_to_string(&lqr_csv).unwrap();
    assert_eq!(text.lines().count(), 101, "a header and the whole horizon");
    let last: Vec<&str> = text.lines().last().unwrap().split(',').collect();
    let (theta, theta_dot): (f64, f64) = (last[2].parse().unwrap(), last[3].parse().unwrap());
    assert!(
        theta.abs() < 1e-2 && theta_dot.abs() < 1e-2,
        "the LQR from 0.3 rad ended at θ = {theta}, θ̇ = {theta_dot}"
    );
    let csv = dir.join("p.csv");
    let o = regulus(&[
        "simulate",
        "--env",
        "Pendulum-v1",
        "--policy",
        "zero",
        "--steps",
        "3",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read_to_string(&csv).unwrap().starts_with("step,t,theta,theta_dot,torque,reward"));
}

#[test]
fn simulate_bad_input_is_explained() {
    let o = regulus(&["simulate", "--env", "cartpol"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("cartpole-balance"), "{}", stderr(&o));
    let o = regulus(&["simulate", "--env", "cartpole-balance", "--init", "1,2"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("x, x_dot, theta, theta_dot"), "{}", stderr(&o));
    let o = regulus(&["simulate", "--env", "cartpole-balance", "--policy", "smart"]);
    assert!(stderr(&o).contains("zero, random, lqr"), "{}", stderr(&o));
    let dir = temp_dir("badcfg");
    let cfg = dir.join("c.toml");
    std::fs::write(&cfg, "[plant]\npole_lenght = 2.0\n").unwrap();
    let o = regulus(&["simulate", "--env", "cartpole-balance", "--config", cfg.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("pole_lenght"), "{}", stderr(&o));
    let o = regulus(&["simulate", "--env", "cartpole-balance", "--plot", "/tmp/x.jpg"]);
    assert!(stderr(&o).contains(".png or .svg"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"));
}

#[test]
fn lqr_json_has_the_documented_keys_and_the_thesis_gain() {
    let o = regulus(&["lqr", "--env", "pendulum-balance", "--discrete", "--dt", "0.025", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let k = v["K"][0].as_array().unwrap();
    assert!((k[0].as_f64().unwrap().abs() - 19.3141).abs() < 1e-4);
    assert!((k[1].as_f64().unwrap().abs() - 6.2241).abs() < 1e-4);
    assert_eq!(v["P"].as_array().unwrap().len(), 2);
    assert_eq!(v["eigenvalues"].as_array().unwrap().len(), 2);
    assert!(v["residual"].as_f64().unwrap() < 1e-10);
    let o = regulus(&["lqr", "--env", "cartpole-balance", "--q", "1,2"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("Q needs 4"), "{}", stderr(&o));
    let o = regulus(&["lqr", "--env", "CartPole-v1"]);
    assert!(!o.status.success() && stderr(&o).contains("not built on a regulus plant"));
    // The continuous Furuta design is flagged as unstable at the env's sampling interval.
    let o = regulus(&["lqr", "--env", "furuta-balance"]);
    assert!(stdout(&o).contains("UNSTABLE"), "{}", stdout(&o));
}

#[test]
fn lqe_json_has_the_documented_keys_and_python_controls_gains() {
    let o = regulus(&[
        "lqe",
        "--env",
        "cartpole-balance",
        "--discrete",
        "--measure",
        "x,theta",
        "--qn",
        "1e-4",
        "--rn",
        "1e-4",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in ["A", "C", "Qn", "Rn", "L", "M", "P", "Z", "poles"] {
        assert!(!v[key].is_null(), "{key} missing");
    }
    // tests/fixtures/kalman/kalman.json: control.dlqe on the same model and noise.
    let path = format!("{}/../../tests/fixtures/kalman/kalman.json", env!("CARGO_MANIFEST_DIR"));
    let f: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let want =
        f["plants"].as_array().unwrap().iter().find(|c| c["name"] == "cartpole_balance_discrete").unwrap();
    let flat = |m: &serde_json::Value| -> Vec<f64> {
        m.as_array()
            .unwrap()
            .iter()
            .flat_map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
            .collect()
    };
    for (got, want) in flat(&v["L"]).iter().zip(flat(&want["l"])) {
        assert!((got - want).abs() <= 1e-6 * want.abs().max(1e-3), "L: {got} vs {want}");
    }
    let o =
        regulus(&["lqe", "--env", "cartpole-balance", "--measure", "x_dot", "--qn", "1e-4", "--rn", "1e-4"]);
    assert!(!o.status.success() && stderr(&o).contains("not detectable"), "{}", stderr(&o));
    let o = regulus(&["lqe", "--env", "cartpole-balance", "--measure", "phi", "--qn", "1", "--rn", "1"]);
    assert!(stderr(&o).contains("its states are x, x_dot, theta, theta_dot"), "{}", stderr(&o));
    let o =
        regulus(&["lqe", "--env", "cartpole-balance", "--measure", "x,theta", "--qn", "1,2", "--rn", "1"]);
    assert!(stderr(&o).contains("Qn needs one value per state (4)"), "{}", stderr(&o));
}

#[test]
fn solve_reproduces_the_slides_second_iteration() {
    let o = regulus(&["solve", "--mdp", "gridworld", "--method", "vi", "--iterations", "2", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["iterations"], 2);
    let top = v["values"][0].as_array().unwrap();
    assert!((top[2].as_f64().unwrap() - 0.72).abs() < 0.005, "{top:?}");
    assert!(v["values"][1][1].is_null(), "obstacles are null");
    let o = regulus(&["solve", "--mdp", "gridworld", "--method", "simplex"]);
    assert!(!o.status.success());
}

#[test]
fn reproduce_rejects_bad_flags_and_foreign_directories_before_training() {
    let o = regulus(&["reproduce", "--jobs", "0", "--out", "/nonexistent/x"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--jobs must be at least 1"), "{}", stderr(&o));
    let o = regulus(&["reproduce", "--quick", "--full"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("cannot be used with"), "{}", stderr(&o));
    // A directory holding runs from before is not overwritten without --resume.
    let dir = temp_dir("reproduce-existing");
    std::fs::create_dir_all(dir.join("runs/pendulum-balance.dqn.s0")).unwrap();
    let o = regulus(&["reproduce", "--out", dir.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--resume"), "{}", stderr(&o));
    assert!(dir.join("runs/pendulum-balance.dqn.s0").exists());
    let o = regulus(&["reproduce", "--only", "roa,swing", "--out", "/nonexistent/x"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("unknown study `swing`; choose from roa, stability"), "{}", stderr(&o));
}

#[test]
fn eval_reports_lengths_and_the_success_rate_on_goal_tasks_only() {
    let dir = temp_dir("eval-success");
    for (env, agent) in [("robot-nav", "td3"), ("pendulum-balance", "td3")] {
        let run = dir.join(env);
        train_tiny(env, agent, &run);
        let o = regulus(&["eval", "--run", run.to_str().unwrap(), "--episodes", "3", "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["returns"].as_array().unwrap().len(), 3);
        let lengths: Vec<u64> =
            v["lengths"].as_array().unwrap().iter().map(|l| l.as_u64().unwrap()).collect();
        assert_eq!(lengths.len(), 3);
        let mean_length = v["mean_length"].as_f64().unwrap();
        assert!((mean_length - lengths.iter().sum::<u64>() as f64 / 3.0).abs() < 1e-9, "{v}");
        if env == "robot-nav" {
            assert!(lengths.iter().all(|&l| (1..=500).contains(&l)), "{v}");
            let rate = v["success_rate"].as_f64().expect("robot-nav reports success_rate");
            // A share of 3 episodes, and only episodes that ended before the time limit can
            // have reached the goal.
            let reached = rate * 3.0;
            assert!((reached - reached.round()).abs() < 1e-9, "{v}");
            let ended_early = lengths.iter().filter(|&&l| l < 500).count();
            assert!(reached.round() as usize <= ended_early, "{v}");
        } else {
            // pendulum-balance never terminates: every episode runs its 100-step horizon.
            assert_eq!(lengths, [100, 100, 100], "{v}");
            assert!(v.get("success_rate").is_none(), "{v}");
        }
    }
}

#[test]
fn simulate_hybrid_blends_a_trained_run_with_the_lqr() {
    let dir = temp_dir("hybrid");
    let td3 = dir.join("td3");
    train_tiny("pendulum-swingup", "td3", &td3);
    // Started 0.1 rad from upright, the blend is all but pure LQR (LF = exp(−2.6·10⁻⁶)): it
    // brings the pole to upright, whatever the barely trained TD3 would do.
    let csv = dir.join("hybrid.csv");
    let o = regulus(&[
        "simulate",
        "--env",
        "pendulum-swingup",
        "--policy",
        td3.to_str().unwrap(),
        "--hybrid",
        "--discrete",
        "--init",
        "0.1,0",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    let last: Vec<&str> = text.lines().last().unwrap().split(',').collect();
    let theta: f64 = last[2].parse().unwrap();
    assert!(theta.abs() < 1e-3, "hybrid from 0.1 rad ended at θ = {theta}");
    // Not a run directory, or a run on discretized actions: clear errors.
    let o = regulus(&["simulate", "--env", "pendulum-swingup", "--policy", "lqr", "--hybrid"]);
    assert!(!o.status.success() && stderr(&o).contains("run directory"), "{}", stderr(&o));
    let dqn = dir.join("dqn");
    train_tiny("pendulum-balance", "dqn", &dqn);
    let o =
        regulus(&["simulate", "--env", "pendulum-balance", "--policy", dqn.to_str().unwrap(), "--hybrid"]);
    assert!(!o.status.success() && stderr(&o).contains("continuous actions"), "{}", stderr(&o));
}

#[test]
fn study_dp_vs_dqn_writes_its_data_and_figure() {
    let dir = temp_dir("study");
    let o = regulus(&["study", "dp-vs-dqn", "--episodes", "30", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("value iteration: optimal path"), "{}", stdout(&o));
    let csv = std::fs::read_to_string(dir.join("dp_vs_dqn.csv")).unwrap();
    assert_eq!(csv.lines().count(), 31, "a header and one row per episode");
    let values = std::fs::read_to_string(dir.join("values.csv")).unwrap();
    assert_eq!(values.lines().count(), 17, "a header and one row per state of the 16-node graph");
    assert!(std::fs::metadata(dir.join("dp_vs_dqn.png")).unwrap().len() > 1000);
    let o = regulus(&["study", "dp-vs-dq", "--out", dir.to_str().unwrap()]);
    assert!(
        !o.status.success() && stderr(&o).contains("possible values: dp-vs-dqn, gridworld-noise-gamma"),
        "{}",
        stderr(&o)
    );
    // No episodes, or more than memory allows, is a clear error, not a panic or an abort.
    for episodes in ["0", "100000000000000"] {
        let o = regulus(&["study", "dp-vs-dqn", "--episodes", episodes, "--out", dir.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("give 1 to 10000000"), "{}", stderr(&o));
    }
}

#[test]
fn an_installed_binary_finds_its_presets_from_any_directory() {
    // What `cargo install` makes: the binary alone in a bin directory, run from elsewhere.
    let dir = temp_dir("installed");
    let (bin, work) = (dir.join("bin"), dir.join("work"));
    std::fs::create_dir_all(&bin).unwrap();
    std::fs::create_dir_all(&work).unwrap();
    let exe = bin.join("regulus");
    std::fs::copy(env!("CARGO_BIN_EXE_regulus"), &exe).unwrap();
    let train = |out: &str| {
        // Another test's child forked while the copy was open for writing can hold it a moment
        // ("text file busy"), so the first exec may have to wait.
        for _ in 0..100 {
            let result = Command::new(&exe)
                .current_dir(&work)
                .args(["train", "--env", "CartPole-v1", "--agent", "dqn", "--steps", "300", "--quiet"])
                .args(["--set", "loop.learning_starts=100", "--set", "loop.eval_every=0", "--out", out])
                .output();
            match result {
                Err(e) if e.kind() == std::io::ErrorKind::ExecutableFileBusy => {
                    std::thread::sleep(std::time::Duration::from_millis(20))
                }
                other => return other.unwrap(),
            }
        }
        panic!("{} stayed busy", exe.display())
    };
    let o = train("built-in");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("using the built-in preset CartPole-v1.dqn"), "{}", stderr(&o));
    // The preset's settings reached the run (the zoo's CartPole DQN has 256×256 layers).
    let config = std::fs::read_to_string(work.join("built-in/config.toml")).unwrap();
    assert!(config.contains("hidden = [256, 256]"), "{config}");
    // configs/ beside the executable comes before the built-in copy, and ./configs before both.
    let preset = include_str!("../../../configs/CartPole-v1.dqn.toml");
    std::fs::create_dir_all(bin.join("configs")).unwrap();
    std::fs::write(bin.join("configs/CartPole-v1.dqn.toml"), preset.replace("[256, 256]", "[32, 32]"))
        .unwrap();
    let o = train("beside");
    assert!(
        stderr(&o).contains(&format!("using the preset {}", bin.join("configs").display())),
        "{}",
        stderr(&o)
    );
    assert!(std::fs::read_to_string(work.join("beside/config.toml")).unwrap().contains("hidden = [32, 32]"));
    std::fs::create_dir_all(work.join("configs")).unwrap();
    std::fs::write(work.join("configs/CartPole-v1.dqn.toml"), preset.replace("[256, 256]", "[16, 16]"))
        .unwrap();
    let o = train("here");
    assert!(stderr(&o).contains("using the preset configs/CartPole-v1.dqn.toml"), "{}", stderr(&o));
    assert!(std::fs::read_to_string(work.join("here/config.toml")).unwrap().contains("hidden = [16, 16]"));
}

#[test]
fn the_envs_table_lines_up_and_piped_progress_is_whole_lines() {
    let o = regulus(&["envs"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let lines: Vec<Vec<char>> = text.lines().map(|l| l.chars().collect()).collect();
    let header = &lines[0];
    let at = |name: &str| {
        let h: String = header.iter().collect();
        h[..h.find(name).unwrap()].chars().count()
    };
    for column in ["observation", "action", "description"] {
        let c = at(column);
        for line in &lines[1..] {
            assert!(
                line[c - 1] == ' ' && line[c] != ' ',
                "{column} does not start at {c} in {:?}",
                String::from_iter(line)
            );
        }
    }
    // Progress on a pipe (as here): newline-terminated lines, never carriage returns.
    let dir = temp_dir("piped");
    let run = dir.join("run");
    let o = regulus(&[
        "train",
        "--env",
        "Pendulum-v1",
        "--agent",
        "td3",
        "--steps",
        "600",
        "--set",
        "td3.hidden=[8]",
        "--set",
        "loop.learning_starts=200",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(!err.contains('\r'), "{err:?}");
    assert!(err.lines().any(|l| l.starts_with("[100%] step 600/600")), "{err}");
    // One line per 5 % of the run (three 200-step episodes: 33 %, 67 %, 100 %), each step once.
    let progress: Vec<&str> = err.lines().filter(|l| l.starts_with('[')).collect();
    assert_eq!(progress.len(), 3, "{err}");
    assert!(progress[0].starts_with("[ 33%] step 200/600"), "{err}");
}

#[test]
fn the_summary_rate_counts_only_the_steps_of_this_call() {
    let dir = temp_dir("rate");
    train_tiny("CartPole-v1", "dqn", &dir);
    let run = dir.to_str().unwrap();
    let o = regulus(&["train", "--quiet", "--resume", run]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("(nothing left to train)"), "{}", stdout(&o));
    let summary = std::fs::read_to_string(dir.join("config.toml")).unwrap();
    let total: u64 = summary
        .lines()
        .find_map(|l| l.strip_prefix("total_steps = "))
        .and_then(|v| v.trim().parse().ok())
        .expect("the config names its total steps");
    let more = (total + 300).to_string();
    let o = regulus(&["train", "--quiet", "--resume", run, "--steps", &more]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("(300 of them now, "), "{}", stdout(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn reproduce_plan_json_lists_every_job_with_its_resolved_config() {
    let o = regulus(&[
        "reproduce",
        "--plan",
        "--json",
        "--only",
        "stability,pg",
        "--seed",
        "4",
        "--out",
        "somewhere",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let plan: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(plan["budget"], "quick");
    let jobs = plan["jobs"].as_array().unwrap();
    assert!(!jobs.is_empty());
    let mut steps = Vec::new();
    for job in jobs {
        let name = job["name"].as_str().unwrap();
        assert_eq!(job["run_dir"], format!("somewhere/runs/{name}"));
        let seed = job["seed"].as_u64().unwrap();
        assert!((4..7).contains(&seed), "{name}: 3 seeds from --seed 4");
        // The config is what the runner trains: it parses, and names the job's env, agent and seed.
        let config: toml::Table = toml::from_str(job["config"].as_str().unwrap()).unwrap();
        assert_eq!(config["env"].as_str(), job["env"].as_str());
        assert_eq!(config["agent"].as_str(), job["agent"].as_str());
        assert_eq!(config["seed"].as_integer(), Some(seed as i64));
        assert_eq!(config["loop"]["total_steps"].as_integer(), job["steps"].as_u64().map(|s| s as i64));
        steps.push(job["steps"].as_u64().unwrap());
    }
    assert!(steps.windows(2).all(|w| w[0] >= w[1]), "longest first: {steps:?}");
    let o = regulus(&["reproduce", "--json"]);
    assert!(!o.status.success(), "--json without --plan is refused");
}

#[test]
fn reproduce_smoke_is_a_scale_of_its_own() {
    let o = regulus(&["reproduce", "--smoke", "--plan", "--json", "--only", "stability", "--out", "x"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let plan: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(plan["budget"], "smoke");
    let jobs = plan["jobs"].as_array().unwrap();
    assert_eq!(jobs.len(), 3 * 2, "three agents of the stability study, two seeds");
    assert!(jobs.iter().all(|j| j["steps"] == 300), "{jobs:?}");
    for other in ["--quick", "--full"] {
        let o = regulus(&["reproduce", "--smoke", other, "--plan"]);
        assert!(!o.status.success() && stderr(&o).contains("cannot be used with"), "{}", stderr(&o));
    }
}

#[test]
fn runs_lists_finished_and_resumable_runs_under_a_directory() {
    let dir = temp_dir("runs-list");
    let train = |name: &str, extra: &[&str]| {
        let out = dir.join("sweep").join(name);
        let mut a = vec!["train", "--quiet", "--env", "Pendulum-v1", "--agent", "td3", "--steps", "400"];
        a.extend_from_slice(&["--set", "td3.hidden=[8]", "--set", "loop.learning_starts=100"]);
        a.extend_from_slice(&["--set", "loop.eval_every=200"]);
        a.extend_from_slice(extra);
        a.extend_from_slice(&["--out", out.to_str().unwrap()]);
        let o = regulus(&a);
        assert!(o.status.success(), "{}", stderr(&o));
    };
    train("done", &[]);
    train("short", &["--seed", "3"]);
    // Asking for more steps than the run has taken leaves it resumable.
    let short = dir.join("sweep").join("short");
    let config = std::fs::read_to_string(short.join("config.toml")).unwrap();
    std::fs::write(short.join("config.toml"), config.replace("total_steps = 400", "total_steps = 800"))
        .unwrap();
    let o = regulus(&["runs", dir.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 2, "{rows:?}");
    assert_eq!(rows[0]["status"], "finished");
    assert_eq!(rows[0]["steps"], 400);
    assert_eq!(rows[0]["agent"], "td3");
    assert!(rows[0]["last_eval"].as_f64().unwrap() < 0.0);
    assert_eq!(rows[1]["status"], "resumable");
    let counts = (rows[1]["steps"].as_u64(), rows[1]["total_steps"].as_u64(), rows[1]["seed"].as_u64());
    assert_eq!(counts, (Some(400), Some(800), Some(3)));
    let o = regulus(&["runs", dir.to_str().unwrap()]);
    let table = stdout(&o);
    assert!(table.lines().next().unwrap().starts_with("run"), "{table}");
    assert!(table.contains("400/400") && table.contains("400/800") && table.contains("resumable"), "{table}");
    let o = regulus(&["runs", dir.join("nowhere").to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("is not a directory"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_commands_help_ends_with_an_example() {
    let commands = [
        "envs",
        "lqr",
        "lqe",
        "solve",
        "reproduce",
        "study",
        "train",
        "eval",
        "runs",
        "compare",
        "simulate",
        "export",
    ];
    for command in commands {
        let o = regulus(&[command, "--help"]);
        assert!(o.status.success(), "{command}: {}", stderr(&o));
        let help = stdout(&o);
        let example = help.lines().find_map(|l| l.strip_prefix("Example: regulus "));
        let example = example.unwrap_or_else(|| panic!("{command} --help has no example:\n{help}"));
        assert!(example.starts_with(&format!("{command} ")), "{example}");
        // The examples that write nothing and train nothing are run as they stand.
        if ["envs", "lqr", "lqe", "solve"].contains(&command) {
            let args: Vec<&str> = example.split_whitespace().collect();
            let o = regulus(&args);
            assert!(o.status.success(), "`regulus {example}`: {}", stderr(&o));
        }
    }
}

#[test]
fn compare_groups_runs_over_seeds_and_tables_their_final_values() {
    let dir = temp_dir("compare");
    let mut last_evals = std::collections::BTreeMap::<String, Vec<f64>>::new();
    for lr in ["0.001", "0.0003"] {
        for seed in ["0", "1"] {
            let out = dir.join(format!("lr{lr}-s{seed}"));
            let lr_set = format!("td3.learning_rate={lr}");
            let o = regulus(&[
                "train",
                "--quiet",
                "--env",
                "Pendulum-v1",
                "--agent",
                "td3",
                "--steps",
                "600",
                "--seed",
                seed,
                "--set",
                "td3.hidden=[8]",
                "--set",
                "loop.learning_starts=100",
                "--set",
                "loop.eval_every=200",
                "--set",
                "loop.eval_episodes=1",
                "--set",
                &lr_set,
                "--out",
                out.to_str().unwrap(),
            ]);
            assert!(o.status.success(), "{}", stderr(&o));
            let evals = std::fs::read_to_string(out.join("evaluations.csv")).unwrap();
            let last: f64 = evals.lines().last().unwrap().split(',').nth(1).unwrap().parse().unwrap();
            last_evals.entry(lr.to_string()).or_default().push(last);
        }
    }
    let (png, csv) = (dir.join("c.png"), dir.join("c.csv"));
    let o = regulus(&[
        "compare",
        dir.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = stdout(&o);
    let rows: Vec<&str> = table.lines().filter(|l| l.starts_with("| td3.learning_rate")).collect();
    assert_eq!(rows.len(), 2, "two groups of two seeds:\n{table}");
    for row in rows {
        let lr = row.trim_start_matches("| td3.learning_rate = ").split(' ').next().unwrap();
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        assert_eq!(cells[2], "2", "{row}");
        let finals = &last_evals[lr];
        let mean = (finals[0] + finals[1]) / 2.0;
        assert!(cells[3].starts_with(&format!("{mean:.1} [")), "{row}: mean {mean:.1}");
    }
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
    // Every run's evaluations at 200, 400 and 600: 4 runs × 3 rows under the header.
    assert_eq!(std::fs::read_to_string(&csv).unwrap().lines().count(), 1 + 4 * 3);
    let o = regulus(&["compare", dir.to_str().unwrap(), "--metric", "nope"]);
    assert!(!o.status.success() && stderr(&o).contains("eval/mean_reward"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn json_is_alone_on_stdout_for_every_command_that_has_it() {
    let dir = temp_dir("json-everywhere");
    let run = dir.join("run");
    let run = run.to_str().unwrap();
    let train = [
        "train",
        "--json",
        "--env",
        "Pendulum-v1",
        "--agent",
        "td3",
        "--steps",
        "300",
        "--set",
        "td3.hidden=[8]",
        "--set",
        "loop.learning_starts=100",
        "--set",
        "loop.eval_every=100",
        "--set",
        "loop.eval_episodes=1",
        "--out",
        run,
    ];
    let onnx = dir.join("p.onnx");
    let commands: Vec<Vec<&str>> = vec![
        train.to_vec(),
        vec!["envs", "--json"],
        vec!["lqr", "--env", "cartpole-balance", "--json"],
        vec!["solve", "--mdp", "gridworld", "--json"],
        vec!["eval", "--run", run, "--episodes", "2", "--json"],
        vec!["runs", dir.to_str().unwrap(), "--json"],
        vec!["compare", run, "--json"],
        vec!["simulate", "--env", "cartpole-balance", "--policy", "lqr", "--json"],
        vec!["export", "--run", run, "--format", "onnx", "--out", onnx.to_str().unwrap(), "--json"],
    ];
    for args in commands {
        let o = regulus(&args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        let parsed: Result<serde_json::Value, _> = serde_json::from_slice(&o.stdout);
        assert!(parsed.is_ok(), "{args:?}: stdout is not JSON alone:\n{}", stdout(&o));
    }
    let o = regulus(&["simulate", "--env", "cartpole-balance", "--policy", "lqr", "--json", "--out", "-"]);
    assert!(!o.status.success() && stderr(&o).contains("standard output"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `regulus bench`: the peak and each workload's work, time and rate, consistent with each
/// other, and a clear error for a workload that does not exist.
#[test]
fn bench_reports_work_time_and_rate_against_the_measured_peak() {
    let out = regulus(&["bench", "--quick", "td3-rltools", "ppo", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is JSON alone");
    let peak = &v["peak"];
    let peak_gflops = peak["gflops"].as_f64().unwrap();
    assert!(peak_gflops > 0.1, "{peak}");
    assert!(peak["lanes"].as_u64().unwrap() >= 8);
    assert!(v["machine"]["cpus"].as_u64().unwrap() >= 1);
    let workloads = v["workloads"].as_array().unwrap();
    assert_eq!(
        workloads.iter().map(|w| w["name"].as_str().unwrap()).collect::<Vec<_>>(),
        ["td3-rltools", "ppo"]
    );
    let mut before = peak_gflops;
    for w in workloads {
        assert!(w["steps"].as_u64().unwrap() >= 1000, "{w}");
        // Each workload's shares are of the higher of the peaks measured around it.
        assert_eq!(w["peak_before_gflops"].as_f64().unwrap(), before, "{w}");
        let after = w["peak_after_gflops"].as_f64().unwrap();
        assert!(after > 0.1, "{w}");
        assert_eq!(w["peak_gflops"].as_f64().unwrap(), before.max(after), "{w}");
        let peak_gflops = before.max(after);
        before = after;
        for part in ["training", "updates"] {
            let t = &w[part];
            let (flops, secs, gflops) =
                (t["flops"].as_f64().unwrap(), t["seconds"].as_f64().unwrap(), t["gflops"].as_f64().unwrap());
            assert!(flops > 1e6 && secs > 0.0, "{w}");
            assert!((gflops - flops / secs * 1e-9).abs() <= 1e-9 * gflops.max(1.0), "{w}");
            assert!((t["share_of_peak"].as_f64().unwrap() - gflops / peak_gflops).abs() < 1e-9, "{w}");
        }
        assert!(w["last_return"].as_f64().is_some(), "{w}");
    }

    let out = regulus(&["bench", "td3-fast"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("unknown workload `td3-fast`") && err.contains("td3-rltools"), "{err}");
}

/// `regulus bench --speedup`: one workload at one thread and at two, taking turns, ending
/// alike (same turns, work and last return), with the speed-up their times give and the
/// ceiling of two copies; and a clear error where there is nothing to compare.
#[test]
fn bench_speedup_compares_one_thread_with_n_in_one_process() {
    let out = regulus(&["bench", "--quick", "--threads", "2", "--speedup", "td3-rltools", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is JSON alone");
    let pairs = v["speedups"].as_array().unwrap();
    assert_eq!(pairs.len(), 1, "{v}");
    let p = &pairs[0];
    assert_eq!(p["same_results"], true, "{p}");
    let (one, two) = (&p["one_thread"], &p["threads"]);
    assert_eq!((one["threads"].as_u64(), two["threads"].as_u64()), (Some(1), Some(2)), "{p}");
    assert_eq!(one["training"]["flops"], two["training"]["flops"], "{p}");
    assert_eq!(one["last_return"], two["last_return"], "{p}");
    // Pendulum's episodes are 200 steps: 1000 steps are 5 of them, and the turn after the last.
    assert_eq!(p["turns"].as_u64(), Some(6), "{p}");
    let ratio = one["training"]["seconds"].as_f64().unwrap() / two["training"]["seconds"].as_f64().unwrap();
    assert!((p["speedup"].as_f64().unwrap() - ratio).abs() < 1e-9, "{p}");
    assert_eq!(p["speedup_by_fifth"].as_array().unwrap().len(), 5, "{p}");
    // Two one-thread copies computing together: the host's ceiling, with the split run's
    // share of it.
    let c = &p["ceiling"];
    assert_eq!((c["copies"].as_u64(), &c["same_results"]), (Some(2), &serde_json::json!(true)), "{c}");
    let (fixed, balanced) = (c["speedup"].as_f64().unwrap(), c["balanced"].as_f64().unwrap());
    assert!(fixed > 0.0 && fixed <= balanced + 1e-9, "{c}");
    assert!((c["share"].as_f64().unwrap() - p["speedup"].as_f64().unwrap() / balanced).abs() < 1e-9, "{c}");

    for (args, says) in [
        (&["bench", "--speedup", "td3-rltools"][..], "--threads 2"),
        (&["bench", "--speedup", "--threads", "2", "--peak-only"][..], "--peak-only"),
    ] {
        let out = regulus(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{args:?}: {err}");
    }
}

#[test]
fn solve_pomdp_gives_the_documented_keys_and_explains_mismatched_flags() {
    let out = regulus(&["solve", "--pomdp", "tiger", "--method", "pbvi", "--beliefs", "20", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is JSON alone");
    // The tiger's V(b0) (Kaelbling, Littman & Cassandra 1998; tools/make_pomdp_fixtures.py).
    assert!((v["value"].as_f64().unwrap() - 19.371).abs() < 0.01, "{v}");
    let vectors = v["alpha_vectors"].as_array().unwrap();
    assert_eq!(vectors.len(), v["actions"].as_array().unwrap().len());
    assert!(vectors.iter().all(|a| a.as_array().unwrap().len() == 2));
    assert!(v["bound"].as_f64().unwrap() < 1e-3 && v["states"][0] == "tiger-left", "{v}");
    for (args, says) in [
        (&["solve", "--pomdp", "tiger", "--method", "vi"][..], "solves MDPs"),
        (&["solve", "--method", "perseus"][..], "solves POMDPs"),
        (&["solve", "--pomdp", "tiger", "--method", "qmdp", "--beliefs", "5"][..], "pbvi or perseus"),
        (&["solve", "--pomdp", "missing.POMDP"][..], "could not read missing.POMDP"),
    ] {
        let out = regulus(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(stderr(&out).contains(says), "{args:?}: {}", stderr(&out));
    }
}

#[test]
fn the_gridworld_pomdp_is_written_in_cassandras_format_and_its_belief_policy_simulated() {
    let dir = temp_dir("gridworld-pomdp");
    let file = dir.join("gridworld.POMDP");
    let file_arg = file.to_str().unwrap();
    let out = regulus(&[
        "solve",
        "--pomdp",
        "gridworld",
        "--method",
        "qmdp",
        "--write-pomdp",
        file_arg,
        "--episodes",
        "300",
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // What was written solves to the same value.
    let again = regulus(&["solve", "--pomdp", file_arg, "--method", "qmdp", "--json"]);
    let w: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    assert_eq!(v["value"], w["value"]);
    // QMDP's V(b0) bounds what its belief policy earns; the policy reaches the +1 exit mostly.
    let sim = &v["simulation"];
    let (mean, ci) = (sim["mean_discounted_return"].as_f64().unwrap(), sim["ci95"].as_f64().unwrap());
    assert!(mean < v["value"].as_f64().unwrap() + ci && mean > 0.3, "{v}");
    assert_eq!(sim["episodes"], 300);

    // `simulate` runs a belief policy in the POMDP env, and refuses one on a plant.
    let out = regulus(&["simulate", "--env", "tiger", "--policy", "pbvi", "--steps", "50", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // Listening costs 1 and a right door pays 10: a belief policy ends well above −50.
    assert!(s["total_reward"].as_f64().unwrap() > 0.0 && s["steps"] == 50, "{s}");
    let out = regulus(&["simulate", "--env", "pendulum-balance", "--policy", "perseus"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("give a POMDP env"), "{}", stderr(&out));
}
