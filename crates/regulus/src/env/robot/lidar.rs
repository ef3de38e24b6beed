//! A planar laser scanner: N beams fanned symmetrically about the heading, each an exact ray
//! cast against the arena ([`Arena::ray`]), with optional Gaussian range noise.
//!
//! Beam k of N points at heading + α_k with α_k = −fov/2 + k·fov/(N−1) (both edges included;
//! a single beam points straight ahead). A full circle (fov = 360°) uses α_k = −180° + k·360°/N
//! so that no direction is doubled. The default — 10 beams over the 180° in front, 3.5 m range
//! — is the mapless-navigation setting the survey cites (§1) with the TurtleBot3 LDS's range.
//! Ranges are measured from the robot's centre, where the scanner sits.

use super::arena::{Arena, Vec2};
use crate::env::EnvError;
use rand::Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// Settings of the laser scanner.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LidarParams {
    /// Number of beams (default 10).
    pub beams: usize,
    /// Field of view \[deg\], centred on the heading (default 180; at most 360).
    pub fov_deg: f64,
    /// Maximum range \[m\] (default 3.5): nothing nearer reads as this.
    pub max_range: f64,
    /// Standard deviation of zero-mean Gaussian noise added to each range \[m\] (default 0);
    /// noisy ranges are clipped to \[0, max_range\].
    pub noise_std: f64,
}

impl Default for LidarParams {
    fn default() -> Self {
        Self { beams: 10, fov_deg: 180.0, max_range: 3.5, noise_std: 0.0 }
    }
}

/// The scanner, with its beam directions precomputed.
#[derive(Debug, Clone)]
pub struct Lidar {
    params: LidarParams,
    /// (cos α_k, sin α_k) per beam, in the robot frame.
    offsets: Vec<Vec2>,
    angles: Vec<f64>,
    noise: Option<Normal<f64>>,
}

impl Lidar {
    /// Builds the scanner, checking its settings.
    pub fn new(params: LidarParams) -> Result<Self, EnvError> {
        if params.beams == 0 || params.beams > 4096 {
            return Err(EnvError::InvalidConfig(format!(
                "lidar.beams = {} must lie in 1..=4096",
                params.beams
            )));
        }
        if !(params.fov_deg.is_finite() && params.fov_deg > 0.0 && params.fov_deg <= 360.0) {
            return Err(EnvError::InvalidConfig(format!(
                "lidar.fov_deg = {} must lie in (0, 360]",
                params.fov_deg
            )));
        }
        if !(params.max_range.is_finite() && params.max_range > 0.0) {
            return Err(EnvError::InvalidConfig(format!(
                "lidar.max_range = {} must be finite and > 0",
                params.max_range
            )));
        }
        if !(params.noise_std.is_finite() && params.noise_std >= 0.0) {
            return Err(EnvError::InvalidConfig(format!(
                "lidar.noise_std = {} must be finite and ≥ 0",
                params.noise_std
            )));
        }
        let n = params.beams;
        let fov = params.fov_deg.to_radians();
        let angles: Vec<f64> = (0..n)
            .map(|k| {
                if params.fov_deg >= 360.0 {
                    -std::f64::consts::PI + k as f64 * fov / n as f64
                } else if n == 1 {
                    0.0
                } else {
                    -0.5 * fov + k as f64 * fov / (n - 1) as f64
                }
            })
            .collect();
        let offsets = angles.iter().map(|a| [a.cos(), a.sin()]).collect();
        let noise = (params.noise_std > 0.0).then(|| Normal::new(0.0, params.noise_std).expect("std ≥ 0"));
        Ok(Self { params, offsets, angles, noise })
    }

    /// The settings.
    pub fn params(&self) -> &LidarParams {
        &self.params
    }

    /// The beam angles relative to the heading \[rad\].
    pub fn angles(&self) -> &[f64] {
        &self.angles
    }

    /// Number of beams.
    pub fn beams(&self) -> usize {
        self.offsets.len()
    }

    /// Writes the noiseless range of every beam from `pose` = (x, y, heading) into `out`
    /// (length [`Lidar::beams`]).
    #[inline]
    pub fn scan(&self, arena: &Arena, pose: [f64; 3], out: &mut [f64]) {
        const CHUNK: usize = 32;
        let (s, c) = pose[2].sin_cos();
        let mut dirs = [[0.0; 2]; CHUNK];
        for (offsets, out) in self.offsets.chunks(CHUNK).zip(out.chunks_mut(CHUNK)) {
            for (d, [ca, sa]) in dirs.iter_mut().zip(offsets) {
                *d = [c * ca - s * sa, s * ca + c * sa];
            }
            arena.rays([pose[0], pose[1]], &dirs[..offsets.len()], self.params.max_range, out);
        }
    }

    /// [`Lidar::scan`] plus the configured noise, drawn from `rng`, clipped to \[0, max_range\].
    #[inline]
    pub fn scan_noisy(&self, arena: &Arena, pose: [f64; 3], rng: &mut impl Rng, out: &mut [f64]) {
        self.scan(arena, pose, out);
        if let Some(noise) = &self.noise {
            for o in out.iter_mut() {
                *o = (*o + noise.sample(rng)).clamp(0.0, self.params.max_range);
            }
        }
    }
}
