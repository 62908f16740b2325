//! The self-attention discriminator (the paper's Section 4, Eq. 6, Figure 4): for a pair
//! `(s_t, a_t)`, the query is an embedding of the current state, the keys are embeddings of the
//! past states `s_{t-K..t-1}` and the values embeddings of the past actions `a_{t-K..t-1}` of the
//! same episode ("past states and actions as keys and values, the current state as the query"):
//!
//! `Attention(Q, K, V) = softmax(Q K^T / sqrt(d_k)) V` (Eq. 6).
//!
//! The attention output is concatenated with an embedding of `(s_t, a_t)` and an MLP head gives
//! the logit of `D(s_t, a_t)`.
//!
//! Windows hold `K` slots, oldest first; slot `K - 1` is `t - 1`. Slots before the episode's
//! start are masked: their weight is exactly 0, so their content cannot matter. At `t = 0` every
//! slot is masked and the attention output is the zero vector (weights all 0), never a NaN from a
//! softmax over nothing.
//!
//! Parameters (in the discriminator's store): `disc.wq`, `disc.wk` (state -> `d_k`), `disc.wv`
//! (one-hot action -> `d_k`), `disc.pair` (`[s, one_hot(a)]` -> hidden), `disc.hidden`
//! (`[pair, attention]` -> hidden), `disc.out` (hidden -> 1), each `.weight` `(out, in)` and `.bias`.

use crate::nn::Linear;
use crate::nn::{Activation, ParamStore};
use crate::Result;
use candle_core::{Module, Tensor, D};
use rand_chacha::ChaCha8Rng;

/// Masked positions get this added to their score before the softmax (and their weight is then
/// multiplied by 0).
const MASKED: f64 = -1e9;

/// The attention network; inputs are already normalized if normalization is on.
#[derive(Clone)]
pub struct AttentionNet {
    wq: Linear,
    wk: Linear,
    wv: Linear,
    pair: Linear,
    hidden: Linear,
    out: Linear,
    activation: Activation,
    d_k: usize,
}

fn linear(
    store: &mut ParamStore,
    name: &str,
    fan_in: usize,
    fan_out: usize,
    rng: &mut ChaCha8Rng,
) -> Result<Linear> {
    crate::nn::linear(store, name, fan_in, fan_out, 1.0, rng)
}

/// The layer names, for gradient-norm diagnostics.
pub const LAYERS: [&str; 6] = [
    "disc.wq",
    "disc.wk",
    "disc.wv",
    "disc.pair",
    "disc.hidden",
    "disc.out",
];

impl AttentionNet {
    /// Creates the parameters in `store`.
    pub fn new(
        store: &mut ParamStore,
        obs_dim: usize,
        n_actions: usize,
        hidden: usize,
        d_k: usize,
        activation: Activation,
        rng: &mut ChaCha8Rng,
    ) -> Result<Self> {
        Ok(Self {
            wq: linear(store, "disc.wq", obs_dim, d_k, rng)?,
            wk: linear(store, "disc.wk", obs_dim, d_k, rng)?,
            wv: linear(store, "disc.wv", n_actions, d_k, rng)?,
            pair: linear(store, "disc.pair", obs_dim + n_actions, hidden, rng)?,
            hidden: linear(store, "disc.hidden", hidden + d_k, hidden, rng)?,
            out: linear(store, "disc.out", hidden, 1, rng)?,
            activation,
            d_k,
        })
    }

    fn act(&self, x: &Tensor) -> Result<Tensor> {
        self.activation.apply(x)
    }

    /// Logits `(B,)` and attention weights `(B, K)`.
    ///
    /// `s` `(B, d)`, `a` `(B, A)` one-hot, `hist_s` `(B, K, d)`, `hist_a` `(B, K, A)` one-hot,
    /// `mask` `(B, K)` with 1 for real past steps and 0 for slots before the episode start.
    pub fn forward(
        &self,
        s: &Tensor,
        a: &Tensor,
        hist_s: &Tensor,
        hist_a: &Tensor,
        mask: &Tensor,
    ) -> Result<(Tensor, Tensor)> {
        let q = self.wq.forward(s)?.unsqueeze(1)?; // (B, 1, dk)
        let k = self.wk.forward(hist_s)?; // (B, K, dk)
        let v = self.wv.forward(hist_a)?; // (B, K, dk)
        let scores =
            (crate::nn::matmul(&q, &k.transpose(1, 2)?.contiguous()?)? / (self.d_k as f64).sqrt())?; // (B, 1, K)
        let mask3 = mask.unsqueeze(1)?;
        let scores = (scores + ((&mask3 - 1.0)? * -MASKED)?)?; // 0 where real, -1e9 where masked
        let weights = (candle_nn::ops::softmax(&scores, D::Minus1)? * &mask3)?; // (B, 1, K)
        let attended = crate::nn::matmul(&weights, &v)?.squeeze(1)?; // (B, dk)
        let pair = self.act(&self.pair.forward(&Tensor::cat(&[s, a], 1)?)?)?;
        let h = self.act(&self.hidden.forward(&Tensor::cat(&[&pair, &attended], 1)?)?)?;
        let logits = self.out.forward(&h)?.squeeze(1)?;
        Ok((logits, weights.squeeze(1)?))
    }
}
