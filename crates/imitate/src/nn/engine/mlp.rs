//! A multi-layer perceptron on flat, batch-major `f32` buffers: forward with bias and activation
//! fused into the pass after each product, backward by hand, nothing allocated once the
//! [`Tape`] has seen the batch size.

use super::product::{product, View};
use super::{settings, Grads};
use crate::nn::{tanh_f32, Activation, MlpSpec, ParamStore};
use crate::{Error, Result};
use candle_core::Tensor;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;
use std::path::Path;

/// One fully connected layer `y = x wᵀ + b`: `w` row-major `(fan_out, fan_in)` and `b`
/// `(fan_out,)`, as PyTorch's `nn.Linear` (and as saved).
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    /// Input width.
    pub fan_in: usize,
    /// Output width.
    pub fan_out: usize,
    /// Weights, `fan_out * fan_in`.
    pub w: Vec<f32>,
    /// Biases, `fan_out`.
    pub b: Vec<f32>,
}

/// An MLP `input -> hidden.. -> output` with `activation` after every hidden layer; its
/// parameters are named `prefix.l{i}.weight` and `prefix.l{i}.bias`, as [`crate::nn::Mlp`]'s.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    prefix: String,
    layers: Vec<Dense>,
    activation: Activation,
}

/// The layer outputs of one forward pass (what backward needs) and backward's scratch, sized for
/// the largest batch seen.
#[derive(Debug, Default, Clone)]
pub struct Tape {
    batch: usize,
    out_len: usize,
    pub(super) outs: Vec<Vec<f32>>,
    delta: Vec<f32>,
    delta_prev: Vec<f32>,
}

impl Tape {
    /// An empty tape; it grows on first use.
    pub fn new() -> Self {
        Self::default()
    }

    /// The output of the last forward pass, `(batch, output)` (the buffers are sized for the
    /// largest batch seen; this is the last pass's rows only).
    pub fn output(&self) -> &[f32] {
        self.outs.last().map_or(&[], |o| &o[..self.out_len])
    }

    /// The batch of the last forward pass.
    pub fn batch(&self) -> usize {
        self.batch
    }
}

pub(super) fn grow(buf: &mut Vec<f32>, n: usize) {
    if buf.len() < n {
        buf.resize(n, 0.0);
    }
}

impl Mlp {
    /// A fresh network, drawn from `rng` exactly as [`crate::nn::Mlp::new`] draws its own
    /// (PyTorch's `nn.Linear` initialisation, uniform in `±1/sqrt(fan_in)`, weights then biases,
    /// layer by layer; the output layer scaled by `out_gain`).
    pub fn new(prefix: &str, spec: &MlpSpec, out_gain: f64, rng: &mut ChaCha8Rng) -> Self {
        let widths = widths(spec);
        let last = widths.len() - 2;
        let mut draw = |n: usize, bound: f64, gain: f64| -> Vec<f32> {
            (0..n)
                .map(|_| ((rng.random::<f64>() * 2.0 - 1.0) * bound * gain) as f32)
                .collect()
        };
        let layers = (0..widths.len() - 1)
            .map(|i| {
                let (fan_in, fan_out) = (widths[i], widths[i + 1]);
                let gain = if i == last { out_gain } else { 1.0 };
                let bound = 1.0 / (fan_in as f64).sqrt();
                let w = draw(fan_in * fan_out, bound, gain);
                let b = draw(fan_out, bound, gain);
                Dense {
                    fan_in,
                    fan_out,
                    w,
                    b,
                }
            })
            .collect();
        Self {
            prefix: prefix.into(),
            layers,
            activation: spec.activation,
        }
    }

    /// The network of `spec` whose parameters are `store`'s `prefix.l{i}.*` (e.g. a candle
    /// [`crate::nn::Mlp`]'s), copied.
    pub fn from_store(store: &ParamStore, prefix: &str, spec: &MlpSpec) -> Result<Self> {
        let mut rng = rand::SeedableRng::seed_from_u64(0);
        let mut net = Self::new(prefix, spec, 1.0, &mut rng);
        net.load(&store.tensors(""), "", Path::new("(parameters)"))?;
        Ok(net)
    }

    /// Its layers.
    pub fn layers(&self) -> &[Dense] {
        &self.layers
    }

    /// Its layers, to change in place (their shapes are fixed).
    pub(crate) fn layers_mut(&mut self) -> &mut [Dense] {
        &mut self.layers
    }

    /// Input width.
    pub fn input(&self) -> usize {
        self.layers[0].fan_in
    }

    /// Hidden non-linearity.
    pub fn activation(&self) -> Activation {
        self.activation
    }

    /// Output width.
    pub fn output(&self) -> usize {
        self.layers[self.layers.len() - 1].fan_out
    }

    /// Multiply-adds of one forward pass per sample.
    pub fn fmas_per_sample(&self) -> usize {
        self.layers.iter().map(|l| l.fan_in * l.fan_out).sum()
    }

    /// Layer names (`prefix.l0`, ...), whose `.weight` and `.bias` are the parameters.
    pub fn layer_names(&self) -> Vec<String> {
        (0..self.layers.len())
            .map(|i| format!("{}.l{i}", self.prefix))
            .collect()
    }

    /// Parameter names with their values and shapes, in layer order (bias before weight).
    pub fn named(&self) -> Vec<(String, &[f32], Vec<usize>)> {
        let mut out = Vec::with_capacity(2 * self.layers.len());
        for (i, l) in self.layers.iter().enumerate() {
            let name = format!("{}.l{i}", self.prefix);
            out.push((format!("{name}.bias"), l.b.as_slice(), vec![l.fan_out]));
            out.push((
                format!("{name}.weight"),
                l.w.as_slice(),
                vec![l.fan_out, l.fan_in],
            ));
        }
        out
    }

    /// The largest magnitude among the parameters (for [`crate::divergence`]).
    pub fn max_abs(&self) -> f64 {
        let params = self.layers.iter().flat_map(|l| [&l.b[..], &l.w[..]]);
        crate::divergence::max_abs(params)
    }

    /// The parameters, mutably, in [`Mlp::named`]'s order.
    pub fn params_mut(&mut self) -> Vec<&mut [f32]> {
        let mut out = Vec::with_capacity(2 * self.layers.len());
        for l in &mut self.layers {
            out.push(l.b.as_mut_slice());
            out.push(l.w.as_mut_slice());
        }
        out
    }

    /// Values keyed `prefix + name`, as candle tensors (policy files, checkpoints).
    pub fn tensors(&self, prefix: &str) -> Result<HashMap<String, Tensor>> {
        let dev = crate::nn::device();
        self.named()
            .into_iter()
            .map(|(k, v, shape)| Ok((format!("{prefix}{k}"), Tensor::from_slice(v, shape, &dev)?)))
            .collect()
    }

    /// Overwrites every parameter from `map[prefix + name]`, checking presence, shape and
    /// finiteness; `file` names the source in errors. Nothing changes on error.
    pub fn load(&mut self, map: &HashMap<String, Tensor>, prefix: &str, file: &Path) -> Result<()> {
        let mut values = Vec::new();
        for (k, _, shape) in self.named() {
            let key = format!("{prefix}{k}");
            let t = map
                .get(&key)
                .ok_or_else(|| Error::bad_file(file, format!("missing tensor `{key}`")))?;
            if t.dims() != shape.as_slice() {
                return Err(Error::bad_file(
                    file,
                    format!(
                        "tensor `{key}` has shape {:?}, the network needs {shape:?}",
                        t.dims()
                    ),
                ));
            }
            let v = t
                .to_dtype(candle_core::DType::F32)?
                .flatten_all()?
                .to_vec1::<f32>()?;
            if v.iter().any(|x| !x.is_finite()) {
                return Err(Error::bad_file(
                    file,
                    format!("tensor `{key}` holds NaN or infinite values"),
                ));
            }
            values.push(v);
        }
        for (dst, v) in self.params_mut().into_iter().zip(values) {
            dst.copy_from_slice(&v);
        }
        Ok(())
    }

    /// Copies every parameter of `other` (same shapes).
    pub fn copy_from(&mut self, other: &Mlp) {
        for (d, s) in self.layers.iter_mut().zip(&other.layers) {
            d.w.copy_from_slice(&s.w);
            d.b.copy_from_slice(&s.b);
        }
    }

    /// `self = tau * src + (1 - tau) * self` per parameter (Polyak averaging of target
    /// networks), in `f32` as [`ParamStore::polyak_from`] computes it.
    pub fn polyak_from(&mut self, src: &Mlp, tau: f64) {
        let (tau, keep) = (tau as f32, (1.0 - tau) as f32);
        let mix = |d: &mut [f32], s: &[f32]| {
            for (d, &s) in d.iter_mut().zip(s) {
                *d = s * tau + *d * keep;
            }
        };
        for (d, s) in self.layers.iter_mut().zip(&src.layers) {
            super::simd(|| {
                mix(&mut d.w, &s.w);
                mix(&mut d.b, &s.b);
            });
        }
    }

    /// Runs `x` (`(batch, input)` row-major) through the network, keeping each layer's output
    /// on `tape`; returns the output `(batch, output)`.
    ///
    /// # Panics
    /// If `x.len() != batch * input`.
    pub fn forward<'t>(&self, x: &[f32], batch: usize, tape: &'t mut Tape) -> &'t [f32] {
        assert_eq!(x.len(), batch * self.input(), "forward: input shape");
        let (path, threads) = settings();
        tape.batch = batch;
        tape.out_len = batch * self.output();
        tape.outs.resize_with(self.layers.len(), Vec::new);
        let last = self.layers.len() - 1;
        for (i, l) in self.layers.iter().enumerate() {
            let (before, rest) = tape.outs.split_at_mut(i);
            let input = if i == 0 {
                x
            } else {
                &before[i - 1][..batch * l.fan_in]
            };
            let out = &mut rest[0];
            grow(out, batch * l.fan_out);
            let w = View::rows(&l.w, l.fan_out, l.fan_in).t();
            product(path, threads, out, View::rows(input, batch, l.fan_in), w);
            let act = if i < last {
                Some(self.activation)
            } else {
                None
            };
            let y = &mut out[..batch * l.fan_out];
            super::simd(|| bias_activation(y, &l.b, act));
        }
        &tape.outs[last][..batch * self.output()]
    }

    /// Back-propagates `dout = dL/d(output)` (`(batch, output)`) through the pass on `tape`
    /// (made from input `x`): writes the parameter gradients into `grads` (when given, each
    /// overwritten) and `dL/dx` into `dx` (when given). With neither, it does nothing.
    ///
    /// # Panics
    /// If the shapes disagree with the tape's forward pass.
    pub fn backward(
        &self,
        x: &[f32],
        tape: &mut Tape,
        dout: &[f32],
        mut grads: Option<&mut Grads>,
        mut dx: Option<&mut [f32]>,
    ) {
        let batch = tape.batch;
        assert_eq!(
            dout.len(),
            batch * self.output(),
            "backward: output gradient shape"
        );
        let (path, threads) = settings();
        let Tape {
            outs,
            delta,
            delta_prev,
            ..
        } = tape;
        grow(delta, batch * self.output());
        delta[..dout.len()].copy_from_slice(dout);
        for i in (0..self.layers.len()).rev() {
            let l = &self.layers[i];
            let g = &delta[..batch * l.fan_out];
            let input = if i == 0 {
                x
            } else {
                &outs[i - 1][..batch * l.fan_in]
            };
            if let Some(gr) = grads.as_deref_mut() {
                let (db, dw) = gr.layer_mut(i);
                super::simd(|| bias_grad(db, g, l.fan_out));
                let gt = View::rows(g, batch, l.fan_out).t();
                product(path, threads, dw, gt, View::rows(input, batch, l.fan_in));
            }
            let w = View::rows(&l.w, l.fan_out, l.fan_in);
            if i == 0 {
                if let Some(dx) = dx.as_deref_mut() {
                    product(path, threads, dx, View::rows(g, batch, l.fan_out), w);
                }
                break;
            }
            grow(delta_prev, batch * l.fan_in);
            product(
                path,
                threads,
                delta_prev,
                View::rows(g, batch, l.fan_out),
                w,
            );
            let d = &mut delta_prev[..batch * l.fan_in];
            super::simd(|| activation_grad(d, input, self.activation));
            std::mem::swap(delta, delta_prev);
        }
    }

    /// A gradient buffer of this network's shapes, zeroed.
    pub fn grads(&self) -> Grads {
        Grads::for_layers(&self.layers)
    }
}

fn widths(spec: &MlpSpec) -> Vec<usize> {
    let mut w = vec![spec.input];
    w.extend(&spec.hidden);
    w.push(spec.output);
    w
}

/// `y = act(y + b)` per row, in one pass.
#[inline(always)]
fn bias_activation(y: &mut [f32], b: &[f32], act: Option<Activation>) {
    for row in y.chunks_exact_mut(b.len()) {
        match act {
            None => row.iter_mut().zip(b).for_each(|(v, &b)| *v += b),
            // Not `max(0.0)`, which turns NaN into 0: a NaN must reach the checks downstream.
            Some(Activation::Relu) => row.iter_mut().zip(b).for_each(|(v, &b)| {
                let z = *v + b;
                *v = if z < 0.0 { 0.0 } else { z };
            }),
            Some(Activation::Tanh) => row
                .iter_mut()
                .zip(b)
                .for_each(|(v, &b)| *v = tanh_f32(*v + b)),
        }
    }
}

/// `g *= act'(y)` where `y = act(z)` is the layer's output: `1 - y^2` for tanh, `y > 0` for relu.
#[inline(always)]
fn activation_grad(g: &mut [f32], y: &[f32], act: Activation) {
    match act {
        Activation::Tanh => g.iter_mut().zip(y).for_each(|(g, &y)| *g *= 1.0 - y * y),
        // A select, not a branch: the mask is as good as random, and a conditional store
        // mispredicted half the time (measured: a fifth of SAC's time).
        Activation::Relu => g
            .iter_mut()
            .zip(y)
            .for_each(|(g, &y)| *g = if y > 0.0 { *g } else { 0.0 }),
    }
}

/// `db = sum over rows of g`, rows in order (the same sum on every CPU).
#[inline(always)]
fn bias_grad(db: &mut [f32], g: &[f32], width: usize) {
    db.fill(0.0);
    for row in g.chunks_exact(width) {
        db.iter_mut().zip(row).for_each(|(d, &v)| *d += v);
    }
}

/// Parameters: tensors `{name}/{parameter}`, as a [`ParamStore`] of the same network writes them.
impl crate::checkpoint::Checkpointed for Mlp {
    fn save(&self, name: &str, ck: &mut crate::checkpoint::Checkpoint) -> Result<()> {
        ck.tensors.extend(self.tensors(&format!("{name}/"))?);
        Ok(())
    }
    fn restore(&mut self, name: &str, ck: &crate::checkpoint::Restore<'_>) -> Result<()> {
        self.load(ck.tensors(), &format!("{name}/"), ck.file())
    }
}
