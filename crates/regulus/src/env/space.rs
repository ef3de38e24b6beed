//! Observation and action spaces (Gymnasium's `Box` and `Discrete`).

use rand::Rng;

/// A space of observations or actions.
#[derive(Debug, Clone, PartialEq)]
pub enum Space {
    /// Real vectors with element-wise bounds (`±∞` for unbounded).
    Box {
        /// Lower bounds.
        low: Vec<f64>,
        /// Upper bounds.
        high: Vec<f64>,
    },
    /// The integers `0..n`.
    Discrete {
        /// Number of elements.
        n: usize,
    },
}

impl Space {
    /// A box with the same bounds `[low, high]` in each of `dim` coordinates.
    pub fn uniform_box(dim: usize, low: f64, high: f64) -> Self {
        Space::Box { low: vec![low; dim], high: vec![high; dim] }
    }

    /// The length of a vector in the space (1 for `Discrete`).
    pub fn dim(&self) -> usize {
        match self {
            Space::Box { low, .. } => low.len(),
            Space::Discrete { .. } => 1,
        }
    }

    /// Whether `x` lies in a `Box` space (false for `Discrete`).
    pub fn contains(&self, x: &[f64]) -> bool {
        match self {
            Space::Box { low, high } => {
                x.len() == low.len()
                    && x.iter().zip(low.iter().zip(high)).all(|(v, (lo, hi))| *lo <= *v && *v <= *hi)
            }
            Space::Discrete { .. } => false,
        }
    }

    /// Draws a uniform element: for a `Box` with infinite bounds, a standard normal draw in
    /// that coordinate (as Gymnasium does); for `Discrete`, an index as `f64`.
    pub fn sample(&self, rng: &mut impl Rng, out: &mut [f64]) {
        match self {
            Space::Box { low, high } => {
                for ((o, lo), hi) in out.iter_mut().zip(low).zip(high) {
                    *o = match (lo.is_finite(), hi.is_finite()) {
                        (true, true) => rng.random_range(*lo..=*hi),
                        (true, false) => lo + rng.sample::<f64, _>(rand_distr::Exp1),
                        (false, true) => hi - rng.sample::<f64, _>(rand_distr::Exp1),
                        (false, false) => rng.sample(rand_distr::StandardNormal),
                    };
                }
            }
            Space::Discrete { n } => out[0] = rng.random_range(0..*n) as f64,
        }
    }

    /// A one-line description, e.g. `Box(3, [-1, 1])` or `Discrete(2)`.
    pub fn describe(&self) -> String {
        match self {
            Space::Discrete { n } => format!("Discrete({n})"),
            Space::Box { low, high } => {
                let fmt = |v: &f64| {
                    if v.is_infinite() {
                        if *v > 0.0 {
                            "inf".to_string()
                        } else {
                            "-inf".to_string()
                        }
                    } else {
                        format!("{v}")
                    }
                };
                let lows: Vec<String> = low.iter().map(fmt).collect();
                let highs: Vec<String> = high.iter().map(fmt).collect();
                if lows.iter().all(|l| *l == lows[0])
                    && highs.iter().all(|h| *h == highs[0])
                    && !lows.is_empty()
                {
                    format!("Box({}, [{}, {}])", low.len(), lows[0], highs[0])
                } else {
                    format!("Box({}, low=[{}], high=[{}])", low.len(), lows.join(", "), highs.join(", "))
                }
            }
        }
    }
}

/// An action handed to [`Env::step`](super::Env::step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action<'a> {
    /// A vector for a `Box` action space.
    Continuous(&'a [f64]),
    /// An index for a `Discrete` action space.
    Discrete(usize),
}
