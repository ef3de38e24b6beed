//! Linearization, LQR design and the hybrid controller, checked against SciPy fixtures
//! (`tools/make_riccati_fixtures.py`) and in the nonlinear simulation.

#[path = "common/fixture_matrix.rs"]
mod fixture_matrix;
use fixture_matrix::matrix;
use nalgebra::DMatrix;
use regulus::control::{linearize, Design, HybridPolicy, LinearityFactor, Lqr, LqrError, LqrPolicy};
use regulus::env::{make, make_with_config, Env, EnvError, ResetOptions};
use regulus::policy::{rollout, Policy, ZeroPolicy};
use serde_json::Value;
use std::path::PathBuf;

fn fixtures() -> Value {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/riccati/balance.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn rel_err(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

const CASES: [(&str, &str); 3] = [
    ("pendulum_balance", "pendulum-balance"),
    ("cartpole_balance", "cartpole-balance"),
    ("furuta_balance", "furuta-balance"),
];

#[test]
fn linearizations_and_zero_order_hold_match_the_fixtures() {
    let fx = fixtures();
    for (key, id) in CASES {
        let env = make(id).unwrap();
        let plant = env.plant().unwrap();
        let lin = linearize(plant, &plant.upright());
        let c = &fx[key]["continuous"];
        // Central differences: ~1e-10 relative, far below any modelling error.
        assert!(rel_err(&lin.a, &matrix(&c["a"])) < 1e-8, "{id} A:\n{}", lin.a);
        assert!(rel_err(&lin.b, &matrix(&c["b"])) < 1e-8, "{id} B");
        let d = &fx[key]["discrete"];
        let disc = lin.discretize(d["dt"].as_f64().unwrap());
        assert!(rel_err(&disc.a, &matrix(&d["a"])) < 1e-8, "{id} A_d");
        assert!(rel_err(&disc.b, &matrix(&d["b"])) < 1e-7, "{id} B_d");
    }
}

#[test]
fn gains_match_scipy_for_the_three_balance_plants() {
    let fx = fixtures();
    for (key, id) in CASES {
        let env = make(id).unwrap();
        let cont = Lqr::for_env(env.as_ref(), None, None, Design::Continuous).unwrap();
        let c = &fx[key]["continuous"];
        assert!(rel_err(&cont.solution.p, &matrix(&c["p"])) < 1e-6, "{id} P");
        assert!(rel_err(&cont.k, &matrix(&c["k"])) < 1e-6, "{id} K = {}", cont.k);
        assert!(cont.is_stable());
        let d = &fx[key]["discrete"];
        let disc = Lqr::for_env(env.as_ref(), None, None, Design::Discrete { dt: d["dt"].as_f64().unwrap() })
            .unwrap();
        assert!(rel_err(&disc.solution.p, &matrix(&d["p"])) < 1e-6, "{id} P_d");
        assert!(rel_err(&disc.k, &matrix(&d["k"])) < 1e-6, "{id} K_d = {}", disc.k);
        assert!(disc.is_stable());
    }
}

#[test]
fn pendulum_discrete_gain_is_the_thesis_matlab_gain() {
    // Thesis §3.3.1: K = [−19.3141, 6.2241] (signs follow its angle convention).
    let env = make("pendulum-balance").unwrap();
    let lqr = Lqr::for_env(env.as_ref(), None, None, Design::Discrete { dt: 0.025 }).unwrap();
    assert!((lqr.k[(0, 0)].abs() - 19.3141).abs() < 1e-4, "K = {}", lqr.k);
    assert!((lqr.k[(0, 1)].abs() - 6.2241).abs() < 1e-4, "K = {}", lqr.k);
}

fn settle(id: &str, policy: &mut dyn Policy, theta0: f64) -> (Vec<f64>, bool) {
    let mut env = make_with_config(id, "[task]\nhorizon = 400").unwrap();
    let n = env.plant().unwrap().state_dim();
    let mut x0 = vec![0.0; n];
    x0[n - 2] = theta0;
    let traj = rollout(env.as_mut(), policy, 400, Some(0), &ResetOptions::from_state(x0)).unwrap();
    let last = traj.steps.last().unwrap();
    (last.state.clone(), traj.steps.iter().any(|s| s.terminated))
}

#[test]
fn lqr_brings_every_plant_back_upright_from_10_degrees() {
    for (_, id) in CASES {
        let env = make(id).unwrap();
        let continuous = Lqr::for_env(env.as_ref(), None, None, Design::Continuous).unwrap();
        // The continuous Furuta design is unstable when sampled at the env's 25 ms (see
        // `Lqr::sampled_spectral_radius`); the discrete design is the one to use there.
        let sampled_stable = continuous.sampled_spectral_radius(env.dt()) < 1.0;
        assert_eq!(sampled_stable, id != "furuta-balance", "{id}");
        let designs: &[Design] = if sampled_stable {
            &[Design::Continuous, Design::Discrete { dt: 0.025 }]
        } else {
            &[Design::Discrete { dt: 0.025 }]
        };
        for &design in designs {
            let env = make(id).unwrap();
            let mut policy = LqrPolicy::for_env(env.as_ref(), None, None, design).unwrap();
            let (x, terminated) = settle(id, &mut policy, 10f64.to_radians());
            assert!(!terminated, "{id} {design:?} terminated");
            assert!(x.iter().all(|v| v.abs() < 1e-3), "{id} {design:?}: final state {x:?}");
        }
    }
}

#[test]
fn continuous_furuta_design_sampled_at_25ms_is_unstable_in_simulation_too() {
    let env = make("furuta-balance").unwrap();
    let mut policy = LqrPolicy::for_env(env.as_ref(), None, None, Design::Continuous).unwrap();
    let (x, _) = settle("furuta-balance", &mut policy, 10f64.to_radians());
    assert!(x.iter().any(|v| v.abs() > 1e-2), "{x:?}");
    // Sampled ten times faster, the same gain works.
    let mut fast = make_with_config("furuta-balance", "dt = 0.0025\n[task]\nhorizon = 4000").unwrap();
    let traj = rollout(
        fast.as_mut(),
        &mut policy,
        4000,
        None,
        &ResetOptions::from_state(vec![0.0, 0.0, 0.1745, 0.0]),
    )
    .unwrap();
    assert!(traj.steps.last().unwrap().state.iter().all(|v| v.abs() < 1e-3));
}

#[test]
fn without_control_the_plants_fall() {
    // The settling test above can fail: with u = 0 the pole leaves upright.
    for (_, id) in CASES {
        let (x, _) = settle(id, &mut ZeroPolicy, 10f64.to_radians());
        let n = x.len();
        assert!(x[n - 2].abs() > 0.5, "{id}: {x:?}");
    }
}

#[test]
fn lqr_policy_wraps_angles_to_the_nearest_upright() {
    let env = make("pendulum-balance").unwrap();
    let mut p = LqrPolicy::for_env(env.as_ref(), None, None, Design::Continuous).unwrap();
    let (mut a, mut b) = ([0.0], [0.0]);
    p.act(&[], &[0.05, 0.0], &mut a).unwrap();
    p.act(&[], &[0.05 + 2.0 * std::f64::consts::PI, 0.0], &mut b).unwrap();
    assert!((a[0] - b[0]).abs() < 1e-12);
    // 20·0.05 = 1 N·m of 5 N·m: the normalized action is −0.2; far away it saturates at −1.
    assert!((a[0] + 20.117 * 0.05 / 5.0).abs() < 1e-3, "{a:?}");
    p.act(&[], &[1.5, 0.0], &mut a).unwrap();
    assert_eq!(a[0], -1.0);
}

#[test]
fn thesis_linearity_factor() {
    let lf = LinearityFactor::thesis(0);
    assert_eq!(lf.eval(&[0.0]), 1.0);
    assert!((lf.eval(&[0.8]) - (-2.6f64 * 0.8f64.powi(6)).exp()).abs() < 1e-15);
    assert!(lf.eval(&[0.6]) > 0.85 && lf.eval(&[1.2]) < 0.01);
    assert!((lf.eval(&[-0.8]) - lf.eval(&[0.8])).abs() < 1e-15);
    let env = make("cartpole-balance").unwrap();
    assert_eq!(LinearityFactor::for_plant(env.plant().unwrap()).state_index, 2);
}

struct Constant(f64);
impl Policy for Constant {
    fn name(&self) -> String {
        format!("{}", self.0)
    }
    fn act(&mut self, _: &[f64], _: &[f64], a: &mut [f64]) -> Result<(), EnvError> {
        a.fill(self.0);
        Ok(())
    }
}

#[test]
fn hybrid_blends_by_the_linearity_factor() {
    let mut h =
        HybridPolicy::new(Box::new(Constant(1.0)), Box::new(Constant(-1.0)), LinearityFactor::thesis(0));
    let mut a = [0.0];
    for theta in [0.0, 0.5, 0.8, 1.0, 3.0] {
        h.act(&[], &[theta], &mut a).unwrap();
        let lf = (-2.6 * f64::powi(theta, 6)).exp();
        assert!((a[0] - (lf - (1.0 - lf))).abs() < 1e-12, "θ = {theta}");
    }
    // LQR near upright + a do-nothing "agent": stabilizes from 10° like the LQR alone.
    for (_, id) in CASES {
        let env = make(id).unwrap();
        let lqr = LqrPolicy::for_env(env.as_ref(), None, None, Design::Discrete { dt: env.dt() }).unwrap();
        let factor = LinearityFactor::for_plant(env.plant().unwrap());
        let mut hybrid = HybridPolicy::new(Box::new(lqr), Box::new(ZeroPolicy), factor);
        let (x, _) = settle(id, &mut hybrid, 10f64.to_radians());
        assert!(x.iter().all(|v| v.abs() < 1e-3), "{id}: {x:?}");
    }
}

#[test]
fn lqr_design_errors_are_clear() {
    let env = make("cartpole-balance").unwrap();
    let err = Lqr::for_env(env.as_ref(), Some(&[1.0, 2.0]), None, Design::Continuous).unwrap_err();
    assert!(
        matches!(err, LqrError::Weights(_)) && err.to_string().contains("x, x_dot, theta, theta_dot"),
        "{err}"
    );
    let err = Lqr::for_env(env.as_ref(), None, Some(&[-1.0]), Design::Continuous).unwrap_err();
    assert!(matches!(err, LqrError::Riccati(_)), "{err}");
    let err = Lqr::for_env(env.as_ref(), None, None, Design::Discrete { dt: 0.0 }).unwrap_err();
    assert!(err.to_string().contains("dt"));
    let gym = make("CartPole-v1").unwrap();
    assert!(matches!(
        LqrPolicy::for_env(gym.as_ref(), None, None, Design::Continuous),
        Err(LqrError::Env(_))
    ));
    // A cart-pole with no weight on anything but x̃ is still solvable; one with the pole
    // unobservable in the cost is detectable through x, so it also works: no false alarms.
    assert!(Lqr::for_env(env.as_ref(), Some(&[1.0, 0.0, 0.0, 0.0]), None, Design::Continuous).is_ok());
    let _: &dyn Env = env.as_ref();
}
