//! Generative adversarial imitation learning (Ho & Ermon, 2016) with a PPO learner, as in the
//! paper's Algorithm 1, with its two additions as options:
//!
//! 1. collect a rollout with the current policy and push its `(s, a)` (and, for the attention
//!    discriminator, each pair's window of past steps) into the FIFO replay buffer R of
//!    capacity C (lines 4-7);
//! 2. train the discriminator on balanced minibatches: policy pairs from R (label 1) and expert
//!    pairs (label 0), loss Eq. (2) (lines 8-10);
//! 3. relabel the rollout's rewards with `-log D(s, a)` and run a PPO update on them (line 11);
//! 4. with residual state normalization, refresh its statistics from R (expert states plus the
//!    policy states held) and hand the new input map to the networks (lines 12-13). The
//!    statistics stay fixed within an iteration; the first ones come from the expert alone
//!    (line 1: R <- T_expert).

use super::attention_discriminator::History;
use super::discriminator::{
    bce_with_logits, reward_from_logits, Batch, DiscKind, Discriminator, DiscriminatorSpec,
};
use super::replay::ReplayBuffer;
use super::residual_state_norm::{compute_stats_of, NormStats, StateNormConfig};
use super::Demonstrations;
use crate::nn::{self, Activation, Adam, AdamConfig};
use crate::rl::{Ppo, PpoConfig};
use crate::trainer::{Row, Trainer};
use crate::{Error, Result};
use candle_core::{DType, Tensor};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;

/// GAIL's hyperparameters (the learner's are in `ppo`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GailConfig {
    /// The PPO learner.
    pub ppo: PpoConfig,
    /// Hidden widths of the discriminator.
    pub disc_hidden: Vec<usize>,
    /// Hidden non-linearity of the discriminator.
    pub disc_activation: Activation,
    /// Adam learning rate of the discriminator (Table 1's "GAIL learning rate").
    pub disc_lr: f64,
    /// Policy samples (and as many expert samples) per discriminator minibatch.
    pub disc_batch_size: usize,
    /// Discriminator minibatch steps per iteration.
    pub disc_updates: usize,
    /// Capacity C of the replay buffer of policy samples.
    pub replay_capacity: usize,
    /// Discriminator architecture.
    pub disc: DiscKind,
    /// Past steps the attention discriminator attends to.
    pub history: usize,
    /// Key/query/value width of the attention discriminator.
    pub attn_dim: usize,
    /// Residual state normalization.
    pub state_norm: StateNormConfig,
}

impl Default for GailConfig {
    /// Plain GAIL.
    fn default() -> Self {
        Self {
            ppo: PpoConfig::default(),
            disc_hidden: vec![128],
            disc_activation: Activation::Relu,
            disc_lr: 1e-3,
            disc_batch_size: 256,
            disc_updates: 1,
            replay_capacity: 4096,
            disc: DiscKind::Mlp,
            history: 0,
            attn_dim: 32,
            state_norm: StateNormConfig::default(),
        }
    }
}

/// Default attention window when `--history` is not given.
pub const DEFAULT_HISTORY: usize = 4;

impl GailConfig {
    /// Checks every value and combination, naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        self.ppo.validate()?;
        self.state_norm.validate()?;
        let bad = |f: &str, why: &str| Err(Error::Config(format!("gail.{f}: {why}")));
        if self.ppo.normalize_obs
            && self.state_norm.enabled()
            && (self.state_norm.inputs.policy || self.state_norm.inputs.value)
        {
            return bad(
                "ppo.normalize_obs (--obs-norm)",
                "the learner's running observation normalization and the state normalization of \
                 its inputs (--norm-inputs policy/value) cannot both map the same inputs",
            );
        }
        if !(self.disc_lr > 0.0 && self.disc_lr.is_finite()) {
            return bad("disc_lr (--disc-lr)", "must be a positive number");
        }
        for (field, v) in [
            ("disc_batch_size (--disc-batch)", self.disc_batch_size),
            ("disc_updates (--disc-updates)", self.disc_updates),
            ("replay_capacity (--replay-capacity)", self.replay_capacity),
        ] {
            if v == 0 {
                return bad(field, "must be at least 1");
            }
        }
        if self.disc_hidden.is_empty() || self.disc_hidden.contains(&0) {
            return bad(
                "disc_hidden",
                "needs at least one layer, each of width >= 1",
            );
        }
        match self.disc {
            DiscKind::Attention if self.history == 0 => bad(
                "history",
                "the attention discriminator needs a history of at least 1 step (--history)",
            ),
            DiscKind::Attention if self.attn_dim == 0 => bad("attn_dim", "must be at least 1"),
            DiscKind::Mlp if self.history != 0 => bad(
                "history",
                "only the attention discriminator uses a history (--disc attention)",
            ),
            _ => Ok(()),
        }
    }
}

/// Means over one iteration's discriminator steps.
struct DiscStats {
    loss: f64,
    /// Fraction of expert samples classified as expert (logit < 0), before each step.
    acc_expert: f64,
    /// Fraction of policy samples classified as policy (logit > 0), before each step.
    acc_policy: f64,
    grad_norm: f64,
    layer_grad_norms: Vec<(String, f64)>,
}

/// A GAIL learner.
pub struct Gail {
    /// Hyperparameters.
    pub config: GailConfig,
    /// The policy learner.
    pub ppo: Ppo,
    /// The discriminator.
    pub disc: Discriminator,
    disc_opt: Adam,
    /// Policy samples R.
    pub replay: ReplayBuffer,
    expert_obs: Vec<f32>,
    /// Flat action rows of the demonstrations.
    expert_actions: Vec<f32>,
    /// Index of the first transition of each expert transition's episode.
    expert_ep_start: Vec<usize>,
    /// The running episodes' recent steps, for the windows of the next rollout.
    history: History,
    /// The normalization statistics in force, if normalization is on.
    pub norm: Option<NormStats>,
}

impl Gail {
    /// A learner imitating `demos` on `env_id`.
    pub fn new(
        env_id: &str,
        demos: &Demonstrations,
        config: GailConfig,
        seed: u64,
        total_steps: u64,
    ) -> Result<Self> {
        config.validate()?;
        let mut ppo = Ppo::new(env_id, config.ppo.clone(), seed, total_steps)?;
        let spec = DiscriminatorSpec {
            obs_dim: ppo.venv.obs_dim(),
            n_actions: match ppo.venv.action_space() {
                imitate_envs::Space::Discrete { n } => *n,
                imitate_envs::Space::Box { low, .. } => low.len(),
            },
            discrete: ppo.venv.action_space().discrete_n().is_some(),
            hidden: config.disc_hidden.clone(),
            activation: config.disc_activation,
            kind: config.disc,
            history: config.history,
            attn_dim: config.attn_dim,
        };
        let disc = Discriminator::new(spec, &mut ppo.rng)?;
        let disc_opt = Adam::new(&disc.params, AdamConfig::with_lr(config.disc_lr));
        let k = disc.history();
        let replay = ReplayBuffer::new(
            config.replay_capacity,
            ppo.venv.obs_dim(),
            k,
            disc.spec.act_width(),
        );
        let mut expert_ep_start = Vec::with_capacity(demos.len());
        for (s, e) in demos.episode_ranges() {
            expert_ep_start.extend(std::iter::repeat_n(s, e - s));
        }
        let mut gail = Self {
            expert_obs: demos.obs.clone(),
            expert_actions: demos.actions.clone(),
            expert_ep_start,
            history: History::new(config.ppo.n_envs, k),
            config,
            ppo,
            disc,
            disc_opt,
            replay,
            norm: None,
        };
        gail.refresh_normalization()?;
        Ok(gail)
    }

    fn obs_dim(&self) -> usize {
        self.ppo.venv.obs_dim()
    }

    fn act_width(&self) -> usize {
        self.disc.spec.act_width()
    }

    fn expert_len(&self) -> usize {
        self.expert_ep_start.len()
    }

    /// Expert pair `i` with its window, appended to `out`.
    fn push_expert(&self, i: usize, out: &mut Batch) {
        let (d, k, w) = (self.obs_dim(), self.disc.history(), self.act_width());
        out.obs
            .extend_from_slice(&self.expert_obs[i * d..(i + 1) * d]);
        out.actions
            .extend_from_slice(&self.expert_actions[i * w..(i + 1) * w]);
        if k == 0 {
            out.hist_len.push(0);
            return;
        }
        let first = i.saturating_sub(k).max(self.expert_ep_start[i]);
        let real = i - first;
        out.hist_obs
            .extend(std::iter::repeat_n(0.0, (k - real) * d));
        out.hist_actions
            .extend(std::iter::repeat_n(0.0, (k - real) * w));
        out.hist_obs
            .extend_from_slice(&self.expert_obs[first * d..i * d]);
        out.hist_actions
            .extend_from_slice(&self.expert_actions[first * w..i * w]);
        out.hist_len.push(real);
    }

    /// The first `n` expert pairs (for exporting attention weights).
    pub fn expert_batch(&self, n: usize) -> Batch {
        let mut b = Batch::default();
        for i in 0..n.min(self.expert_len()) {
            self.push_expert(i, &mut b);
        }
        b
    }

    /// The last rollout as discriminator pairs with their windows, advancing the per-env
    /// histories across the rollout.
    fn rollout_batch(&mut self) -> Batch {
        let ro = &self.ppo.rollout;
        let (n, d, k, w) = (ro.n_envs, ro.obs_dim, self.disc.history(), ro.act_width);
        let mut b = Batch {
            obs: ro.obs.clone(),
            actions: ro.actions.clone(),
            ..Default::default()
        };
        for i in 0..ro.len() {
            let e = i % n;
            if k == 0 {
                b.hist_len.push(0);
                continue;
            }
            let real = self
                .history
                .window(e, d, w, &mut b.hist_obs, &mut b.hist_actions);
            b.hist_len.push(real);
            let done = ro.terminated[i] || ro.truncated[i];
            let (s, a) = (&ro.obs[i * d..(i + 1) * d], &ro.actions[i * w..(i + 1) * w]);
            self.history.push(e, s, a, done);
        }
        b
    }

    /// Recomputes the normalization statistics from expert states plus the replay buffer's
    /// policy states (Algorithm 1, lines 12-13) and gives the networks the new input map.
    fn refresh_normalization(&mut self) -> Result<()> {
        let cfg = self.config.state_norm;
        if !cfg.enabled() {
            return Ok(());
        }
        let parts = [self.expert_obs.as_slice(), self.replay.states()];
        let stats = compute_stats_of(&parts, self.obs_dim(), &cfg)?;
        self.apply_normalization(stats)
    }

    fn apply_normalization(&mut self, stats: NormStats) -> Result<()> {
        let cfg = self.config.state_norm;
        let t = stats.transform(cfg.residual)?;
        if cfg.inputs.policy {
            self.ppo.actor.set_input_transform(Some(t.clone()));
        }
        if cfg.inputs.value {
            self.ppo.critic.set_input_transform(Some(t.clone()));
        }
        self.disc.set_input_transform(cfg.inputs.disc.then_some(t));
        self.norm = Some(stats);
        Ok(())
    }

    /// Discriminator training (Eq. 2) on `disc_updates` balanced minibatches.
    fn train_discriminator(&mut self) -> Result<DiscStats> {
        let b = self.config.disc_batch_size;
        let dev = nn::device();
        let labels = Tensor::cat(
            &[
                Tensor::ones(b, DType::F32, &dev)?,
                Tensor::zeros(b, DType::F32, &dev)?,
            ],
            0,
        )?;
        let (mut loss_sum, mut acc_e, mut acc_p, mut gn) = (0.0, 0.0, 0.0, 0.0);
        let mut layers: Vec<(String, f64)> = Vec::new();
        for _ in 0..self.config.disc_updates {
            let mut batch = self.replay.sample(b, &mut self.ppo.rng);
            for _ in 0..b {
                let i = self.ppo.rng.random_range(0..self.expert_len());
                self.push_expert(i, &mut batch);
            }
            let x = self.disc.logits(&batch)?;
            // Eq. (2): -E_pi[log D] - E_E[log(1 - D)], each expectation over its own half.
            let loss = bce_with_logits(&x, &labels)?.mean_all()?;
            let l = loss.to_scalar::<f32>()? as f64;
            if !l.is_finite() {
                return Err(Error::NonFinite(format!(
                    "discriminator loss at iteration {}",
                    self.ppo.iteration
                )));
            }
            let logits = x.to_vec1::<f32>()?;
            acc_p += logits[..b].iter().filter(|&&v| v > 0.0).count() as f64 / b as f64;
            acc_e += logits[b..].iter().filter(|&&v| v < 0.0).count() as f64 / b as f64;
            let stats = self.disc_opt.step(&loss.backward()?)?;
            loss_sum += l;
            gn += stats.grad_norm;
            crate::rl::ppo::accumulate(&mut layers, stats.layer_norms.iter());
        }
        let k = self.config.disc_updates as f64;
        layers.iter_mut().for_each(|(_, v)| *v /= k);
        Ok(DiscStats {
            loss: loss_sum / k,
            acc_expert: acc_e / k,
            acc_policy: acc_p / k,
            grad_norm: gn / k,
            layer_grad_norms: layers,
        })
    }
}

impl Trainer for Gail {
    fn iterate(&mut self) -> Result<Row> {
        self.ppo.collect()?;
        let batch = self.rollout_batch();
        self.replay.push(&batch);
        let d = self.train_discriminator()?;
        let rewards = reward_from_logits(&self.disc.logits(&batch)?)?.to_vec1::<f32>()?;
        let stats = self.ppo.update(&rewards)?;
        self.refresh_normalization()?;
        let mut row = self.ppo.metrics_row(&stats);
        row.push("disc_loss", d.loss);
        row.push("disc_acc_expert", d.acc_expert);
        row.push("disc_acc_policy", d.acc_policy);
        let n = rewards.len().max(1) as f64;
        row.push(
            "gail_reward_mean",
            rewards.iter().map(|&r| r as f64).sum::<f64>() / n,
        );
        row.push("grad_norm_disc", d.grad_norm);
        for (layer, v) in d.layer_grad_norms {
            row.push(format!("grad_norm/{layer}"), v);
        }
        if let Some(s) = &self.norm {
            row.push("norm_guarded_scale", s.guarded_scale as f64);
            row.push("norm_guarded_midrange", s.guarded_midrange as f64);
            let t = s.transform(self.config.state_norm.residual)?;
            // Largest network input over the policy's latest states: how far normalization
            // stretches them (Eq. 5 divides by mid-ranges that may be near 0).
            let dim = self.obs_dim();
            let max = batch
                .obs
                .chunks(dim)
                .flat_map(|s| {
                    s.iter()
                        .enumerate()
                        .map(|(i, &x)| (x * t.mul()[i] + t.add()[i]).abs())
                })
                .fold(0.0f32, f32::max);
            row.push("norm_input_absmax", max as f64);
            let min_mid = s
                .midrange
                .iter()
                .map(|m| m.abs())
                .fold(f64::INFINITY, f64::min);
            row.push("norm_min_abs_midrange", min_mid);
        }
        Ok(row)
    }

    fn env_steps(&self) -> u64 {
        self.ppo.env_steps
    }

    fn checkpoint(&self) -> Result<(HashMap<String, Tensor>, serde_json::Value)> {
        let (mut t, ppo) = self.ppo.checkpoint()?;
        t.extend(self.disc.params.tensors("disc/"));
        t.extend(self.disc_opt.state_tensors("disc_opt/")?);
        let (data, head) = self.replay.raw();
        let dev = nn::device();
        let (n, d, k) = (data.len(), self.obs_dim(), self.disc.history());
        let u32s = |v: &[usize]| v.iter().map(|&a| a as u32).collect::<Vec<u32>>();
        t.insert(
            "replay/obs".into(),
            Tensor::from_slice(&data.obs, (n, d), &dev)?,
        );
        let w = self.act_width();
        t.insert(
            "replay/actions".into(),
            Tensor::from_slice(&data.actions, n * w, &dev)?,
        );
        t.insert(
            "replay/hist_obs".into(),
            Tensor::from_slice(&data.hist_obs, n * k * d, &dev)?,
        );
        t.insert(
            "replay/hist_actions".into(),
            Tensor::from_slice(&data.hist_actions, n * k * w, &dev)?,
        );
        t.insert(
            "replay/hist_len".into(),
            Tensor::from_vec(u32s(&data.hist_len), n, &dev)?,
        );
        let state = serde_json::json!({
            "ppo": ppo,
            "disc_opt_t": self.disc_opt.steps(),
            "replay_head": head,
            "history": self.history,
            "norm": self.norm,
        });
        Ok((t, state))
    }

    fn restore(
        &mut self,
        t: &HashMap<String, Tensor>,
        state: &serde_json::Value,
        file: &Path,
    ) -> Result<()> {
        let bad = |m: String| Error::bad_file(file, m);
        let ppo = state
            .get("ppo")
            .ok_or_else(|| bad("checkpoint lacks `ppo`".into()))?;
        self.ppo.restore(t, ppo, file)?;
        self.disc.params.load(t, "disc/", file)?;
        let steps = state
            .get("disc_opt_t")
            .and_then(|v| v.as_u64())
            .unwrap_or(0);
        self.disc_opt.load_state(t, "disc_opt/", steps, file)?;
        let get = |k: &str| t.get(k).ok_or_else(|| bad(format!("missing tensor `{k}`")));
        let usizes = |k: &str| -> Result<Vec<usize>> {
            Ok(get(k)?
                .flatten_all()?
                .to_vec1::<u32>()?
                .into_iter()
                .map(|a| a as usize)
                .collect())
        };
        let data = Batch {
            obs: get("replay/obs")?.flatten_all()?.to_vec1::<f32>()?,
            actions: get("replay/actions")?.flatten_all()?.to_vec1::<f32>()?,
            hist_obs: get("replay/hist_obs")?.flatten_all()?.to_vec1::<f32>()?,
            hist_actions: get("replay/hist_actions")?
                .flatten_all()?
                .to_vec1::<f32>()?,
            hist_len: usizes("replay/hist_len")?,
        };
        let head = state
            .get("replay_head")
            .and_then(|v| v.as_u64())
            .unwrap_or(0) as usize;
        self.replay = ReplayBuffer::from_raw(
            self.config.replay_capacity,
            self.obs_dim(),
            self.disc.history(),
            self.act_width(),
            data,
            head,
        )
        .ok_or_else(|| bad("the saved replay buffer does not fit this configuration".into()))?;
        let field = |k: &str| state.get(k).cloned().unwrap_or(serde_json::Value::Null);
        self.history = serde_json::from_value(field("history"))
            .map_err(|e| bad(format!("checkpoint field `history`: {e}")))?;
        if self.history.k() != self.disc.history() {
            return Err(bad(
                "checkpoint field `history`: window length differs from the configuration".into(),
            ));
        }
        let norm: Option<NormStats> = serde_json::from_value(field("norm"))
            .map_err(|e| bad(format!("checkpoint field `norm`: {e}")))?;
        match norm {
            Some(s) if self.config.state_norm.enabled() => {
                if s.center.len() != self.obs_dim() {
                    return Err(bad(format!(
                        "checkpoint field `norm`: statistics for {} features, the environment's observations have {}",
                        s.center.len(),
                        self.obs_dim()
                    )));
                }
                self.apply_normalization(s)?;
            }
            None if !self.config.state_norm.enabled() => {}
            _ => {
                return Err(bad(
                    "checkpoint field `norm` does not match the configuration's state_norm".into(),
                ))
            }
        }
        Ok(())
    }
}
