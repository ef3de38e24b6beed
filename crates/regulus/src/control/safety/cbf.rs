//! The CBF safety filter: min ½‖u − u_rl‖² subject to each barrier's constraint a·u ≥ b and
//! the actuator limits.
//!
//! f and g come from the plant model itself: f(x) = ẋ at u = 0 and gⱼ(x) = ẋ at u = eⱼ minus
//! f(x), exact for a control-affine plant (checked when the filter is built). With one input,
//! every constraint bounds u from one side, so the feasible set is an interval and the QP's
//! solution is the proposal clipped to it; no solver is needed. Where the interval is empty
//! (the input bound cannot satisfy every constraint: an infeasible corner), the filter applies
//! the action that violates the constraints least and says so.

use super::{Barrier, Correction, SafetyError, SafetyFilter};
use crate::env::task::deviation_from;
use crate::plant::{Equilibrium, Plant};
use nalgebra::DMatrix;

/// Below this |a|, a constraint does not depend on u.
const INPUT_FREE: f64 = 1e-12;

/// A control-barrier-function filter for a single-input, control-affine plant.
#[derive(Debug)]
pub struct CbfFilter {
    plant: Box<dyn Plant>,
    barriers: Vec<Barrier>,
    alpha: f64,
    limits: Vec<f64>,
    equilibrium: Equilibrium,
    deviation: Vec<f64>,
    f: Vec<f64>,
    g: DMatrix<f64>,
    scratch: Vec<f64>,
    constraints: Vec<(Vec<f64>, f64)>,
}

impl Clone for CbfFilter {
    fn clone(&self) -> Self {
        Self {
            plant: self.plant.clone_box(),
            barriers: self.barriers.clone(),
            alpha: self.alpha,
            limits: self.limits.clone(),
            equilibrium: self.equilibrium.clone(),
            deviation: self.deviation.clone(),
            f: self.f.clone(),
            g: self.g.clone(),
            scratch: self.scratch.clone(),
            constraints: Vec::new(),
        }
    }
}

/// Where on a grid the CBF condition can be met within the actuator limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Validity {
    /// Grid states inside the safe set (every h ≥ 0).
    pub checked: usize,
    /// Of those, the states where no admissible action satisfies every constraint.
    pub infeasible: usize,
}

impl Validity {
    /// The share of checked states that are infeasible.
    pub fn infeasible_share(&self) -> f64 {
        if self.checked == 0 {
            0.0
        } else {
            self.infeasible as f64 / self.checked as f64
        }
    }
}

impl CbfFilter {
    /// A filter keeping every barrier of `barriers` on `plant`, with the class-K function
    /// α(h) = `alpha`·h (for a limit, both poles at −`alpha`).
    pub fn new(plant: &dyn Plant, barriers: Vec<Barrier>, alpha: f64) -> Result<Self, SafetyError> {
        if plant.action_dim() != 1 {
            return Err(SafetyError::Plant(format!(
                "the CBF filter's closed form is for one input; the {} plant has {}",
                plant.name(),
                plant.action_dim()
            )));
        }
        if !(alpha.is_finite() && alpha > 0.0) {
            return Err(SafetyError::Settings(format!("alpha = {alpha}: it must be a finite number > 0")));
        }
        if barriers.is_empty() {
            return Err(SafetyError::Settings("the CBF filter needs at least one barrier".into()));
        }
        let n = plant.state_dim();
        for b in &barriers {
            let fits = match b {
                Barrier::Ellipsoid { half_axes } => half_axes.len() == n,
                Barrier::Quadratic { matrix, .. } => matrix.shape() == (n, n),
                Barrier::Limit { state, velocity, .. } => *state < n && *velocity < n,
            };
            if !fits {
                return Err(SafetyError::Settings(format!(
                    "a barrier does not fit the {}-state {} plant",
                    n,
                    plant.name()
                )));
            }
        }
        let mut filter = Self {
            plant: plant.clone_box(),
            barriers,
            alpha,
            limits: plant.action_limits(),
            equilibrium: plant.upright(),
            deviation: vec![0.0; n],
            f: vec![0.0; n],
            g: DMatrix::zeros(n, 1),
            scratch: vec![0.0; n],
            constraints: Vec::new(),
        };
        filter.check_control_affine()?;
        Ok(filter)
    }

    /// ẋ(x, u) = f + g u must hold at full actuation, or the filter's constraints are wrong.
    fn check_control_affine(&mut self) -> Result<(), SafetyError> {
        let n = self.f.len();
        let limit = self.limits[0];
        for k in 0..8 {
            let x: Vec<f64> =
                (0..n).map(|i| self.equilibrium.state[i] + 0.3 * ((k * n + i) as f64).sin()).collect();
            self.affine_parts(&x);
            for u in [limit, -limit, 0.37 * limit] {
                self.plant.derivative(&x, &[u], &mut self.scratch);
                for i in 0..n {
                    let predicted = self.f[i] + self.g[(i, 0)] * u;
                    if (predicted - self.scratch[i]).abs() > 1e-9 * (1.0 + self.scratch[i].abs()) {
                        return Err(SafetyError::Plant(format!(
                            "the {} plant is not control-affine in its input, so the CBF constraint is not linear in u",
                            self.plant.name()
                        )));
                    }
                }
            }
        }
        Ok(())
    }

    fn affine_parts(&mut self, x: &[f64]) {
        self.plant.derivative(x, &[0.0], &mut self.f);
        self.plant.derivative(x, &[1.0], &mut self.scratch);
        for i in 0..self.f.len() {
            self.g[(i, 0)] = self.scratch[i] - self.f[i];
        }
    }

    fn set_deviation(&mut self, x: &[f64]) {
        deviation_from(&self.equilibrium, self.plant.states(), x, &mut self.deviation);
    }

    /// The smallest barrier value at raw state `x` (≥ 0: inside the safe set).
    pub fn safety_margin(&mut self, x: &[f64]) -> f64 {
        self.set_deviation(x);
        self.barriers.iter().map(|b| b.value(&self.deviation)).fold(f64::INFINITY, f64::min)
    }

    /// The margin of the set the filter keeps invariant at raw state `x` (see
    /// [`Barrier::invariant_margin`]; ≥ 0: inside).
    pub fn invariant_margin(&mut self, x: &[f64]) -> f64 {
        self.set_deviation(x);
        let d = &self.deviation;
        self.barriers.iter().map(|b| b.invariant_margin(d, x, self.alpha)).fold(f64::INFINITY, f64::min)
    }

    /// The interval of admissible inputs at `x` (lo > hi where there is none), and whether an
    /// input-free constraint fails there.
    fn admissible(&mut self, x: &[f64]) -> (f64, f64, bool) {
        self.set_deviation(x);
        self.affine_parts(x);
        self.constraints.clear();
        for b in &self.barriers {
            b.constraints(&self.deviation, x, &self.f, &self.g, self.alpha, &mut self.constraints);
        }
        let (mut lo, mut hi, mut fails) = (-self.limits[0], self.limits[0], false);
        for (a, b) in &self.constraints {
            if a[0] > INPUT_FREE {
                lo = lo.max(b / a[0]);
            } else if a[0] < -INPUT_FREE {
                hi = hi.min(b / a[0]);
            } else if *b > 0.0 {
                fails = true;
            }
        }
        (lo, hi, fails)
    }

    /// The largest violation max(b − a·u, 0) over the constraints of the last
    /// [`CbfFilter::admissible`].
    fn violation(&self, u: f64) -> f64 {
        self.constraints.iter().map(|(a, b)| (b - a[0] * u).max(0.0)).fold(0.0, f64::max)
    }

    /// Checks the CBF condition on a grid: `ranges` gives each state's (low, high) deviation
    /// from upright and `points` the points per axis; only grid states inside the set the
    /// filter keeps invariant count ([`CbfFilter::invariant_margin`]).
    pub fn is_valid(&mut self, ranges: &[(f64, f64)], points: usize) -> Result<Validity, SafetyError> {
        let n = self.f.len();
        if ranges.len() != n || points < 2 {
            return Err(SafetyError::Settings(format!(
                "the grid needs one (low, high) range per state ({n}) and at least 2 points per axis"
            )));
        }
        let total = points.checked_pow(n as u32).filter(|t| *t <= 50_000_000).ok_or_else(|| {
            SafetyError::Settings(format!("{points} points on each of {n} axes is too large a grid"))
        })?;
        let mut validity = Validity { checked: 0, infeasible: 0 };
        let mut x = vec![0.0; n];
        for k in 0..total {
            let mut rest = k;
            for i in 0..n {
                let (lo, hi) = ranges[i];
                let t = (rest % points) as f64 / (points - 1) as f64;
                rest /= points;
                x[i] = self.equilibrium.state[i] + lo + t * (hi - lo);
            }
            if self.invariant_margin(&x) < 0.0 {
                continue;
            }
            validity.checked += 1;
            let (lo, hi, fails) = self.admissible(&x);
            if fails || lo > hi {
                validity.infeasible += 1;
            }
        }
        Ok(validity)
    }
}

impl SafetyFilter for CbfFilter {
    fn name(&self) -> String {
        format!("CBF (α = {})", self.alpha)
    }

    fn filter(&mut self, state: &[f64], proposed: &[f64], applied: &mut [f64]) -> Correction {
        let limit = self.limits[0];
        let (lo, hi, fails) = self.admissible(state);
        let wanted = proposed[0].clamp(-limit, limit);
        let (u, infeasible) = if !fails && lo <= hi {
            (wanted.clamp(lo, hi), false)
        } else {
            // The largest violation is convex and piecewise linear in u: a golden-section
            // search over the actuator's range finds its minimum.
            let (mut a, mut b) = (-limit, limit);
            let r = (5f64.sqrt() - 1.0) / 2.0;
            for _ in 0..80 {
                let (c, d) = (b - r * (b - a), a + r * (b - a));
                if self.violation(c) <= self.violation(d) {
                    b = d;
                } else {
                    a = c;
                }
            }
            (0.5 * (a + b), true)
        };
        applied[0] = u;
        let magnitude = (u - proposed[0]).abs();
        Correction { corrected: u != proposed[0], magnitude, infeasible }
    }

    fn clone_box(&self) -> Box<dyn SafetyFilter> {
        Box::new(self.clone())
    }
}
