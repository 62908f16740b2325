//! The categorical distribution of a discrete policy: `pi(a|s) = softmax(logits(s))_a`.

use super::finite_rows;
use crate::Result;
use candle_core::{Tensor, D};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Categorical distributions over `n` actions for a batch of states, from logits `(batch, n)`.
pub struct Categorical {
    logits: Tensor,
    log_p: Tensor,
}

impl Categorical {
    /// The distributions with the given logits `(batch, n)`. Keeps
    /// `log pi(.|s) = logits - logsumexp(logits)`, computed as candle's `log_softmax` does:
    /// `(l - max) - ln(sum_j exp(l_j - max))`.
    pub fn new(logits: &Tensor) -> Result<Self> {
        Ok(Self {
            log_p: candle_nn::ops::log_softmax(logits, D::Minus1)?,
            logits: logits.clone(),
        })
    }

    /// `log pi(a|s)` of every action, `(batch, n)`, differentiable.
    pub fn log_probs(&self) -> &Tensor {
        &self.log_p
    }

    /// `log pi(a|s)` of the `u32 (batch,)` action indices, `(batch,)`, differentiable.
    pub fn log_prob(&self, actions: &Tensor) -> Result<Tensor> {
        Ok(self.log_p.gather(&actions.unsqueeze(1)?, 1)?.squeeze(1)?)
    }

    /// The entropy `H = -sum_a pi(a|s) log pi(a|s)` per state, `(batch,)`, differentiable.
    pub fn entropy(&self) -> Result<Tensor> {
        Ok((self.log_p.exp()? * &self.log_p)?.sum(1)?.neg()?)
    }

    /// One index per state drawn by inversion: one `u ~ U[0, 1)` (`rng.random::<f32>()`) per
    /// state, and the first index whose cumulative probability `sum_{j<=i} exp(l_j - lse)`
    /// exceeds `u` (the last index if rounding leaves the sum below `u`). As `f32` rows.
    pub fn sample(&self, rng: &mut ChaCha8Rng) -> Result<Vec<f32>> {
        self.draw_all(Some(rng))
    }

    /// The most probable index of each state (the first of equal ones), as `f32` rows.
    pub fn mode(&self) -> Result<Vec<f32>> {
        self.draw_all(None)
    }

    fn draw_all(&self, rng: Option<&mut ChaCha8Rng>) -> Result<Vec<f32>> {
        let rows = finite_rows(&self.logits)?;
        let n = rows.first().map_or(1, |r| r.len().max(1));
        let flat: Vec<f32> = rows.into_iter().flatten().collect();
        Ok(draw(&flat, n, rng))
    }
}

/// One index per row of logits `(batch, n)` (row-major): drawn as [`Categorical::sample`] with
/// `rng`, the mode as [`Categorical::mode`] without; as `f32` rows. The one implementation
/// behind both the tensor distribution and the engine policy, so they draw the same numbers.
pub fn draw(logits: &[f32], n: usize, mut rng: Option<&mut ChaCha8Rng>) -> Vec<f32> {
    logits
        .chunks_exact(n)
        .map(|row| match rng.as_deref_mut() {
            Some(r) => inverse_cdf(row, r) as f32,
            None => argmax(row) as f32,
        })
        .collect()
}

/// The index whose cumulative probability first exceeds one uniform draw.
fn inverse_cdf(row: &[f32], rng: &mut ChaCha8Rng) -> usize {
    let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let lse = max + row.iter().map(|&l| (l - max).exp()).sum::<f32>().ln();
    let u: f32 = rng.random();
    let mut acc = 0.0;
    for (i, &l) in row.iter().enumerate() {
        acc += (l - lse).exp();
        if u < acc {
            return i;
        }
    }
    row.len() - 1
}

/// The index of the largest value, the first of equal ones.
fn argmax(row: &[f32]) -> usize {
    let mut best = 0;
    for (i, &v) in row.iter().enumerate() {
        if v > row[best] {
            best = i;
        }
    }
    best
}
