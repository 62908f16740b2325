//! What every iterative algorithm implements so that one loop can drive, checkpoint and resume
//! it: [`Trainer`] and its metrics [`Row`] (its checkpoint goes through [`crate::checkpoint`]). The loop
//! itself and the run directory it writes live in the experiments layer (`imitate-experiments`).

use crate::checkpoint::{Checkpoint, Restore};
pub use crate::divergence::Vitals;
use crate::limits::Count;
use crate::Result;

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

/// The environment-step budget a run may ask for (`--steps`): at least one step (a run of none
/// would save its untrained initial policy), at most 10^9 (days of training at the fastest).
pub const STEP_BUDGET: Count = Count::new(1, 1_000_000_000);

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
    /// Its largest weight and learned reward after the last iteration, which the training loop
    /// checks against its [`crate::divergence::DivergenceGuard`] before any checkpoint.
    fn vitals(&self) -> Result<Vitals>;
}
