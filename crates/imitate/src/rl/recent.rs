//! The window of most recently finished episodes behind the `ep_return_mean` and
//! `ep_length_mean` metrics of PPO and SAC (as SB3's `ep_info_buffer`).

use crate::checkpoint::{Checkpoint, Checkpointed, Restore};
use crate::Result;
use imitate_envs::EpisodeStats;
use std::collections::VecDeque;

/// Returns and lengths of the last `capacity` finished episodes.
#[derive(Debug, Clone, PartialEq)]
pub struct RecentEpisodes {
    capacity: usize,
    returns: VecDeque<f64>,
    lengths: VecDeque<usize>,
}

impl RecentEpisodes {
    /// An empty window of `capacity` episodes.
    pub fn new(capacity: usize) -> Self {
        Self {
            capacity,
            returns: VecDeque::new(),
            lengths: VecDeque::new(),
        }
    }

    /// Adds the episodes that just finished, dropping the oldest beyond the capacity.
    pub fn record(&mut self, finished: &[EpisodeStats]) {
        for ep in finished {
            self.returns.push_back(ep.ret);
            self.lengths.push_back(ep.len);
            if self.returns.len() > self.capacity {
                self.returns.pop_front();
                self.lengths.pop_front();
            }
        }
    }

    /// Mean return (environment reward) over the window, if any episode finished.
    pub fn mean_return(&self) -> Option<f64> {
        let v: Vec<f64> = self.returns.iter().copied().collect();
        (!v.is_empty()).then(|| crate::stats::mean(&v))
    }

    /// Mean length over the window, if any episode finished.
    pub fn mean_length(&self) -> Option<f64> {
        let v: Vec<f64> = self.lengths.iter().map(|&l| l as f64).collect();
        (!v.is_empty()).then(|| crate::stats::mean(&v))
    }

    /// The returns in the window, oldest first.
    pub fn returns(&self) -> &VecDeque<f64> {
        &self.returns
    }

    /// The lengths in the window, oldest first.
    pub fn lengths(&self) -> &VecDeque<usize> {
        &self.lengths
    }

    /// Replaces the window (a checkpoint's).
    pub fn set(&mut self, returns: VecDeque<f64>, lengths: VecDeque<usize>) {
        self.returns = returns;
        self.lengths = lengths;
    }
}

/// The recent episodes' window: fields `{name}_returns` and `{name}_lengths`.
impl Checkpointed for RecentEpisodes {
    fn save(&self, name: &str, ck: &mut Checkpoint) -> Result<()> {
        ck.set(&format!("{name}_returns"), self.returns())?;
        ck.set(&format!("{name}_lengths"), self.lengths())
    }
    fn restore(&mut self, name: &str, ck: &Restore<'_>) -> Result<()> {
        let returns = ck.parse(&format!("{name}_returns"))?;
        let lengths = ck.parse(&format!("{name}_lengths"))?;
        self.set(returns, lengths);
        Ok(())
    }
}
