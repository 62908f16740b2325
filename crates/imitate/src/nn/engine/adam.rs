//! Adam over flat parameter buffers: the same update as [`crate::nn::Adam`] (the code is
//! shared), on slices instead of candle variables, with the same checkpoint layout.

use crate::checkpoint::{Checkpoint, Checkpointed, Restore};
use crate::nn::adam::{add_norm, clip_scale, update, StepConsts};
use crate::nn::{AdamConfig, StepStats};
use crate::Result;
use candle_core::Tensor;

/// Adam's moments for a fixed list of named parameter buffers.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    /// Hyperparameters; `lr` may be changed between steps.
    pub config: AdamConfig,
    names: Vec<String>,
    shapes: Vec<Vec<usize>>,
    m: Vec<Vec<f32>>,
    v: Vec<Vec<f32>>,
    t: u64,
}

impl Adam {
    /// Moments for parameters `(name, shape)`, in the order [`Adam::step`] gets them.
    pub fn new(params: Vec<(String, Vec<usize>)>, config: AdamConfig) -> Self {
        let (names, shapes): (Vec<_>, Vec<_>) = params.into_iter().unzip();
        let zeros = || {
            shapes
                .iter()
                .map(|s| vec![0.0; s.iter().product()])
                .collect()
        };
        Self {
            config,
            m: zeros(),
            v: zeros(),
            names,
            shapes,
            t: 0,
        }
    }

    /// Moments for the parameters of `nets`, in order (see [`super::Mlp::named`]).
    pub fn for_nets(nets: &[&super::Mlp], config: AdamConfig) -> Self {
        let params = nets
            .iter()
            .flat_map(|n| n.named().into_iter().map(|(k, _, s)| (k, s)))
            .collect();
        Self::new(params, config)
    }

    /// One update of `params` from `grads` (both in construction order). A non-finite gradient
    /// is an error and leaves every parameter untouched.
    ///
    /// # Panics
    /// If the lists' lengths or the buffers' sizes differ from the construction's.
    pub fn step(&mut self, params: Vec<&mut [f32]>, grads: Vec<&[f32]>) -> Result<StepStats> {
        assert!(params.len() == self.names.len() && grads.len() == self.names.len());
        let mut sq = 0.0f64;
        let mut layers: Vec<(String, f64)> = Vec::new();
        for (name, g) in self.names.iter().zip(&grads) {
            sq += add_norm(name, g, &mut layers)?;
        }
        let grad_norm = sq.sqrt();
        let scale = clip_scale(&self.config, grad_norm);
        self.t += 1;
        let k = StepConsts::new(&self.config, self.t);
        for (i, (p, g)) in params.into_iter().zip(grads).enumerate() {
            assert_eq!(
                p.len(),
                self.m[i].len(),
                "adam: size of `{}`",
                self.names[i]
            );
            update(&k, scale, p, g, &mut self.m[i], &mut self.v[i]);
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
}

/// As [`crate::nn::Adam`]'s: tensors `{name}/m.{parameter}` and `{name}/v.{parameter}`, the
/// step count as field `{name}_t`, so checkpoints of either load into the other.
impl Checkpointed for Adam {
    fn save(&self, name: &str, ck: &mut Checkpoint) -> Result<()> {
        let dev = crate::nn::device();
        for (i, p) in self.names.iter().enumerate() {
            for (kind, buf) in [("m", &self.m[i]), ("v", &self.v[i])] {
                let t = Tensor::from_slice(buf, self.shapes[i].as_slice(), &dev)?;
                ck.tensors.insert(format!("{name}/{kind}.{p}"), t);
            }
        }
        ck.set(&format!("{name}_t"), self.t)
    }

    fn restore(&mut self, name: &str, ck: &Restore<'_>) -> Result<()> {
        let t = ck.u64(&format!("{name}_t"))?;
        let mut loaded = Vec::with_capacity(2 * self.names.len());
        for (i, p) in self.names.iter().enumerate() {
            for kind in ["m", "v"] {
                let key = format!("{name}/{kind}.{p}");
                let vals = ck.tensor(&key)?.flatten_all()?.to_vec1::<f32>()?;
                if vals.len() != self.m[i].len() {
                    return Err(ck.bad(format!("tensor `{key}` has the wrong size")));
                }
                loaded.push(vals);
            }
        }
        let mut it = loaded.into_iter();
        for i in 0..self.names.len() {
            if let (Some(m), Some(v)) = (it.next(), it.next()) {
                self.m[i] = m;
                self.v[i] = v;
            }
        }
        self.t = t;
        Ok(())
    }
}
