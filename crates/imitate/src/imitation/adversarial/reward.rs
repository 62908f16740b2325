//! How the discriminator's logits become the generator's rewards. GAIL's is the one form
//! today; AIRL's `log D - log(1 - D)` adds a variant here, not a copy of the learner.

use super::super::discriminator::reward_from_logits;
use crate::Result;
use candle_core::Tensor;

/// A reward form over discriminator logits `x` (`D = sigmoid(x)`, the probability that a pair
/// is the policy's).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RewardForm {
    /// GAIL's `-log D(s, a)` (Ho & Ermon 2016; the paper's Algorithm 1, line 11): positive,
    /// larger where the pair looks like the expert's.
    #[default]
    Gail,
}

impl RewardForm {
    /// One reward per logit.
    pub fn rewards(self, logits: &Tensor) -> Result<Vec<f32>> {
        match self {
            RewardForm::Gail => Ok(reward_from_logits(logits)?.to_vec1::<f32>()?),
        }
    }
}
