//! A post-posed shield with the LQR as its fallback (Alshiekh et al. 2018, with the safe set
//! of a Lyapunov function): the safe set is a sublevel set V(x̃) = x̃ᵀ P x̃ ≤ c of the discrete
//! LQR's cost-to-go, with c found by simulation so that the saturated LQR keeps every sampled
//! state of the set inside it and inside the task's limits. A one-step look-ahead on the
//! plant model passes the agent's action when the next state stays in the set and applies the
//! LQR's action when it would not — from inside the set the LQR keeps it there.

use super::{Correction, SafetyError, SafetyFilter};
use crate::control::lqr::{Design, Lqr, LqrPolicy};
use crate::env::task::deviation_from;
use crate::env::Env;
use crate::plant::{Equilibrium, Integrator, Plant};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;

/// How a shield's level was verified.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShieldLevel {
    /// The level c of the safe set V ≤ c.
    pub level: f64,
    /// Sampled states per candidate level (half on the boundary, half inside).
    pub samples: usize,
    /// Steps each was simulated under the LQR.
    pub horizon: usize,
}

/// The LQR fallback shield.
#[derive(Debug)]
pub struct LqrShield {
    plant: Box<dyn Plant>,
    integrator: Integrator,
    dt: f64,
    lqr: LqrPolicy,
    p: DMatrix<f64>,
    level: f64,
    limits: Vec<f64>,
    equilibrium: Equilibrium,
    deviation: DVector<f64>,
    next: Vec<f64>,
}

impl Clone for LqrShield {
    fn clone(&self) -> Self {
        Self {
            plant: self.plant.clone_box(),
            integrator: self.integrator,
            dt: self.dt,
            lqr: self.lqr.clone(),
            p: self.p.clone(),
            level: self.level,
            limits: self.limits.clone(),
            equilibrium: self.equilibrium.clone(),
            deviation: self.deviation.clone(),
            next: self.next.clone(),
        }
    }
}

impl LqrShield {
    /// The shield for `env` (its plant, task weights, Δt and termination limits) at the level
    /// `level` when given, else at the largest one [`LqrShield::verify`] accepts with 400
    /// states simulated for 400 steps (10 s at the thesis's Δt).
    pub fn for_env(env: &dyn Env, level: Option<f64>) -> Result<(Self, ShieldLevel), SafetyError> {
        let (plant, task) = match (env.plant(), env.task()) {
            (Some(p), Some(t)) => (p, t),
            _ => return Err(SafetyError::Plant(format!("{} is not built on a regulus plant", env.id()))),
        };
        let lqr = Lqr::for_env(env, None, None, Design::Discrete { dt: env.dt() })
            .map_err(|e| SafetyError::Plant(format!("no LQR for {}: {e}", env.id())))?;
        let mut shield = Self {
            plant: plant.clone_box(),
            integrator: Integrator::Rk4 { substeps: 4 },
            dt: env.dt(),
            lqr: LqrPolicy::new(&lqr, plant),
            p: lqr.solution.p.clone(),
            level: 0.0,
            limits: task.limits.clone(),
            equilibrium: plant.upright(),
            deviation: DVector::zeros(plant.state_dim()),
            next: vec![0.0; plant.state_dim()],
        };
        let verified = match level {
            Some(c) if c.is_finite() && c > 0.0 => ShieldLevel { level: c, samples: 0, horizon: 0 },
            Some(c) => {
                return Err(SafetyError::Settings(format!("the shield's level {c} must be a number > 0")))
            }
            None => shield.verified_level(lqr.k.as_slice())?,
        };
        shield.level = verified.level;
        Ok((shield, verified))
    }

    /// [`LqrShield::verify`] with 400 states for 400 steps, once per process for each shield:
    /// a training run builds its train and eval envs alike, and a study many runs of one env,
    /// and each verification simulates 160,000 steps per candidate level. The key holds
    /// everything the verification reads (P, K, Δt, limits, the equilibrium) and the plant's
    /// f(x, u) at fixed probe points, so plants that differ in any parameter do not share one.
    fn verified_level(&mut self, k: &[f64]) -> Result<ShieldLevel, SafetyError> {
        use std::collections::HashMap;
        use std::sync::{Mutex, OnceLock};
        static VERIFIED: OnceLock<Mutex<HashMap<Vec<u64>, ShieldLevel>>> = OnceLock::new();
        let (n, m) = (self.plant.state_dim(), self.plant.action_dim());
        let mut key: Vec<f64> = self.p.iter().chain(k).copied().collect();
        key.push(self.dt);
        key.extend(&self.limits);
        key.extend(self.equilibrium.state.iter().chain(&self.equilibrium.action));
        let mut rng = Pcg64Mcg::seed_from_u64(0x5111e1d);
        let mut dx = vec![0.0; n];
        for _ in 0..4 {
            let x: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let u: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..1.0)).collect();
            self.plant.derivative(&x, &u, &mut dx);
            key.extend(&dx);
        }
        let key: Vec<u64> = key.iter().map(|v| v.to_bits()).collect();
        let cache = VERIFIED.get_or_init(|| Mutex::new(HashMap::new()));
        if let Some(level) = cache.lock().unwrap_or_else(|e| e.into_inner()).get(&key) {
            return Ok(*level);
        }
        let level = self.verify(400, 400, 0)?;
        cache.lock().unwrap_or_else(|e| e.into_inner()).insert(key, level);
        Ok(level)
    }

    /// The largest level c = 2⁻ᵏ · 10⁶ (k = 0…60) from which `samples` states of V ≤ c, each
    /// simulated `horizon` steps under the saturated LQR, all stay in V ≤ c and within the
    /// task's limits and end within a hundredth of it.
    pub fn verify(&mut self, samples: usize, horizon: usize, seed: u64) -> Result<ShieldLevel, SafetyError> {
        let n = self.p.nrows();
        let chol = nalgebra::Cholesky::new(self.p.clone())
            .ok_or_else(|| SafetyError::Plant("the LQR's P is not positive definite".into()))?;
        // x̃ = √c · L⁻ᵀ z has V = c‖z‖².
        let l_inv_t = chol.l().try_inverse().expect("a Cholesky factor is invertible").transpose();
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let directions: Vec<(DVector<f64>, f64)> = (0..samples)
            .map(|k| {
                let z = DVector::from_iterator(n, (0..n).map(|_| rng.sample::<f64, _>(StandardNormal)));
                let radius = if k % 2 == 0 { 1.0 } else { rng.random::<f64>().powf(1.0 / n as f64) };
                (&l_inv_t * z.normalize(), radius)
            })
            .collect();
        for k in 0..=60 {
            let c = 1e6 * 0.5f64.powi(k);
            if directions.iter().all(|(d, r)| self.stays(&(d * (r * c.sqrt())), c, horizon)) {
                return Ok(ShieldLevel { level: c, samples, horizon });
            }
        }
        Err(SafetyError::Plant(
            "no level down to 1e-12 is kept by the LQR; the shield has no safe set".into(),
        ))
    }

    /// Whether the saturated LQR from deviation `d0` keeps V ≤ `c` and the task's limits for
    /// `horizon` steps and ends within V ≤ c/100.
    fn stays(&mut self, d0: &DVector<f64>, c: f64, horizon: usize) -> bool {
        let mut x: Vec<f64> = (0..d0.len()).map(|i| self.equilibrium.state[i] + d0[i]).collect();
        let mut u = vec![0.0; self.plant.action_dim()];
        for _ in 0..horizon {
            if !self.within_limits(&x) || self.lyapunov(&x) > c * (1.0 + 1e-9) {
                return false;
            }
            self.lqr.control(&x, &mut u);
            if self.integrator.advance(self.plant.as_ref(), &mut x, &u, self.dt).is_err() {
                return false;
            }
        }
        self.within_limits(&x) && self.lyapunov(&x) <= c / 100.0
    }

    fn within_limits(&mut self, x: &[f64]) -> bool {
        self.set_deviation(x);
        self.deviation.iter().zip(&self.limits).all(|(d, l)| d.abs() <= *l)
    }

    fn set_deviation(&mut self, x: &[f64]) {
        deviation_from(&self.equilibrium, self.plant.states(), x, self.deviation.as_mut_slice());
    }

    /// V(x̃) = x̃ᵀ P x̃ at raw state `x`.
    pub fn lyapunov(&mut self, x: &[f64]) -> f64 {
        self.set_deviation(x);
        self.deviation.dot(&(&self.p * &self.deviation))
    }

    /// The level c of the safe set.
    pub fn level(&self) -> f64 {
        self.level
    }

    /// P of V(x̃) = x̃ᵀ P x̃ (the discrete LQR's Riccati solution).
    pub fn lyapunov_matrix(&self) -> &DMatrix<f64> {
        &self.p
    }

    /// Whether raw state `x` is in the safe set.
    pub fn contains(&mut self, x: &[f64]) -> bool {
        self.lyapunov(x) <= self.level
    }
}

impl SafetyFilter for LqrShield {
    fn name(&self) -> String {
        "LQR shield".into()
    }

    fn filter(&mut self, state: &[f64], proposed: &[f64], applied: &mut [f64]) -> Correction {
        let mut next = std::mem::take(&mut self.next);
        next.copy_from_slice(state);
        let stepped = self.integrator.advance(self.plant.as_ref(), &mut next, proposed, self.dt).is_ok();
        let safe = stepped && self.contains(&next);
        self.next = next;
        if safe {
            applied.copy_from_slice(proposed);
            return Correction::default();
        }
        self.lqr.control(state, applied);
        let magnitude = applied.iter().zip(proposed).map(|(a, p)| (a - p).powi(2)).sum::<f64>().sqrt();
        // Outside the set already, the LQR is the best the shield has, not a guarantee.
        let infeasible = !self.contains(state);
        Correction { corrected: magnitude > 0.0, magnitude, infeasible }
    }

    fn clone_box(&self) -> Box<dyn SafetyFilter> {
        Box::new(self.clone())
    }
}
