//! The attention discriminator's windows, built in one place: each `(s, a)` pair comes with the
//! past `K` pairs of its episode (oldest first, zero-padded and masked where the episode is
//! younger than `K`; the paper's Figure 4). Expert pairs take theirs from the demonstrations
//! ([`ExpertPairs`]); policy pairs from the running episodes' [`History`] as a generator's
//! transitions arrive ([`policy_pairs`]); the replay buffer stores pairs with their windows.
//! With `K = 0` (the MLP discriminator) the windows are empty.

use super::discriminator::Batch;
use super::Demonstrations;
use std::collections::VecDeque;

/// The last `K` `(s, a)` of each running episode, one per environment: what the windows of the
/// next transitions are made of.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct History {
    k: usize,
    per_env: Vec<VecDeque<(Vec<f32>, Vec<f32>)>>,
}

impl History {
    /// Empty histories for `n_envs` environments, windows of `k`.
    pub fn new(n_envs: usize, k: usize) -> Self {
        Self {
            k,
            per_env: vec![VecDeque::new(); n_envs],
        }
    }

    /// Window length.
    pub fn k(&self) -> usize {
        self.k
    }

    /// Appends environment `env`'s window (`k * d` obs, `k * w` action floats, oldest first,
    /// zeros where masked) to `obs`/`acts`, and returns how many slots are real.
    pub fn window(
        &self,
        env: usize,
        d: usize,
        w: usize,
        obs: &mut Vec<f32>,
        acts: &mut Vec<f32>,
    ) -> usize {
        let h = &self.per_env[env];
        let pad = self.k - h.len();
        obs.extend(std::iter::repeat_n(0.0, pad * d));
        acts.extend(std::iter::repeat_n(0.0, pad * w));
        for (o, a) in h {
            obs.extend_from_slice(o);
            acts.extend_from_slice(a);
        }
        h.len()
    }

    /// Records that environment `env` took `a` in `s`; `done` ends its episode.
    pub fn push(&mut self, env: usize, s: &[f32], a: &[f32], done: bool) {
        let h = &mut self.per_env[env];
        if done {
            h.clear();
            return;
        }
        if self.k == 0 {
            return;
        }
        if h.len() == self.k {
            h.pop_front();
        }
        h.push_back((s.to_vec(), a.to_vec()));
    }
}

/// The demonstrations as discriminator pairs, each with its window.
pub struct ExpertPairs {
    obs: Vec<f32>,
    /// Flat action rows.
    actions: Vec<f32>,
    /// Index of the first transition of each transition's episode.
    ep_start: Vec<usize>,
    obs_dim: usize,
    act_width: usize,
    k: usize,
}

impl ExpertPairs {
    /// The pairs of `demos`, with windows of `k` past steps; `act_width` floats per action.
    pub fn new(demos: &Demonstrations, obs_dim: usize, act_width: usize, k: usize) -> Self {
        let mut ep_start = Vec::with_capacity(demos.len());
        for (s, e) in demos.episode_ranges() {
            ep_start.extend(std::iter::repeat_n(s, e - s));
        }
        Self {
            obs: demos.obs.clone(),
            actions: demos.actions.clone(),
            ep_start,
            obs_dim,
            act_width,
            k,
        }
    }

    /// Window-less pairs from flat rows (`obs_dim` floats of state, `act_width` of action).
    pub(crate) fn from_flat(
        obs: Vec<f32>,
        actions: Vec<f32>,
        obs_dim: usize,
        act_width: usize,
    ) -> Self {
        Self {
            ep_start: vec![0; obs.len() / obs_dim.max(1)],
            obs,
            actions,
            obs_dim,
            act_width,
            k: 0,
        }
    }

    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.ep_start.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.ep_start.is_empty()
    }

    /// The expert states, `len * obs_dim` (the state normalization's statistics).
    pub fn states(&self) -> &[f32] {
        &self.obs
    }

    /// Appends pair `i` with its window to `out`.
    pub fn push(&self, i: usize, out: &mut Batch) {
        let (d, k, w) = (self.obs_dim, self.k, self.act_width);
        out.obs.extend_from_slice(&self.obs[i * d..(i + 1) * d]);
        out.actions
            .extend_from_slice(&self.actions[i * w..(i + 1) * w]);
        if k == 0 {
            out.hist_len.push(0);
            return;
        }
        let first = i.saturating_sub(k).max(self.ep_start[i]);
        let real = i - first;
        out.hist_obs
            .extend(std::iter::repeat_n(0.0, (k - real) * d));
        out.hist_actions
            .extend(std::iter::repeat_n(0.0, (k - real) * w));
        out.hist_obs.extend_from_slice(&self.obs[first * d..i * d]);
        out.hist_actions
            .extend_from_slice(&self.actions[first * w..i * w]);
        out.hist_len.push(real);
    }

    /// The first `n` pairs (for exporting attention weights).
    pub fn first(&self, n: usize) -> Batch {
        let mut b = Batch::default();
        for i in 0..n.min(self.len()) {
            self.push(i, &mut b);
        }
        b
    }
}

/// The transitions a generator collected last, time-major (row `t * n_envs + env`).
pub struct Transitions<'a> {
    /// Environments collected from.
    pub n_envs: usize,
    /// Observation width.
    pub obs_dim: usize,
    /// Floats per action row (1 for a discrete index).
    pub act_width: usize,
    /// Observations, `len * obs_dim`.
    pub obs: &'a [f32],
    /// The observation after each step (the final one where an episode ended), `len * obs_dim`.
    pub next_obs: &'a [f32],
    /// Flat action rows, `len * act_width`.
    pub actions: &'a [f32],
    /// The episode ended in a terminal state after this step.
    pub terminated: &'a [bool],
    /// The episode was truncated after this step.
    pub truncated: &'a [bool],
}

impl Transitions<'_> {
    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.terminated.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.terminated.is_empty()
    }
}

/// A generator's transitions as discriminator pairs with their windows, advancing each
/// environment's `history` across them.
pub fn policy_pairs(t: &Transitions<'_>, history: &mut History) -> Batch {
    let (n, d, w, k) = (t.n_envs, t.obs_dim, t.act_width, history.k());
    let mut b = Batch {
        obs: t.obs.to_vec(),
        actions: t.actions.to_vec(),
        ..Default::default()
    };
    for i in 0..t.len() {
        if k == 0 {
            b.hist_len.push(0);
            continue;
        }
        let e = i % n;
        let real = history.window(e, d, w, &mut b.hist_obs, &mut b.hist_actions);
        b.hist_len.push(real);
        let done = t.terminated[i] || t.truncated[i];
        let (s, a) = (&t.obs[i * d..(i + 1) * d], &t.actions[i * w..(i + 1) * w]);
        history.push(e, s, a, done);
    }
    b
}
