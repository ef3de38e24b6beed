//! `Pendulum-v1` and `CartPole-v1` replay Gymnasium's own trajectories (fixtures made by
//! `tools/make_gym_fixtures.py` with gymnasium installed) to 1e-6.

use regulus::env::{make, Action, ResetOptions};
use serde_json::Value;
use std::path::PathBuf;

fn fixtures() -> Vec<Value> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/gym");
    let mut files: Vec<_> =
        std::fs::read_dir(&dir).expect("fixture dir").map(|e| e.unwrap().path()).collect();
    files.sort();
    files.iter().map(|p| serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()).collect()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

#[test]
fn ports_replay_gymnasium_trajectories() {
    let cases = fixtures();
    assert!(cases.len() >= 8, "expected the 8 committed fixtures");
    let mut checked_truncation = 0;
    let mut checked_termination = 0;
    for case in &cases {
        let id = case["env"].as_str().unwrap();
        let mut env = make(id).unwrap();
        env.reset(Some(0), &ResetOptions::from_state(floats(&case["initial_state"]))).unwrap();
        for (k, row) in case["steps"].as_array().unwrap().iter().enumerate() {
            let a = row["action"].as_f64().unwrap();
            let continuous = [a];
            let action = if id == "CartPole-v1" {
                Action::Discrete(a as usize)
            } else {
                Action::Continuous(&continuous)
            };
            let step = env.step(action).unwrap();
            let (reward, terminated, truncated) = (step.reward, step.terminated, step.truncated);
            let obs = step.obs.to_vec();
            // A balanced cart-pole is open-loop unstable: a one-ulp difference between NumPy's
            // and libm's sin/cos grows ~10× every 25 steps, reaching 1e-6 near step 430
            // (Python's own `math.sin` replays the fixture no better). States are compared
            // over the first 400 steps; rewards and episode ends over all of them.
            if k >= 400 {
                continue_flags(id, k, row, reward, terminated, truncated);
                checked_truncation += truncated as usize;
                continue;
            }
            for (ours, theirs) in env.state().iter().zip(floats(&row["state"])) {
                assert!((ours - theirs).abs() < 1e-6, "{id} step {k}: state {ours} vs {theirs}");
            }
            // Gymnasium's observations are float32.
            for (ours, theirs) in obs.iter().zip(floats(&row["obs"])) {
                assert!(
                    (ours - theirs).abs() < 1e-5 * theirs.abs().max(1.0),
                    "{id} step {k}: obs {ours} vs {theirs}"
                );
            }
            continue_flags(id, k, row, reward, terminated, truncated);
            checked_truncation += truncated as usize;
            checked_termination += terminated as usize;
        }
    }
    assert!(checked_truncation >= 2 && checked_termination >= 2, "fixtures must exercise both episode ends");
}

fn continue_flags(id: &str, k: usize, row: &Value, reward: f64, terminated: bool, truncated: bool) {
    assert!((reward - row["reward"].as_f64().unwrap()).abs() < 1e-6, "{id} step {k}: reward");
    assert_eq!(terminated, row["terminated"].as_bool().unwrap(), "{id} step {k}: terminated");
    assert_eq!(truncated, row["truncated"].as_bool().unwrap(), "{id} step {k}: truncated");
}

#[test]
fn cartpole_v1_pays_nothing_after_termination() {
    let mut env = make("CartPole-v1").unwrap();
    env.reset(Some(0), &ResetOptions::from_state(vec![2.39, 1.0, 0.0, 0.0])).unwrap();
    let first = env.step(Action::Discrete(1)).unwrap();
    assert!(first.terminated);
    assert_eq!(first.reward, 1.0);
    let after = env.step(Action::Discrete(1)).unwrap();
    assert_eq!(after.reward, 0.0);
}

#[test]
fn ports_reject_wrong_action_kinds() {
    let mut env = make("CartPole-v1").unwrap();
    env.reset(Some(0), &ResetOptions::default()).unwrap();
    assert!(env.step(Action::Continuous(&[1.0])).is_err());
    assert!(env.step(Action::Discrete(2)).is_err());
    let mut env = make("Pendulum-v1").unwrap();
    env.reset(Some(0), &ResetOptions::default()).unwrap();
    assert!(env.step(Action::Continuous(&[f64::NAN])).is_err());
    assert!(env.step(Action::Discrete(0)).is_err());
}

#[test]
fn gymnasium_start_distributions() {
    let mut env = make("CartPole-v1").unwrap();
    for seed in 0..50 {
        let (obs, _) = env.reset(Some(seed), &ResetOptions::default()).unwrap();
        assert!(obs.iter().all(|v| v.abs() <= 0.05));
    }
    let mut env = make("Pendulum-v1").unwrap();
    let mut spread: f64 = 0.0;
    for seed in 0..50 {
        env.reset(Some(seed), &ResetOptions::default()).unwrap();
        let s = env.state();
        assert!(s[0].abs() <= std::f64::consts::PI && s[1].abs() <= 1.0);
        spread = spread.max(s[0].abs());
    }
    assert!(spread > 2.5, "θ should cover most of (−π, π)");
}
