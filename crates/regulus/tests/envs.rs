//! Gymnasium semantics of the registered envs, their wrappers and the vector env.

use regulus::env::wrappers::{
    DiscretizeActions, NormalizeObservation, ObservationNoise, PotentialShaping, RewardTransform, TimeLimit,
};
use regulus::env::{make, make_with_config, registered, Action, Env, EnvError, ResetOptions, Space, VecEnv};

fn zero_action(env: &dyn Env) -> Vec<f64> {
    vec![0.0; env.action_space().dim()]
}

fn act<'a>(env: &dyn Env, a: &'a [f64]) -> Action<'a> {
    match env.action_space() {
        Space::Discrete { .. } => Action::Discrete(0),
        Space::Box { .. } => Action::Continuous(a),
    }
}

#[test]
fn every_registered_env_resets_and_steps_within_its_spaces() {
    for spec in registered() {
        let mut env = make(spec.id).unwrap();
        assert_eq!(env.max_episode_steps(), Some(spec.horizon), "{}", spec.id);
        let obs = env.reset(Some(1), &ResetOptions::default()).unwrap().0.to_vec();
        assert!(env.observation_space().contains(&obs), "{}: {obs:?}", spec.id);
        let a = zero_action(env.as_ref());
        let step = env.step(act(env.as_ref(), &a)).unwrap();
        assert!(step.reward.is_finite());
        assert_eq!(env.state().len(), env.state_names().len());
        assert_eq!(env.applied_action().len(), env.action_names().len());
    }
}

#[test]
fn same_seed_same_episode_and_different_seed_different_start() {
    let mut a = make("cartpole-balance").unwrap();
    let mut b = make("cartpole-balance").unwrap();
    let (oa, _) = a.reset(Some(7), &ResetOptions::default()).unwrap();
    let oa = oa.to_vec();
    let (ob, _) = b.reset(Some(7), &ResetOptions::default()).unwrap();
    assert_eq!(oa, ob.to_vec());
    for _ in 0..50 {
        let sa = a.step(Action::Continuous(&[0.3])).unwrap().obs.to_vec();
        let sb = b.step(Action::Continuous(&[0.3])).unwrap().obs.to_vec();
        assert_eq!(sa, sb);
    }
    let (oc, _) = b.reset(Some(8), &ResetOptions::default()).unwrap();
    assert_ne!(oa, oc.to_vec());
}

#[test]
fn balance_start_is_uniform_within_45_degrees() {
    let mut env = make("furuta-balance").unwrap();
    let mut extremes = (0.0f64, 0.0f64);
    for seed in 0..200 {
        env.reset(Some(seed), &ResetOptions::default()).unwrap();
        let theta = env.state()[2];
        assert!(theta.abs() <= std::f64::consts::FRAC_PI_4 + 1e-12);
        extremes = (extremes.0.min(theta), extremes.1.max(theta));
        assert_eq!(env.state()[0], 0.0);
    }
    assert!(extremes.0 < -0.7 && extremes.1 > 0.7, "{extremes:?}");
}

#[test]
fn angles_are_observed_as_sin_cos_pairs() {
    let mut env = make("cartpole-balance").unwrap();
    let (obs, _) = env.reset(None, &ResetOptions::from_state(vec![0.5, -0.25, 0.3, 2.0])).unwrap();
    let expected = [0.5, -0.25, 0.3f64.sin(), 0.3f64.cos(), 2.0];
    for (o, e) in obs.iter().zip(expected) {
        assert!((o - e).abs() < 1e-15);
    }
    let mut env = make("furuta-balance").unwrap();
    let (obs, _) = env.reset(None, &ResetOptions::from_state(vec![1.0, 0.1, -0.2, 0.3])).unwrap();
    assert_eq!(obs.len(), 6);
    assert!((obs[0] - 1f64.sin()).abs() < 1e-15 && (obs[4] - 0.2f64.cos()).abs() < 1e-15);
}

#[test]
fn actions_are_scaled_to_the_plant_limits_and_clipped() {
    let mut env = make("cartpole-balance").unwrap();
    env.reset(Some(0), &ResetOptions::default()).unwrap();
    env.step(Action::Continuous(&[0.5])).unwrap();
    assert_eq!(env.applied_action(), &[35.0]);
    env.step(Action::Continuous(&[3.0])).unwrap();
    assert_eq!(env.applied_action(), &[70.0]);
    env.step(Action::Continuous(&[-9.0])).unwrap();
    assert_eq!(env.applied_action(), &[-70.0]);
}

#[test]
fn reward_is_offset_minus_the_thesis_cost() {
    // Eq. 3.2 with offset 5: from rest at upright with u = 0 the plant stays put, L = 0.
    let mut env = make("cartpole-balance").unwrap();
    env.reset(None, &ResetOptions::from_state(vec![0.0; 4])).unwrap();
    let step = env.step(Action::Continuous(&[0.0])).unwrap();
    assert!((step.reward - 5.0).abs() < 1e-12);
    // Pendulum (eq. 3.1, offset 0) held at θ: after one step from rest the cost is known.
    let mut env = make("pendulum-balance").unwrap();
    env.reset(None, &ResetOptions::from_state(vec![0.0, 0.0])).unwrap();
    let step = env.step(Action::Continuous(&[1.0])).unwrap();
    let (reward, cost) = (step.reward, step.info.cost);
    let s = env.state().to_vec();
    let expected = s[0] * s[0] + 0.2 * s[1] * s[1] + 0.1 * 25.0;
    assert!((cost - expected).abs() < 1e-12 && (reward + expected).abs() < 1e-12);
}

#[test]
fn swingup_cost_wraps_the_angle_so_hanging_costs_pi_squared() {
    let mut env = make("pendulum-swingup").unwrap();
    env.reset(None, &ResetOptions::from_state(vec![std::f64::consts::PI, 0.0])).unwrap();
    let step = env.step(Action::Continuous(&[0.0])).unwrap();
    // One step from the (stable) hanging rest stays there.
    assert!((step.info.cost - std::f64::consts::PI.powi(2)).abs() < 1e-9);
    let (obs, _) = env.reset(Some(3), &ResetOptions::default()).unwrap();
    assert!(obs[1] < -0.99, "starts hanging: cos θ ≈ −1");
}

#[test]
fn furuta_swingup_stops_the_arm_at_170_degrees_and_pays_for_hanging() {
    use std::f64::consts::PI;
    let mut env = make("furuta-swingup").unwrap();
    // Hanging at rest: reward = offset 100 − 10π² > 0, so ending an episode early never pays.
    env.reset(None, &ResetOptions::from_state(vec![0.0, 0.0, PI, 0.0])).unwrap();
    let step = env.step(Action::Continuous(&[0.0])).unwrap();
    assert!((step.info.cost - 10.0 * PI * PI).abs() < 1e-6, "{}", step.info.cost);
    assert!((step.reward - (100.0 - step.info.cost)).abs() < 1e-9 && step.reward > 0.0);
    assert!(!step.terminated);
    // The arm driven past +170° meets its stop: terminated, not truncated; 165° is still free.
    for (phi, stops) in [(165.0f64, false), (171.0, true), (-171.0, true)] {
        env.reset(None, &ResetOptions::from_state(vec![phi.to_radians(), 0.0, PI, 0.0])).unwrap();
        let step = env.step(Action::Continuous(&[0.0])).unwrap();
        assert_eq!(step.terminated, stops, "φ = {phi}°");
        assert!(!step.truncated);
    }
}

#[test]
fn termination_and_truncation_are_distinct() {
    // The cart leaves its 5 m track: terminated, not truncated.
    let mut env = make("cartpole-balance").unwrap();
    env.reset(None, &ResetOptions::from_state(vec![4.99, 2.0, 0.0, 0.0])).unwrap();
    let step = env.step(Action::Continuous(&[0.0])).unwrap();
    assert!(step.terminated && !step.truncated);
    // The pole falls past 90°.
    env.reset(None, &ResetOptions::from_state(vec![0.0, 0.0, 1.5, 3.0])).unwrap();
    let mut fell = false;
    for _ in 0..20 {
        let s = env.step(Action::Continuous(&[0.0])).unwrap();
        if s.terminated {
            fell = true;
            break;
        }
    }
    assert!(fell);
    // The pendulum never terminates; it is truncated at exactly its horizon of 100 steps.
    let mut env = make("pendulum-balance").unwrap();
    env.reset(Some(0), &ResetOptions::default()).unwrap();
    for k in 1..=100 {
        let s = env.step(Action::Continuous(&[0.0])).unwrap();
        assert!(!s.terminated);
        assert_eq!(s.truncated, k == 100, "step {k}");
    }
}

#[test]
fn bad_input_gets_clear_errors() {
    let err = make("cartpole").err().unwrap();
    let msg = err.to_string();
    assert!(msg.contains("cartpole-balance") && msg.contains("CartPole-v1"), "{msg}");
    let mut env = make("cartpole-balance").unwrap();
    assert!(matches!(env.step(Action::Continuous(&[0.0])), Err(EnvError::NotReset)));
    let err = env.reset(None, &ResetOptions::from_state(vec![0.0; 3])).unwrap_err();
    assert!(err.to_string().contains("x, x_dot, theta, theta_dot"), "{err}");
    env.reset(Some(0), &ResetOptions::default()).unwrap();
    assert!(matches!(env.step(Action::Continuous(&[f64::NAN])), Err(EnvError::InvalidAction(_))));
    assert!(matches!(env.step(Action::Continuous(&[f64::INFINITY])), Err(EnvError::InvalidAction(_))));
    assert!(matches!(env.step(Action::Continuous(&[0.0, 1.0])), Err(EnvError::InvalidAction(_))));
    let err = make_with_config("pendulum-balance", "[plant]\nmas = 2.0").err().unwrap();
    assert!(err.to_string().contains("mas"), "{err}");
    let err = make_with_config("pendulum-balance", "[plant]\nmass = -2.0").err().unwrap();
    assert!(err.to_string().contains("mass"), "{err}");
    let err = make_with_config("pendulum-balance", "[task]\nq = [1.0]").err().unwrap();
    assert!(err.to_string().contains("task.q"), "{err}");
    let err = make_with_config("pendulum-balance", "dt = -0.1").err().unwrap();
    assert!(err.to_string().contains("dt"), "{err}");
    assert!(make_with_config("CartPole-v1", "dt = 0.1").is_err());
}

#[test]
fn config_overrides_apply() {
    let cfg = "dt = 0.05\nintegrator = { method = \"rk4\", substeps = 2 }\n[plant]\nmass = 2.0\n[task]\nhorizon = 7\noffset = 1.5";
    let mut env = make_with_config("pendulum-balance", cfg).unwrap();
    assert_eq!(env.dt(), 0.05);
    assert_eq!(env.max_episode_steps(), Some(7));
    env.reset(None, &ResetOptions::from_state(vec![0.0, 0.0])).unwrap();
    let s = env.step(Action::Continuous(&[0.0])).unwrap();
    assert!((s.reward - 1.5).abs() < 1e-12);
}

#[test]
fn time_limit_reward_transform_and_shaping() {
    let base = make("pendulum-balance").unwrap();
    let mut env = RewardTransform::new(Box::new(TimeLimit::new(base, 3).unwrap()), 10.0, 0.5).unwrap();
    env.reset(None, &ResetOptions::from_state(vec![0.0, 0.0])).unwrap();
    let s1 = env.step(Action::Continuous(&[0.0])).unwrap();
    assert!((s1.reward - 5.0).abs() < 1e-12);
    env.step(Action::Continuous(&[0.0])).unwrap();
    assert!(env.step(Action::Continuous(&[0.0])).unwrap().truncated);

    // Shaping with Φ = θ̇ adds γΦ(s′) − Φ(s); over an episode the sum telescopes.
    let gamma = 1.0;
    let mut shaped =
        PotentialShaping::new(make("pendulum-balance").unwrap(), Box::new(|s: &[f64]| s[1]), gamma).unwrap();
    let mut plain = make("pendulum-balance").unwrap();
    let start = ResetOptions::from_state(vec![0.3, 0.0]);
    shaped.reset(None, &start).unwrap();
    plain.reset(None, &start).unwrap();
    let (mut sum_shaped, mut sum_plain) = (0.0, 0.0);
    for _ in 0..100 {
        sum_shaped += shaped.step(Action::Continuous(&[0.1])).unwrap().reward;
        sum_plain += plain.step(Action::Continuous(&[0.1])).unwrap().reward;
    }
    let final_phi = plain.state()[1];
    assert!((sum_shaped - (sum_plain + final_phi - 0.0)).abs() < 1e-9);
}

#[test]
fn discretized_actions_are_evenly_spaced() {
    // The thesis's pendulum DQN: 21 actions of 0.5 N·m over ±5 N·m.
    let mut env = DiscretizeActions::new(make("pendulum-balance").unwrap(), 21).unwrap();
    assert_eq!(env.action_space(), &Space::Discrete { n: 21 });
    assert_eq!(env.continuous_action(0), vec![-1.0]);
    assert_eq!(env.continuous_action(10), vec![0.0]);
    env.reset(Some(0), &ResetOptions::default()).unwrap();
    env.step(Action::Discrete(11)).unwrap();
    assert!((env.applied_action()[0] - 0.5).abs() < 1e-12);
    assert!(env.step(Action::Discrete(21)).is_err());
    assert!(DiscretizeActions::new(make("CartPole-v1").unwrap(), 3).is_err());
}

#[test]
fn observation_noise_is_seeded_and_zero_mean() {
    let run = |seed| {
        let mut env = ObservationNoise::new(make("pendulum-balance").unwrap(), &[0.1]).unwrap();
        let (obs, _) = env.reset(Some(seed), &ResetOptions::from_state(vec![0.0, 0.0])).unwrap();
        obs.to_vec()
    };
    assert_eq!(run(1), run(1));
    assert_ne!(run(1), run(2));
    let mut env = ObservationNoise::new(make("pendulum-balance").unwrap(), &[0.1]).unwrap();
    let mut mean = 0.0;
    let n = 2000;
    for seed in 0..n {
        let (obs, _) = env.reset(Some(seed), &ResetOptions::from_state(vec![0.0, 0.0])).unwrap();
        mean += obs[2] / n as f64; // θ̇ = 0 exactly
    }
    assert!(mean.abs() < 0.01, "mean noise {mean}");
    assert!(ObservationNoise::new(make("pendulum-balance").unwrap(), &[0.1, 0.2]).is_err());
    assert!(ObservationNoise::new(make("pendulum-balance").unwrap(), &[-1.0]).is_err());
}

#[test]
fn running_normalization_centres_observations() {
    let mut env = NormalizeObservation::new(make("cartpole-balance").unwrap());
    for seed in 0..30 {
        env.reset(Some(seed), &ResetOptions::default()).unwrap();
        for _ in 0..20 {
            if env.step(Action::Continuous(&[0.2])).unwrap().terminated {
                break;
            }
        }
    }
    let (mean, var) = env.statistics();
    assert!(var.iter().all(|v| *v > 0.0));
    // cos θ of a pole within ±45° averages well above 0.7.
    assert!(mean[3] > 0.7, "{mean:?}");
}

#[test]
fn vector_env_autoresets_in_the_same_step() {
    let envs = (0..3).map(|_| make("cartpole-balance").unwrap()).collect();
    let mut venv = VecEnv::new(envs).unwrap();
    venv.reset(Some(10)).unwrap();
    // Copy i was seeded with 10 + i: the same start as a single env reset with that seed.
    let mut single = make("cartpole-balance").unwrap();
    let (o, _) = single.reset(Some(12), &ResetOptions::default()).unwrap();
    assert_eq!(&venv.envs()[2].observation().to_vec(), &o.to_vec());
    let actions = [Action::Continuous(&[1.0]), Action::Continuous(&[1.0]), Action::Continuous(&[-1.0])];
    let mut ended = false;
    for _ in 0..400 {
        let step = venv.step(&actions).unwrap();
        if step.terminated[0] || step.truncated[0] {
            let row0 = step.observations[0..5].to_vec();
            let final_obs = venv.final_observation(0).unwrap().to_vec();
            assert_ne!(row0, final_obs, "row 0 holds the new episode's first observation");
            // The new episode starts within the 45° start distribution.
            assert!(row0[3] > std::f64::consts::FRAC_PI_4.cos() - 1e-12);
            ended = true;
            break;
        }
        assert!(venv.final_observation(0).is_none());
    }
    assert!(ended, "full force must end an episode");
    assert!(venv.step(&actions[..2]).is_err());
}
