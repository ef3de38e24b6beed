//! Verdicts over seeds: a claim of the thesis about a statistic, checked against the 95 %
//! confidence interval of that statistic's mean over independent seeds.
//!
//! The statistic of a claim is one number per seed (say, an agent's mean total reward minus the
//! LQR's). Its mean gets a two-sided 95 % Student-t interval, and the claim "the statistic is
//! above (or below) a threshold" is
//! - **agrees** when the whole interval lies on the claimed side of the threshold,
//! - **disagrees** when the whole interval lies on the other side,
//! - **inconclusive** when the interval straddles (or touches) it, and always with fewer than
//!   two seeds: a finding is never decided from a single run.
//!
//! The t-interval is the conservative choice at three to five seeds: a percentile bootstrap
//! over so few values covers the mean far less often than it claims to (Agarwal et al. 2021
//! recommend it only for many runs or with stratification over tasks).

use super::seeds::{ci95_half_width, mean_sd};
use serde::Serialize;

/// What a reproduction concludes about one claim.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// The interval lies on the side the thesis claims.
    Agrees,
    /// The interval lies on the other side.
    Disagrees,
    /// The interval straddles the claim, or there are too few seeds to tell.
    Inconclusive,
}

impl Verdict {
    /// Every claim must hold: one that disagrees decides against, and all must agree for
    /// "agrees".
    pub fn all(verdicts: impl IntoIterator<Item = Verdict>) -> Verdict {
        let mut all_agree = true;
        let mut any = false;
        for v in verdicts {
            any = true;
            match v {
                Verdict::Disagrees => return Verdict::Disagrees,
                Verdict::Inconclusive => all_agree = false,
                Verdict::Agrees => {}
            }
        }
        if any && all_agree {
            Verdict::Agrees
        } else {
            Verdict::Inconclusive
        }
    }

    /// The word the report prints.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Agrees => "agrees",
            Verdict::Disagrees => "disagrees",
            Verdict::Inconclusive => "inconclusive",
        }
    }
}

/// The mean of per-seed values with its 95 % confidence interval.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Interval {
    /// The mean over seeds.
    pub mean: f64,
    /// Lower end of the 95 % interval.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Seeds.
    pub n: usize,
}

impl Interval {
    /// The mean of `values` with its two-sided 95 % Student-t interval (a point for one
    /// value; NaN for none).
    pub fn t95(values: &[f64]) -> Self {
        if values.is_empty() {
            return Self { mean: f64::NAN, lo: f64::NAN, hi: f64::NAN, n: 0 };
        }
        let (mean, _) = mean_sd(values);
        let h = ci95_half_width(values);
        Self { mean, lo: mean - h, hi: mean + h, n: values.len() }
    }

    /// "1.23 [0.98, 1.48]" with `digits` decimals.
    pub fn show(&self, digits: usize) -> String {
        format!("{:.*} [{:.*}, {:.*}]", digits, self.mean, digits, self.lo, digits, self.hi)
    }
}

/// Which side of the threshold the thesis puts the statistic on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// The statistic is claimed to exceed the threshold.
    Above,
    /// The statistic is claimed to stay under it.
    Below,
}

/// One claim about a per-seed statistic, with its values and interval.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Claim {
    /// What the statistic is, in words ("TD3's mean total reward − the LQR's, |θ₀| ≥ 30°").
    pub statistic: String,
    /// The statistic's value per seed.
    pub values: Vec<f64>,
    /// Their mean and 95 % interval.
    pub interval: Interval,
    /// The side the thesis claims.
    pub side: Side,
    /// The threshold the claim compares with.
    pub threshold: f64,
    /// The statistic is computed exactly, not sampled over seeds (a sweep of a deterministic
    /// solver): its single value is compared with the threshold as it is.
    pub exact: bool,
}

impl Claim {
    /// The claim that `statistic` (one value per seed) lies on `side` of `threshold`.
    pub fn new(statistic: impl Into<String>, values: Vec<f64>, side: Side, threshold: f64) -> Self {
        let interval = Interval::t95(&values);
        Self { statistic: statistic.into(), values, interval, side, threshold, exact: false }
    }

    /// The claim that an exactly computed `value` lies on `side` of `threshold`: agrees or
    /// disagrees by the value itself (inconclusive only on the threshold), with no interval.
    pub fn exact(statistic: impl Into<String>, value: f64, side: Side, threshold: f64) -> Self {
        let interval = Interval { mean: value, lo: value, hi: value, n: 1 };
        Self { statistic: statistic.into(), values: vec![value], interval, side, threshold, exact: true }
    }

    /// The same claim about a statistic that can only take values in `[lo, hi]` (a share in
    /// [0, 1]): the interval is cut to that range, which changes no verdict about a threshold
    /// inside it.
    pub fn within(mut self, lo: f64, hi: f64) -> Self {
        self.interval.lo = self.interval.lo.clamp(lo, hi);
        self.interval.hi = self.interval.hi.clamp(lo, hi);
        self
    }

    /// The verdict of the interval against the threshold (see the module docs).
    pub fn verdict(&self) -> Verdict {
        let Interval { lo, hi, n, .. } = self.interval;
        if (n < 2 && !self.exact) || lo.is_nan() || hi.is_nan() {
            return Verdict::Inconclusive;
        }
        let (claimed, other) = match self.side {
            Side::Above => (lo > self.threshold, hi < self.threshold),
            Side::Below => (hi < self.threshold, lo > self.threshold),
        };
        if claimed {
            Verdict::Agrees
        } else if other {
            Verdict::Disagrees
        } else {
            Verdict::Inconclusive
        }
    }

    /// "statistic: mean [lo, hi] over n seeds (claim > threshold)".
    pub fn describe(&self, digits: usize) -> String {
        let op = match self.side {
            Side::Above => ">",
            Side::Below => "<",
        };
        if self.exact {
            return format!(
                "{}: {:.*} (exact; claimed: {op} {})",
                self.statistic,
                digits,
                self.interval.mean,
                trim_number(self.threshold, digits)
            );
        }
        format!(
            "{}: {} over {} seeds (thesis: {op} {})",
            self.statistic,
            self.interval.show(digits),
            self.interval.n,
            trim_number(self.threshold, digits)
        )
    }
}

fn trim_number(v: f64, digits: usize) -> String {
    if v == v.round() {
        format!("{v:.0}")
    } else {
        format!("{v:.digits$}")
    }
}

/// Welch's 95 % interval of the difference of two independent samples' means (a − b), with
/// the Welch–Satterthwaite degrees of freedom.
pub fn welch_difference(a: &[f64], b: &[f64]) -> Interval {
    let n = a.len().min(b.len());
    let (ma, sa) = mean_sd(a);
    let (mb, sb) = mean_sd(b);
    let diff = ma - mb;
    if a.len() < 2 || b.len() < 2 {
        return Interval { mean: diff, lo: f64::NAN, hi: f64::NAN, n };
    }
    let (va, vb) = (sa * sa / a.len() as f64, sb * sb / b.len() as f64);
    let se = (va + vb).sqrt();
    if se == 0.0 {
        return Interval { mean: diff, lo: diff, hi: diff, n };
    }
    let df = (va + vb).powi(2)
        / (va * va / (a.len() as f64 - 1.0) + vb * vb / (b.len() as f64 - 1.0)).max(f64::MIN_POSITIVE);
    let h = super::seeds::t975(df) * se;
    Interval { mean: diff, lo: diff - h, hi: diff + h, n }
}
