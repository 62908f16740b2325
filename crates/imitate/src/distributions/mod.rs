//! The action distributions of a policy, one file each, in the manner of Stable-Baselines3's
//! `distributions.py`: each is built from the network's output for a batch of states and gives
//! the log-probability of given actions (a differentiable tensor), the entropy, a sample drawn
//! with the caller's generator and the mode.
//!
//! * [`Categorical`]: `pi(a|s) = softmax(logits(s))` over `n` actions (PPO, BC, GAIL on discrete
//!   spaces).
//! * [`DiagGaussian`]: `N(mu(s), diag(sigma)^2)` with a state-independent `sigma` (PPO on boxes).
//! * [`SquashedGaussian`]: `a = scale * tanh(u) + bias`, `u ~ N(mu(s), diag(sigma(s))^2)` (SAC),
//!   with the affine map [`Squash`].
//!
//! There is one log-probability implementation per distribution, the tensor one: training
//! differentiates it and acting evaluates it on the sampled actions, so the log-probability a
//! rollout records is bit for bit the one training recomputes. Sampling reads the network's
//! output as plain numbers and draws, per row and then per dimension, exactly the numbers the
//! policy has always drawn, so seeded runs keep their actions.

pub mod categorical;
pub mod diag_gaussian;
pub mod squashed_gaussian;

pub use categorical::Categorical;
pub use diag_gaussian::DiagGaussian;
pub use squashed_gaussian::{Squash, SquashedGaussian, LOG_STD_MAX, LOG_STD_MIN};

use crate::{Error, Result};
use candle_core::Tensor;

/// `ln(2 pi) / 2`, the constant of a standard normal's log-density.
pub const HALF_LN_2PI: f64 = 0.918_938_533_204_672_7;

/// The rows of a `(batch, width)` network output as plain numbers, for sampling.
///
/// # Errors
/// Some output is NaN or infinite ([`Error::NonFinite`]): nothing can be sampled from it.
pub(crate) fn finite_rows(out: &Tensor) -> Result<Vec<Vec<f32>>> {
    let rows = out.to_vec2::<f32>()?;
    if rows.iter().flatten().any(|v| !v.is_finite()) {
        return Err(Error::NonFinite("policy outputs".into()));
    }
    Ok(rows)
}
