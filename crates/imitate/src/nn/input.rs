//! A per-feature affine map applied to observations before a network, `y = x * mul + add`,
//! optionally clipped to `[-clip, clip]` (PPO's running observation normalization).
//! State normalization (with or without its residual connection) is such a map once its
//! statistics are fixed; keeping the networks ignorant of how it was computed keeps them small.

use crate::{Error, Result};
use candle_core::Tensor;
use std::collections::HashMap;
use std::path::Path;

/// `y = x * mul + add`, broadcast over a batch.
#[derive(Debug, Clone)]
pub struct InputTransform {
    mul: Vec<f32>,
    add: Vec<f32>,
    mul_t: Tensor,
    add_t: Tensor,
    clip: Option<f32>,
    clip_t: Option<Tensor>,
}

impl PartialEq for InputTransform {
    fn eq(&self, other: &Self) -> bool {
        self.mul == other.mul && self.add == other.add && self.clip == other.clip
    }
}

/// Candle's `clamp` of one `f32`: `maximum(lo)` then `minimum(hi)`, each `if a < b` selects.
fn clamp_f32(y: f32, lo: f32, hi: f32) -> f32 {
    let m = if y < lo { lo } else { y };
    if m > hi {
        hi
    } else {
        m
    }
}

impl InputTransform {
    /// The map with these coefficients; they must be finite and of equal length.
    pub fn new(mul: Vec<f32>, add: Vec<f32>) -> Result<Self> {
        if mul.len() != add.len() {
            return Err(Error::Config(
                "input transform: mul and add differ in length".into(),
            ));
        }
        if mul.iter().chain(&add).any(|v| !v.is_finite()) {
            return Err(Error::NonFinite("input transform coefficients".into()));
        }
        let d = mul.len();
        let dev = super::device();
        Ok(Self {
            mul_t: Tensor::from_slice(&mul, (1, d), &dev)?,
            add_t: Tensor::from_slice(&add, (1, d), &dev)?,
            mul,
            add,
            clip: None,
            clip_t: None,
        })
    }

    /// The same map followed by clipping to `[-clip, clip]`; `clip` must be positive.
    pub fn with_clip(mut self, clip: f32) -> Result<Self> {
        if !(clip > 0.0 && clip.is_finite()) {
            return Err(Error::Config(format!(
                "input transform: clip must be a positive number, not {clip}"
            )));
        }
        self.clip = Some(clip);
        self.clip_t = Some(Tensor::new(&[clip], &super::device())?);
        Ok(self)
    }

    /// The clipping bound, if any.
    pub fn clip(&self) -> Option<f32> {
        self.clip
    }

    /// Input width.
    pub fn dim(&self) -> usize {
        self.mul.len()
    }

    /// Coefficients `mul`.
    pub fn mul(&self) -> &[f32] {
        &self.mul
    }

    /// Coefficients `add`.
    pub fn add(&self) -> &[f32] {
        &self.add
    }

    /// Applies the map to a `(batch, dim)` tensor.
    pub fn apply(&self, x: &Tensor) -> Result<Tensor> {
        let y = x.broadcast_mul(&self.mul_t)?.broadcast_add(&self.add_t)?;
        Ok(match self.clip {
            Some(c) => y.clamp(-c, c)?,
            None => y,
        })
    }

    /// Applies the map to flat `(batch, dim)` rows into `out` (resized), computing exactly what
    /// [`InputTransform::apply`] computes: `x * mul`, then `+ add`, then the clip as candle's
    /// `clamp` (`maximum(-clip)` then `minimum(clip)`).
    pub fn apply_slice(&self, x: &[f32], out: &mut Vec<f32>) {
        out.clear();
        let d = self.mul.len().max(1);
        for row in x.chunks_exact(d) {
            for ((&v, &m), &a) in row.iter().zip(&self.mul).zip(&self.add) {
                let y = v * m + a;
                out.push(match self.clip {
                    Some(c) => clamp_f32(y, -c, c),
                    None => y,
                });
            }
        }
    }

    /// As tensors `{prefix}mul`, `{prefix}add` (and `{prefix}clip`), for saving.
    pub fn tensors(&self, prefix: &str) -> HashMap<String, Tensor> {
        let mut t = HashMap::from([
            (format!("{prefix}mul"), self.mul_t.clone()),
            (format!("{prefix}add"), self.add_t.clone()),
        ]);
        if let Some(c) = &self.clip_t {
            t.insert(format!("{prefix}clip"), c.clone());
        }
        t
    }

    /// Reads the map saved by [`InputTransform::tensors`], checking it has width `dim`.
    pub fn load(
        map: &HashMap<String, Tensor>,
        prefix: &str,
        dim: usize,
        file: &Path,
    ) -> Result<Self> {
        let get = |k: &str| -> Result<Vec<f32>> {
            let key = format!("{prefix}{k}");
            let t = map
                .get(&key)
                .ok_or_else(|| Error::bad_file(file, format!("missing tensor `{key}`")))?;
            Ok(t.flatten_all()?.to_vec1::<f32>()?)
        };
        let (mul, add) = (get("mul")?, get("add")?);
        if mul.len() != dim || add.len() != dim {
            return Err(Error::bad_file(
                file,
                format!(
                    "normalization statistics `{prefix}*` have {} features, the environment's observations have {dim}",
                    mul.len()
                ),
            ));
        }
        let t = InputTransform::new(mul, add)
            .map_err(|e| Error::bad_file(file, format!("`{prefix}*`: {e}")))?;
        match map.get(&format!("{prefix}clip")) {
            None => Ok(t),
            Some(c) => {
                let c = c.flatten_all()?.to_vec1::<f32>()?;
                let &[c] = c.as_slice() else {
                    return Err(Error::bad_file(
                        file,
                        format!("tensor `{prefix}clip` must hold one number"),
                    ));
                };
                t.with_clip(c)
                    .map_err(|e| Error::bad_file(file, format!("`{prefix}clip`: {e}")))
            }
        }
    }
}
