//! What every iterative algorithm implements so that one loop can drive, checkpoint and resume
//! it: [`Trainer`], its metrics [`Row`], and [`StateReader`] for its checkpoint state. The loop
//! itself and the run directory it writes live in the experiments layer (`imitate-experiments`).

use crate::checkpoint::{Checkpoint, Restore};
use crate::{Error, Result};
use std::path::Path;

/// A metrics row: named numbers in column order (NaN is written as an empty cell).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Row(pub Vec<(String, f64)>);

impl Row {
    /// Appends a column.
    pub fn push(&mut self, name: impl Into<String>, v: f64) {
        self.0.push((name.into(), v));
    }
    /// Appends a column whose value may be missing.
    pub fn push_opt(&mut self, name: impl Into<String>, v: Option<f64>) {
        self.push(name, v.unwrap_or(f64::NAN));
    }
    /// The value of a column.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.0.iter().find(|(n, _)| n == name).map(|(_, v)| *v)
    }
}

/// What the experiments layer's training loop (`imitate_experiments::run::train`) drives: one
/// algorithm that improves in iterations.
pub trait Trainer {
    /// Runs one iteration (collect, learn) and reports its metrics (without wall time).
    fn iterate(&mut self) -> Result<Row>;
    /// Environment steps taken so far.
    fn env_steps(&self) -> u64;
    /// Everything a resume needs.
    fn checkpoint(&self) -> Result<Checkpoint>;
    /// Restores a checkpoint.
    fn restore(&mut self, ck: &Restore<'_>) -> Result<()>;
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
