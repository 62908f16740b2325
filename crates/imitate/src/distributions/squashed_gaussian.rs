//! The tanh-squashed Gaussian of SAC's policy: `a = scale * tanh(u) + bias` with
//! `u ~ N(mu(s), diag(sigma(s))^2)`, where the network outputs `mu` and a raw log-std per
//! dimension (CleanRL's SAC actor; SB3's `SquashedDiagGaussianDistribution`).

use super::{finite_rows, HALF_LN_2PI};
use crate::{nn, Error, Result};
use candle_core::Tensor;
use imitate_envs::Space;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Lower bound of a squashed policy's log-std (CleanRL's SAC).
pub const LOG_STD_MIN: f64 = -5.0;
/// Upper bound of a squashed policy's log-std; see [`LOG_STD_MIN`].
pub const LOG_STD_MAX: f64 = 2.0;

/// The affine map `a = scale * y + bias` from `(-1, 1)` onto an action box `[low, high]`:
/// `scale = (high - low) / 2`, `bias = (high + low) / 2`.
pub struct Squash {
    dim: usize,
    scale: Vec<f32>,
    bias: Vec<f32>,
    scale_t: Tensor,
    bias_t: Tensor,
    log_scale_sum: f64,
}

impl Squash {
    /// The map onto `space`, which must be a box with finite bounds, `low < high`.
    ///
    /// # Errors
    /// [`Error::Config`] for a discrete space, infinite bounds or `low >= high`.
    pub fn new(space: &Space) -> Result<Self> {
        let Space::Box { low, high } = space else {
            return Err(Error::Config(
                "a squashed (SAC) policy needs a continuous (Box) action space".into(),
            ));
        };
        if low.iter().chain(high).any(|v| !v.is_finite())
            || low.iter().zip(high).any(|(l, h)| l >= h)
        {
            return Err(Error::Config(
                "a squashed (SAC) policy needs finite action bounds with low < high".into(),
            ));
        }
        let scale: Vec<f32> = low.iter().zip(high).map(|(l, h)| (h - l) / 2.0).collect();
        let bias: Vec<f32> = low.iter().zip(high).map(|(l, h)| (h + l) / 2.0).collect();
        let (dim, dev) = (low.len(), nn::device());
        Ok(Self {
            dim,
            scale_t: Tensor::from_slice(&scale, (1, dim), &dev)?,
            bias_t: Tensor::from_slice(&bias, (1, dim), &dev)?,
            log_scale_sum: scale.iter().map(|&s| (s as f64).ln()).sum(),
            scale,
            bias,
        })
    }

    /// The action dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// `scale_i = (high_i - low_i) / 2`.
    pub fn scale(&self) -> &[f32] {
        &self.scale
    }

    /// `bias_i = (high_i + low_i) / 2`.
    pub fn bias(&self) -> &[f32] {
        &self.bias
    }

    /// `sum_i ln(scale_i)`, the affine map's part of the change of variables.
    pub fn log_scale_sum(&self) -> f64 {
        self.log_scale_sum
    }

    /// One action per row of a squashed policy's network output `out` (`(batch, 2 dim)`
    /// row-major: means, then raw log-stds): `a_i = scale_i tanh(mu_i + sigma_i z_i) + bias_i`
    /// in `f64` with `z_i ~ N(0, 1)` drawn in order of row and then dimension
    /// (`rng.sample(StandardNormal)`), or `z = 0` without `rng` (the squashed mean), and
    /// `log sigma_i` recomputed in `f64` from the raw output; flat `f32` rows in the box.
    pub fn draw(&self, out: &[f32], mut rng: Option<&mut ChaCha8Rng>) -> Vec<f32> {
        let d = self.dim;
        let half = 0.5 * (LOG_STD_MAX - LOG_STD_MIN);
        let mut actions = Vec::with_capacity(out.len() / 2);
        for row in out.chunks_exact(2 * d) {
            for i in 0..d {
                let log_std = LOG_STD_MIN + half * ((row[d + i] as f64).tanh() + 1.0);
                let z: f64 = match rng.as_deref_mut() {
                    None => 0.0,
                    Some(r) => r.sample(rand_distr::StandardNormal),
                };
                let u = row[i] as f64 + log_std.exp() * z;
                actions.push((self.scale[i] as f64 * u.tanh() + self.bias[i] as f64) as f32);
            }
        }
        actions
    }

    /// `a = scale * tanh(u) + bias` of pre-squash values `u` `(batch, dim)`, differentiable.
    pub fn squash(&self, u: &Tensor) -> Result<Tensor> {
        let (scale, bias) = self.affine(u)?;
        Ok(u.tanh()?.broadcast_mul(&scale)?.broadcast_add(&bias)?)
    }

    /// `u = atanh(y)`, `y = (a - bias) / scale` clamped into `[-1 + 1e-6, 1 - 1e-6]` (so that
    /// actions on the bounds stay finite), computed as `ln((1 + y) / (1 - y)) / 2`.
    pub fn unsquash(&self, actions: &Tensor) -> Result<Tensor> {
        let (scale, bias) = self.affine(actions)?;
        let y = actions
            .broadcast_sub(&bias)?
            .broadcast_div(&scale)?
            .clamp(-1.0 + 1e-6, 1.0 - 1e-6)?;
        Ok(((((&y + 1.0)? / (1.0 - &y)?)?.log()?) * 0.5)?)
    }

    /// `scale` and `bias` as `(1, dim)` tensors of `like`'s dtype (`f32` unless a test asks for
    /// `f64`).
    fn affine(&self, like: &Tensor) -> Result<(Tensor, Tensor)> {
        let dt = like.dtype();
        Ok((self.scale_t.to_dtype(dt)?, self.bias_t.to_dtype(dt)?))
    }
}

/// Tanh-squashed diagonal Gaussians for a batch of states, from the network's output
/// `(batch, 2 dim)`: the means `mu` and then the raw log-stds, which `tanh` maps into
/// `[LOG_STD_MIN, LOG_STD_MAX]`: `log sigma = MIN + (MAX - MIN) (tanh(raw) + 1) / 2`.
pub struct SquashedGaussian<'a> {
    squash: &'a Squash,
    out: Tensor,
    mu: Tensor,
    log_std: Tensor,
}

impl<'a> SquashedGaussian<'a> {
    /// The distributions of the network output `out` `(batch, 2 dim)` onto `squash`'s box.
    pub fn new(out: &Tensor, squash: &'a Squash) -> Result<Self> {
        let dim = squash.dim;
        let mu = out.narrow(1, 0, dim)?;
        let raw = out.narrow(1, dim, dim)?.tanh()?;
        let log_std = ((raw + 1.0)? * (0.5 * (LOG_STD_MAX - LOG_STD_MIN)))? + LOG_STD_MIN;
        Ok(Self {
            squash,
            out: out.clone(),
            mu,
            log_std: log_std?,
        })
    }

    /// The means of `u`, `(batch, dim)`.
    pub fn mean(&self) -> &Tensor {
        &self.mu
    }

    /// The log-stds of `u`, `(batch, dim)`, inside `[LOG_STD_MIN, LOG_STD_MAX]`.
    pub fn log_std(&self) -> &Tensor {
        &self.log_std
    }

    /// `log pi(a|s)` at pre-squash values `u` with standardised `z = (u - mu) / sigma`, both
    /// `(batch, dim)`, by the change of variables of SAC (Haarnoja et al. 2018, Eq. 21) with the
    /// affine rescaling: `log pi(a|s) = log N(u; mu, sigma) - sum_i ln(scale_i (1 - tanh(u_i)^2))`,
    /// where `ln(1 - tanh(u)^2) = 2 (ln 2 - u - softplus(-2u))` is the stable form. `(batch,)`,
    /// differentiable in `u`, `z` and the network output.
    pub fn log_prob_at(&self, u: &Tensor, z: &Tensor) -> Result<Tensor> {
        let log_n = ((z.sqr()? * -0.5)? - &self.log_std)? - HALF_LN_2PI;
        let log_jac = ((nn::softplus(&(u * -2.0)?)? + u)?.neg()? + std::f64::consts::LN_2)? * 2.0;
        Ok(((log_n? - log_jac?)?.sum(1)? - self.squash.log_scale_sum)?)
    }

    /// `log pi(a|s)` of actions `(batch, dim)` inside the box, `(batch,)`, differentiable:
    /// [`Self::log_prob_at`] at `u = atanh((a - bias) / scale)` ([`Squash::unsquash`]).
    pub fn log_prob(&self, actions: &Tensor) -> Result<Tensor> {
        let u = self.squash.unsquash(actions)?;
        let z = ((&u - &self.mu)? / self.log_std.exp()?)?;
        self.log_prob_at(&u, &z)
    }

    /// SAC's single-sample entropy estimate `-log pi(a|s)` at the given log-probabilities (there
    /// is no closed form), `(batch,)`.
    pub fn entropy_estimate(log_prob: &Tensor) -> Result<Tensor> {
        Ok(log_prob.neg()?)
    }

    /// A reparameterised sample `a = scale * tanh(mu + sigma * noise) + bias` and its
    /// `log pi(a|s)` ([`Self::log_prob_at`] at `u = mu + sigma * noise`, `z = noise`), both
    /// differentiable in the network output (SAC's actor loss). `noise` is standard normal,
    /// `(batch, dim)`.
    pub fn rsample(&self, noise: &Tensor) -> Result<(Tensor, Tensor)> {
        let u = (&self.mu + (self.log_std.exp()? * noise)?)?;
        let a = self.squash.squash(&u)?;
        let log_prob = self.log_prob_at(&u, noise)?;
        Ok((a, log_prob))
    }

    /// One action per state, `a_i = scale_i tanh(mu_i + sigma_i z_i) + bias_i` in `f64` with
    /// `z_i ~ N(0, 1)` drawn in order of state and then dimension (`rng.sample(StandardNormal)`)
    /// and `log sigma_i` recomputed in `f64` from the raw output; flat `f32` rows in the box.
    pub fn sample(&self, rng: &mut ChaCha8Rng) -> Result<Vec<f32>> {
        self.draw(Some(rng))
    }

    /// The squashed mean `scale * tanh(mu) + bias` of each state (in `f64`), as flat `f32` rows.
    pub fn mode(&self) -> Result<Vec<f32>> {
        self.draw(None)
    }

    /// `scale tanh(mu + sigma z) + bias` with `z` drawn from `rng`, or `z = 0` without one.
    fn draw(&self, rng: Option<&mut ChaCha8Rng>) -> Result<Vec<f32>> {
        let rows: Vec<f32> = finite_rows(&self.out)?.into_iter().flatten().collect();
        Ok(self.squash.draw(&rows, rng))
    }
}
