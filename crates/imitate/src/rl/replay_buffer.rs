//! The transition buffer of off-policy learners (SAC): a ring of `(s, a, r, s', done)` that
//! overwrites its oldest transition once full, as SB3's `ReplayBuffer`. Storage grows with use,
//! so a large capacity costs memory only once it is filled.

use crate::nn;
use crate::{Error, Result};
use candle_core::Tensor;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;
use std::path::Path;

/// A ring buffer of transitions.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayBuffer {
    capacity: usize,
    obs_dim: usize,
    act_dim: usize,
    obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    next_obs: Vec<f32>,
    /// 1.0 where the episode terminated (no bootstrap); truncations are 0.0.
    dones: Vec<f32>,
    /// Where the next transition goes once the buffer is full.
    pos: usize,
    /// Transitions held whose `dones` is 1.
    terminals: usize,
}

/// A sampled minibatch as tensors: `obs (b, obs_dim)`, `actions (b, act_dim)`, `rewards (b,)`,
/// `next_obs (b, obs_dim)`, `dones (b,)`.
pub struct Sample {
    /// Observations.
    pub obs: Tensor,
    /// Actions, as stepped.
    pub actions: Tensor,
    /// Rewards.
    pub rewards: Tensor,
    /// Next observations (the final observation where the episode ended).
    pub next_obs: Tensor,
    /// 1 where the episode terminated.
    pub dones: Tensor,
}

/// A sampled minibatch as flat row-major buffers, shaped as [`Sample`]'s tensors.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Batch {
    /// Observations, `(b, obs_dim)`.
    pub obs: Vec<f32>,
    /// Actions, `(b, act_dim)`.
    pub actions: Vec<f32>,
    /// Rewards, `(b,)`.
    pub rewards: Vec<f32>,
    /// Next observations, `(b, obs_dim)`.
    pub next_obs: Vec<f32>,
    /// 1 where the episode terminated, `(b,)`.
    pub dones: Vec<f32>,
}

impl Batch {
    fn clear(&mut self) {
        for v in [
            &mut self.obs,
            &mut self.actions,
            &mut self.rewards,
            &mut self.next_obs,
            &mut self.dones,
        ] {
            v.clear();
        }
    }
}

impl ReplayBuffer {
    /// An empty buffer of `capacity` transitions.
    pub fn new(capacity: usize, obs_dim: usize, act_dim: usize) -> Result<Self> {
        if capacity == 0 {
            return Err(Error::Config("sac.buffer_size: must be at least 1".into()));
        }
        Ok(Self {
            capacity,
            obs_dim,
            act_dim,
            obs: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            next_obs: Vec::new(),
            dones: Vec::new(),
            pos: 0,
            terminals: 0,
        })
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Whether it holds nothing.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// Adds a transition, overwriting the oldest once full.
    pub fn push(&mut self, obs: &[f32], action: &[f32], reward: f32, next_obs: &[f32], done: bool) {
        debug_assert_eq!(obs.len(), self.obs_dim);
        debug_assert_eq!(action.len(), self.act_dim);
        let d = if done { 1.0 } else { 0.0 };
        self.terminals += done as usize;
        if self.len() < self.capacity {
            self.obs.extend_from_slice(obs);
            self.actions.extend_from_slice(action);
            self.rewards.push(reward);
            self.next_obs.extend_from_slice(next_obs);
            self.dones.push(d);
        } else {
            let (i, od, ad) = (self.pos, self.obs_dim, self.act_dim);
            self.obs[i * od..(i + 1) * od].copy_from_slice(obs);
            self.actions[i * ad..(i + 1) * ad].copy_from_slice(action);
            self.rewards[i] = reward;
            self.next_obs[i * od..(i + 1) * od].copy_from_slice(next_obs);
            self.terminals -= (self.dones[i] == 1.0) as usize;
            self.dones[i] = d;
            self.pos = (self.pos + 1) % self.capacity;
        }
    }

    /// Transitions held that ended their episode in a terminal state (not a truncation).
    pub fn terminals(&self) -> usize {
        self.terminals
    }

    /// The state and the action of transition `i` (in storage order), if held.
    pub fn pair(&self, i: usize) -> Option<(&[f32], &[f32])> {
        let (od, ad) = (self.obs_dim, self.act_dim);
        (i < self.len()).then(|| {
            (
                &self.obs[i * od..(i + 1) * od],
                &self.actions[i * ad..(i + 1) * ad],
            )
        })
    }

    /// `batch` transitions drawn uniformly with replacement, as tensors (the draws of
    /// [`ReplayBuffer::sample_into`]).
    pub fn sample(&self, batch: usize, rng: &mut ChaCha8Rng) -> Result<Sample> {
        let mut b = Batch::default();
        self.sample_into(batch, rng, &mut b)?;
        let (od, ad, dev) = (self.obs_dim, self.act_dim, nn::device());
        Ok(Sample {
            obs: Tensor::from_vec(b.obs, (batch, od), &dev)?,
            actions: Tensor::from_vec(b.actions, (batch, ad), &dev)?,
            rewards: Tensor::from_vec(b.rewards, batch, &dev)?,
            next_obs: Tensor::from_vec(b.next_obs, (batch, od), &dev)?,
            dones: Tensor::from_vec(b.dones, batch, &dev)?,
        })
    }

    /// `batch` transitions drawn uniformly with replacement (one `random_range` per row) into
    /// `out`, whose buffers are reused.
    pub fn sample_into(&self, batch: usize, rng: &mut ChaCha8Rng, out: &mut Batch) -> Result<()> {
        if self.is_empty() {
            return Err(Error::Config("sampling from an empty replay buffer".into()));
        }
        let (od, ad) = (self.obs_dim, self.act_dim);
        out.clear();
        for _ in 0..batch {
            let i = rng.random_range(0..self.len());
            out.obs.extend_from_slice(&self.obs[i * od..(i + 1) * od]);
            out.actions
                .extend_from_slice(&self.actions[i * ad..(i + 1) * ad]);
            out.rewards.push(self.rewards[i]);
            out.next_obs
                .extend_from_slice(&self.next_obs[i * od..(i + 1) * od]);
            out.dones.push(self.dones[i]);
        }
        Ok(())
    }

    /// The contents as tensors keyed `prefix{obs,actions,rewards,next_obs,dones}`, and the
    /// write position, for checkpoints.
    pub fn state_tensors(&self, prefix: &str) -> Result<(HashMap<String, Tensor>, usize)> {
        let (n, dev) = (self.len(), nn::device());
        let t = HashMap::from([
            (
                format!("{prefix}obs"),
                Tensor::from_slice(&self.obs, (n, self.obs_dim), &dev)?,
            ),
            (
                format!("{prefix}actions"),
                Tensor::from_slice(&self.actions, (n, self.act_dim), &dev)?,
            ),
            (
                format!("{prefix}rewards"),
                Tensor::from_slice(&self.rewards, n, &dev)?,
            ),
            (
                format!("{prefix}next_obs"),
                Tensor::from_slice(&self.next_obs, (n, self.obs_dim), &dev)?,
            ),
            (
                format!("{prefix}dones"),
                Tensor::from_slice(&self.dones, n, &dev)?,
            ),
        ]);
        Ok((t, self.pos))
    }

    /// Whether every transition pushed so far is still held (the ring has not wrapped), so that
    /// the actions in order are a complete log of what was stepped.
    pub fn holds_all(&self, pushed: u64) -> bool {
        self.len() as u64 == pushed && self.pos == 0
    }

    /// The actions as a `(len, act_dim)` tensor keyed `{prefix}actions`: with the environment's
    /// initial state they regenerate the whole buffer (see `Sac::checkpoint`).
    pub fn action_tensors(&self, prefix: &str) -> Result<HashMap<String, Tensor>> {
        Ok(HashMap::from([(
            format!("{prefix}actions"),
            Tensor::from_slice(&self.actions, (self.len(), self.act_dim), &nn::device())?,
        )]))
    }

    /// Restores what [`ReplayBuffer::state_tensors`] saved, checking every shape.
    pub fn load_state(
        &mut self,
        map: &HashMap<String, Tensor>,
        prefix: &str,
        pos: usize,
        file: &Path,
    ) -> Result<()> {
        let get = |k: &str, width: usize| -> Result<Vec<f32>> {
            let key = format!("{prefix}{k}");
            let t = map
                .get(&key)
                .ok_or_else(|| Error::bad_file(file, format!("missing tensor `{key}`")))?;
            let v = t.flatten_all()?.to_vec1::<f32>()?;
            if width == 0 || v.len() % width != 0 {
                return Err(Error::bad_file(
                    file,
                    format!("tensor `{key}` does not hold rows of {width}"),
                ));
            }
            Ok(v)
        };
        let rewards = get("rewards", 1)?;
        let n = rewards.len();
        let obs = get("obs", self.obs_dim)?;
        let actions = get("actions", self.act_dim)?;
        let next_obs = get("next_obs", self.obs_dim)?;
        let dones = get("dones", 1)?;
        if obs.len() != n * self.obs_dim
            || next_obs.len() != n * self.obs_dim
            || actions.len() != n * self.act_dim
            || dones.len() != n
            || n > self.capacity
            || (pos != 0 && pos >= n)
        {
            return Err(Error::bad_file(
                file,
                format!("replay buffer `{prefix}*` tensors disagree in length"),
            ));
        }
        if obs
            .iter()
            .chain(&actions)
            .chain(&rewards)
            .chain(&next_obs)
            .any(|v| !v.is_finite())
        {
            return Err(Error::bad_file(
                file,
                format!("replay buffer `{prefix}*` holds NaN or infinite values"),
            ));
        }
        (self.obs, self.actions, self.rewards) = (obs, actions, rewards);
        self.terminals = dones.iter().filter(|&&d| d == 1.0).count();
        (self.next_obs, self.dones, self.pos) = (next_obs, dones, pos);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The terminal count follows pushes and overwrites, and a restored buffer recounts.
    #[test]
    fn terminal_transitions_are_counted_through_overwrites_and_restores() {
        let mut r = ReplayBuffer::new(3, 1, 1).expect("buffer");
        let push = |r: &mut ReplayBuffer, v: f32, done: bool| r.push(&[v], &[v], 0.0, &[v], done);
        push(&mut r, 0.0, true);
        push(&mut r, 1.0, false);
        push(&mut r, 2.0, true);
        assert_eq!(r.terminals(), 2);
        push(&mut r, 3.0, false); // overwrites the terminal 0
        assert_eq!(r.terminals(), 1);
        push(&mut r, 4.0, true); // overwrites 1
        assert_eq!(r.terminals(), 2);
        assert_eq!(r.pair(1), Some((&[4.0][..], &[4.0][..])));
        assert_eq!(r.pair(3), None);
        let (t, pos) = r.state_tensors("r/").expect("tensors");
        let mut back = ReplayBuffer::new(3, 1, 1).expect("buffer");
        back.load_state(&t, "r/", pos, Path::new("x"))
            .expect("load");
        assert_eq!(back.terminals(), 2);
        assert!(back == r);
    }
}
