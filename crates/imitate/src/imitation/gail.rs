//! Generative adversarial imitation learning (Ho & Ermon, 2016) with a PPO learner, as in the
//! paper's Algorithm 1:
//!
//! 1. collect a rollout with the current policy and push its `(s, a)` into the FIFO replay
//!    buffer R of capacity C (lines 4-7);
//! 2. train the discriminator on balanced minibatches: policy pairs from R (label 1) and expert
//!    pairs (label 0), loss Eq. (2) (lines 8-10);
//! 3. relabel the rollout's rewards with `-log D(s, a)` and run a PPO update on them (line 11).

use super::discriminator::{bce_with_logits, reward_from_logits, Discriminator, DiscriminatorSpec};
use super::replay::ReplayBuffer;
use super::Demonstrations;
use crate::nn::{self, Activation, Adam, AdamConfig};
use crate::rl::{Ppo, PpoConfig};
use crate::run::{Row, Trainer};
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
}

impl Default for GailConfig {
    fn default() -> Self {
        Self {
            ppo: PpoConfig::default(),
            disc_hidden: vec![128],
            disc_activation: Activation::Relu,
            disc_lr: 1e-3,
            disc_batch_size: 256,
            disc_updates: 1,
            replay_capacity: 4096,
        }
    }
}

impl GailConfig {
    /// Checks every value, naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        self.ppo.validate()?;
        let bad = |f: &str, why: &str| Err(Error::Config(format!("gail.{f}: {why}")));
        if !(self.disc_lr > 0.0 && self.disc_lr.is_finite()) {
            return bad("disc_lr", "must be a positive number");
        }
        if self.disc_batch_size == 0 || self.disc_updates == 0 || self.replay_capacity == 0 {
            return bad(
                "disc_batch_size/disc_updates/replay_capacity",
                "must be at least 1",
            );
        }
        if self.disc_hidden.is_empty() || self.disc_hidden.contains(&0) {
            return bad(
                "disc_hidden",
                "needs at least one layer, each of width >= 1",
            );
        }
        Ok(())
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
    expert_actions: Vec<usize>,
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
            n_actions: ppo.actor.spec.num_actions()?,
            hidden: config.disc_hidden.clone(),
            activation: config.disc_activation,
        };
        let disc = Discriminator::new(spec, &mut ppo.rng)?;
        let disc_opt = Adam::new(&disc.params, AdamConfig::with_lr(config.disc_lr));
        let replay = ReplayBuffer::new(config.replay_capacity, ppo.venv.obs_dim());
        Ok(Self {
            expert_obs: demos.obs.clone(),
            expert_actions: demos.actions.iter().map(|&a| a as usize).collect(),
            config,
            ppo,
            disc,
            disc_opt,
            replay,
        })
    }

    fn sample_expert(&mut self, batch: usize) -> (Vec<f32>, Vec<usize>) {
        let d = self.ppo.venv.obs_dim();
        let mut obs = Vec::with_capacity(batch * d);
        let mut acts = Vec::with_capacity(batch);
        for _ in 0..batch {
            let i = self.ppo.rng.random_range(0..self.expert_actions.len());
            obs.extend_from_slice(&self.expert_obs[i * d..(i + 1) * d]);
            acts.push(self.expert_actions[i]);
        }
        (obs, acts)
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
            let (mut obs, mut acts) = self.replay.sample(b, &mut self.ppo.rng);
            let (eo, ea) = self.sample_expert(b);
            obs.extend_from_slice(&eo);
            acts.extend_from_slice(&ea);
            let x = self.disc.logits(&self.disc.input(&obs, &acts)?)?;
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
            for (name, v) in stats.layer_norms {
                match layers.iter_mut().find(|(n, _)| *n == name) {
                    Some((_, s)) => *s += v,
                    None => layers.push((name, v)),
                }
            }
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

    /// `-log D(s, a)` for the transitions of the last rollout.
    pub fn rollout_rewards(&self) -> Result<Vec<f32>> {
        let ro = &self.ppo.rollout;
        let x = self.disc.logits(&self.disc.input(&ro.obs, &ro.actions)?)?;
        Ok(reward_from_logits(&x)?.to_vec1::<f32>()?)
    }
}

impl Trainer for Gail {
    fn iterate(&mut self) -> Result<Row> {
        self.ppo.collect()?;
        let ro = &self.ppo.rollout;
        self.replay.push(&ro.obs, &ro.actions);
        let d = self.train_discriminator()?;
        let rewards = self.rollout_rewards()?;
        let stats = self.ppo.update(&rewards)?;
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
        Ok(row)
    }

    fn env_steps(&self) -> u64 {
        self.ppo.env_steps
    }

    fn checkpoint(&self) -> Result<(HashMap<String, Tensor>, serde_json::Value)> {
        let (mut t, ppo) = self.ppo.checkpoint()?;
        t.extend(self.disc.params.tensors("disc/"));
        t.extend(self.disc_opt.state_tensors("disc_opt/")?);
        let (obs, acts, head) = self.replay.raw();
        let dev = nn::device();
        let n = acts.len();
        t.insert(
            "replay/obs".into(),
            Tensor::from_slice(obs, (n, self.ppo.venv.obs_dim()), &dev)?,
        );
        let acts: Vec<u32> = acts.iter().map(|&a| a as u32).collect();
        t.insert("replay/actions".into(), Tensor::from_vec(acts, n, &dev)?);
        let state = serde_json::json!({
            "ppo": ppo,
            "disc_opt_t": self.disc_opt.steps(),
            "replay_head": head,
        });
        Ok((t, state))
    }

    fn restore(
        &mut self,
        t: &HashMap<String, Tensor>,
        state: &serde_json::Value,
        file: &Path,
    ) -> Result<()> {
        let ppo = state
            .get("ppo")
            .ok_or_else(|| Error::bad_file(file, "checkpoint lacks `ppo`"))?;
        self.ppo.restore(t, ppo, file)?;
        self.disc.params.load(t, "disc/", file)?;
        let steps = state
            .get("disc_opt_t")
            .and_then(|v| v.as_u64())
            .unwrap_or(0);
        self.disc_opt.load_state(t, "disc_opt/", steps, file)?;
        let get = |k: &str| {
            t.get(k)
                .ok_or_else(|| Error::bad_file(file, format!("missing tensor `{k}`")))
        };
        let obs = get("replay/obs")?.flatten_all()?.to_vec1::<f32>()?;
        let acts = get("replay/actions")?.to_vec1::<u32>()?;
        let acts: Vec<usize> = acts.into_iter().map(|a| a as usize).collect();
        let head = state
            .get("replay_head")
            .and_then(|v| v.as_u64())
            .unwrap_or(0) as usize;
        self.replay = ReplayBuffer::from_raw(
            self.config.replay_capacity,
            self.ppo.venv.obs_dim(),
            obs,
            acts,
            head,
        )
        .ok_or_else(|| {
            Error::bad_file(
                file,
                "the saved replay buffer does not fit this configuration",
            )
        })?;
        Ok(())
    }
}
