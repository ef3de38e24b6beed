//! The sensor model of the plant envs (`[measurement]`) and frame stacking (`frame_stack`).

use regulus::env::{make_with_config, Action, Env, EnvError, ResetOptions, Space};
use std::f64::consts::PI;

fn sensor(measure: &str, noise: &str, extra: &str) -> String {
    format!("{extra}\n[measurement]\nmeasure = [{measure}]\nnoise_std = [{noise}]\n")
}

fn step_zero(env: &mut dyn Env) -> Vec<f64> {
    env.step(Action::Continuous(&[0.0])).unwrap().obs.to_vec()
}

#[test]
fn a_noiseless_sensor_reads_the_measured_states_with_angles_modulo_a_turn() {
    let mut env = make_with_config("cartpole-balance", &sensor("\"theta\", \"x\"", "0", "")).unwrap();
    assert_eq!(env.observation_space().dim(), 2);
    let x0 = vec![0.3, -1.0, 2.0 * PI + 0.2, 0.5];
    let (obs, _) = env.reset(Some(0), &ResetOptions::from_state(x0)).unwrap();
    assert!((obs[0] - 0.2).abs() < 1e-12, "θ read modulo a turn: {obs:?}");
    assert_eq!(obs[1], 0.3);
    let obs = step_zero(env.as_mut());
    let state = env.state();
    assert!((obs[0] - (state[2] - 2.0 * PI)).abs() < 1e-12 && obs[1] == state[0]);
    let model = env.measurement().expect("the env reports its sensor");
    assert_eq!((model.states.clone(), model.angles.clone()), (vec![2, 0], vec![true, false]));
}

#[test]
fn sensor_noise_has_the_configured_bias_and_spread_and_repeats_with_the_seed() {
    let config = "[measurement]\nmeasure = [\"x\", \"theta\"]\nnoise_std = [0.05, 0.01]\nbias = [0.1, 0.0]\n";
    let mut env = make_with_config("cartpole-balance", config).unwrap();
    let n = 4000;
    let (mut sum, mut sq) = ([0.0; 2], [0.0; 2]);
    for seed in 0..n {
        let (obs, _) = env.reset(Some(seed), &ResetOptions::from_state(vec![0.0; 4])).unwrap();
        for k in 0..2 {
            sum[k] += obs[k];
            sq[k] += obs[k] * obs[k];
        }
    }
    let nf = n as f64;
    for (k, (bias, sd)) in [(0.1, 0.05), (0.0, 0.01)].into_iter().enumerate() {
        let mean = sum[k] / nf;
        let var = sq[k] / nf - mean * mean;
        // Four standard errors of the mean and of the variance (normal: var·√(2/n)).
        assert!((mean - bias).abs() < 4.0 * sd / nf.sqrt(), "reading {k}: mean {mean}");
        assert!((var - sd * sd).abs() < 4.0 * sd * sd * (2.0 / nf).sqrt(), "reading {k}: variance {var}");
    }
    let run = |seed| {
        let mut env = make_with_config("cartpole-balance", config).unwrap();
        let mut obs = env.reset(Some(seed), &ResetOptions::default()).unwrap().0.to_vec();
        for _ in 0..5 {
            obs.extend(step_zero(env.as_mut()));
        }
        obs
    };
    assert_eq!(run(3), run(3));
    assert_ne!(run(3), run(4));
}

#[test]
fn the_reward_and_the_raw_state_do_not_see_the_sensor() {
    let mut plain = make_with_config("furuta-balance", "").unwrap();
    let mut sensed = make_with_config("furuta-balance", &sensor("\"phi\", \"theta\"", "0.1", "")).unwrap();
    plain.reset(Some(5), &ResetOptions::default()).unwrap();
    sensed.reset(Some(5), &ResetOptions::default()).unwrap();
    for _ in 0..20 {
        let a = plain.step(Action::Continuous(&[0.3])).unwrap().reward;
        let b = sensed.step(Action::Continuous(&[0.3])).unwrap().reward;
        assert_eq!(a, b);
        assert_eq!(plain.state(), sensed.state());
    }
}

#[test]
fn frame_stack_keeps_the_last_k_readings_oldest_first_padded_with_the_reset() {
    let mut env =
        make_with_config("cartpole-balance", &sensor("\"x\", \"theta\"", "0", "frame_stack = 3")).unwrap();
    assert_eq!(env.observation_space().dim(), 6);
    let (obs, _) = env.reset(Some(0), &ResetOptions::from_state(vec![0.0, 1.0, 0.1, 0.0])).unwrap();
    let first = obs[..2].to_vec();
    assert_eq!(obs, [first.clone(), first.clone(), first.clone()].concat());
    let second = step_zero(env.as_mut());
    assert_eq!(second[..4], [first.clone(), first.clone()].concat()[..]);
    let reading = [env.state()[0], env.state()[2]];
    assert_eq!(second[4..], reading[..]);
    let third = step_zero(env.as_mut());
    assert_eq!(third[..2], first[..]);
    assert_eq!(third[2..4], reading[..]);
    assert_eq!(env.measurement().map(|m| m.latest(&third).to_vec()), Some(third[4..].to_vec()));
    // Without a sensor it stacks the full observation: (x, ẋ, sin θ, cos θ, θ̇) per frame.
    let full = make_with_config("cartpole-balance", "frame_stack = 2").unwrap();
    assert_eq!(full.observation_space().dim(), 10);
    let Space::Box { low, .. } = full.observation_space() else { panic!("a box") };
    assert_eq!(low[2], -1.0);
    assert_eq!(low[7], -1.0);
}

#[test]
fn a_wrong_sensor_is_a_config_error_that_names_the_problem() {
    let error = |id: &str, config: &str| match make_with_config(id, config) {
        Err(EnvError::InvalidConfig(m)) => m,
        Err(other) => panic!("{other}"),
        Ok(_) => panic!("{config} was accepted"),
    };
    let m = error("cartpole-balance", &sensor("\"alpha\"", "0", ""));
    assert!(m.contains("no state `alpha`") && m.contains("x, x_dot, theta, theta_dot"), "{m}");
    assert!(error("cartpole-balance", &sensor("\"x\", \"x\"", "0", "")).contains("twice"));
    assert!(error("cartpole-balance", &sensor("", "0", "")).contains("empty"));
    assert!(
        error("cartpole-balance", &sensor("\"x\", \"theta\"", "0.1, 0.1, 0.1", "")).contains("give 1 or 2")
    );
    assert!(error("cartpole-balance", &sensor("\"x\"", "-0.1", "")).contains("≥ 0"));
    assert!(error("cartpole-balance", &sensor("\"x\"", "0", "frame_stack = 0")).contains("at least 1"));
    assert!(error("cartpole-balance", "[measurement]\nmeasure = [\"x\"]\nnoise = 0.1\n").contains("noise"));
    assert!(error("CartPole-v1", &sensor("\"x\"", "0", "")).contains("takes no config"));
}
