//! The FIFO replay buffer of policy pairs (Algorithm 1, lines 4-7): `(s, a)` with their windows,
//! what the discriminator trains on (SAC's buffer of transitions is [`crate::rl::ReplayBuffer`]).

use super::discriminator::Batch;
use crate::checkpoint::{Checkpoint, Checkpointed, Restore};
use crate::Result;
use candle_core::Tensor;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Holds at most `capacity` recent policy pairs (with their windows of past steps, for the
/// attention discriminator); pushing more drops the oldest.
#[derive(Debug, Clone)]
pub struct PairReplay {
    capacity: usize,
    obs_dim: usize,
    history: usize,
    act_width: usize,
    data: Batch,
    /// Slot the next push overwrites once full.
    head: usize,
}

impl PairReplay {
    /// An empty buffer for pairs of observation width `obs_dim` and action width `act_width`,
    /// with windows of `history` steps.
    pub fn new(capacity: usize, obs_dim: usize, history: usize, act_width: usize) -> Self {
        Self {
            capacity: capacity.max(1),
            obs_dim,
            history,
            act_width,
            data: Batch::default(),
            head: 0,
        }
    }

    /// Number of pairs held.
    pub fn len(&self) -> usize {
        self.data.len()
    }

    /// Whether it holds nothing.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Capacity C.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Observation width.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Window length of each pair.
    pub fn history(&self) -> usize {
        self.history
    }

    /// Floats per action row.
    pub fn act_width(&self) -> usize {
        self.act_width
    }

    fn overwrite(&mut self, slot: usize, src: &Batch, i: usize) {
        let (d, k, w) = (self.obs_dim, self.history, self.act_width);
        let b = &mut self.data;
        b.obs[slot * d..(slot + 1) * d].copy_from_slice(&src.obs[i * d..(i + 1) * d]);
        b.actions[slot * w..(slot + 1) * w].copy_from_slice(&src.actions[i * w..(i + 1) * w]);
        b.hist_obs[slot * k * d..(slot + 1) * k * d]
            .copy_from_slice(&src.hist_obs[i * k * d..(i + 1) * k * d]);
        b.hist_actions[slot * k * w..(slot + 1) * k * w]
            .copy_from_slice(&src.hist_actions[i * k * w..(i + 1) * k * w]);
        b.hist_len[slot] = src.hist_len[i];
    }

    /// Appends the pairs of `batch`, evicting the oldest beyond capacity.
    pub fn push(&mut self, batch: &Batch) {
        for i in 0..batch.len() {
            if self.data.len() < self.capacity {
                self.data
                    .push_from(batch, i, self.obs_dim, self.history, self.act_width);
            } else {
                self.overwrite(self.head, batch, i);
                self.head = (self.head + 1) % self.capacity;
            }
        }
    }

    /// Pairs in insertion order, oldest first.
    pub fn ordered(&self) -> Batch {
        let n = self.len();
        let start = if n < self.capacity { 0 } else { self.head };
        let mut out = Batch::default();
        for j in 0..n {
            out.push_from(
                &self.data,
                (start + j) % n,
                self.obs_dim,
                self.history,
                self.act_width,
            );
        }
        out
    }

    /// Every state held (`len * obs_dim`), in storage order.
    pub fn states(&self) -> &[f32] {
        &self.data.obs
    }

    /// Draws `batch` pairs uniformly with replacement.
    pub fn sample(&self, batch: usize, rng: &mut ChaCha8Rng) -> Batch {
        let mut out = Batch::default();
        for _ in 0..batch {
            let i = rng.random_range(0..self.len());
            out.push_from(&self.data, i, self.obs_dim, self.history, self.act_width);
        }
        out
    }

    /// The storage as it is (slot order) and the next slot to overwrite, for checkpoints.
    pub fn raw(&self) -> (&Batch, usize) {
        (&self.data, self.head)
    }

    /// Rebuilds a buffer from [`PairReplay::raw`]'s parts; `None` if they do not fit.
    pub fn from_raw(
        capacity: usize,
        obs_dim: usize,
        history: usize,
        act_width: usize,
        data: Batch,
        head: usize,
    ) -> Option<Self> {
        let n = data.len();
        let ok = data.obs.len() == n * obs_dim
            && data.actions.len() == n * act_width
            && data.hist_obs.len() == n * history * obs_dim
            && data.hist_actions.len() == n * history * act_width
            && data.hist_len.len() == n
            && n <= capacity
            && (head == 0 || (n == capacity && head < capacity));
        ok.then_some(Self {
            capacity,
            obs_dim,
            history,
            act_width,
            data,
            head,
        })
    }
}

/// The replay buffer of policy pairs: tensors `{name}/obs`, `{name}/actions`,
/// `{name}/hist_obs`, `{name}/hist_actions`, `{name}/hist_len` and field `{name}_head`.
impl Checkpointed for PairReplay {
    fn save(&self, name: &str, ck: &mut Checkpoint) -> Result<()> {
        let (data, head) = self.raw();
        let dev = crate::nn::device();
        let (n, d, k, w) = (data.len(), self.obs_dim(), self.history(), self.act_width());
        let lens: Vec<u32> = data.hist_len.iter().map(|&l| l as u32).collect();
        let t = &mut ck.tensors;
        t.insert(
            format!("{name}/obs"),
            Tensor::from_slice(&data.obs, (n, d), &dev)?,
        );
        t.insert(
            format!("{name}/actions"),
            Tensor::from_slice(&data.actions, n * w, &dev)?,
        );
        let hist_obs = Tensor::from_slice(&data.hist_obs, n * k * d, &dev)?;
        t.insert(format!("{name}/hist_obs"), hist_obs);
        let hist_actions = Tensor::from_slice(&data.hist_actions, n * k * w, &dev)?;
        t.insert(format!("{name}/hist_actions"), hist_actions);
        t.insert(format!("{name}/hist_len"), Tensor::from_vec(lens, n, &dev)?);
        ck.set(&format!("{name}_head"), head)
    }
    fn restore(&mut self, name: &str, ck: &Restore<'_>) -> Result<()> {
        let floats = |k: &str| -> Result<Vec<f32>> {
            Ok(ck
                .tensor(&format!("{name}/{k}"))?
                .flatten_all()?
                .to_vec1::<f32>()?)
        };
        let lens = ck.tensor(&format!("{name}/hist_len"))?.flatten_all()?;
        let data = Batch {
            obs: floats("obs")?,
            actions: floats("actions")?,
            hist_obs: floats("hist_obs")?,
            hist_actions: floats("hist_actions")?,
            hist_len: lens
                .to_vec1::<u32>()?
                .into_iter()
                .map(|l| l as usize)
                .collect(),
            log_pi: Vec::new(),
        };
        let head = ck.u64(&format!("{name}_head"))? as usize;
        let (c, d, k, w) = (
            self.capacity(),
            self.obs_dim(),
            self.history(),
            self.act_width(),
        );
        *self = PairReplay::from_raw(c, d, k, w, data, head)
            .ok_or_else(|| ck.bad("the saved replay buffer does not fit this configuration"))?;
        Ok(())
    }
}
