//! Integrators that advance a plant over one control interval Δt with the action held
//! (zero-order hold), as in thesis §2.10 (adaptive RK4, Δt = 0.025 s).
//!
//! All integrators keep their stages in stack arrays of [`MAX_STATE`] and allocate nothing.

use super::{Plant, MAX_STATE};
use serde::{Deserialize, Serialize};

/// How a plant is advanced over one control interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "snake_case", deny_unknown_fields)]
pub enum Integrator {
    /// Classic fourth-order Runge–Kutta with `substeps` equal steps per interval.
    Rk4 {
        /// Steps per control interval (≥ 1).
        substeps: u32,
    },
    /// RK4 with step-doubling error control: each step of size h is compared with two steps
    /// of h/2 and accepted when the scaled difference is below one; the accepted value is the
    /// Richardson-extrapolated (fifth-order) one. Every interval starts with h = Δt, so the
    /// result does not depend on history.
    AdaptiveRk4 {
        /// Relative tolerance per step.
        rtol: f64,
        /// Absolute tolerance per step.
        atol: f64,
        /// Most sub-steps per control interval before giving up.
        max_substeps: u32,
    },
    /// Explicit (forward) Euler with `substeps` steps per interval.
    Euler {
        /// Steps per control interval (≥ 1).
        substeps: u32,
    },
    /// Semi-implicit (symplectic) Euler for states laid out as (q₁, q̇₁, q₂, q̇₂, …): the
    /// velocities are updated first and the positions use the new velocities.
    SemiImplicitEuler {
        /// Steps per control interval (≥ 1).
        substeps: u32,
    },
}

impl Default for Integrator {
    /// Adaptive RK4 with rtol = atol = 1e-9, the thesis's choice of method.
    fn default() -> Self {
        Integrator::AdaptiveRk4 { rtol: 1e-9, atol: 1e-9, max_substeps: 100_000 }
    }
}

/// Why an interval could not be integrated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntegrationError {
    /// The state became NaN or infinite.
    #[error("the state became non-finite ({state:?}); check the action and the plant parameters")]
    NonFinite {
        /// The offending state.
        state: Vec<f64>,
    },
    /// The adaptive integrator needed more sub-steps than allowed.
    #[error("adaptive RK4 needed more than {max_substeps} sub-steps in one interval; raise `max_substeps` or loosen `rtol`/`atol`")]
    TooManySubsteps {
        /// The configured limit.
        max_substeps: u32,
    },
    /// The integrator's own settings are invalid.
    #[error("invalid integrator setting: {0}")]
    InvalidSetting(&'static str),
}

impl Integrator {
    /// Checks the integrator's settings.
    pub fn validate(&self) -> Result<(), IntegrationError> {
        match *self {
            Integrator::Rk4 { substeps }
            | Integrator::Euler { substeps }
            | Integrator::SemiImplicitEuler { substeps } => {
                if substeps == 0 {
                    return Err(IntegrationError::InvalidSetting("`substeps` must be at least 1"));
                }
            }
            Integrator::AdaptiveRk4 { rtol, atol, max_substeps } => {
                if !(rtol.is_finite() && atol.is_finite() && rtol >= 0.0 && atol >= 0.0 && rtol + atol > 0.0)
                {
                    return Err(IntegrationError::InvalidSetting(
                        "`rtol` and `atol` must be finite, ≥ 0 and not both 0",
                    ));
                }
                if max_substeps == 0 {
                    return Err(IntegrationError::InvalidSetting("`max_substeps` must be at least 1"));
                }
            }
        }
        Ok(())
    }

    /// Advances `x` in place over `dt` with the action `u` held.
    pub fn advance<P: Plant + ?Sized>(
        &self,
        plant: &P,
        x: &mut [f64],
        u: &[f64],
        dt: f64,
    ) -> Result<(), IntegrationError> {
        let n = x.len();
        debug_assert!(n <= MAX_STATE);
        match *self {
            Integrator::Rk4 { substeps } => {
                let h = dt / substeps as f64;
                for _ in 0..substeps {
                    rk4_step(plant, x, u, h);
                }
            }
            Integrator::Euler { substeps } => {
                let h = dt / substeps as f64;
                let mut k = [0.0; MAX_STATE];
                for _ in 0..substeps {
                    plant.derivative(x, u, &mut k[..n]);
                    for i in 0..n {
                        x[i] += h * k[i];
                    }
                }
            }
            Integrator::SemiImplicitEuler { substeps } => {
                let h = dt / substeps as f64;
                let mut k = [0.0; MAX_STATE];
                for _ in 0..substeps {
                    plant.derivative(x, u, &mut k[..n]);
                    for i in (0..n).step_by(2) {
                        x[i + 1] += h * k[i + 1];
                        x[i] += h * x[i + 1];
                    }
                }
            }
            Integrator::AdaptiveRk4 { rtol, atol, max_substeps } => {
                adaptive_rk4(plant, x, u, dt, rtol, atol, max_substeps)?;
            }
        }
        if x.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(IntegrationError::NonFinite { state: x.to_vec() })
        }
    }
}

/// One classic RK4 step of size h.
#[inline]
fn rk4_step<P: Plant + ?Sized>(plant: &P, x: &mut [f64], u: &[f64], h: f64) {
    let n = x.len();
    let mut k1 = [0.0; MAX_STATE];
    let mut k2 = [0.0; MAX_STATE];
    let mut k3 = [0.0; MAX_STATE];
    let mut k4 = [0.0; MAX_STATE];
    let mut tmp = [0.0; MAX_STATE];
    plant.derivative(x, u, &mut k1[..n]);
    for i in 0..n {
        tmp[i] = x[i] + 0.5 * h * k1[i];
    }
    plant.derivative(&tmp[..n], u, &mut k2[..n]);
    for i in 0..n {
        tmp[i] = x[i] + 0.5 * h * k2[i];
    }
    plant.derivative(&tmp[..n], u, &mut k3[..n]);
    for i in 0..n {
        tmp[i] = x[i] + h * k3[i];
    }
    plant.derivative(&tmp[..n], u, &mut k4[..n]);
    for i in 0..n {
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

fn adaptive_rk4<P: Plant + ?Sized>(
    plant: &P,
    x: &mut [f64],
    u: &[f64],
    dt: f64,
    rtol: f64,
    atol: f64,
    max_substeps: u32,
) -> Result<(), IntegrationError> {
    let n = x.len();
    let mut t = 0.0;
    let mut h = dt;
    let mut taken = 0u32;
    let mut big = [0.0; MAX_STATE];
    let mut small = [0.0; MAX_STATE];
    while t < dt {
        // Never step past the end of the interval; treat a round-off remainder as done.
        if dt - t <= 1e-14 * dt {
            break;
        }
        h = h.min(dt - t);
        if taken >= max_substeps {
            return Err(IntegrationError::TooManySubsteps { max_substeps });
        }
        taken += 1;
        big[..n].copy_from_slice(x);
        rk4_step(plant, &mut big[..n], u, h);
        small[..n].copy_from_slice(x);
        rk4_step(plant, &mut small[..n], u, 0.5 * h);
        rk4_step(plant, &mut small[..n], u, 0.5 * h);
        // RK4 is fourth order, so the two-half-step result carries 1/15 of the difference.
        let mut err: f64 = 0.0;
        for i in 0..n {
            let scale = atol + rtol * x[i].abs().max(small[i].abs());
            err = err.max((small[i] - big[i]).abs() / 15.0 / scale);
        }
        if !err.is_finite() {
            return Err(IntegrationError::NonFinite { state: small[..n].to_vec() });
        }
        if err <= 1.0 {
            for i in 0..n {
                x[i] = small[i] + (small[i] - big[i]) / 15.0;
            }
            t += h;
            // Grow cautiously: the local error scales with h⁵.
            let grow = if err == 0.0 { 4.0 } else { (0.9 * err.powf(-0.2)).clamp(1.0, 4.0) };
            h *= grow;
        } else {
            h *= (0.9 * err.powf(-0.2)).clamp(0.1, 0.9);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{CartPole, Furuta, FurutaParams, Pendulum, PendulumParams};

    fn frictionless_pendulum() -> Pendulum {
        Pendulum::new(PendulumParams { friction: 0.0, ..PendulumParams::default() }).unwrap()
    }

    fn integrate(plant: &dyn Plant, integ: Integrator, x0: &[f64], dt: f64, steps: usize) -> Vec<f64> {
        let mut x = x0.to_vec();
        let u = vec![0.0; plant.action_dim()];
        for _ in 0..steps {
            integ.advance(plant, &mut x, &u, dt).unwrap();
        }
        x
    }

    #[test]
    fn rk4_is_fourth_order() {
        let p = frictionless_pendulum();
        let x0 = [2.0, 0.5];
        let reference = integrate(&p, Integrator::Rk4 { substeps: 4096 }, &x0, 2.0, 1);
        let err = |substeps| {
            let x = integrate(&p, Integrator::Rk4 { substeps }, &x0, 2.0, 1);
            ((x[0] - reference[0]).powi(2) + (x[1] - reference[1]).powi(2)).sqrt()
        };
        let (e1, e2, e3) = (err(32), err(64), err(128));
        let r1 = e1 / e2;
        let r2 = e2 / e3;
        assert!((13.0..19.0).contains(&r1), "error ratio {r1} (expected ~16)");
        assert!((13.0..19.0).contains(&r2), "error ratio {r2} (expected ~16)");
    }

    #[test]
    fn euler_is_first_order() {
        let p = frictionless_pendulum();
        let x0 = [2.0, 0.5];
        let reference = integrate(&p, Integrator::Rk4 { substeps: 4096 }, &x0, 1.0, 1);
        let err = |substeps| {
            let x = integrate(&p, Integrator::Euler { substeps }, &x0, 1.0, 1);
            (x[0] - reference[0]).abs()
        };
        let ratio = err(1000) / err(2000);
        assert!((1.8..2.2).contains(&ratio), "ratio {ratio}");
    }

    fn relative_energy_drift(plant: &dyn Plant, x0: &[f64]) -> f64 {
        let e0 = plant.energy(x0);
        let x = integrate(plant, Integrator::default(), x0, 0.025, 1000);
        ((plant.energy(&x) - e0) / e0.abs().max(1e-12)).abs()
    }

    #[test]
    fn adaptive_default_conserves_energy_of_frictionless_plants() {
        let pendulum = frictionless_pendulum();
        let drift = relative_energy_drift(&pendulum, &[2.5, 0.3]);
        assert!(drift < 1e-6, "pendulum drift {drift}");
        let cartpole = CartPole::default();
        let drift = relative_energy_drift(&cartpole, &[0.0, 0.2, 2.0, 0.5]);
        assert!(drift < 1e-6, "cart-pole drift {drift}");
        for params in [FurutaParams::default(), FurutaParams::swing_up()] {
            let furuta = Furuta::new(params).unwrap();
            let drift = relative_energy_drift(&furuta, &[0.0, 0.5, 2.0, 0.5]);
            assert!(drift < 1e-6, "Furuta drift {drift}");
        }
    }

    #[test]
    fn energy_drift_check_detects_dissipation() {
        // The same check must fail when the plant is not conservative.
        let damped = Pendulum::new(PendulumParams { friction: 0.05, ..PendulumParams::default() }).unwrap();
        assert!(relative_energy_drift(&damped, &[2.5, 0.3]) > 1e-3);
    }

    #[test]
    fn adaptive_agrees_with_fine_fixed_step_reference() {
        let plants: Vec<Box<dyn Plant>> =
            vec![Box::new(Pendulum::default()), Box::new(CartPole::default()), Box::new(Furuta::default())];
        for plant in &plants {
            let n = plant.state_dim();
            let mut x0 = vec![0.1; n];
            x0[n - 2] = 2.0;
            let fine = integrate(plant.as_ref(), Integrator::Rk4 { substeps: 400 }, &x0, 0.025, 200);
            let adaptive = integrate(plant.as_ref(), Integrator::default(), &x0, 0.025, 200);
            for i in 0..n {
                assert!(
                    (fine[i] - adaptive[i]).abs() < 1e-6 * fine[i].abs().max(1.0),
                    "{} state {i}: {} vs {}",
                    plant.name(),
                    fine[i],
                    adaptive[i]
                );
            }
        }
    }

    #[test]
    fn non_finite_state_is_an_error() {
        let p = Pendulum::default();
        let mut x = [0.0, 0.0];
        let r = Integrator::Rk4 { substeps: 1 }.advance(&p, &mut x, &[f64::NAN], 0.025);
        assert!(matches!(r, Err(IntegrationError::NonFinite { .. })));
    }

    #[test]
    fn invalid_settings_are_rejected() {
        assert!(Integrator::Rk4 { substeps: 0 }.validate().is_err());
        assert!(Integrator::AdaptiveRk4 { rtol: 0.0, atol: 0.0, max_substeps: 10 }.validate().is_err());
        assert!(Integrator::default().validate().is_ok());
    }
}
