//! A named, ordered set of trainable variables with seeded initialisation.
//!
//! candle-nn's `VarMap` draws initial weights from candle's unseedable CPU generator; runs here
//! must be reproducible from one seed, so parameters are drawn from the caller's generator.

use crate::checkpoint::{Checkpoint, Checkpointed, Restore};
use crate::{Error, Result};
use candle_core::{DType, Tensor, Var};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// Trainable variables by name, iterated in name order (so reductions over them are
/// deterministic).
#[derive(Default, Clone)]
pub struct ParamStore {
    vars: BTreeMap<String, Var>,
}

impl ParamStore {
    /// An empty store.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a variable drawn uniformly from `[-bound, bound)`, scaled by `gain`.
    pub fn uniform(
        &mut self,
        name: &str,
        shape: &[usize],
        bound: f64,
        gain: f64,
        rng: &mut ChaCha8Rng,
    ) -> Result<Tensor> {
        let n: usize = shape.iter().product();
        let data: Vec<f32> = (0..n)
            .map(|_| ((rng.random::<f64>() * 2.0 - 1.0) * bound * gain) as f32)
            .collect();
        self.insert(name, Tensor::from_vec(data, shape, &super::device())?)
    }

    /// Adds a variable with the given initial value.
    pub fn insert(&mut self, name: &str, init: Tensor) -> Result<Tensor> {
        let var = Var::from_tensor(&init.to_dtype(DType::F32)?)?;
        let t = var.as_tensor().clone();
        self.vars.insert(name.to_string(), var);
        Ok(t)
    }

    /// The variables in name order.
    pub fn vars(&self) -> impl Iterator<Item = (&String, &Var)> {
        self.vars.iter()
    }

    /// Number of scalar parameters.
    pub fn num_params(&self) -> usize {
        self.vars.values().map(|v| v.elem_count()).sum()
    }

    /// Current values, keyed `prefix + name`.
    pub fn tensors(&self, prefix: &str) -> HashMap<String, Tensor> {
        self.vars
            .iter()
            .map(|(k, v)| (format!("{prefix}{k}"), v.as_tensor().clone()))
            .collect()
    }

    /// Overwrites every variable from `map[prefix + name]`, checking that all are present
    /// with the same shape. `file` names the source in errors.
    pub fn load(&self, map: &HashMap<String, Tensor>, prefix: &str, file: &Path) -> Result<()> {
        for (k, var) in &self.vars {
            let key = format!("{prefix}{k}");
            let t = map
                .get(&key)
                .ok_or_else(|| Error::bad_file(file, format!("missing tensor `{key}`")))?;
            if t.dims() != var.dims() {
                return Err(Error::bad_file(
                    file,
                    format!(
                        "tensor `{key}` has shape {:?}, the network needs {:?}",
                        t.dims(),
                        var.dims()
                    ),
                ));
            }
            let t = t.to_dtype(DType::F32)?;
            let values = t.flatten_all()?.to_vec1::<f32>()?;
            if values.iter().any(|x| !x.is_finite()) {
                return Err(Error::bad_file(
                    file,
                    format!("tensor `{key}` holds NaN or infinite values"),
                ));
            }
            var.set(&t)?;
        }
        Ok(())
    }

    /// Copies every value from `other` (same names and shapes), e.g. to restore best weights.
    pub fn copy_from(&self, other: &ParamStore) -> Result<()> {
        for (k, var) in &self.vars {
            if let Some(src) = other.vars.get(k) {
                var.set(&src.as_tensor().copy()?)?;
            }
        }
        Ok(())
    }

    /// The largest magnitude among the variables (for [`crate::divergence`]).
    pub fn max_abs(&self) -> Result<f64> {
        let mut m = 0.0f64;
        for var in self.vars.values() {
            let v = var.as_tensor().flatten_all()?.to_vec1::<f32>()?;
            m = m.max(crate::divergence::max_abs([&v[..]]));
        }
        Ok(m)
    }

    /// Moves every variable towards the same-named one of `src`:
    /// `self = tau * src + (1 - tau) * self` (the Polyak update of target networks).
    pub fn polyak_from(&self, src: &ParamStore, tau: f64) -> Result<()> {
        for (k, var) in &self.vars {
            let s = src
                .vars
                .get(k)
                .ok_or_else(|| Error::Config(format!("polyak update: the source lacks `{k}`")))?;
            let mixed = ((s.as_tensor() * tau)? + (var.as_tensor() * (1.0 - tau))?)?;
            var.set(&mixed)?;
        }
        Ok(())
    }

    /// A deep copy with independent storage.
    pub fn snapshot(&self) -> Result<ParamStore> {
        let mut out = ParamStore::new();
        for (k, v) in &self.vars {
            out.insert(k, v.as_tensor().copy()?)?;
        }
        Ok(out)
    }
}

/// Parameters: tensors `{name}/{parameter}`.
impl Checkpointed for ParamStore {
    fn save(&self, name: &str, ck: &mut Checkpoint) -> Result<()> {
        ck.tensors.extend(self.tensors(&format!("{name}/")));
        Ok(())
    }
    fn restore(&mut self, name: &str, ck: &Restore<'_>) -> Result<()> {
        self.load(ck.tensors(), &format!("{name}/"), ck.file())
    }
}
