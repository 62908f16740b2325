//! The diagonal Gaussian of a continuous PPO policy: `pi(.|s) = N(mu(s), diag(sigma)^2)` with a
//! state-independent `sigma = exp(log_std)` (SB3's `DiagGaussianDistribution`, CleanRL's PPO).

use super::{finite_rows, HALF_LN_2PI};
use crate::Result;
use candle_core::Tensor;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Diagonal Gaussians for a batch of states: means `(batch, dim)` and one log-std `(dim,)`
/// shared by every state.
pub struct DiagGaussian {
    mean: Tensor,
    log_std: Tensor,
}

impl DiagGaussian {
    /// The distributions with means `mean` `(batch, dim)` (the network's output) and log-std
    /// `log_std` `(dim,)` (a parameter).
    pub fn new(mean: &Tensor, log_std: &Tensor) -> Self {
        Self {
            mean: mean.clone(),
            log_std: log_std.clone(),
        }
    }

    /// `log pi(a|s) = sum_i -z_i^2 / 2 - log sigma_i - ln(2 pi) / 2` with
    /// `z_i = (a_i - mu_i) / sigma_i`, of actions `(batch, dim)`; `(batch,)`, differentiable in
    /// the means and the log-std.
    pub fn log_prob(&self, actions: &Tensor) -> Result<Tensor> {
        let ls = self.log_std.unsqueeze(0)?;
        let z = (actions - &self.mean)?.broadcast_div(&ls.exp()?)?;
        let per_dim = ((z.sqr()? * -0.5)?.broadcast_sub(&ls)? - HALF_LN_2PI)?;
        Ok(per_dim.sum(1)?)
    }

    /// The entropy `H = sum_i 1/2 + ln(2 pi) / 2 + log sigma_i`, the same for every state,
    /// `(batch,)`, differentiable in the log-std.
    pub fn entropy(&self) -> Result<Tensor> {
        let h = (&self.log_std + (0.5 + HALF_LN_2PI))?.sum_all()?;
        Ok(h.broadcast_as(self.mean.dim(0)?)?.contiguous()?)
    }

    /// One action per state, `a_i = mu_i + sigma_i z_i` in `f64` with `z_i ~ N(0, 1)` drawn in
    /// order of state and then dimension (`rng.sample(StandardNormal)`); flat `f32` rows,
    /// unbounded (clip them for the environment, see `EnvActions::from_rows`).
    pub fn sample(&self, rng: &mut ChaCha8Rng) -> Result<Vec<f32>> {
        self.draw(Some(rng))
    }

    /// The mean of each state, the most probable action, as flat `f32` rows.
    pub fn mode(&self) -> Result<Vec<f32>> {
        self.draw(None)
    }

    /// `mu + sigma z` with `z` drawn from `rng`, or `z = 0` without one.
    fn draw(&self, rng: Option<&mut ChaCha8Rng>) -> Result<Vec<f32>> {
        let ls = self.log_std.to_vec1::<f32>()?;
        let rows: Vec<f32> = finite_rows(&self.mean)?.into_iter().flatten().collect();
        Ok(draw(&rows, &ls, rng))
    }
}

/// One action per row of means `(batch, dim)` (row-major) with log-std `log_std` `(dim,)`:
/// `mu + sigma z` in `f64`, `z ~ N(0, 1)` drawn from `rng` in order of row and then dimension,
/// or `z = 0` without it. The one implementation behind both the tensor distribution and the
/// engine policy, so they draw the same numbers.
pub fn draw(mean: &[f32], log_std: &[f32], mut rng: Option<&mut ChaCha8Rng>) -> Vec<f32> {
    let mut out = Vec::with_capacity(mean.len());
    for row in mean.chunks_exact(log_std.len().max(1)) {
        for (&mu, &ls) in row.iter().zip(log_std) {
            let z: f64 = match rng.as_deref_mut() {
                None => 0.0,
                Some(r) => r.sample(rand_distr::StandardNormal),
            };
            out.push((mu as f64 + (ls as f64).exp() * z) as f32);
        }
    }
    out
}
