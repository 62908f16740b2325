//! AIRL's discriminator (Fu et al. 2018, "Learning robust rewards with adversarial inverse
//! reinforcement learning"), on the MLP engine.
//!
//! AIRL writes the expert's probability as `D_E(s, a, s') = exp f / (exp f + pi(a|s))` with the
//! shaped reward `f(s, a, s') = g(s) + gamma h(s') - h(s)` (Eq. 4 there): `g` the reward (of the
//! state only, or of the pair), `h` a potential; a terminated transition has no `h(s')`. In this
//! project's convention (`D` the probability that a pair is the policy's, the paper's Eq. 2) the
//! logit is
//!
//! `x = log pi(a|s) - f(s, a, s')`,
//!
//! so the adversarial base trains `f` with the same loss as GAIL's discriminator, and the `logit`
//! reward form, `-x = f - log pi`, is AIRL's reward for its learner (`imitation`'s
//! `reward_train`). What AIRL recovers is `g` (`imitation`'s `reward_test`), saved with the run
//! for a fresh learner to optimise ([`super::learned_reward`]).
//!
//! AIRL's pairs carry their transition, so the replay buffer and the expert pairs hold them as
//! they hold GAIL's: each state row is `[s | s' | terminated]` ([`rows`]), `2 d + 1` floats.

use crate::checkpoint::{Checkpoint, Checkpointed, Restore};
use crate::imitation::discriminator::Batch;
use crate::nn::engine::{self, Grads, Tape};
use crate::nn::{Activation, AdamConfig, MlpSpec};
use crate::{Error, Result};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;

/// AIRL's choices.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AirlSpec {
    /// `g(s)` rather than `g(s, a)`: the state-only reward, the one Fu et al. show recovers the
    /// true reward up to a constant (and transfers to new dynamics).
    pub state_only: bool,
    /// The discount of the shaping term, the learner's.
    pub gamma: f64,
}

/// Width of an AIRL state row for observations of width `d`: `[s | s' | terminated]`.
pub fn row_width(d: usize) -> usize {
    2 * d + 1
}

/// AIRL state rows `[s | s' | terminated]` of transitions (`obs` and `next_obs` of width `d`).
///
/// With `absorbing` (Kostrikov et al. 2019; `gail.absorbing`), states are flagged, `[s, 0]`,
/// and a terminal transition leads to the absorbing state `[0.., 1]` instead: it is no longer
/// terminated, the chain goes on there ([`absorbing_rows`]), so the rows are of width
/// `row_width(d + 1)`.
pub fn rows(
    obs: &[f32],
    next_obs: &[f32],
    terminated: &[bool],
    d: usize,
    absorbing: bool,
) -> Vec<f32> {
    let width = if absorbing {
        row_width(d + 1)
    } else {
        row_width(d)
    };
    let mut out = Vec::with_capacity(terminated.len() * width);
    for (i, &t) in terminated.iter().enumerate() {
        out.extend_from_slice(&obs[i * d..(i + 1) * d]);
        if !absorbing {
            out.extend_from_slice(&next_obs[i * d..(i + 1) * d]);
            out.push(t as u8 as f32);
            continue;
        }
        out.push(0.0);
        match t {
            true => push_absorbing_state(&mut out, d),
            false => {
                out.extend_from_slice(&next_obs[i * d..(i + 1) * d]);
                out.push(0.0);
            }
        }
        out.push(0.0);
    }
    out
}

fn push_absorbing_state(out: &mut Vec<f32>, d: usize) {
    out.extend(std::iter::repeat_n(0.0, d));
    out.push(1.0);
}

/// The absorbing state's transition to itself, as a row of [`rows`] with `absorbing`.
pub fn absorbing_row(d: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(row_width(d + 1));
    push_absorbing_state(&mut out, d);
    push_absorbing_state(&mut out, d);
    out.push(0.0);
    out
}

/// `pairs` (rows of [`rows`] with `absorbing`, actions of `w` floats) each followed by the
/// absorbing state's own transition (action zeros) where `terminated` says it ended its
/// episode: what the replay buffer and the expert pairs hold.
pub fn absorbing_rows(pairs: &Batch, terminated: &[bool], d: usize, w: usize) -> Batch {
    let width = row_width(d + 1);
    let mut out = Batch::default();
    for (i, &t) in terminated.iter().enumerate().take(pairs.len()) {
        out.obs
            .extend_from_slice(&pairs.obs[i * width..(i + 1) * width]);
        out.actions
            .extend_from_slice(&pairs.actions[i * w..(i + 1) * w]);
        out.hist_len.push(0);
        if t {
            out.obs.extend(absorbing_row(d));
            out.actions.extend(std::iter::repeat_n(0.0, w));
            out.hist_len.push(0);
        }
    }
    out
}

/// The states `s` of AIRL state rows.
pub fn states(rows: &[f32], d: usize) -> Vec<f32> {
    rows.chunks_exact(row_width(d))
        .flat_map(|r| r[..d].iter().copied())
        .collect()
}

/// The networks `g` and `h` (parameters `{prefix}_g.l{i}.*` and `{prefix}_h.l{i}.*`).
#[derive(Debug, Clone, PartialEq)]
pub struct AirlNet {
    /// The reward `g(s)` or `g(s, a)`.
    g: engine::Mlp,
    /// The potential `h(s)`.
    h: engine::Mlp,
    spec: AirlSpec,
    obs_dim: usize,
    n_actions: usize,
    discrete: bool,
}

/// The buffers of [`AirlNet`]'s passes, kept between them.
#[derive(Debug, Default)]
pub struct AirlWork {
    g_in: Vec<f32>,
    g_tape: Tape,
    g_out: Vec<f32>,
    /// `h`'s input: the batch's states `s`, then its next states `s'`.
    h_in: Vec<f32>,
    h_tape: Tape,
    h_out: Vec<f32>,
    terminated: Vec<bool>,
    dg: Vec<f32>,
    dh: Vec<f32>,
    grads: Option<(Grads, Grads)>,
}

impl AirlNet {
    /// Fresh networks of `hidden` widths for observations of width `obs_dim` and actions of
    /// `n_actions` (one-hot when `discrete`), drawn from `rng` (`g` first).
    pub fn new(
        prefix: &str,
        obs_dim: usize,
        (n_actions, discrete): (usize, bool),
        (hidden, activation): (&[usize], Activation),
        spec: AirlSpec,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let mlp = |input| MlpSpec {
            input,
            hidden: hidden.to_vec(),
            output: 1,
            activation,
        };
        let g_in = obs_dim + if spec.state_only { 0 } else { n_actions };
        let g = engine::Mlp::new(&format!("{prefix}_g"), &mlp(g_in), 1.0, rng);
        let h = engine::Mlp::new(&format!("{prefix}_h"), &mlp(obs_dim), 1.0, rng);
        Self {
            g,
            h,
            spec,
            obs_dim,
            n_actions,
            discrete,
        }
    }

    /// Its choices.
    pub fn spec(&self) -> AirlSpec {
        self.spec
    }

    /// Observation width (a state row is [`row_width`] of it).
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Runs `g`, and `h` too `with_h`, on the state `rows` and flat `actions`; returns the
    /// batch size.
    fn run(&self, rows: &[f32], actions: &[f32], with_h: bool, w: &mut AirlWork) -> Result<usize> {
        let (d, width) = (self.obs_dim, row_width(self.obs_dim));
        let b = rows.len() / width;
        let act_w = if self.discrete { 1 } else { self.n_actions };
        if rows.len() != b * width || actions.len() != b * act_w {
            return Err(Error::Config(format!(
                "AIRL pairs: {} state floats and {} action floats do not make rows of {width} and {act_w}",
                rows.len(),
                actions.len()
            )));
        }
        w.g_in.clear();
        w.h_in.clear();
        w.terminated.clear();
        for (i, r) in rows.chunks_exact(width).enumerate() {
            w.g_in.extend_from_slice(&r[..d]);
            if !self.spec.state_only {
                let a = &actions[i * act_w..(i + 1) * act_w];
                match self.discrete {
                    true => w
                        .g_in
                        .extend((0..self.n_actions).map(|j| (j == a[0] as usize) as u8 as f32)),
                    false => w.g_in.extend_from_slice(a),
                }
            }
            w.h_in.extend_from_slice(&r[..d]);
            w.terminated.push(r[2 * d] != 0.0);
        }
        for r in rows.chunks_exact(width) {
            w.h_in.extend_from_slice(&r[d..2 * d]);
        }
        w.g_out.clear();
        w.g_out
            .extend_from_slice(self.g.forward(&w.g_in, b, &mut w.g_tape));
        if with_h {
            w.h_out.clear();
            w.h_out
                .extend_from_slice(self.h.forward(&w.h_in, 2 * b, &mut w.h_tape));
        }
        Ok(b)
    }

    /// The learned reward `g` of each pair.
    pub fn reward(&self, rows: &[f32], actions: &[f32], w: &mut AirlWork) -> Result<Vec<f32>> {
        self.run(rows, actions, false, w)?;
        Ok(w.g_out.clone())
    }

    /// The shaped reward `f = g + gamma (1 - terminated) h(s') - h(s)` of each transition.
    pub fn shaped(&self, rows: &[f32], actions: &[f32], w: &mut AirlWork) -> Result<Vec<f32>> {
        let b = self.run(rows, actions, true, w)?;
        Ok(self.f(b, w))
    }

    fn f(&self, b: usize, w: &AirlWork) -> Vec<f32> {
        let gamma = self.spec.gamma as f32;
        (0..b)
            .map(|i| {
                let next = if w.terminated[i] { 0.0 } else { w.h_out[b + i] };
                w.g_out[i] + gamma * next - w.h_out[i]
            })
            .collect()
    }

    /// The discriminator's logits `log pi(a|s) - f(s, a, s')`, given `log_pi` per pair.
    pub fn logits(
        &self,
        rows: &[f32],
        actions: &[f32],
        log_pi: &[f32],
        w: &mut AirlWork,
    ) -> Result<Vec<f32>> {
        let b = self.run(rows, actions, true, w)?;
        if log_pi.len() != b {
            return Err(Error::Config(format!(
                "AIRL needs the policy's log-probability of each of the {b} pairs, got {}",
                log_pi.len()
            )));
        }
        Ok(self
            .f(b, w)
            .iter()
            .zip(log_pi)
            .map(|(f, lp)| lp - f)
            .collect())
    }

    /// The parameter gradients of a loss whose gradient by the last [`Self::logits`] is
    /// `dlogits`, kept on `w` ([`Self::grads`]). With `df = -dx`: `dg = df`, `dh(s) = -df`,
    /// `dh(s') = gamma (1 - terminated) df`.
    pub fn backward(&self, dlogits: &[f32], w: &mut AirlWork) {
        let b = dlogits.len();
        let gamma = self.spec.gamma as f32;
        w.dg.clear();
        w.dg.extend(dlogits.iter().map(|&dx| -dx));
        w.dh.clear();
        w.dh.extend(dlogits.iter().copied());
        w.dh.extend(
            dlogits
                .iter()
                .zip(&w.terminated)
                .map(|(&dx, &t)| if t { 0.0 } else { -gamma * dx }),
        );
        let (gg, gh) = w
            .grads
            .get_or_insert_with(|| (self.g.grads(), self.h.grads()));
        debug_assert_eq!(w.h_in.len(), 2 * b * self.obs_dim);
        self.g
            .backward(&w.g_in, &mut w.g_tape, &w.dg, Some(gg), None);
        self.h
            .backward(&w.h_in, &mut w.h_tape, &w.dh, Some(gh), None);
    }

    /// The gradients of the last [`Self::backward`], in [`Self::params_mut`]'s order.
    pub fn grads<'w>(&self, w: &'w AirlWork) -> Vec<&'w [f32]> {
        match &w.grads {
            Some((gg, gh)) => gg.slices().into_iter().chain(gh.slices()).collect(),
            None => Vec::new(),
        }
    }

    /// Adam over `g`'s and `h`'s parameters.
    pub fn optimizer(&self, config: AdamConfig) -> engine::Adam {
        engine::Adam::for_nets(&[&self.g, &self.h], config)
    }

    /// The parameters, `g`'s then `h`'s.
    pub fn params_mut(&mut self) -> Vec<&mut [f32]> {
        let mut p = self.g.params_mut();
        p.extend(self.h.params_mut());
        p
    }

    /// The largest parameter magnitude.
    pub fn max_abs(&self) -> f64 {
        self.g.max_abs().max(self.h.max_abs())
    }

    /// Layer names, `g`'s then `h`'s.
    pub fn layer_names(&self) -> Vec<String> {
        let mut n = self.g.layer_names();
        n.extend(self.h.layer_names());
        n
    }

    /// The parameters as tensors keyed `prefix + name` (reward files).
    pub fn tensors(&self, prefix: &str) -> Result<HashMap<String, candle_core::Tensor>> {
        let mut t = self.g.tensors(prefix)?;
        t.extend(self.h.tensors(prefix)?);
        Ok(t)
    }

    /// Overwrites the parameters from `map[prefix + name]` (see [`engine::Mlp::load`]).
    pub fn load(
        &mut self,
        map: &HashMap<String, candle_core::Tensor>,
        prefix: &str,
        file: &Path,
    ) -> Result<()> {
        self.g.load(map, prefix, file)?;
        self.h.load(map, prefix, file)
    }
}

/// Parameters: `g`'s and `h`'s tensors under `{name}/`.
impl Checkpointed for AirlNet {
    fn save(&self, name: &str, ck: &mut Checkpoint) -> Result<()> {
        ck.put(name, &self.g)?;
        ck.put(name, &self.h)
    }
    fn restore(&mut self, name: &str, ck: &Restore<'_>) -> Result<()> {
        ck.take(name, &mut self.g)?;
        ck.take(name, &mut self.h)
    }
}
