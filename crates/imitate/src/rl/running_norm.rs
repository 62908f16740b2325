//! Running observation normalization for PPO, as SB3's `VecNormalize` (`norm_obs=True`):
//! per-feature mean and variance over every observation seen (Chan et al.'s parallel update,
//! SB3's `RunningMeanStd` with `epsilon = 1e-4`), then `clip((x - mean) / sqrt(var + 1e-8), ±10)`.
//!
//! The map is frozen while a rollout is collected and learned from, and refreshed after the
//! update, so PPO's probability ratios compare the same inputs; rollouts keep the raw
//! observations (GAIL's discriminator and demonstrations see those).

use crate::nn::InputTransform;
use crate::Result;
use serde::{Deserialize, Serialize};

/// SB3's `clip_obs`.
pub const CLIP_OBS: f32 = 10.0;
/// SB3's variance guard.
const EPS: f64 = 1e-8;

/// Per-feature running mean and variance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunningMeanStd {
    /// Means.
    pub mean: Vec<f64>,
    /// Population variances.
    pub var: Vec<f64>,
    /// Number of observations (starting from SB3's 1e-4).
    pub count: f64,
}

impl RunningMeanStd {
    /// Mean 0, variance 1, count 1e-4: the identity map until data arrives.
    pub fn new(dim: usize) -> Self {
        Self {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: 1e-4,
        }
    }

    /// Folds in the rows of `batch` (`n * dim`, row-major).
    pub fn update(&mut self, batch: &[f32]) {
        let d = self.mean.len();
        let n = batch.len() / d;
        if n == 0 {
            return;
        }
        let mut bm = vec![0.0f64; d];
        for row in batch.chunks_exact(d) {
            for (m, &x) in bm.iter_mut().zip(row) {
                *m += x as f64;
            }
        }
        bm.iter_mut().for_each(|m| *m /= n as f64);
        let mut bv = vec![0.0f64; d];
        for row in batch.chunks_exact(d) {
            for ((v, &x), m) in bv.iter_mut().zip(row).zip(&bm) {
                *v += (x as f64 - m).powi(2);
            }
        }
        bv.iter_mut().for_each(|v| *v /= n as f64);
        let (ca, cb) = (self.count, n as f64);
        let tot = ca + cb;
        for i in 0..d {
            let delta = bm[i] - self.mean[i];
            let m2 = self.var[i] * ca + bv[i] * cb + delta * delta * ca * cb / tot;
            self.mean[i] += delta * cb / tot;
            self.var[i] = m2 / tot;
        }
        self.count = tot;
    }

    /// The frozen map `clip((x - mean) / sqrt(var + eps), ±CLIP_OBS)`.
    pub fn transform(&self) -> Result<InputTransform> {
        let mul: Vec<f32> = self
            .var
            .iter()
            .map(|v| (1.0 / (v + EPS).sqrt()) as f32)
            .collect();
        let add: Vec<f32> = self
            .mean
            .iter()
            .zip(&mul)
            .map(|(m, &k)| (-m * k as f64) as f32)
            .collect();
        InputTransform::new(mul, add)?.with_clip(CLIP_OBS)
    }
}
