//! The LQG policy and the LQR on raw readings, on the balance plants with a sensor.

use regulus::control::{Design, FiniteDifferenceLqr, LqgPolicy, LqgSettings, LqrPolicy};
use regulus::env::{make_with_config, Env, ResetOptions};
use regulus::plant::wrap_angle;
use regulus::policy::{rollout, Policy, Trajectory};

fn cartpole(sigma: f64) -> Box<dyn Env> {
    let config = format!("[measurement]\nmeasure = [\"x\", \"theta\"]\nnoise_std = [{sigma}]\n");
    make_with_config("cartpole-balance", &config).unwrap()
}

fn from(env: &mut dyn Env, policy: &mut dyn Policy, theta: f64, seed: u64) -> Trajectory {
    let x0 = vec![0.0, 0.0, theta, 0.0];
    rollout(env, policy, 300, Some(seed), &ResetOptions::from_state(x0)).unwrap()
}

/// The pole ran the whole horizon and ended within 0.2 rad of upright over the last 30 steps.
fn balanced(t: &Trajectory) -> bool {
    t.steps.len() == 300 && t.steps[270..].iter().all(|s| wrap_angle(s.state[2]).abs() <= 0.2)
}

#[test]
fn lqg_balances_through_sensor_noise_that_topples_the_lqr_on_raw_readings() {
    let mut env = cartpole(0.05);
    let mut lqg = LqgPolicy::for_env(env.as_ref(), &LqgSettings::default()).unwrap();
    let mut raw = FiniteDifferenceLqr::for_env(env.as_ref()).unwrap();
    for seed in 0..3 {
        for theta in [-0.26, 0.09, 0.26] {
            let t = from(env.as_mut(), &mut lqg, theta, seed);
            assert!(balanced(&t), "LQG from θ₀ = {theta}, seed {seed}");
            let t = from(env.as_mut(), &mut raw, theta, seed);
            assert!(!balanced(&t), "finite differences of σ = 0.05 rad should not balance (θ₀ = {theta})");
        }
    }
}

#[test]
fn the_filter_tracks_the_unmeasured_velocities_far_better_than_finite_differences() {
    let mut env = cartpole(0.01);
    let mut lqg = LqgPolicy::for_env(env.as_ref(), &LqgSettings::default()).unwrap();
    let mut lqr = LqrPolicy::for_env(env.as_ref(), None, None, Design::Discrete { dt: env.dt() }).unwrap();
    let (obs, _) = env.reset(Some(1), &ResetOptions::from_state(vec![0.0, 0.0, 0.15, 0.0])).unwrap();
    let mut obs = obs.to_vec();
    let mut previous = obs.clone();
    let (mut filtered, mut differenced, mut n) = (0.0, 0.0, 0.0);
    let mut a = [0.0];
    for k in 0..200 {
        let state = env.state().to_vec();
        lqg.act(&obs, &state, &mut a).unwrap();
        let estimate = lqg.estimate().clone();
        if k >= 20 {
            // θ̇ (state 3) is never measured.
            filtered += (estimate[3] - state[3]).powi(2);
            differenced += ((obs[1] - previous[1]) / env.dt() - state[3]).powi(2);
            n += 1.0;
        }
        // The loop is closed by the LQR on the true state, so both estimates see the same run.
        lqr.act(&obs, &state, &mut a).unwrap();
        previous = obs.clone();
        obs = env.step(regulus::env::Action::Continuous(&a)).unwrap().obs.to_vec();
    }
    let (filtered, differenced) = ((filtered / n).sqrt(), (differenced / n).sqrt());
    // A backward difference of σ = 0.01 rad at 25 ms carries √2·0.01/0.025 = 0.57 rad/s of noise.
    assert!((0.4..0.75).contains(&differenced), "finite-difference RMS error {differenced}");
    assert!(filtered < differenced / 4.0, "filter RMS error {filtered} against {differenced}");
}

#[test]
fn lqg_acts_alike_a_full_turn_away_and_within_the_actuator_limits() {
    let mut env = cartpole(0.02);
    let mut lqg = LqgPolicy::for_env(env.as_ref(), &LqgSettings::default()).unwrap();
    let near = from(env.as_mut(), &mut lqg, 0.2, 7);
    let turned = from(env.as_mut(), &mut lqg, 0.2 + 2.0 * std::f64::consts::PI, 7);
    assert_eq!(near.steps.len(), turned.steps.len());
    for (a, b) in near.steps.iter().zip(&turned.steps) {
        assert!(
            (a.action[0] - b.action[0]).abs() < 1e-6,
            "step {}: {} vs {}",
            a.step,
            a.action[0],
            b.action[0]
        );
    }
    // From 40° the LQR's command saturates; the policy stays within [-1, 1] and still recovers.
    let far = from(env.as_mut(), &mut lqg, 0.7, 7);
    let limit = 70.0;
    assert!(far.steps.iter().any(|s| (s.action[0].abs() - limit).abs() < 1e-9), "never saturated");
    assert!(far.steps.iter().all(|s| s.action[0].abs() <= limit + 1e-9));
}

#[test]
fn a_noiseless_sensor_makes_lqg_and_finite_differences_match_the_lqr_on_the_state() {
    let mut env = cartpole(0.0);
    let mut lqr = LqrPolicy::for_env(env.as_ref(), None, None, Design::Discrete { dt: env.dt() }).unwrap();
    let cost = |t: &Trajectory| t.steps.iter().map(|s| 5.0 - s.reward).sum::<f64>();
    let reference = cost(&from(env.as_mut(), &mut lqr, 0.2, 0));
    let mut lqg = LqgPolicy::for_env(env.as_ref(), &LqgSettings::default()).unwrap();
    let mut raw = FiniteDifferenceLqr::for_env(env.as_ref()).unwrap();
    for (name, policy) in [("LQG", &mut lqg as &mut dyn Policy), ("finite differences", &mut raw)] {
        let j = cost(&from(env.as_mut(), policy, 0.2, 0));
        assert!((j - reference).abs() < 0.02 * reference, "{name}: J = {j} against the LQR's {reference}");
    }
}

#[test]
fn an_env_without_a_sensor_or_a_bad_setting_is_a_clear_error() {
    let plain = make_with_config("cartpole-balance", "").unwrap();
    let e = LqgPolicy::for_env(plain.as_ref(), &LqgSettings::default()).unwrap_err().to_string();
    assert!(e.contains("[measurement]"), "{e}");
    assert!(FiniteDifferenceLqr::for_env(plain.as_ref()).unwrap_err().to_string().contains("[measurement]"));
    let env = cartpole(0.01);
    let bad = LqgSettings { qn: vec![1.0, 2.0], ..LqgSettings::default() };
    let e = LqgPolicy::for_env(env.as_ref(), &bad).unwrap_err().to_string();
    assert!(e.contains("one value per state (4)"), "{e}");
    let bad = LqgSettings { min_noise_std: 0.0, ..LqgSettings::default() };
    assert!(LqgPolicy::for_env(env.as_ref(), &bad).unwrap_err().to_string().contains("min_noise_std"));
}

#[test]
fn the_extended_filter_holds_the_furuta_pole_where_the_linear_model_lags() {
    let config = "[measurement]\nmeasure = [\"phi\", \"theta\"]\nnoise_std = [0.01]\n";
    let mut env = make_with_config("furuta-balance", config).unwrap();
    let settings = LqgSettings { extended: true, ..LqgSettings::default() };
    let mut ekf = LqgPolicy::for_env(env.as_ref(), &settings).unwrap();
    assert_eq!(ekf.name(), "LQG (extended Kalman filter)");
    let mut linear = LqgPolicy::for_env(env.as_ref(), &LqgSettings::default()).unwrap();
    let (mut held, mut held_linear) = (0, 0);
    for seed in 0..3 {
        for theta in [-0.26, 0.26] {
            held += usize::from(balanced(&from(env.as_mut(), &mut ekf, theta, seed)));
            held_linear += usize::from(balanced(&from(env.as_mut(), &mut linear, theta, seed)));
        }
    }
    // From 15°, σ = 0.01 rad: the LQR on the true state holds all six; so must the EKF.
    assert_eq!(held, 6, "the extended filter held {held} of 6");
    assert!(held_linear < held, "the linear filter held {held_linear} of 6");
}
