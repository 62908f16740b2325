//! Adam (Kingma & Ba, 2014) with gradient-norm clipping and a saveable state.
//!
//! candle-nn's `AdamW` keeps its moments private (so a checkpoint could not resume it exactly)
//! and defaults to weight decay 0.01; this is plain Adam, as `torch.optim.Adam`.

use super::ParamStore;
use crate::checkpoint::{Checkpoint, Checkpointed, Restore};
use crate::{Error, Result};
use candle_core::backprop::GradStore;
use candle_core::{Tensor, Var};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;

/// Adam's hyperparameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AdamConfig {
    /// Step size.
    pub lr: f64,
    /// First-moment decay.
    pub beta1: f64,
    /// Second-moment decay.
    pub beta2: f64,
    /// Denominator guard.
    pub eps: f64,
    /// Rescale the gradient when its global L2 norm exceeds this.
    pub max_grad_norm: Option<f64>,
}

impl AdamConfig {
    /// `torch.optim.Adam` defaults with the given learning rate.
    pub fn with_lr(lr: f64) -> Self {
        Self {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            max_grad_norm: None,
        }
    }
}

/// What one optimiser step saw.
#[derive(Debug, Clone, Default)]
pub struct StepStats {
    /// Global gradient L2 norm before clipping.
    pub grad_norm: f64,
    /// Per-layer gradient L2 norms (weight and bias together), by layer name.
    pub layer_norms: Vec<(String, f64)>,
}

/// `x`, or 0 where `x` is subnormal (below `f32::MIN_POSITIVE` in magnitude).
///
/// The moments of a parameter whose gradient stays 0 (a dead ReLU unit) decay geometrically
/// through the subnormal range, where every x86 multiply takes a microcode assist: after 90k SAC
/// steps on Humanoid-v5, 5% of the moments were subnormal and Adam took a quarter of the run's
/// time. Flushing them changes no parameter in practice: a subnormal `m` moves `p` by at most
/// `lr / (1 - beta1) * 1.2e-38 / eps` (1.2e-32 for lr = 1e-3), less than half an ulp of any
/// `|p| > 1e-24`, and a subnormal `v` is swamped by `eps` in the denominator.
#[inline(always)]
fn flush_subnormal(x: f32) -> f32 {
    if x.abs() < f32::MIN_POSITIVE {
        0.0
    } else {
        x
    }
}

/// The factor a gradient of global norm `grad_norm` is scaled by: `max / (norm + 1e-6)` above
/// `max_grad_norm` (as `torch.nn.utils.clip_grad_norm_`), else 1.
pub(crate) fn clip_scale(config: &AdamConfig, grad_norm: f64) -> f32 {
    match config.max_grad_norm {
        Some(max) if grad_norm > max => (max / (grad_norm + 1e-6)) as f32,
        _ => 1.0,
    }
}

/// What Adam's update of step `t` multiplies by, in `f32`.
pub(crate) struct StepConsts {
    step_size: f32,
    bc2_sqrt: f32,
    b1: f32,
    b2: f32,
    eps: f32,
}

impl StepConsts {
    /// The constants of step `t` (counted from 1) under `c`.
    pub(crate) fn new(c: &AdamConfig, t: u64) -> Self {
        let bc1 = 1.0 - c.beta1.powi(t as i32);
        let bc2 = 1.0 - c.beta2.powi(t as i32);
        Self {
            step_size: (c.lr / bc1) as f32,
            bc2_sqrt: bc2.sqrt() as f32,
            b1: c.beta1 as f32,
            b2: c.beta2 as f32,
            eps: c.eps as f32,
        }
    }
}

/// One Adam update of parameters `p` from gradients `g` scaled by `scale`, with moments `m`
/// and `v`: `p -= lr/bc1 * m / (sqrt(v)/sqrt(bc2) + eps)`, as `torch.optim.Adam`.
///
/// Compiled for AVX-512 and AVX2 besides the baseline and picked at run time: each element's
/// arithmetic (IEEE multiplies, adds, divisions and square roots, never contracted into fused
/// multiply-adds) is the same at every vector width, so every CPU gets the same bits.
pub(crate) fn update(
    k: &StepConsts,
    scale: f32,
    p: &mut [f32],
    g: &[f32],
    m: &mut [f32],
    v: &mut [f32],
) {
    super::engine::simd(|| update_lanes(k, scale, p, g, m, v))
}

#[inline(always)]
fn update_lanes(
    k: &StepConsts,
    scale: f32,
    p: &mut [f32],
    g: &[f32],
    m: &mut [f32],
    v: &mut [f32],
) {
    // Zipped iterators (no bounds checks) let this loop vectorize; the arithmetic per element is
    // the same as an indexed loop's.
    for (((pj, &gj), mj), vj) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
        let gj = gj * scale;
        *mj = flush_subnormal(k.b1 * *mj + (1.0 - k.b1) * gj);
        *vj = flush_subnormal(k.b2 * *vj + (1.0 - k.b2) * gj * gj);
        *pj -= k.step_size * *mj / (vj.sqrt() / k.bc2_sqrt + k.eps);
    }
}

/// `sum g_i^2` of parameter `name`'s gradient `g`, added to its layer's entry of `layers` (the
/// layer is the name up to its last `.`; consecutive parameters of one layer share an entry).
///
/// # Errors
/// [`Error::NonFinite`] for a non-finite gradient.
pub(crate) fn add_norm(name: &str, g: &[f32], layers: &mut Vec<(String, f64)>) -> Result<f64> {
    let s = sum_squares(g);
    if !s.is_finite() {
        return Err(Error::NonFinite(format!("gradient of `{name}`")));
    }
    let layer = name.rsplit_once('.').map_or(name, |(l, _)| l);
    match layers.last_mut() {
        Some((l, acc)) if l == layer => *acc += s,
        _ => layers.push((layer.to_string(), s)),
    }
    Ok(s)
}

/// `sum g_i^2` in `f64`, in a fixed order: eight running sums over the elements `i mod 8`,
/// then added in order. The same on every CPU, and not one long chain of dependent additions
/// (which took a tenth of SAC's optimiser time).
pub(crate) fn sum_squares(g: &[f32]) -> f64 {
    let mut acc = [0f64; 8];
    let chunks = g.chunks_exact(8);
    let tail = chunks.remainder();
    for c in chunks {
        for (a, &x) in acc.iter_mut().zip(c) {
            *a += x as f64 * x as f64;
        }
    }
    for (a, &x) in acc.iter_mut().zip(tail) {
        *a += x as f64 * x as f64;
    }
    acc.iter().sum()
}

/// Adam over the variables of one [`ParamStore`].
pub struct Adam {
    /// Hyperparameters; `lr` may be changed between steps (annealing).
    pub config: AdamConfig,
    params: Vec<(String, Var)>,
    m: Vec<Vec<f32>>,
    v: Vec<Vec<f32>>,
    t: u64,
}

impl Adam {
    /// An optimiser over every variable of `store`.
    pub fn new(store: &ParamStore, config: AdamConfig) -> Self {
        let params: Vec<(String, Var)> =
            store.vars().map(|(k, v)| (k.clone(), v.clone())).collect();
        let m = params
            .iter()
            .map(|(_, v)| vec![0.0; v.elem_count()])
            .collect();
        let v = params
            .iter()
            .map(|(_, v)| vec![0.0; v.elem_count()])
            .collect();
        Self {
            config,
            params,
            m,
            v,
            t: 0,
        }
    }

    /// One update from the gradients in `grads`. Variables without a gradient are left alone.
    /// A non-finite gradient is an error and leaves every parameter untouched.
    pub fn step(&mut self, grads: &GradStore) -> Result<StepStats> {
        let mut gs: Vec<Option<Vec<f32>>> = Vec::with_capacity(self.params.len());
        let mut sq = 0.0f64;
        let mut layers: Vec<(String, f64)> = Vec::new();
        for (name, var) in &self.params {
            let g = match grads.get(var.as_tensor()) {
                Some(g) => g.flatten_all()?.to_vec1::<f32>()?,
                None => {
                    gs.push(None);
                    continue;
                }
            };
            sq += add_norm(name, &g, &mut layers)?;
            gs.push(Some(g));
        }
        let grad_norm = sq.sqrt();
        let scale = clip_scale(&self.config, grad_norm);
        self.t += 1;
        let consts = StepConsts::new(&self.config, self.t);
        for (i, g) in gs.into_iter().enumerate() {
            let Some(g) = g else { continue };
            let var = &self.params[i].1;
            let mut p = var.as_tensor().flatten_all()?.to_vec1::<f32>()?;
            update(&consts, scale, &mut p, &g, &mut self.m[i], &mut self.v[i]);
            var.set(&Tensor::from_vec(p, var.dims(), var.device())?)?;
        }
        Ok(StepStats {
            grad_norm,
            layer_norms: layers.into_iter().map(|(l, s)| (l, s.sqrt())).collect(),
        })
    }

    /// Number of steps taken.
    pub fn steps(&self) -> u64 {
        self.t
    }

    /// The moments as tensors keyed `prefix{m|v}.name`, for checkpoints.
    pub fn state_tensors(&self, prefix: &str) -> Result<HashMap<String, Tensor>> {
        let mut out = HashMap::new();
        for (i, (name, var)) in self.params.iter().enumerate() {
            let dev = var.device();
            out.insert(
                format!("{prefix}m.{name}"),
                Tensor::from_slice(&self.m[i], var.dims(), dev)?,
            );
            out.insert(
                format!("{prefix}v.{name}"),
                Tensor::from_slice(&self.v[i], var.dims(), dev)?,
            );
        }
        Ok(out)
    }

    /// Restores moments saved by [`Adam::state_tensors`] and the step count `t`.
    pub fn load_state(
        &mut self,
        map: &HashMap<String, Tensor>,
        prefix: &str,
        t: u64,
        file: &Path,
    ) -> Result<()> {
        for (i, (name, var)) in self.params.iter().enumerate() {
            for (kind, dst) in [("m", &mut self.m[i]), ("v", &mut self.v[i])] {
                let key = format!("{prefix}{kind}.{name}");
                let t = map
                    .get(&key)
                    .ok_or_else(|| Error::bad_file(file, format!("missing tensor `{key}`")))?;
                let vals = t.flatten_all()?.to_vec1::<f32>()?;
                if vals.len() != var.elem_count() {
                    return Err(Error::bad_file(
                        file,
                        format!("tensor `{key}` has the wrong size"),
                    ));
                }
                *dst = vals;
            }
        }
        self.t = t;
        Ok(())
    }
}

/// Adam: moments as tensors `{name}/m.{parameter}` and `{name}/v.{parameter}`, the step count
/// as field `{name}_t`.
impl Checkpointed for Adam {
    fn save(&self, name: &str, ck: &mut Checkpoint) -> Result<()> {
        ck.tensors.extend(self.state_tensors(&format!("{name}/"))?);
        ck.set(&format!("{name}_t"), self.steps())
    }
    fn restore(&mut self, name: &str, ck: &Restore<'_>) -> Result<()> {
        let t = ck.u64(&format!("{name}_t"))?;
        self.load_state(ck.tensors(), &format!("{name}/"), t, ck.file())
    }
}
