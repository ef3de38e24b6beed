//! Plant models: equilibria, Jacobians, parameter validation, closed-form linearizations.

use nalgebra::DMatrix;
use regulus::plant::{
    central_difference_jacobians, CartPole, CartPoleParams, Furuta, FurutaParams, Pendulum, PendulumParams,
    Plant, PlantError,
};

fn max_abs_diff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).abs().max()
}

#[test]
fn upright_is_an_equilibrium_of_every_plant() {
    let plants: Vec<Box<dyn Plant>> = vec![
        Box::new(Pendulum::default()),
        Box::new(CartPole::default()),
        Box::new(Furuta::default()),
        Box::new(Furuta::new(FurutaParams::swing_up()).unwrap()),
    ];
    for p in &plants {
        let eq = p.upright();
        let mut dx = vec![1.0; p.state_dim()];
        p.derivative(&eq.state, &eq.action, &mut dx);
        assert!(dx.iter().all(|v| v.abs() < 1e-14), "{}: f(x*, u*) = {dx:?}", p.name());
        // And hanging down is one too, a stable one.
        let mut hanging = eq.state.clone();
        hanging[p.state_dim() - 2] = std::f64::consts::PI;
        p.derivative(&hanging, &eq.action, &mut dx);
        assert!(dx.iter().all(|v| v.abs() < 1e-12), "{}: hanging f = {dx:?}", p.name());
    }
}

#[test]
fn pendulum_analytic_jacobian_matches_central_differences() {
    let p = Pendulum::default();
    for x in [[0.0, 0.0], [0.7, -1.3], [3.0, 4.0]] {
        let (a, b) = p.jacobians(&x, &[0.5]);
        let (an, bn) = central_difference_jacobians(&p, &x, &[0.5]);
        assert!(max_abs_diff(&a, &an) < 1e-8 && max_abs_diff(&b, &bn) < 1e-8);
    }
}

#[test]
fn cartpole_upright_linearization_matches_closed_form() {
    // Linearizing eq. 2.24 at upright: M0 (ẍ, θ̈) = (F − b ẋ, m g (l/2) θ − β θ̇).
    let params = CartPoleParams { cart_friction: 0.3, pole_friction: 0.05, ..CartPoleParams::default() };
    let p = CartPole::new(params).unwrap();
    let (m, big_m, l, g) = (params.pole_mass, params.cart_mass, params.pole_length, params.gravity);
    let m0 = nalgebra::Matrix2::new(big_m + m, m * l / 2.0, m * l / 2.0, m * l * l / 3.0);
    let inv = m0.try_inverse().unwrap();
    let mut a = DMatrix::zeros(4, 4);
    a[(0, 1)] = 1.0;
    a[(2, 3)] = 1.0;
    // Columns of the generalized force w.r.t. (ẋ, θ, θ̇).
    let dq_dxdot = nalgebra::Vector2::new(-params.cart_friction, 0.0);
    let dq_dtheta = nalgebra::Vector2::new(0.0, m * g * l / 2.0);
    let dq_dthetadot = nalgebra::Vector2::new(0.0, -params.pole_friction);
    for (col, dq) in [(1, dq_dxdot), (2, dq_dtheta), (3, dq_dthetadot)] {
        let acc = inv * dq;
        a[(1, col)] = acc[0];
        a[(3, col)] = acc[1];
    }
    let bu = inv * nalgebra::Vector2::new(1.0, 0.0);
    let b = DMatrix::from_row_slice(4, 1, &[0.0, bu[0], 0.0, bu[1]]);
    let (an, bn) = p.jacobians(&[0.0; 4], &[0.0]);
    assert!(max_abs_diff(&a, &an) < 1e-7, "A:\n{a}\nvs\n{an}");
    assert!(max_abs_diff(&b, &bn) < 1e-7);
}

#[test]
fn furuta_upright_linearization_matches_closed_form() {
    for params in [FurutaParams::default(), FurutaParams::swing_up()] {
        let p = Furuta::new(params).unwrap();
        let (alpha, beta, gamma, delta) = params.constants();
        let d0 = nalgebra::Matrix2::new(alpha, gamma, gamma, beta).try_inverse().unwrap();
        let a_theta = d0 * nalgebra::Vector2::new(0.0, delta);
        let b_u = d0 * nalgebra::Vector2::new(1.0, 0.0);
        let (a, b) = p.jacobians(&[0.0; 4], &[0.0]);
        assert!((a[(1, 2)] - a_theta[0]).abs() < 1e-6 && (a[(3, 2)] - a_theta[1]).abs() < 1e-6);
        assert!((b[(1, 0)] - b_u[0]).abs() < 1e-6 && (b[(3, 0)] - b_u[1]).abs() < 1e-6);
        assert!(a[(1, 1)].abs() < 1e-8 && a[(3, 3)].abs() < 1e-8, "no damping at upright without friction");
    }
}

#[test]
fn thesis_determinant_of_the_furuta_mass_matrix() {
    // §3.4.1: det D(0, 0) = 0.0197 kg²m⁴ for the §3.3.3 parameters.
    let det = Furuta::default().mass_matrix_determinant_upright();
    assert!((det - 0.0197).abs() < 5e-5, "det = {det}");
}

#[test]
fn invalid_parameters_are_rejected_with_the_parameter_named() {
    let err = Pendulum::new(PendulumParams { mass: -1.0, ..Default::default() }).unwrap_err();
    assert!(matches!(err, PlantError::OutOfRange { name: "mass", .. }));
    assert!(err.to_string().contains("mass"));
    assert!(CartPole::new(CartPoleParams { pole_length: 0.0, ..Default::default() }).is_err());
    assert!(CartPole::new(CartPoleParams { gravity: f64::NAN, ..Default::default() }).is_err());
    let singular = FurutaParams { inertia: 0.0, arm_mass: 0.0, tip_mass: 0.0, ..FurutaParams::default() };
    // With no inertia besides the pendulum the mass matrix still has full rank: m_p l_a² term.
    assert!(Furuta::new(singular).is_ok());
}

#[test]
fn parameters_parse_from_toml_and_reject_unknown_keys() {
    let p: PendulumParams = toml::from_str("mass = 2.0").unwrap();
    assert_eq!(p.mass, 2.0);
    assert_eq!(p.length, 1.0);
    let err = toml::from_str::<PendulumParams>("mas = 2.0").unwrap_err();
    assert!(err.to_string().contains("mas"));
}
