//! The FIFO replay buffer of policy samples (Algorithm 1, lines 4-7).

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Holds at most `capacity` recent `(s, a)` pairs of the policy; pushing more drops the oldest.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReplayBuffer {
    capacity: usize,
    obs_dim: usize,
    obs: Vec<f32>,
    actions: Vec<usize>,
    /// Slot the next push overwrites once full.
    head: usize,
}

impl ReplayBuffer {
    /// An empty buffer.
    pub fn new(capacity: usize, obs_dim: usize) -> Self {
        Self {
            capacity: capacity.max(1),
            obs_dim,
            obs: Vec::new(),
            actions: Vec::new(),
            head: 0,
        }
    }

    /// Number of pairs held.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// Whether it holds nothing.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// Capacity C.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Appends pairs (`obs` is `actions.len() * obs_dim`), evicting the oldest beyond capacity.
    pub fn push(&mut self, obs: &[f32], actions: &[usize]) {
        let d = self.obs_dim;
        for (i, &a) in actions.iter().enumerate() {
            let row = &obs[i * d..(i + 1) * d];
            if self.actions.len() < self.capacity {
                self.obs.extend_from_slice(row);
                self.actions.push(a);
            } else {
                self.obs[self.head * d..(self.head + 1) * d].copy_from_slice(row);
                self.actions[self.head] = a;
                self.head = (self.head + 1) % self.capacity;
            }
        }
    }

    /// Pairs in insertion order, oldest first.
    pub fn ordered(&self) -> (Vec<f32>, Vec<usize>) {
        let d = self.obs_dim;
        let n = self.len();
        let start = if n < self.capacity { 0 } else { self.head };
        let mut obs = Vec::with_capacity(n * d);
        let mut acts = Vec::with_capacity(n);
        for k in 0..n {
            let i = (start + k) % n;
            obs.extend_from_slice(&self.obs[i * d..(i + 1) * d]);
            acts.push(self.actions[i]);
        }
        (obs, acts)
    }

    /// The storage as it is (slot order, not insertion order) and the next slot to overwrite,
    /// for checkpoints that resume exactly.
    pub fn raw(&self) -> (&[f32], &[usize], usize) {
        (&self.obs, &self.actions, self.head)
    }

    /// Rebuilds a buffer from [`ReplayBuffer::raw`]'s parts.
    pub fn from_raw(
        capacity: usize,
        obs_dim: usize,
        obs: Vec<f32>,
        actions: Vec<usize>,
        head: usize,
    ) -> Option<Self> {
        let ok = obs.len() == actions.len() * obs_dim
            && actions.len() <= capacity
            && (head == 0 || (actions.len() == capacity && head < capacity));
        ok.then_some(Self {
            capacity,
            obs_dim,
            obs,
            actions,
            head,
        })
    }

    /// Draws `batch` pairs uniformly with replacement.
    pub fn sample(&self, batch: usize, rng: &mut ChaCha8Rng) -> (Vec<f32>, Vec<usize>) {
        let d = self.obs_dim;
        let mut obs = Vec::with_capacity(batch * d);
        let mut acts = Vec::with_capacity(batch);
        for _ in 0..batch {
            let i = rng.random_range(0..self.len());
            obs.extend_from_slice(&self.obs[i * d..(i + 1) * d]);
            acts.push(self.actions[i]);
        }
        (obs, acts)
    }
}
