//! Soft actor-critic (Haarnoja et al., 2018) for continuous actions, following CleanRL's
//! `sac_continuous_action.py`: twin Q-networks with Polyak-averaged targets, a tanh-squashed
//! Gaussian policy, automatic entropy tuning, delayed policy updates. Every hyperparameter is in
//! [`SacConfig`]; one [`Sac::iterate`] is `steps_per_iteration` environment steps, each followed
//! by one gradient step once `learning_starts` steps have been collected.
//!
//! This is how the MuJoCo experts are trained: PPO experts on Humanoid are weak.

use super::recent::RecentEpisodes;
use super::replay_buffer::ReplayBuffer;
use crate::checkpoint::{Checkpoint, Restore};
use crate::nn::{self, Activation, Adam, AdamConfig, Mlp, MlpSpec, ParamStore};
use crate::policy::{Actor, ActorSpec};
use crate::trainer::{Row, Trainer};
use crate::{Error, Result};
use candle_core::{Tensor, D};
use imitate_envs::{Space, VecActions, VecEnv};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// SAC's hyperparameters (defaults: CleanRL's `sac_continuous_action.py`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SacConfig {
    /// Name of the preset these values started from.
    pub preset: String,
    /// Replay capacity in transitions.
    pub buffer_size: usize,
    /// Minibatch size of every gradient step.
    pub batch_size: usize,
    /// Environment steps of uniformly random actions before learning starts.
    pub learning_starts: u64,
    /// Discount factor.
    pub gamma: f64,
    /// Polyak coefficient of the target networks.
    pub tau: f64,
    /// Adam learning rate of the policy.
    pub policy_lr: f64,
    /// Adam learning rate of the Q-networks (and of the entropy temperature).
    pub q_lr: f64,
    /// The policy is updated `policy_frequency` times every `policy_frequency` steps
    /// (delayed updates, TD3-style).
    pub policy_frequency: u64,
    /// Steps between target-network updates.
    pub target_network_frequency: u64,
    /// Initial entropy temperature (the fixed one when `autotune` is off).
    pub alpha: f64,
    /// Tune the temperature so that the policy's entropy tracks `target_entropy`.
    pub autotune: bool,
    /// Target entropy; `None` means `-dim(A)`.
    pub target_entropy: Option<f64>,
    /// Hidden widths of the policy and of each Q-network.
    pub hidden: Vec<usize>,
    /// Environment steps per iteration (one metrics row each).
    pub steps_per_iteration: usize,
}

impl Default for SacConfig {
    fn default() -> Self {
        Self {
            preset: "default".into(),
            buffer_size: 1_000_000,
            batch_size: 256,
            learning_starts: 5_000,
            gamma: 0.99,
            tau: 0.005,
            policy_lr: 3e-4,
            q_lr: 1e-3,
            policy_frequency: 2,
            target_network_frequency: 1,
            alpha: 0.2,
            autotune: true,
            target_entropy: None,
            hidden: vec![256, 256],
            steps_per_iteration: 1_000,
        }
    }
}

impl SacConfig {
    /// Checks every value, naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        let bad = |f: &str, why: &str| Err(Error::Config(format!("sac.{f}: {why}")));
        if self.buffer_size == 0 || self.batch_size == 0 || self.steps_per_iteration == 0 {
            return bad(
                "buffer_size/batch_size/steps_per_iteration",
                "must be at least 1",
            );
        }
        if self.policy_frequency == 0 || self.target_network_frequency == 0 {
            return bad(
                "policy_frequency/target_network_frequency",
                "must be at least 1",
            );
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return bad("gamma", "must be in [0, 1]");
        }
        if !(self.tau > 0.0 && self.tau <= 1.0) {
            return bad("tau", "must be in (0, 1]");
        }
        for (f, v) in [
            ("policy_lr", self.policy_lr),
            ("q_lr", self.q_lr),
            ("alpha", self.alpha),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return bad(f, "must be a positive number");
            }
        }
        if self.target_entropy.is_some_and(|t| !t.is_finite()) {
            return bad("target_entropy", "must be finite");
        }
        if self.hidden.is_empty() || self.hidden.contains(&0) {
            return bad("hidden", "needs at least one layer, each of width >= 1");
        }
        Ok(())
    }
}

/// Twin Q-functions `Q_k(s, a) = MLP_k([s, a])`, in one parameter store.
struct TwinQ {
    params: ParamStore,
    q1: Mlp,
    q2: Mlp,
}

impl TwinQ {
    fn new(input: usize, hidden: &[usize], rng: &mut ChaCha8Rng) -> Result<Self> {
        let mut params = ParamStore::new();
        let spec = MlpSpec {
            input,
            hidden: hidden.to_vec(),
            output: 1,
            activation: Activation::Relu,
        };
        let q1 = Mlp::new(&mut params, "q1", &spec, 1.0, rng)?;
        let q2 = Mlp::new(&mut params, "q2", &spec, 1.0, rng)?;
        Ok(Self { params, q1, q2 })
    }

    /// `(Q1(s, a), Q2(s, a))`, each `(batch,)`; with `frozen`, no gradients for the weights.
    fn forward(&self, obs: &Tensor, actions: &Tensor, frozen: bool) -> Result<(Tensor, Tensor)> {
        let x = Tensor::cat(&[obs, actions], D::Minus1)?;
        let f = |m: &Mlp| {
            if frozen {
                m.forward_frozen(&x)
            } else {
                m.forward(&x)
            }
        };
        Ok((f(&self.q1)?.squeeze(1)?, f(&self.q2)?.squeeze(1)?))
    }
}

/// Averages over one iteration's gradient steps.
#[derive(Debug, Clone, Default)]
struct StepSums {
    q_loss: f64,
    q_value: f64,
    actor_loss: f64,
    alpha_loss: f64,
    entropy: f64,
    q_grad_norm: f64,
    actor_grad_norm: f64,
    q_steps: u64,
    actor_steps: u64,
}

/// A SAC learner: networks, optimisers, replay buffer, one environment, generator, counters.
pub struct Sac {
    /// Hyperparameters.
    pub config: SacConfig,
    /// The policy (a squashed Gaussian).
    pub actor: Actor,
    q: TwinQ,
    q_target: TwinQ,
    log_alpha: ParamStore,
    actor_opt: Adam,
    q_opt: Adam,
    alpha_opt: Adam,
    target_entropy: f64,
    /// The transitions learned from.
    pub replay: ReplayBuffer,
    venv: VecEnv,
    /// The seed of the environment's first reset: with the actions stepped since, it
    /// regenerates the replay buffer.
    venv_seed: u64,
    /// The generator behind exploration, noise and sampling.
    pub rng: ChaCha8Rng,
    /// Environment steps taken so far.
    pub env_steps: u64,
    /// Gradient steps of the Q-networks so far.
    pub updates: u64,
    recent: RecentEpisodes,
}

/// Finished episodes behind `ep_return_mean`.
const RECENT: usize = 10;

impl Sac {
    /// A learner on `env_id` (continuous actions), seeded with `seed`.
    pub fn new(env_id: &str, config: SacConfig, seed: u64) -> Result<Self> {
        config.validate()?;
        let mut venv = VecEnv::new(1, || imitate_envs::make(env_id))?;
        let Space::Box { low, .. } = venv.action_space() else {
            return Err(Error::Config(format!(
                "SAC needs continuous actions, and {env_id} has a discrete action space; use --algo ppo"
            )));
        };
        let act_dim = low.len();
        let obs_dim = venv.obs_dim();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let spec = ActorSpec {
            obs_dim,
            action_space: venv.action_space().clone(),
            hidden: config.hidden.clone(),
            activation: Activation::Relu,
            input_transform: false,
            squashed: true,
        };
        let actor = Actor::new(spec, &mut rng)?;
        let q = TwinQ::new(obs_dim + act_dim, &config.hidden, &mut rng)?;
        let q_target = TwinQ::new(obs_dim + act_dim, &config.hidden, &mut rng)?;
        q_target.params.copy_from(&q.params)?;
        let mut log_alpha = ParamStore::new();
        log_alpha.insert(
            "log_alpha",
            Tensor::new(&[config.alpha.ln() as f32], &nn::device())?,
        )?;
        let actor_opt = Adam::new(&actor.params, AdamConfig::with_lr(config.policy_lr));
        let q_opt = Adam::new(&q.params, AdamConfig::with_lr(config.q_lr));
        let alpha_opt = Adam::new(&log_alpha, AdamConfig::with_lr(config.q_lr));
        let target_entropy = config.target_entropy.unwrap_or(-(act_dim as f64));
        let replay = ReplayBuffer::new(config.buffer_size, obs_dim, act_dim)?;
        let venv_seed = rng.random();
        venv.reset(venv_seed);
        Ok(Self {
            config,
            actor,
            q,
            q_target,
            log_alpha,
            actor_opt,
            q_opt,
            alpha_opt,
            target_entropy,
            replay,
            venv,
            venv_seed,
            rng,
            env_steps: 0,
            updates: 0,
            recent: RecentEpisodes::new(RECENT),
        })
    }

    /// The current entropy temperature `alpha = exp(log_alpha)`.
    pub fn alpha(&self) -> Result<f64> {
        let (_, v) = self
            .log_alpha
            .vars()
            .next()
            .ok_or_else(|| Error::Config("SAC lacks log_alpha".into()))?;
        Ok((v.as_tensor().flatten_all()?.to_vec1::<f32>()?[0] as f64).exp())
    }

    fn log_alpha_tensor(&self) -> Result<Tensor> {
        let (_, v) = self
            .log_alpha
            .vars()
            .next()
            .ok_or_else(|| Error::Config("SAC lacks log_alpha".into()))?;
        Ok(v.as_tensor().clone())
    }

    /// Standard normal noise `(batch, dim)` from the learner's generator.
    fn noise(&mut self, batch: usize) -> Result<Tensor> {
        let dim = self.actor.spec.action_width();
        let v: Vec<f32> = (0..batch * dim)
            .map(|_| self.rng.sample::<f32, _>(rand_distr::StandardNormal))
            .collect();
        Ok(Tensor::from_vec(v, (batch, dim), &nn::device())?)
    }

    /// One environment step: uniform random actions before `learning_starts`, the policy's
    /// samples after; the transition goes into the replay buffer (truncations bootstrap).
    fn env_step(&mut self) -> Result<()> {
        let obs = self.venv.obs().to_vec();
        let action = if self.env_steps < self.config.learning_starts {
            let Space::Box { low, high } = self.venv.action_space() else {
                unreachable!("checked in Sac::new")
            };
            let (low, high) = (low.clone(), high.clone());
            low.iter()
                .zip(&high)
                .map(|(&l, &h)| l + (h - l) * self.rng.random::<f32>())
                .collect::<Vec<f32>>()
        } else {
            self.actor.act(&obs, Some(&mut self.rng))?.0
        };
        self.step_with(obs, &action)?;
        self.recent.record(self.venv.finished());
        self.env_steps += 1;
        Ok(())
    }

    /// Steps the environment with `action` from observation `obs` and stores the transition.
    fn step_with(&mut self, obs: Vec<f32>, action: &[f32]) -> Result<()> {
        self.venv.step(VecActions::Continuous(action))?;
        let done = self.venv.terminated()[0] || self.venv.truncated()[0];
        let next = if done {
            self.venv.final_obs(0).to_vec()
        } else {
            self.venv.obs().to_vec()
        };
        let reward = self.venv.rewards()[0] as f32;
        if !reward.is_finite() || next.iter().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite(format!(
                "{} transition at step {}",
                self.venv.id(),
                self.env_steps
            )));
        }
        self.replay
            .push(&obs, action, reward, &next, self.venv.terminated()[0]);
        Ok(())
    }

    /// Rebuilds the replay buffer by stepping the environment from its first reset with the
    /// `actions` of a checkpoint, in order. The environment must then be in the checkpoint's
    /// saved state (`saved_venv`), bit for bit: this holds for a deterministic simulator on the
    /// same build, and a mismatch is refused rather than trained on.
    fn regenerate_replay(
        &mut self,
        actions: &Tensor,
        saved_venv: &serde_json::Value,
        file: &Path,
    ) -> Result<()> {
        let width = self.actor.spec.action_width();
        let a = actions.flatten_all()?.to_vec1::<f32>()?;
        let n = self.env_steps as usize;
        if a.len() != n * width || a.iter().any(|v| !v.is_finite()) {
            return Err(Error::bad_file(
                file,
                format!(
                    "tensor `replay/actions` must hold {n} finite rows of {width} (one per \
                     environment step)"
                ),
            ));
        }
        tracing::info!(
            "{}: regenerating the replay buffer from {n} actions",
            file.display()
        );
        self.replay = ReplayBuffer::new(self.config.buffer_size, self.venv.obs_dim(), width)?;
        self.venv.reset(self.venv_seed);
        for row in a.chunks(width) {
            let obs = self.venv.obs().to_vec();
            self.step_with(obs, row)?;
        }
        if &self.venv.save_state() != saved_venv {
            return Err(Error::bad_file(
                file,
                format!(
                    "replaying its {n} actions did not reproduce the saved environment state, \
                     so the replay buffer cannot be rebuilt (was the checkpoint written with \
                     another MuJoCo build?)"
                ),
            ));
        }
        Ok(())
    }

    /// One gradient step of the Q-networks, the delayed policy and temperature steps, and the
    /// target update.
    fn learn(&mut self, sums: &mut StepSums) -> Result<()> {
        let cfg = self.config.clone();
        let b = self.replay.sample(cfg.batch_size, &mut self.rng)?;
        let alpha = self.alpha()?;
        // y = r + gamma (1 - done) (min_k Q'_k(s', a') - alpha log pi(a'|s')), a' ~ pi(.|s')
        let noise = self.noise(cfg.batch_size)?;
        let (next_a, next_logp) = self.actor.rsample(&b.next_obs, &noise)?;
        let (t1, t2) = self.q_target.forward(&b.next_obs, &next_a.detach(), true)?;
        let soft = (t1.minimum(&t2)? - (next_logp.detach() * alpha)?)?;
        let not_done = (1.0 - &b.dones)?;
        let y = (&b.rewards + ((soft * not_done)? * cfg.gamma)?)?.detach();
        let (q1, q2) = self.q.forward(&b.obs, &b.actions, false)?;
        let q_loss = ((&q1 - &y)?.sqr()?.mean_all()? + (&q2 - &y)?.sqr()?.mean_all()?)?;
        let ql = q_loss.to_scalar::<f32>()? as f64;
        if !ql.is_finite() {
            return Err(Error::NonFinite(format!(
                "SAC Q loss at gradient step {}",
                self.updates
            )));
        }
        let st = self.q_opt.step(&q_loss.backward()?)?;
        sums.q_loss += ql;
        sums.q_value += q1.mean_all()?.to_scalar::<f32>()? as f64;
        sums.q_grad_norm += st.grad_norm;
        sums.q_steps += 1;
        self.updates += 1;

        if self.updates % cfg.policy_frequency == 0 {
            for _ in 0..cfg.policy_frequency {
                let alpha = self.alpha()?;
                let noise = self.noise(cfg.batch_size)?;
                let (pi, logp) = self.actor.rsample(&b.obs, &noise)?;
                let (q1, q2) = self.q.forward(&b.obs, &pi, true)?;
                let actor_loss = ((&logp * alpha)? - q1.minimum(&q2)?)?.mean_all()?;
                let al = actor_loss.to_scalar::<f32>()? as f64;
                if !al.is_finite() {
                    return Err(Error::NonFinite(format!(
                        "SAC policy loss at gradient step {}",
                        self.updates
                    )));
                }
                let st = self.actor_opt.step(&actor_loss.backward()?)?;
                sums.actor_loss += al;
                sums.actor_grad_norm += st.grad_norm;
                sums.actor_steps += 1;
                let logp = logp.detach();
                sums.entropy -= logp.mean_all()?.to_scalar::<f32>()? as f64;
                if cfg.autotune {
                    // J(alpha) = E[-alpha (log pi(a|s) + target_entropy)] (Haarnoja et al.
                    // 2018b, Eq. 18), on the policy step's sample (as SB3; CleanRL draws anew).
                    let la = self.log_alpha_tensor()?;
                    let alpha_loss = (la
                        .exp()?
                        .broadcast_mul(&(&logp + self.target_entropy)?)?
                        .mean_all()?
                        .neg())?;
                    sums.alpha_loss += alpha_loss.to_scalar::<f32>()? as f64;
                    self.alpha_opt.step(&alpha_loss.backward()?)?;
                }
            }
        }
        if self.updates % cfg.target_network_frequency == 0 {
            self.q_target.params.polyak_from(&self.q.params, cfg.tau)?;
        }
        Ok(())
    }

    /// Mean return over the most recent finished episodes, if any finished.
    pub fn recent_return(&self) -> Option<f64> {
        self.recent.mean_return()
    }

    /// Everything needed to resume exactly: weights of all networks, optimiser moments and the
    /// replay buffer as tensors; counters, generator and environment state as JSON.
    ///
    /// Until the replay ring wraps, the buffer is saved as its actions alone (`replay:
    /// "actions"`): stepping the environment again from its first reset with them regenerates
    /// every transition, so a Humanoid-v5 checkpoint at 1M steps is 75 MB instead of 2.9 GB and
    /// small enough to carry from machine to machine. After the ring wraps it is saved whole.
    pub fn checkpoint(&self) -> Result<Checkpoint> {
        let mut ck = Checkpoint::new();
        ck.put("actor", &self.actor.params)?;
        ck.put("q", &self.q.params)?;
        ck.put("q_target", &self.q_target.params)?;
        ck.put("alpha", &self.log_alpha)?;
        ck.put("actor_opt", &self.actor_opt)?;
        ck.put("q_opt", &self.q_opt)?;
        ck.put("alpha_opt", &self.alpha_opt)?;
        let compact = self.replay.holds_all(self.env_steps);
        let pos = if compact {
            ck.tensors.extend(self.replay.action_tensors("replay/")?);
            0
        } else {
            let (rt, pos) = self.replay.state_tensors("replay/")?;
            ck.tensors.extend(rt);
            pos
        };
        ck.set("replay", if compact { "actions" } else { "full" })?;
        ck.set("replay_pos", pos)?;
        ck.set("venv_seed", self.venv_seed)?;
        ck.set("env_steps", self.env_steps)?;
        ck.set("updates", self.updates)?;
        ck.put("rng", &self.rng)?;
        ck.put("venv", &self.venv)?;
        ck.put("recent", &self.recent)?;
        Ok(ck)
    }

    /// Restores what [`Sac::checkpoint`] produced.
    pub fn restore(&mut self, ck: &Restore<'_>) -> Result<()> {
        ck.take("actor", &mut self.actor.params)?;
        ck.take("q", &mut self.q.params)?;
        ck.take("q_target", &mut self.q_target.params)?;
        ck.take("alpha", &mut self.log_alpha)?;
        ck.take("actor_opt", &mut self.actor_opt)?;
        ck.take("q_opt", &mut self.q_opt)?;
        ck.take("alpha_opt", &mut self.alpha_opt)?;
        self.env_steps = ck.u64("env_steps")?;
        self.restore_replay(ck)?;
        self.updates = ck.u64("updates")?;
        ck.take("rng", &mut self.rng)?;
        ck.take("recent", &mut self.recent)?;
        ck.take("venv", &mut self.venv)
    }

    /// The replay buffer: whole (`replay = "full"`, and checkpoints from before the compact form,
    /// which have no `replay` field), or regenerated from its actions (`"actions"`).
    fn restore_replay(&mut self, ck: &Restore<'_>) -> Result<()> {
        let fields = ck.fields();
        let form = fields.field("replay").ok().and_then(|v| v.as_str());
        match form.unwrap_or("full") {
            "full" => {
                let pos = ck.u64("replay_pos")? as usize;
                self.replay
                    .load_state(ck.tensors(), "replay/", pos, ck.file())
            }
            "actions" => {
                self.venv_seed = ck.u64("venv_seed")?;
                let actions = ck.tensor("replay/actions")?;
                self.regenerate_replay(actions, fields.field("venv")?, ck.file())
            }
            other => Err(ck.bad(format!(
                "checkpoint field `replay` is `{other}`, not `full` or `actions`"
            ))),
        }
    }
}

/// SAC on the environment's reward: how the MuJoCo experts are trained.
impl Trainer for Sac {
    fn iterate(&mut self) -> Result<Row> {
        let mut sums = StepSums::default();
        for _ in 0..self.config.steps_per_iteration {
            self.env_step()?;
            if self.env_steps > self.config.learning_starts {
                self.learn(&mut sums)?;
            }
        }
        let mut row = Row::default();
        row.push_opt("ep_return_mean", self.recent_return());
        row.push_opt("ep_length_mean", self.recent.mean_length());
        let per = |s: f64, n: u64| if n == 0 { f64::NAN } else { s / n as f64 };
        row.push("q_loss", per(sums.q_loss, sums.q_steps));
        row.push("q_value", per(sums.q_value, sums.q_steps));
        row.push("actor_loss", per(sums.actor_loss, sums.actor_steps));
        row.push("alpha_loss", per(sums.alpha_loss, sums.actor_steps));
        row.push("entropy", per(sums.entropy, sums.actor_steps));
        row.push("alpha", self.alpha()?);
        row.push("grad_norm_q", per(sums.q_grad_norm, sums.q_steps));
        row.push(
            "grad_norm_actor",
            per(sums.actor_grad_norm, sums.actor_steps),
        );
        row.push("gradient_steps", self.updates as f64);
        Ok(row)
    }
    fn env_steps(&self) -> u64 {
        self.env_steps
    }
    fn checkpoint(&self) -> Result<Checkpoint> {
        Sac::checkpoint(self)
    }
    fn restore(&mut self, ck: &Restore<'_>) -> Result<()> {
        Sac::restore(self, ck)
    }
}
