//! One checkpoint mechanism. A [`Checkpoint`] is named tensors plus a JSON object (the experiments
//! layer writes both into one `checkpoint.safetensors`, the JSON as its metadata). Every piece of
//! state a resume needs (parameters, optimiser moments, replay buffers, random generators,
//! environment states, episode statistics) implements [`Checkpointed`]: it writes itself under a
//! name and reads itself back from a [`Restore`], which names the file in every error. A learner's
//! checkpoint is its parts under their names, plus its counters.
//!
//! The implementations live beside their types (`nn/params.rs`, `nn/adam.rs`, `rl/recent.rs`,
//! `imitation/replay.rs`); this file holds those for foreign types (the generator, the
//! environments), so it imports nothing of the crate but its errors.

use crate::{Error, Result};
use candle_core::Tensor;
use imitate_envs::VecEnv;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::collections::HashMap;
use std::path::Path;

/// A checkpoint being written: tensors by name and the JSON state.
#[derive(Debug, Default)]
pub struct Checkpoint {
    /// Tensors by name (`actor/l0.weight`, `actor_opt/m.l0.weight`, ...).
    pub tensors: HashMap<String, Tensor>,
    /// The JSON state (counters, generators, environment states, ...).
    pub state: serde_json::Map<String, serde_json::Value>,
}

impl Checkpoint {
    /// An empty checkpoint.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds `part` under `name`.
    pub fn put(&mut self, name: &str, part: &impl Checkpointed) -> Result<()> {
        part.save(name, self)
    }

    /// Sets JSON field `key`.
    pub fn set(&mut self, key: &str, value: impl Serialize) -> Result<()> {
        let v = serde_json::to_value(value)
            .map_err(|e| Error::Config(format!("checkpoint field `{key}`: {e}")))?;
        self.state.insert(key.into(), v);
        Ok(())
    }

    /// Adds `inner`: its tensors alongside these, its JSON state under field `key`.
    pub fn nest(&mut self, key: &str, inner: Checkpoint) {
        self.tensors.extend(inner.tensors);
        self.state
            .insert(key.into(), serde_json::Value::Object(inner.state));
    }

    /// The tensors and the JSON state, as a file holds them.
    pub fn into_parts(self) -> (HashMap<String, Tensor>, serde_json::Value) {
        (self.tensors, serde_json::Value::Object(self.state))
    }
}

/// A checkpoint being read, from `file`.
#[derive(Clone, Copy)]
pub struct Restore<'a> {
    tensors: &'a HashMap<String, Tensor>,
    state: &'a serde_json::Value,
    file: &'a Path,
}

impl<'a> Restore<'a> {
    /// A reader of `tensors` and `state`, which came from `file`.
    pub fn new(
        tensors: &'a HashMap<String, Tensor>,
        state: &'a serde_json::Value,
        file: &'a Path,
    ) -> Self {
        Self {
            tensors,
            state,
            file,
        }
    }

    /// Restores `part` from what it wrote under `name`.
    pub fn take(&self, name: &str, part: &mut impl Checkpointed) -> Result<()> {
        part.restore(name, self)
    }

    /// The JSON state's fields, with errors naming the file.
    pub fn fields(&self) -> StateReader<'a> {
        StateReader::new(self.state, self.file)
    }

    /// JSON field `k` as an unsigned integer.
    pub fn u64(&self, k: &str) -> Result<u64> {
        self.fields().u64(k)
    }

    /// JSON field `k` deserialised.
    pub fn parse<T: serde::de::DeserializeOwned>(&self, k: &str) -> Result<T> {
        self.fields().parse(k)
    }

    /// The checkpoint nested under field `key` (see [`Checkpoint::nest`]).
    pub fn nested(&self, key: &str) -> Result<Restore<'a>> {
        Ok(Self {
            state: self.fields().field(key)?,
            ..*self
        })
    }

    /// Every tensor.
    pub fn tensors(&self) -> &'a HashMap<String, Tensor> {
        self.tensors
    }

    /// Tensor `k`, which must be present.
    pub fn tensor(&self, k: &str) -> Result<&'a Tensor> {
        self.tensors
            .get(k)
            .ok_or_else(|| self.bad(format!("missing tensor `{k}`")))
    }

    /// The file it came from.
    pub fn file(&self) -> &'a Path {
        self.file
    }

    /// An error about this checkpoint.
    pub fn bad(&self, why: impl Into<String>) -> Error {
        Error::bad_file(self.file, why.into())
    }
}

/// State that a checkpoint holds.
pub trait Checkpointed {
    /// Writes itself into `ck` under `name`.
    fn save(&self, name: &str, ck: &mut Checkpoint) -> Result<()>;
    /// Reads back what [`Checkpointed::save`] wrote under `name`, checking it fits.
    fn restore(&mut self, name: &str, ck: &Restore<'_>) -> Result<()>;
}

/// A random generator: its whole state (seed, stream, position) as field `name`.
impl Checkpointed for ChaCha8Rng {
    fn save(&self, name: &str, ck: &mut Checkpoint) -> Result<()> {
        ck.set(name, self)
    }
    fn restore(&mut self, name: &str, ck: &Restore<'_>) -> Result<()> {
        *self = ck.parse(name)?;
        Ok(())
    }
}

/// Environments: their snapshot as field `name`. Environments that cannot snapshot their state
/// are reset with seeds derived from the checkpoint's `env_steps` (not from the restored
/// generator, so exact restorations stay exact), with a warning that the run will not match an
/// uninterrupted one exactly.
impl Checkpointed for VecEnv {
    fn save(&self, name: &str, ck: &mut Checkpoint) -> Result<()> {
        ck.set(name, self.save_state())
    }
    fn restore(&mut self, name: &str, ck: &Restore<'_>) -> Result<()> {
        let fallback = ck.u64("env_steps")?.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        let exact = self
            .load_state(ck.fields().field(name)?, fallback)
            .map_err(|e| ck.bad(format!("checkpoint field `{name}`: {e}")))?;
        if !exact {
            tracing::warn!(
                "{}: {} cannot snapshot its state; its episodes were restarted on resume, so \
                 this run will not match an uninterrupted one exactly",
                ck.file().display(),
                self.id()
            );
        }
        Ok(())
    }
}

/// Reads the fields of a checkpoint's JSON state, naming the file and field in every error.
pub struct StateReader<'a> {
    state: &'a serde_json::Value,
    file: &'a Path,
}

impl<'a> StateReader<'a> {
    /// A reader of `state`, which came from `file`.
    pub fn new(state: &'a serde_json::Value, file: &'a Path) -> Self {
        Self { state, file }
    }

    /// Field `k`, which must be present.
    pub fn field(&self, k: &str) -> Result<&'a serde_json::Value> {
        self.state
            .get(k)
            .ok_or_else(|| Error::bad_file(self.file, format!("checkpoint lacks `{k}`")))
    }

    /// Field `k` as an unsigned integer.
    pub fn u64(&self, k: &str) -> Result<u64> {
        self.field(k)?.as_u64().ok_or_else(|| {
            Error::bad_file(
                self.file,
                format!("checkpoint field `{k}` is not an integer"),
            )
        })
    }

    /// Field `k` deserialised.
    pub fn parse<T: serde::de::DeserializeOwned>(&self, k: &str) -> Result<T> {
        T::deserialize(self.field(k)?)
            .map_err(|e| Error::bad_file(self.file, format!("checkpoint field `{k}`: {e}")))
    }
}
