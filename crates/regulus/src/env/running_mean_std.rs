//! Running mean and variance of a stream of vectors (Chan et al.'s parallel update, as
//! SB3's and Gymnasium's `RunningMeanStd`): the statistics that observation normalization
//! divides by, shared by the `NormalizeObservation` wrapper and PPO (which normalizes inside the
//! agent, as SB3's `VecNormalize` does, so that the statistics travel with its checkpoint).

/// Running mean and variance per coordinate, starting from mean 0, variance 1 and the
/// pseudo-count 1e-4 (SB3's and Gymnasium's start).
#[derive(Debug, Clone)]
pub struct RunningMeanStd {
    mean: Vec<f64>,
    var: Vec<f64>,
    count: f64,
    batch_mean: Vec<f64>,
    batch_var: Vec<f64>,
}

impl PartialEq for RunningMeanStd {
    /// Equal statistics (the scratch space of an update does not count).
    fn eq(&self, other: &Self) -> bool {
        self.mean == other.mean && self.var == other.var && self.count == other.count
    }
}

/// Normalized values are clipped to ±this (SB3's `VecNormalize` `clip_obs`).
pub(crate) const CLIP_OBS: f64 = 10.0;

impl RunningMeanStd {
    /// Fresh statistics for `dim` values.
    pub fn new(dim: usize) -> Self {
        Self {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: 1e-4,
            batch_mean: vec![0.0; dim],
            batch_var: vec![0.0; dim],
        }
    }

    /// Adds the rows of `x` (`rows × dim`) by the parallel update of Chan et al.
    pub fn update(&mut self, x: &[f64]) {
        let d = self.mean.len();
        let rows = x.len() / d;
        if rows == 0 {
            return;
        }
        self.batch_mean.fill(0.0);
        self.batch_var.fill(0.0);
        for row in x.chunks_exact(d) {
            for (m, v) in self.batch_mean.iter_mut().zip(row) {
                *m += v / rows as f64;
            }
        }
        for row in x.chunks_exact(d) {
            for ((s, v), m) in self.batch_var.iter_mut().zip(row).zip(&self.batch_mean) {
                *s += (v - m) * (v - m) / rows as f64;
            }
        }
        let (n_a, n_b) = (self.count, rows as f64);
        let total = n_a + n_b;
        for i in 0..d {
            let delta = self.batch_mean[i] - self.mean[i];
            let m2 = self.var[i] * n_a + self.batch_var[i] * n_b + delta * delta * n_a * n_b / total;
            self.mean[i] += delta * n_b / total;
            self.var[i] = m2 / total;
        }
        self.count = total;
    }

    /// The running mean.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// The running (population) variance.
    pub fn var(&self) -> &[f64] {
        &self.var
    }

    /// Coordinate `i` of a value, normalized with ε = 1e-8 and clipped to ±10 (SB3's
    /// `VecNormalize`).
    pub fn normalize_value(&self, i: usize, x: f64) -> f32 {
        let z = (x - self.mean[i]) / (self.var[i] + 1e-8).sqrt();
        z.clamp(-CLIP_OBS, CLIP_OBS) as f32
    }

    /// Normalizes the rows of `x` into `out` by [`RunningMeanStd::normalize_value`].
    pub fn normalize(&self, x: &[f64], out: &mut [f32]) {
        let d = self.mean.len();
        for (row, o) in x.chunks_exact(d).zip(out.chunks_exact_mut(d)) {
            for i in 0..d {
                o[i] = self.normalize_value(i, row[i]);
            }
        }
    }

    /// Normalizes rows of f32 values (`rows × dim`) in place, as [`RunningMeanStd::normalize`]
    /// does (what a replay buffer stores and an off-policy agent acts on).
    pub fn normalize_in_place(&self, x: &mut [f32]) {
        let d = self.mean.len();
        for row in x.chunks_exact_mut(d) {
            for (i, v) in row.iter_mut().enumerate() {
                *v = self.normalize_value(i, *v as f64);
            }
        }
    }

    /// The statistics as bits, for an exact JSON round trip.
    pub(crate) fn to_bits(&self) -> (Vec<u64>, Vec<u64>, u64) {
        (
            self.mean.iter().map(|v| v.to_bits()).collect(),
            self.var.iter().map(|v| v.to_bits()).collect(),
            self.count.to_bits(),
        )
    }

    /// Statistics restored from [`RunningMeanStd::to_bits`].
    pub(crate) fn from_bits(mean: &[u64], var: &[u64], count: u64) -> Self {
        let d = mean.len();
        Self {
            mean: mean.iter().map(|&b| f64::from_bits(b)).collect(),
            var: var.iter().map(|&b| f64::from_bits(b)).collect(),
            count: f64::from_bits(count),
            batch_mean: vec![0.0; d],
            batch_var: vec![0.0; d],
        }
    }
}

/// The statistics as their bits, so that a checkpoint's JSON round trip is exact.
#[derive(serde::Serialize, serde::Deserialize)]
struct Bits {
    mean: Vec<u64>,
    var: Vec<u64>,
    count: u64,
}

impl serde::Serialize for RunningMeanStd {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let (mean, var, count) = self.to_bits();
        Bits { mean, var, count }.serialize(s)
    }
}

impl<'de> serde::Deserialize<'de> for RunningMeanStd {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let bits = Bits::deserialize(d)?;
        if bits.mean.len() != bits.var.len() {
            return Err(serde::de::Error::custom(
                "observation statistics with unequal mean and variance lengths",
            ));
        }
        Ok(Self::from_bits(&bits.mean, &bits.var, bits.count))
    }
}
