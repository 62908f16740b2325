//! The GAIL discriminator `D(s, a)` and its numerically stable loss and reward.
//!
//! Convention of the paper (Section 3, Eq. 2): `D(s, a)` is the probability that the pair
//! comes from the *policy*; the discriminator is trained towards 1 on policy samples and 0 on
//! expert samples, and the policy is rewarded with `-log D(s, a)`.

use crate::nn::{self, Activation, Mlp, MlpSpec, ParamStore};
use crate::Result;
use candle_core::Tensor;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The discriminator's architecture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DiscriminatorSpec {
    /// Observation width.
    pub obs_dim: usize,
    /// Number of discrete actions (one-hot encoded at the input).
    pub n_actions: usize,
    /// Hidden widths.
    pub hidden: Vec<usize>,
    /// Hidden non-linearity.
    pub activation: Activation,
}

/// An MLP on `[s, one_hot(a)]` giving the logit of `D(s, a)`.
pub struct Discriminator {
    /// Its architecture.
    pub spec: DiscriminatorSpec,
    /// Its parameters.
    pub params: ParamStore,
    mlp: Mlp,
}

impl Discriminator {
    /// A freshly initialised discriminator.
    pub fn new(spec: DiscriminatorSpec, rng: &mut ChaCha8Rng) -> Result<Self> {
        let mut params = ParamStore::new();
        let mlp_spec = MlpSpec {
            input: spec.obs_dim + spec.n_actions,
            hidden: spec.hidden.clone(),
            output: 1,
            activation: spec.activation,
        };
        let mlp = Mlp::new(&mut params, "disc", &mlp_spec, 1.0, rng)?;
        Ok(Self { spec, params, mlp })
    }

    /// Builds the input rows `[s, one_hot(a)]` for `obs` (`n * obs_dim`) and `actions`.
    pub fn input(&self, obs: &[f32], actions: &[usize]) -> Result<Tensor> {
        let (d, k) = (self.spec.obs_dim, self.spec.n_actions);
        let n = actions.len();
        let mut x = Vec::with_capacity(n * (d + k));
        for (i, &a) in actions.iter().enumerate() {
            x.extend_from_slice(&obs[i * d..(i + 1) * d]);
            x.extend((0..k).map(|j| if j == a { 1.0 } else { 0.0 }));
        }
        Ok(Tensor::from_vec(x, (n, d + k), &nn::device())?)
    }

    /// Logits of `D` for input rows built by [`Discriminator::input`], `(batch,)`.
    pub fn logits(&self, input: &Tensor) -> Result<Tensor> {
        Ok(self.mlp.forward(input)?.squeeze(1)?)
    }

    /// Layer names, for gradient-norm diagnostics.
    pub fn layer_names(&self) -> &[String] {
        self.mlp.layer_names()
    }
}

/// Binary cross-entropy of `sigmoid(x)` against labels `y`, elementwise, in the stable form
/// `max(x, 0) - x*y + log(1 + exp(-|x|))` (never `log(sigmoid(x))`, which underflows).
pub fn bce_with_logits(x: &Tensor, y: &Tensor) -> Result<Tensor> {
    let softplus_neg_abs = (x.abs()?.neg()?.exp()? + 1.0)?.log()?;
    Ok(((x.relu()? - (x * y)?)? + softplus_neg_abs)?)
}

/// The GAIL reward `-log D(s, a) = -log sigmoid(x) = softplus(-x)`, computed stably as
/// `max(-x, 0) + log(1 + exp(-|x|))`; always positive.
pub fn reward_from_logits(x: &Tensor) -> Result<Tensor> {
    let softplus_neg_abs = (x.abs()?.neg()?.exp()? + 1.0)?.log()?;
    Ok((x.neg()?.relu()? + softplus_neg_abs)?)
}
