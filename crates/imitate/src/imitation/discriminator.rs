//! The GAIL discriminator `D(s, a)` and its numerically stable loss and reward.
//!
//! Convention of the paper (Section 3, Eq. 2): `D(s, a)` is the probability that the pair
//! comes from the *policy*; the discriminator is trained towards 1 on policy samples and 0 on
//! expert samples, and the policy is rewarded with `-log D(s, a)`.
//!
//! Three architectures: an MLP on `[s, one_hot(a)]` (plain GAIL), the self-attention network
//! of [`super::attention_discriminator`], which also sees a window of the episode's past, and
//! AIRL's `log pi(a|s) - f(s, a, s')` ([`super::airl`]).

use super::airl::{AirlNet, AirlSpec, AirlWork};
use super::attention_discriminator::{self, AttentionNet};
use crate::checkpoint::{Checkpoint, Checkpointed, Restore};
use crate::nn::engine::{self, GradPenalty, Grads, PenaltyValue, Tape};
use crate::nn::{
    self, Activation, Adam, AdamConfig, InputTransform, MlpSpec, ParamStore, StepStats,
};
use crate::{Error, Result};
use candle_core::{DType, Tensor};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::cell::RefCell;

/// The discriminator's architecture.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum DiscKind {
    /// An MLP on `[s, one_hot(a)]`.
    Mlp,
    /// Self-attention over the past `history` steps (the paper's Figure 4).
    Attention,
    /// AIRL's reward and potential networks (Fu et al. 2018; [`super::airl`]).
    Airl,
}

/// The discriminator's shape.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DiscriminatorSpec {
    /// Width of a state row: the observation's (one more with absorbing states; AIRL's
    /// `[s | s' | terminated]` rows, [`super::airl::row_width`]).
    pub obs_dim: usize,
    /// Width of the encoded action: the number of actions (one-hot) for a discrete space, the
    /// dimension (the raw vector) for a box.
    pub n_actions: usize,
    /// Whether actions are discrete indices (one-hot encoded) or raw vectors.
    #[serde(default = "yes")]
    pub discrete: bool,
    /// Hidden widths (the attention network uses the first).
    pub hidden: Vec<usize>,
    /// Hidden non-linearity.
    pub activation: Activation,
    /// Architecture.
    pub kind: DiscKind,
    /// Past steps attended to (attention only).
    pub history: usize,
    /// Key/query/value width (attention only).
    pub attn_dim: usize,
    /// AIRL's choices (AIRL only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub airl: Option<AirlSpec>,
    /// Spectral normalization of every layer's weights (the MLP only;
    /// [`engine::SpectralNorm`]).
    #[serde(default, skip_serializing_if = "is_false")]
    pub spectral_norm: bool,
}

fn yes() -> bool {
    true
}

fn is_false(b: &bool) -> bool {
    !*b
}

impl DiscriminatorSpec {
    /// Floats per action row in a [`Batch`]: 1 (the index) if discrete, else the dimension.
    pub fn act_width(&self) -> usize {
        if self.discrete {
            1
        } else {
            self.n_actions
        }
    }
}

/// Pairs `(s, a)` with their windows of past steps (empty when `history` is 0). Actions are
/// flat rows of `act_width` floats (an index, or a vector).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Batch {
    /// `n * obs_dim`.
    pub obs: Vec<f32>,
    /// `n * act_width`.
    pub actions: Vec<f32>,
    /// `n * history * obs_dim`, oldest slot first, zeros where masked.
    pub hist_obs: Vec<f32>,
    /// `n * history * act_width`.
    pub hist_actions: Vec<f32>,
    /// `n`: real (unmasked) slots of each window, the last ones.
    pub hist_len: Vec<usize>,
    /// `n`: the current policy's `log pi(a|s)` of each pair, for AIRL's discriminator only
    /// (filled just before it sees the batch; never stored, copied or checkpointed).
    pub log_pi: Vec<f32>,
}

impl Batch {
    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.hist_len.len()
    }
    /// Whether it is empty.
    pub fn is_empty(&self) -> bool {
        self.hist_len.is_empty()
    }
    /// Appends pair `i` of `other` (observation width `d`, window `k`, action width `w`).
    pub fn push_from(&mut self, other: &Batch, i: usize, d: usize, k: usize, w: usize) {
        self.obs.extend_from_slice(&other.obs[i * d..(i + 1) * d]);
        self.actions
            .extend_from_slice(&other.actions[i * w..(i + 1) * w]);
        self.hist_obs
            .extend_from_slice(&other.hist_obs[i * k * d..(i + 1) * k * d]);
        self.hist_actions
            .extend_from_slice(&other.hist_actions[i * k * w..(i + 1) * k * w]);
        self.hist_len.push(other.hist_len[i]);
    }
    /// Appends all of `other`.
    pub fn extend(&mut self, other: &Batch) {
        self.obs.extend_from_slice(&other.obs);
        self.actions.extend_from_slice(&other.actions);
        self.hist_obs.extend_from_slice(&other.hist_obs);
        self.hist_actions.extend_from_slice(&other.hist_actions);
        self.hist_len.extend_from_slice(&other.hist_len);
    }
}

enum Net {
    /// On the MLP engine, with the buffers of its passes.
    Mlp(engine::Mlp, Box<RefCell<MlpWork>>),
    /// On candle.
    Attention(AttentionNet),
    /// AIRL's `g` and `h`, on the engine.
    Airl(AirlNet, Box<RefCell<AirlWork>>),
}

/// The MLP discriminator's input rows `[T(s) | enc(a)]`, tape and gradients, kept between
/// passes.
#[derive(Default)]
struct MlpWork {
    x: Vec<f32>,
    states: Vec<f32>,
    tape: Tape,
    dout: Vec<f32>,
    grads: Option<Grads>,
    /// The gradient penalty's points, pass and gradients.
    gp_x: Vec<f32>,
    gp_tape: Tape,
    gp_grads: Option<Grads>,
}

/// A gradient penalty ([`GradPenalty`]) at points between a batch's two halves, in the
/// network's input space: point `i` is `alpha_i * first_i + (1 - alpha_i) * second_i` (the
/// adversarial base puts policy pairs first, expert pairs second).
#[derive(Debug, Clone, Copy)]
pub struct Interpolated<'a> {
    /// Weight and target.
    pub penalty: GradPenalty,
    /// One weight in `[0, 1]` per point (half the batch).
    pub alphas: &'a [f32],
}

/// The optimiser of a [`Discriminator`]: over the engine network's buffers (MLP) or candle's
/// variables (attention); both checkpoint under the same keys.
pub enum DiscOptimizer {
    /// For the MLP discriminator.
    Engine(engine::Adam),
    /// For the attention discriminator.
    Candle(Adam),
}

/// What one discriminator step saw.
pub struct DiscStep {
    /// The loss before the step, `mean BCE(sigmoid(x), y)`.
    pub loss: f64,
    /// The logits before the step.
    pub logits: Vec<f32>,
    /// The optimiser's gradient norms.
    pub stats: StepStats,
    /// The gradient penalty, when one was asked for.
    pub penalty: Option<PenaltyValue>,
}

/// `D(s, a)` as a logit.
pub struct Discriminator {
    /// Its shape.
    pub spec: DiscriminatorSpec,
    /// The attention network's parameters (empty for the MLP discriminator, whose parameters
    /// live in its engine network; [`Checkpointed`] saves either).
    pub params: ParamStore,
    net: Net,
    /// The MLP's spectral normalization, when its spec asks for it.
    sn: Option<engine::SpectralNorm>,
    input: Option<InputTransform>,
}

fn one_hot(actions: &[f32], k: usize) -> Vec<f32> {
    let mut v = vec![0.0f32; actions.len() * k];
    for (i, &a) in actions.iter().enumerate() {
        v[i * k + a as usize] = 1.0;
    }
    v
}

impl Discriminator {
    /// A freshly initialised discriminator.
    pub fn new(spec: DiscriminatorSpec, rng: &mut ChaCha8Rng) -> Result<Self> {
        let mut params = ParamStore::new();
        if spec.spectral_norm && spec.kind != DiscKind::Mlp {
            return Err(Error::Config(
                "spectral normalization is implemented for the MLP discriminator only".into(),
            ));
        }
        let mut net = match spec.kind {
            DiscKind::Mlp => {
                let mlp_spec = MlpSpec {
                    input: spec.obs_dim + spec.n_actions,
                    hidden: spec.hidden.clone(),
                    output: 1,
                    activation: spec.activation,
                };
                let net = engine::Mlp::new("disc", &mlp_spec, 1.0, rng);
                Net::Mlp(net, Box::new(RefCell::new(MlpWork::default())))
            }
            DiscKind::Attention => {
                if spec.history == 0 {
                    return Err(Error::Config(
                        "the attention discriminator needs --history of at least 1".into(),
                    ));
                }
                if spec.attn_dim == 0 || spec.hidden.is_empty() {
                    return Err(Error::Config(
                        "attention needs attn_dim >= 1 and a hidden layer".into(),
                    ));
                }
                Net::Attention(AttentionNet::new(
                    &mut params,
                    spec.obs_dim,
                    spec.n_actions,
                    spec.hidden[0],
                    spec.attn_dim,
                    spec.activation,
                    rng,
                )?)
            }
            DiscKind::Airl => {
                let airl = spec.airl.ok_or_else(|| {
                    Error::Config("an AIRL discriminator needs its AIRL settings".into())
                })?;
                let net = AirlNet::new(
                    "disc",
                    (spec.obs_dim.saturating_sub(1)) / 2,
                    (spec.n_actions, spec.discrete),
                    (&spec.hidden, spec.activation),
                    airl,
                    rng,
                );
                Net::Airl(net, Box::default())
            }
        };
        let sn = match (&mut net, spec.spectral_norm) {
            (Net::Mlp(mlp, _), true) => Some(engine::SpectralNorm::new(mlp, rng)),
            _ => None,
        };
        Ok(Self {
            spec,
            params,
            net,
            sn,
            input: None,
        })
    }

    /// Window length the discriminator needs (0 for the MLP).
    pub fn history(&self) -> usize {
        match self.spec.kind {
            DiscKind::Mlp | DiscKind::Airl => 0,
            DiscKind::Attention => self.spec.history,
        }
    }

    /// The largest magnitude among its trained parameters.
    pub fn max_abs_weight(&self) -> Result<f64> {
        match &self.net {
            Net::Mlp(net, _) => Ok(net
                .max_abs()
                .max(self.sn.as_ref().map_or(0.0, |s| s.max_abs()))),
            Net::Airl(net, _) => Ok(net.max_abs()),
            Net::Attention(_) => self.params.max_abs(),
        }
    }

    /// Sets (or removes) the map applied to states (not actions) first.
    pub fn set_input_transform(&mut self, t: Option<InputTransform>) {
        self.input = t;
    }

    fn states(&self, obs: &[f32], rows: usize) -> Result<Tensor> {
        let x = Tensor::from_slice(obs, (rows, self.spec.obs_dim), &nn::device())?;
        match &self.input {
            Some(t) => t.apply(&x),
            None => Ok(x),
        }
    }

    /// Actions as the network sees them: one-hot for a discrete space, raw for a box.
    fn encode(&self, rows: &[f32]) -> Vec<f32> {
        if self.spec.discrete {
            one_hot(rows, self.spec.n_actions)
        } else {
            rows.to_vec()
        }
    }

    /// Logits `(B,)` and, for attention, the weights `(B, history)`. The MLP discriminator's
    /// logits are values, with no graph behind them (it trains through
    /// [`Discriminator::train_step`]).
    pub fn forward(&self, batch: &Batch) -> Result<(Tensor, Option<Tensor>)> {
        let (b, a_n, d) = (batch.len(), self.spec.n_actions, self.spec.obs_dim);
        let dev = nn::device();
        match &self.net {
            Net::Mlp(..) => {
                let logits = self.mlp_logits(batch)?;
                Ok((Tensor::from_vec(logits, b, &dev)?, None))
            }
            Net::Airl(net, work) => {
                let w = &mut work.borrow_mut();
                let logits = net.logits(&batch.obs, &batch.actions, &batch.log_pi, w)?;
                Ok((Tensor::from_vec(logits, b, &dev)?, None))
            }
            Net::Attention(att) => {
                let s = self.states(&batch.obs, b)?;
                let a = Tensor::from_vec(self.encode(&batch.actions), (b, a_n), &dev)?;
                let k = self.spec.history;
                if batch.hist_len.len() != b || batch.hist_obs.len() != b * k * d {
                    return Err(Error::Config("attention batch without its windows".into()));
                }
                let hs = self.states(&batch.hist_obs, b * k)?.reshape((b, k, d))?;
                let ha = Tensor::from_vec(self.encode(&batch.hist_actions), (b, k, a_n), &dev)?;
                let mut mask = vec![0.0f32; b * k];
                for (i, &len) in batch.hist_len.iter().enumerate() {
                    for j in k - len.min(k)..k {
                        mask[i * k + j] = 1.0;
                    }
                }
                let mask = Tensor::from_vec(mask, (b, k), &dev)?.to_dtype(DType::F32)?;
                let (logits, w) = att.forward(&s, &a, &hs, &ha, &mask)?;
                Ok((logits, Some(w)))
            }
        }
    }

    /// Logits `(B,)`.
    pub fn logits(&self, batch: &Batch) -> Result<Tensor> {
        Ok(self.forward(batch)?.0)
    }

    /// Whether it needs the policy's `log pi(a|s)` of each pair in [`Batch::log_pi`] (AIRL).
    pub fn needs_log_pi(&self) -> bool {
        matches!(self.net, Net::Airl(..))
    }

    /// AIRL's learned reward `g` of `batch`'s pairs, or `None` for another discriminator.
    pub fn airl_reward(&self, batch: &Batch) -> Result<Option<Vec<f32>>> {
        match &self.net {
            Net::Airl(net, work) => Ok(Some(net.reward(
                &batch.obs,
                &batch.actions,
                &mut work.borrow_mut(),
            )?)),
            _ => Ok(None),
        }
    }

    /// AIRL's networks, or `None` for another discriminator.
    pub fn airl(&self) -> Option<&AirlNet> {
        match &self.net {
            Net::Airl(net, _) => Some(net),
            _ => None,
        }
    }

    /// Where the attention discriminator looks: weights `(B, history)`, oldest slot first
    /// (`None` for the MLP discriminator).
    pub fn attention_weights(&self, batch: &Batch) -> Result<Option<Vec<Vec<f32>>>> {
        if self.spec.kind != DiscKind::Attention {
            return Ok(None);
        }
        match self.forward(batch)?.1 {
            Some(w) => Ok(Some(w.to_vec2::<f32>()?)),
            None => Ok(None),
        }
    }

    /// Layer names, for gradient-norm diagnostics.
    pub fn layer_names(&self) -> Vec<String> {
        match &self.net {
            Net::Mlp(m, _) => m.layer_names(),
            Net::Airl(m, _) => m.layer_names(),
            Net::Attention(_) => attention_discriminator::LAYERS
                .iter()
                .map(|s| s.to_string())
                .collect(),
        }
    }
}

impl Discriminator {
    /// `[T(s) | enc(a)]` rows of `batch` into `x` (`states` holds `T(s)` on the way).
    fn mlp_input(&self, batch: &Batch, x: &mut Vec<f32>, states: &mut Vec<f32>) {
        let (d, a_n) = (self.spec.obs_dim, self.spec.n_actions);
        let obs: &[f32] = match &self.input {
            Some(t) => {
                t.apply_slice(&batch.obs, states);
                states
            }
            None => &batch.obs,
        };
        x.clear();
        for (i, s) in obs.chunks_exact(d).enumerate() {
            x.extend_from_slice(s);
            if self.spec.discrete {
                let a = batch.actions[i] as usize;
                x.extend((0..a_n).map(|j| if j == a { 1.0 } else { 0.0 }));
            } else {
                x.extend_from_slice(&batch.actions[i * a_n..(i + 1) * a_n]);
            }
        }
    }

    /// The MLP discriminator's logits of `batch`, on the engine.
    fn mlp_logits(&self, batch: &Batch) -> Result<Vec<f32>> {
        let Net::Mlp(net, work) = &self.net else {
            return Err(Error::Config("not an MLP discriminator".into()));
        };
        let mut w = work.borrow_mut();
        let MlpWork {
            x, states, tape, ..
        } = &mut *w;
        self.mlp_input(batch, x, states);
        Ok(net.forward(x, batch.len(), tape).to_vec())
    }

    /// Adam over this discriminator's parameters.
    pub fn optimizer(&self, config: AdamConfig) -> DiscOptimizer {
        match &self.net {
            Net::Mlp(net, _) => DiscOptimizer::Engine(engine::Adam::for_nets(&[net], config)),
            Net::Airl(net, _) => DiscOptimizer::Engine(net.optimizer(config)),
            Net::Attention(_) => DiscOptimizer::Candle(Adam::new(&self.params, config)),
        }
    }

    /// One step of `opt` on `mean BCE(sigmoid(x), y)` over `batch` with labels `y` (1 for
    /// policy pairs, 0 for expert ones). A non-finite loss is an error, before any step.
    pub fn train_step(
        &mut self,
        opt: &mut DiscOptimizer,
        batch: &Batch,
        y: &[f32],
    ) -> Result<DiscStep> {
        self.train_step_with(opt, batch, y, None)
    }

    /// [`Self::train_step`] with the loss plus the gradient penalty `gp` (the MLP
    /// discriminator only).
    pub fn train_step_with(
        &mut self,
        opt: &mut DiscOptimizer,
        batch: &Batch,
        y: &[f32],
        gp: Option<Interpolated<'_>>,
    ) -> Result<DiscStep> {
        if y.len() != batch.len() {
            return Err(Error::Config(format!(
                "{} labels for {} pairs",
                y.len(),
                batch.len()
            )));
        }
        match (&mut self.net, opt) {
            (Net::Mlp(..), DiscOptimizer::Engine(adam)) => self.mlp_step(adam, batch, y, gp),
            (Net::Airl(..), DiscOptimizer::Engine(adam)) if gp.is_none() => {
                self.airl_step(adam, batch, y)
            }
            (Net::Attention(_) | Net::Airl(..), _) if gp.is_some() => Err(Error::Config(
                "the gradient penalty is implemented for the MLP discriminator only".into(),
            )),
            (Net::Attention(_), DiscOptimizer::Candle(adam)) => {
                let x = self.logits(batch)?;
                let labels = Tensor::from_slice(y, y.len(), &nn::device())?;
                let loss = bce_with_logits(&x, &labels)?.mean_all()?;
                let l = finite_loss(loss.to_scalar::<f32>()?)?;
                let logits = x.to_vec1::<f32>()?;
                let stats = adam.step(&loss.backward()?)?;
                Ok(DiscStep {
                    loss: l,
                    logits,
                    stats,
                    penalty: None,
                })
            }
            _ => Err(Error::Config(
                "the optimiser is not this discriminator's".into(),
            )),
        }
    }

    /// [`Self::train_step`] on the engine: `dL/dx_i = (sigmoid(x_i) - y_i) / n`, with
    /// `sigmoid` in the stable form of `softplus`'s derivative.
    fn mlp_step(
        &mut self,
        adam: &mut engine::Adam,
        batch: &Batch,
        y: &[f32],
        gp: Option<Interpolated<'_>>,
    ) -> Result<DiscStep> {
        let logits = self.mlp_logits(batch)?;
        let Net::Mlp(net, work) = &mut self.net else {
            return Err(Error::Config("not an MLP discriminator".into()));
        };
        let w = work.get_mut();
        let loss = bce_and_grad(&logits, y, &mut w.dout)?;
        let grads = w.grads.get_or_insert_with(|| net.grads());
        net.backward(&w.x, &mut w.tape, &w.dout, Some(grads), None);
        let penalty = match gp {
            Some(gp) => {
                let (x, width) = (&w.x, net.input());
                interpolate(x, width, gp.alphas, &mut w.gp_x)?;
                let g = w.gp_grads.get_or_insert_with(|| net.grads());
                let b = gp.alphas.len();
                let v = net.grad_penalty(&w.gp_x, b, gp.penalty, &mut w.gp_tape, g);
                grads.add(g);
                Some(v)
            }
            None => None,
        };
        let stats = match &mut self.sn {
            Some(sn) => {
                sn.backward(net, grads);
                let stats = adam.step(sn.params_mut(net), grads.slices())?;
                sn.iterate(net);
                stats
            }
            None => adam.step(net.params_mut(), grads.slices())?,
        };
        Ok(DiscStep {
            loss,
            logits,
            stats,
            penalty,
        })
    }
}

impl Discriminator {
    /// [`Self::train_step`] for AIRL: Eq. (2) on `log pi - f`, back through `g` and `h`.
    fn airl_step(&mut self, adam: &mut engine::Adam, batch: &Batch, y: &[f32]) -> Result<DiscStep> {
        let Net::Airl(net, work) = &mut self.net else {
            return Err(Error::Config("not an AIRL discriminator".into()));
        };
        let w = work.get_mut();
        let logits = net.logits(&batch.obs, &batch.actions, &batch.log_pi, w)?;
        let mut dout = Vec::with_capacity(logits.len());
        let loss = bce_and_grad(&logits, y, &mut dout)?;
        net.backward(&dout, w);
        let grads = net.grads(w);
        let stats = adam.step(net.params_mut(), grads)?;
        Ok(DiscStep {
            loss,
            logits,
            stats,
            penalty: None,
        })
    }
}

/// `mean BCE(sigmoid(x), y)` over `logits`, with its gradient by each logit,
/// `(sigmoid(x_i) - y_i) / n`, into `dout` (`sigmoid` in the stable form of `softplus`'s
/// derivative). A non-finite loss is an error.
fn bce_and_grad(logits: &[f32], y: &[f32], dout: &mut Vec<f32>) -> Result<f64> {
    let n = logits.len() as f32;
    dout.clear();
    let mut sum = 0f32;
    for (&x, &y) in logits.iter().zip(y) {
        let e = (-x.abs()).exp();
        sum += x.max(0.0) + (e + 1.0).ln() - x * y;
        let sig = if x > 0.0 {
            1.0 / (1.0 + e)
        } else {
            e / (1.0 + e)
        };
        dout.push((sig - y) / n);
    }
    finite_loss(sum / n)
}

/// Rows `alpha_i * x_i + (1 - alpha_i) * x_{b+i}` of the `2b` rows `x` into `out`.
fn interpolate(x: &[f32], width: usize, alphas: &[f32], out: &mut Vec<f32>) -> Result<()> {
    let b = alphas.len();
    if x.len() != 2 * b * width {
        return Err(Error::Config(format!(
            "a gradient penalty between two halves needs {} rows, the batch has {}",
            2 * b,
            x.len() / width.max(1)
        )));
    }
    out.clear();
    let (first, second) = x.split_at(b * width);
    for (i, &a) in alphas.iter().enumerate() {
        let (p, e) = (
            &first[i * width..(i + 1) * width],
            &second[i * width..(i + 1) * width],
        );
        out.extend(p.iter().zip(e).map(|(&p, &e)| a * p + (1.0 - a) * e));
    }
    Ok(())
}

/// `loss` as `f64`, or [`Error::NonFinite`].
fn finite_loss(loss: f32) -> Result<f64> {
    if loss.is_finite() {
        Ok(loss as f64)
    } else {
        Err(Error::NonFinite("discriminator loss".into()))
    }
}

/// Parameters: tensors `disc/{parameter}` of either architecture (the MLP's as a candle
/// network's store wrote them; with spectral normalization the normalized weights, and the raw
/// ones and singular vectors under `disc_sn/`).
impl Checkpointed for Discriminator {
    fn save(&self, name: &str, ck: &mut Checkpoint) -> Result<()> {
        if let Some(sn) = &self.sn {
            ck.put(&format!("{name}_sn"), sn)?;
        }
        match &self.net {
            Net::Mlp(net, _) => ck.put(name, net),
            Net::Airl(net, _) => ck.put(name, net),
            Net::Attention(_) => ck.put(name, &self.params),
        }
    }
    fn restore(&mut self, name: &str, ck: &Restore<'_>) -> Result<()> {
        if let Some(sn) = &mut self.sn {
            ck.take(&format!("{name}_sn"), sn)?;
        }
        match &mut self.net {
            Net::Mlp(net, _) => ck.take(name, net),
            Net::Airl(net, _) => ck.take(name, net),
            Net::Attention(_) => ck.take(name, &mut self.params),
        }
    }
}

/// Adam's moments under the keys of [`crate::nn::Adam`], for either architecture.
impl Checkpointed for DiscOptimizer {
    fn save(&self, name: &str, ck: &mut Checkpoint) -> Result<()> {
        match self {
            DiscOptimizer::Engine(a) => ck.put(name, a),
            DiscOptimizer::Candle(a) => ck.put(name, a),
        }
    }
    fn restore(&mut self, name: &str, ck: &Restore<'_>) -> Result<()> {
        match self {
            DiscOptimizer::Engine(a) => ck.take(name, a),
            DiscOptimizer::Candle(a) => ck.take(name, a),
        }
    }
}

/// Binary cross-entropy of `sigmoid(x)` against labels `y`, elementwise, in the stable form
/// `max(x, 0) - x*y + log(1 + exp(-|x|))` (never `log(sigmoid(x))`, which underflows).
pub fn bce_with_logits(x: &Tensor, y: &Tensor) -> Result<Tensor> {
    Ok((crate::nn::softplus(x)? - (x * y)?)?)
}

/// The GAIL reward `-log D(s, a) = -log sigmoid(x) = softplus(-x)`, computed stably as
/// `max(-x, 0) + log(1 + exp(-|x|))`; always positive.
pub fn reward_from_logits(x: &Tensor) -> Result<Tensor> {
    crate::nn::softplus(&x.neg()?)
}
