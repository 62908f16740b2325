//! Multi-layer perceptrons.

use super::{Linear, ParamStore};
use crate::limits::Count;
use crate::Result;
use candle_core::{Module, Tensor};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Hidden-layer non-linearity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Activation {
    /// `tanh`, the default of Stable-Baselines3's PPO policies.
    Tanh,
    /// `relu`, as in the paper's reference code.
    Relu,
}

impl Activation {
    /// The non-linearity applied to `x` (tanh through the fast kernel of [`super::tanh`]).
    pub fn apply(&self, x: &Tensor) -> Result<Tensor> {
        Ok(match self {
            Activation::Tanh => super::tanh(x)?,
            Activation::Relu => x.relu()?,
        })
    }
}

/// The hidden layers a configured network may have.
pub const HIDDEN_LAYERS: Count = Count::new(1, 16);
/// The width each hidden layer of a configured network may have.
pub const LAYER_WIDTH: Count = Count::new(1, 4096);

/// Refuses hidden widths `hidden` (the field `name`) with a number of layers outside
/// [`HIDDEN_LAYERS`] or a width outside [`LAYER_WIDTH`].
pub fn check_hidden(name: &str, hidden: &[usize]) -> Result<()> {
    HIDDEN_LAYERS.check_usize(&format!("{name} (layers)"), hidden.len())?;
    hidden
        .iter()
        .try_for_each(|&w| LAYER_WIDTH.check_usize(&format!("{name} (width)"), w))
}

/// Shape of an MLP: `input -> hidden[0] -> ... -> output`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MlpSpec {
    /// Input width.
    pub input: usize,
    /// Hidden widths.
    pub hidden: Vec<usize>,
    /// Output width.
    pub output: usize,
    /// Hidden non-linearity.
    pub activation: Activation,
}

impl MlpSpec {
    /// Its number of weights and biases, or `None` when that overflows `usize`.
    pub fn param_count(&self) -> Option<usize> {
        let mut widths = vec![self.input];
        widths.extend(&self.hidden);
        widths.push(self.output);
        widths.windows(2).try_fold(0usize, |n, w| {
            n.checked_add(w[0].checked_mul(w[1])?.checked_add(w[1])?)
        })
    }
}

/// Creates `name.weight` `(fan_out, fan_in)` and `name.bias` in `store`, initialised as
/// PyTorch's `nn.Linear` (uniform in `±1/sqrt(fan_in)`), scaled by `gain`.
pub fn linear(
    store: &mut ParamStore,
    name: &str,
    fan_in: usize,
    fan_out: usize,
    gain: f64,
    rng: &mut ChaCha8Rng,
) -> Result<Linear> {
    let bound = 1.0 / (fan_in as f64).sqrt();
    let w = store.uniform(
        &format!("{name}.weight"),
        &[fan_out, fan_in],
        bound,
        gain,
        rng,
    )?;
    let b = store.uniform(&format!("{name}.bias"), &[fan_out], bound, gain, rng)?;
    Ok(Linear::new(w, Some(b)))
}

/// A fully connected network with `activation` after every hidden layer.
#[derive(Clone)]
pub struct Mlp {
    layers: Vec<Linear>,
    activation: Activation,
    layer_names: Vec<String>,
}

impl Mlp {
    /// Creates the layers `prefix.l{i}.weight|bias` in `store`, initialised as PyTorch's
    /// `nn.Linear` (uniform in `±1/sqrt(fan_in)`); the output layer's weights are scaled by
    /// `out_gain` (0.01 for policy heads, as CleanRL's small-gain output initialisation).
    pub fn new(
        store: &mut ParamStore,
        prefix: &str,
        spec: &MlpSpec,
        out_gain: f64,
        rng: &mut ChaCha8Rng,
    ) -> Result<Self> {
        let mut widths = vec![spec.input];
        widths.extend(&spec.hidden);
        widths.push(spec.output);
        let mut layers = Vec::new();
        let mut layer_names = Vec::new();
        let last = widths.len() - 2;
        for i in 0..widths.len() - 1 {
            let gain = if i == last { out_gain } else { 1.0 };
            let name = format!("{prefix}.l{i}");
            layers.push(linear(store, &name, widths[i], widths[i + 1], gain, rng)?);
            layer_names.push(name);
        }
        Ok(Self {
            layers,
            activation: spec.activation,
            layer_names,
        })
    }

    /// Applies the network to a `(batch, input)` tensor.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.forward_impl(x, false)
    }

    /// As [`Mlp::forward`], with the parameters held constant: gradients flow to `x` but are
    /// not computed for the weights (e.g. SAC's policy loss through the Q-networks).
    pub fn forward_frozen(&self, x: &Tensor) -> Result<Tensor> {
        self.forward_impl(x, true)
    }

    fn forward_impl(&self, x: &Tensor, frozen: bool) -> Result<Tensor> {
        let mut h = x.clone();
        let last = self.layers.len() - 1;
        for (i, layer) in self.layers.iter().enumerate() {
            h = if frozen {
                layer.detached().forward(&h)?
            } else {
                layer.forward(&h)?
            };
            if i < last {
                h = self.activation.apply(&h)?;
            }
        }
        Ok(h)
    }

    /// Layer names (`prefix.l0`, ...), whose `.weight` and `.bias` are in the store.
    pub fn layer_names(&self) -> &[String] {
        &self.layer_names
    }
}
