//! Proximal policy optimisation (Schulman et al., 2017), CleanRL-style, for categorical and
//! diagonal-Gaussian policies: every hyperparameter in [`PpoConfig`], the algorithm readable top to
//! bottom in [`Ppo`]; optional running observation normalization ([`super::RunningMeanStd`]).
//!
//! The reward is pluggable: [`Ppo::collect`] records the environment's rewards and
//! [`Ppo::update`] takes the rewards to learn from, so GAIL can relabel them in between.

use super::recent::RecentEpisodes;
use super::running_norm::RunningMeanStd;
use super::{gae, Rollout};
use crate::checkpoint::{Checkpoint, Restore};
use crate::nn::{self, Activation, Adam, AdamConfig, InputTransform, StepStats};
use crate::policy::EnvActions;
use crate::policy::{Actor, ActorSpec, Critic};
use crate::trainer::{Row, Trainer};
use crate::{Error, Result};
use candle_core::Tensor;
use imitate_envs::VecEnv;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// A named starting point for [`PpoConfig`] (`--preset`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum PpoPreset {
    /// Tuned for fast, reliable CartPole learning (RL-Baselines3-Zoo's CartPole-v1).
    Default,
    /// The paper's Table 1.
    Paper,
    /// RL-Baselines3-Zoo's LunarLander settings.
    Lunar,
    /// CleanRL's MuJoCo settings (`ppo_continuous_action.py`).
    Mujoco,
}

impl PpoPreset {
    /// Its name in flags, budgets files and `policy.json`.
    pub fn name(self) -> &'static str {
        match self {
            PpoPreset::Default => "default",
            PpoPreset::Paper => "paper",
            PpoPreset::Lunar => "lunar",
            PpoPreset::Mujoco => "mujoco",
        }
    }

    /// Its hyperparameters.
    pub fn config(self) -> PpoConfig {
        match self {
            PpoPreset::Default => PpoConfig::default(),
            PpoPreset::Paper => PpoConfig::paper(),
            PpoPreset::Lunar => PpoConfig::lunar(),
            PpoPreset::Mujoco => PpoConfig::mujoco(),
        }
    }
}

/// PPO's hyperparameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PpoConfig {
    /// The preset these values started from.
    pub preset: PpoPreset,
    /// Parallel environments.
    pub n_envs: usize,
    /// Steps per environment per rollout.
    pub n_steps: usize,
    /// Passes over each rollout.
    pub n_epochs: usize,
    /// Minibatch size (the whole rollout when equal to `n_envs * n_steps`).
    pub minibatch_size: usize,
    /// Discount factor.
    pub gamma: f64,
    /// GAE lambda.
    pub gae_lambda: f64,
    /// Clipping range epsilon of the surrogate objective.
    pub clip_range: f64,
    /// Entropy bonus coefficient.
    pub ent_coef: f64,
    /// Adam learning rate of the policy.
    pub actor_lr: f64,
    /// Adam learning rate of the value function.
    pub critic_lr: f64,
    /// Adam epsilon.
    pub adam_eps: f64,
    /// Decay both learning rates linearly to 0 over the step budget.
    pub anneal_lr: bool,
    /// Gradient-norm clipping threshold, per network.
    pub max_grad_norm: Option<f64>,
    /// Normalise advantages per minibatch.
    pub normalize_advantage: bool,
    /// Hidden widths of policy and value networks.
    pub hidden: Vec<usize>,
    /// Hidden non-linearity.
    pub activation: Activation,
    /// Normalise the policy's and value function's inputs with running observation statistics
    /// (SB3's `VecNormalize(norm_obs=True)`), saved with the policy.
    #[serde(default)]
    pub normalize_obs: bool,
}

impl Default for PpoConfig {
    /// The `default` preset: tuned for fast, reliable CartPole learning (close to the
    /// RL-Baselines3-Zoo CartPole-v1 settings): 8 envs x 32 steps, 20 epochs, lr 1e-3 annealed,
    /// gamma 0.98, lambda 0.8, two tanh layers of 64.
    fn default() -> Self {
        Self {
            preset: PpoPreset::Default,
            n_envs: 8,
            n_steps: 32,
            n_epochs: 20,
            minibatch_size: 256,
            gamma: 0.98,
            gae_lambda: 0.8,
            clip_range: 0.2,
            ent_coef: 0.0,
            actor_lr: 1e-3,
            critic_lr: 1e-3,
            adam_eps: 1e-5,
            anneal_lr: true,
            max_grad_norm: Some(0.5),
            normalize_advantage: true,
            hidden: vec![64, 64],
            activation: Activation::Tanh,
            normalize_obs: false,
        }
    }
}

impl PpoConfig {
    /// The paper's Table 1: one hidden layer of 128 (ReLU), actor lr 1e-3, critic lr 1e-2,
    /// gamma 0.98, lambda 0.95, clip 0.2, 10 epochs on the whole batch, no entropy bonus,
    /// advantage normalisation or gradient clipping (as the "Hands-on RL" code it follows).
    /// Table 1 gives no rollout length: one environment, 500 steps per update (one full
    /// CartPole episode at most) is this project's choice.
    pub fn paper() -> Self {
        Self {
            preset: PpoPreset::Paper,
            n_envs: 1,
            n_steps: 500,
            n_epochs: 10,
            minibatch_size: 500,
            gae_lambda: 0.95,
            critic_lr: 1e-2,
            adam_eps: 1e-8,
            anneal_lr: false,
            max_grad_norm: None,
            normalize_advantage: false,
            hidden: vec![128],
            activation: Activation::Relu,
            ..Self::default()
        }
    }

    /// RL-Baselines3-Zoo's LunarLander-v2 PPO settings: 16 envs x 1024 steps, minibatches of
    /// 64, 4 epochs, gamma 0.999, lambda 0.98, entropy 0.01, lr 3e-4, two tanh layers of 64.
    pub fn lunar() -> Self {
        Self {
            preset: PpoPreset::Lunar,
            n_envs: 16,
            n_steps: 1024,
            n_epochs: 4,
            minibatch_size: 64,
            gamma: 0.999,
            gae_lambda: 0.98,
            ent_coef: 0.01,
            actor_lr: 3e-4,
            critic_lr: 3e-4,
            anneal_lr: false,
            ..Self::default()
        }
    }

    /// CleanRL's `ppo_continuous_action.py` MuJoCo settings: one environment, 2048 steps per
    /// rollout, 10 epochs of minibatches of 64, gamma 0.99, lambda 0.95, lr 3e-4 annealed, two
    /// tanh layers of 64, running observation normalization (CleanRL also normalises rewards;
    /// this preset does not).
    pub fn mujoco() -> Self {
        Self {
            preset: PpoPreset::Mujoco,
            n_envs: 1,
            n_steps: 2048,
            n_epochs: 10,
            minibatch_size: 64,
            gamma: 0.99,
            gae_lambda: 0.95,
            actor_lr: 3e-4,
            critic_lr: 3e-4,
            normalize_obs: true,
            ..Self::default()
        }
    }

    /// Transitions per rollout.
    pub fn batch_size(&self) -> usize {
        self.n_envs * self.n_steps
    }

    /// Checks every value, naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        let bad = |f: &str, why: &str| Err(Error::Config(format!("ppo.{f}: {why}")));
        if self.n_envs == 0 || self.n_steps == 0 || self.n_epochs == 0 || self.minibatch_size == 0 {
            return bad(
                "n_envs/n_steps/n_epochs/minibatch_size",
                "must be at least 1",
            );
        }
        if self.minibatch_size > self.batch_size() {
            return bad("minibatch_size", "is larger than n_envs * n_steps");
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return bad("gamma", "must be in [0, 1]");
        }
        if !(0.0..=1.0).contains(&self.gae_lambda) {
            return bad("gae_lambda", "must be in [0, 1]");
        }
        if self.clip_range.is_nan() || self.clip_range <= 0.0 {
            return bad("clip_range", "must be positive");
        }
        for (f, v) in [("actor_lr", self.actor_lr), ("critic_lr", self.critic_lr)] {
            if !(v > 0.0 && v.is_finite()) {
                return bad(f, "must be a positive number");
            }
        }
        if self.hidden.is_empty() || self.hidden.contains(&0) {
            return bad("hidden", "needs at least one layer, each of width >= 1");
        }
        Ok(())
    }
}

/// Averages over one [`Ppo::update`].
#[derive(Debug, Clone, Default)]
pub struct UpdateStats {
    /// Clipped surrogate loss.
    pub policy_loss: f64,
    /// Value-function MSE.
    pub value_loss: f64,
    /// Mean policy entropy.
    pub entropy: f64,
    /// Approximate KL(old || new), `mean((r - 1) - log r)`.
    pub approx_kl: f64,
    /// Fraction of samples whose ratio was clipped.
    pub clip_fraction: f64,
    /// Mean gradient norm of the policy, before clipping.
    pub actor_grad_norm: f64,
    /// Mean gradient norm of the value function, before clipping.
    pub critic_grad_norm: f64,
    /// Mean gradient norm per layer of both networks (`actor.l0`, ..., `critic.l0`, ...).
    pub layer_grad_norms: Vec<(String, f64)>,
    /// Explained variance of the value targets by the old values.
    pub explained_variance: f64,
}

/// A PPO learner: its networks, optimisers, environments, generator and counters.
///
/// Its interface is narrow: [`Ppo::collect`] a rollout, [`Ppo::update`] from given rewards (the
/// environment's, or a discriminator's), and one slot for what its networks see of an
/// observation ([`Ppo::set_input_transform`]).
pub struct Ppo {
    config: PpoConfig,
    actor: Actor,
    critic: Critic,
    actor_opt: Adam,
    critic_opt: Adam,
    venv: VecEnv,
    rollout: Rollout,
    /// The generator behind action sampling and minibatch shuffling.
    rng: ChaCha8Rng,
    env_steps: u64,
    iteration: u64,
    /// Step budget, for learning-rate annealing.
    total_steps: u64,
    /// The most recent finished episodes (environment reward).
    recent: RecentEpisodes,
    input: InputSlot,
}

/// What the policy and the value function see of an observation: one slot, filled either by
/// the learner's running normalization (`normalize_obs`, SB3's `VecNormalize`) or by a map
/// given from outside (adversarial imitation's state normalization), never both.
enum InputSlot {
    /// Raw observations.
    Raw,
    /// Running observation statistics, refreshed after each update.
    Running(RunningMeanStd),
    /// A map set with [`Ppo::set_input_transform`].
    Given,
}

/// Finished episodes behind `ep_return_mean`.
const RECENT: usize = 20;

impl Ppo {
    /// A learner on `config.n_envs` copies of `env_id`, seeded with `seed`, for a budget of
    /// `total_steps` environment steps.
    pub fn new(env_id: &str, config: PpoConfig, seed: u64, total_steps: u64) -> Result<Self> {
        config.validate()?;
        let mut venv = VecEnv::new(config.n_envs, || imitate_envs::make(env_id))?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let spec = ActorSpec {
            obs_dim: venv.obs_dim(),
            action_space: venv.action_space().clone(),
            hidden: config.hidden.clone(),
            activation: config.activation,
            input_transform: false,
            squashed: false,
        };
        let actor = Actor::new(spec, &mut rng)?;
        let critic = Critic::new(venv.obs_dim(), &config.hidden, config.activation, &mut rng)?;
        let adam = |lr| AdamConfig {
            eps: config.adam_eps,
            max_grad_norm: config.max_grad_norm,
            ..AdamConfig::with_lr(lr)
        };
        let actor_opt = Adam::new(&actor.params, adam(config.actor_lr));
        let critic_opt = Adam::new(&critic.params, adam(config.critic_lr));
        venv.reset(rng.random());
        let rollout = Rollout::new(
            config.n_steps,
            config.n_envs,
            venv.obs_dim(),
            actor.spec.action_width(),
        );
        let input = match config.normalize_obs {
            true => InputSlot::Running(RunningMeanStd::new(venv.obs_dim())),
            false => InputSlot::Raw,
        };
        let mut ppo = Self {
            config,
            actor,
            critic,
            actor_opt,
            critic_opt,
            venv,
            rollout,
            rng,
            env_steps: 0,
            iteration: 0,
            total_steps,
            recent: RecentEpisodes::new(RECENT),
            input,
        };
        ppo.apply_obs_rms()?;
        Ok(ppo)
    }

    /// Gives the policy and the value function the map of the current observation statistics.
    fn apply_obs_rms(&mut self) -> Result<()> {
        if let InputSlot::Running(rms) = &self.input {
            let t = rms.transform()?;
            self.actor.set_input_transform(Some(t.clone()));
            self.critic.set_input_transform(Some(t));
        }
        Ok(())
    }

    /// Gives the policy (`policy`) and the value function (`value`) the map `t` of their
    /// observations, replacing any given before. Refused when the learner normalizes its
    /// observations itself (`normalize_obs`): the slot holds one map.
    pub fn set_input_transform(
        &mut self,
        t: InputTransform,
        policy: bool,
        value: bool,
    ) -> Result<()> {
        if let InputSlot::Running(_) = self.input {
            return Err(Error::Config(
                "the learner normalizes its observations with running statistics (normalize_obs); \
                 it cannot also take another map of them"
                    .into(),
            ));
        }
        if policy {
            self.actor.set_input_transform(Some(t.clone()));
        }
        if value {
            self.critic.set_input_transform(Some(t));
        }
        if policy || value {
            self.input = InputSlot::Given;
        }
        Ok(())
    }

    /// The running observation statistics, with `normalize_obs`.
    pub fn obs_rms(&self) -> Option<&RunningMeanStd> {
        match &self.input {
            InputSlot::Running(rms) => Some(rms),
            _ => None,
        }
    }

    /// Hyperparameters.
    pub fn config(&self) -> &PpoConfig {
        &self.config
    }

    /// The policy.
    pub fn actor(&self) -> &Actor {
        &self.actor
    }

    /// The policy, keeping nothing else.
    pub fn into_actor(self) -> Actor {
        self.actor
    }

    /// The value function.
    pub fn critic(&self) -> &Critic {
        &self.critic
    }

    /// The last rollout.
    pub fn rollout(&self) -> &Rollout {
        &self.rollout
    }

    /// The learner's generator (action sampling, minibatch shuffling). Adversarial imitation
    /// draws its discriminator's minibatches from it too, so one seed drives a whole run.
    pub fn rng_mut(&mut self) -> &mut ChaCha8Rng {
        &mut self.rng
    }

    /// Environment steps taken so far.
    pub fn env_steps(&self) -> u64 {
        self.env_steps
    }

    /// Updates done so far.
    pub fn iteration(&self) -> u64 {
        self.iteration
    }

    /// The step budget (learning-rate annealing runs over it).
    pub fn total_steps(&self) -> u64 {
        self.total_steps
    }

    /// The environments' observation width.
    pub fn obs_dim(&self) -> usize {
        self.venv.obs_dim()
    }

    /// The environments' action space.
    pub fn action_space(&self) -> &imitate_envs::Space {
        self.venv.action_space()
    }

    /// Runs the policy for `n_steps` in every environment, filling [`Ppo::rollout`].
    pub fn collect(&mut self) -> Result<()> {
        let (n, d) = (self.config.n_envs, self.venv.obs_dim());
        let mut ro = std::mem::take(&mut self.rollout);
        ro.clear();
        for _ in 0..self.config.n_steps {
            let obs = self.venv.obs().to_vec();
            let (actions, log_probs) = self.actor.act(&obs, Some(&mut self.rng))?;
            let values = self.critic.values(&obs, d)?;
            let env_actions = EnvActions::from_rows(self.venv.action_space(), &actions);
            self.venv.step(env_actions.as_vec())?;
            ro.obs.extend_from_slice(&obs);
            ro.actions.extend_from_slice(&actions);
            ro.log_probs.extend_from_slice(&log_probs);
            ro.values.extend_from_slice(&values);
            ro.env_rewards
                .extend(self.venv.rewards().iter().map(|&r| r as f32));
            ro.terminated.extend_from_slice(self.venv.terminated());
            ro.truncated.extend_from_slice(self.venv.truncated());
            // Values of the final observations of truncated episodes, in one batch.
            let truncated: Vec<usize> = (0..n)
                .filter(|&i| self.venv.truncated()[i] && !self.venv.terminated()[i])
                .collect();
            let mut final_values = vec![0.0f32; n];
            if !truncated.is_empty() {
                let fo: Vec<f32> = truncated
                    .iter()
                    .flat_map(|&i| self.venv.final_obs(i).to_vec())
                    .collect();
                for (&i, v) in truncated.iter().zip(self.critic.values(&fo, d)?) {
                    final_values[i] = v;
                }
            }
            ro.final_values.extend_from_slice(&final_values);
            for i in 0..n {
                let done = self.venv.terminated()[i] || self.venv.truncated()[i];
                let next = if done {
                    self.venv.final_obs(i)
                } else {
                    &self.venv.obs()[i * d..(i + 1) * d]
                };
                ro.next_obs.extend_from_slice(next);
            }
            self.recent.record(self.venv.finished());
        }
        ro.last_values = self.critic.values(self.venv.obs(), d)?;
        self.env_steps += (n * self.config.n_steps) as u64;
        // The statistics take in this rollout now; the networks see them after the update.
        if let InputSlot::Running(rms) = &mut self.input {
            rms.update(&ro.obs);
        }
        self.rollout = ro;
        Ok(())
    }

    /// One PPO update on the last rollout, learning from `rewards` (one per transition).
    pub fn update(&mut self, rewards: &[f32]) -> Result<UpdateStats> {
        self.check_rewards(rewards)?;
        self.anneal_lr();
        let (n_epochs, minibatch_size) = (self.config.n_epochs, self.config.minibatch_size);
        let (batch, explained_variance) = self.update_batch(rewards)?;
        let mut stats = UpdateStats {
            explained_variance,
            ..Default::default()
        };
        let mut layer_sums: Vec<(String, f64)> = Vec::new();
        let mut n_mb = 0usize;
        let mut idx: Vec<u32> = (0..self.rollout.len() as u32).collect();
        for _epoch in 0..n_epochs {
            shuffle(&mut idx, &mut self.rng);
            for chunk in idx.chunks(minibatch_size) {
                let mb = self.minibatch_step(&batch, chunk)?;
                stats.add(&mb, &mut layer_sums);
                n_mb += 1;
            }
        }
        stats.average(layer_sums, n_mb);
        self.iteration += 1;
        self.apply_obs_rms()?;
        Ok(stats)
    }

    /// Fails unless there is one finite reward per transition of the last rollout.
    fn check_rewards(&self, rewards: &[f32]) -> Result<()> {
        if rewards.len() != self.rollout.len() {
            return Err(Error::Config(format!(
                "{} rewards for {} transitions",
                rewards.len(),
                self.rollout.len()
            )));
        }
        if let Some(i) = rewards.iter().position(|r| !r.is_finite()) {
            return Err(Error::NonFinite(format!("reward of transition {i}")));
        }
        Ok(())
    }

    /// With `anneal_lr`, sets both learning rates to their configured values times the
    /// fraction of the step budget left before the last rollout.
    fn anneal_lr(&mut self) {
        let cfg = &self.config;
        if cfg.anneal_lr && self.total_steps > 0 {
            let frac = (1.0
                - self.env_steps.saturating_sub(self.rollout.len() as u64) as f64
                    / self.total_steps as f64)
                .max(0.0);
            self.actor_opt.config.lr = frac * cfg.actor_lr;
            self.critic_opt.config.lr = frac * cfg.critic_lr;
        }
    }

    /// The last rollout as tensors, with its advantages and returns under `rewards`; and the
    /// explained variance of those returns by the rollout's values.
    fn update_batch(&self, rewards: &[f32]) -> Result<(UpdateBatch, f64)> {
        let ro = &self.rollout;
        let (adv, ret) = gae(ro, rewards, self.config.gamma, self.config.gae_lambda);
        let len = ro.len();
        let dev = nn::device();
        let batch = UpdateBatch {
            obs: Tensor::from_slice(&ro.obs, (len, ro.obs_dim), &dev)?,
            acts: self.actor.action_tensor(&ro.actions)?,
            old_logp: Tensor::from_slice(&ro.log_probs, len, &dev)?,
            adv: Tensor::from_slice(&adv, len, &dev)?,
            ret: Tensor::from_slice(&ret, len, &dev)?,
        };
        Ok((batch, explained_variance(&ro.values, &ret)))
    }

    /// One gradient step of both networks on the rows `chunk` of `batch`: the clipped
    /// surrogate with the entropy bonus, plus the value MSE. Fails on a non-finite loss.
    fn minibatch_step(&mut self, batch: &UpdateBatch, chunk: &[u32]) -> Result<MinibatchStats> {
        let cfg = &self.config;
        let mb = Tensor::from_slice(chunk, chunk.len(), &nn::device())?;
        let (o, a) = (
            batch.obs.index_select(&mb, 0)?,
            batch.acts.index_select(&mb, 0)?,
        );
        let mut mb_adv = batch.adv.index_select(&mb, 0)?;
        if cfg.normalize_advantage && chunk.len() > 1 {
            mb_adv = normalize_advantages(&mb_adv, chunk.len())?;
        }
        let ev = self.actor.evaluate(&o, &a)?;
        let log_ratio = (&ev.log_prob - batch.old_logp.index_select(&mb, 0)?)?;
        let ratio = log_ratio.exp()?;
        let clipped = ratio.clamp(1.0 - cfg.clip_range, 1.0 + cfg.clip_range)?;
        let surr1 = (&mb_adv * &ratio)?;
        let surr2 = (&mb_adv * &clipped)?;
        let policy_loss = surr1.minimum(&surr2)?.mean_all()?.neg()?;
        let entropy = ev.entropy.mean_all()?;
        let actor_loss = (&policy_loss - (&entropy * cfg.ent_coef)?)?;
        let v = self.critic.forward(&o)?;
        let value_loss = (v - batch.ret.index_select(&mb, 0)?)?.sqr()?.mean_all()?;
        let total = (&actor_loss + &value_loss)?;
        let pl = policy_loss.to_scalar::<f32>()? as f64;
        let vl = value_loss.to_scalar::<f32>()? as f64;
        if !pl.is_finite() || !vl.is_finite() {
            return Err(Error::NonFinite(format!(
                "PPO loss at update {} (policy {pl}, value {vl})",
                self.iteration
            )));
        }
        let grads = total.backward()?;
        let actor_step = self.actor_opt.step(&grads)?;
        let critic_step = self.critic_opt.step(&grads)?;
        let (approx_kl, clip_fraction) = ratio_diagnostics(&ratio, &log_ratio, cfg.clip_range)?;
        Ok(MinibatchStats {
            policy_loss: pl,
            value_loss: vl,
            entropy: entropy.to_scalar::<f32>()? as f64,
            approx_kl,
            clip_fraction,
            actor_step,
            critic_step,
        })
    }

    /// Mean return over the most recent finished episodes, if any finished.
    pub fn recent_return(&self) -> Option<f64> {
        self.recent.mean_return()
    }

    /// Mean length over the most recent finished episodes, if any finished.
    pub fn recent_length(&self) -> Option<f64> {
        self.recent.mean_length()
    }

    /// Everything needed to resume exactly: weights, optimiser moments, counters, the
    /// generator, the environments, the recent episodes and the running statistics.
    pub fn checkpoint(&self) -> Result<Checkpoint> {
        let mut ck = Checkpoint::new();
        ck.put("actor", &self.actor.params)?;
        ck.put("critic", &self.critic.params)?;
        ck.put("actor_opt", &self.actor_opt)?;
        ck.put("critic_opt", &self.critic_opt)?;
        ck.set("env_steps", self.env_steps)?;
        ck.set("iteration", self.iteration)?;
        ck.put("rng", &self.rng)?;
        ck.put("venv", &self.venv)?;
        ck.set("obs_rms", self.obs_rms())?;
        ck.put("recent", &self.recent)?;
        Ok(ck)
    }

    /// Restores what [`Ppo::checkpoint`] wrote.
    pub fn restore(&mut self, ck: &Restore<'_>) -> Result<()> {
        ck.take("actor", &mut self.actor.params)?;
        ck.take("critic", &mut self.critic.params)?;
        ck.take("actor_opt", &mut self.actor_opt)?;
        ck.take("critic_opt", &mut self.critic_opt)?;
        self.env_steps = ck.u64("env_steps")?;
        self.iteration = ck.u64("iteration")?;
        ck.take("rng", &mut self.rng)?;
        ck.take("recent", &mut self.recent)?;
        if let InputSlot::Running(_) = self.input {
            let rms: RunningMeanStd = ck.parse("obs_rms")?;
            if rms.mean.len() != self.venv.obs_dim() || rms.var.len() != self.venv.obs_dim() {
                return Err(
                    ck.bad("checkpoint field `obs_rms` does not match the observation width")
                );
            }
            self.input = InputSlot::Running(rms);
            self.apply_obs_rms()?;
        }
        ck.take("venv", &mut self.venv)
    }
}

impl UpdateStats {
    /// Appends this update's columns to a metrics row.
    pub fn write_to(&self, row: &mut Row) {
        row.push("policy_loss", self.policy_loss);
        row.push("value_loss", self.value_loss);
        row.push("entropy", self.entropy);
        row.push("approx_kl", self.approx_kl);
        row.push("clip_fraction", self.clip_fraction);
        row.push("explained_variance", self.explained_variance);
        row.push("grad_norm_actor", self.actor_grad_norm);
        row.push("grad_norm_critic", self.critic_grad_norm);
        for (layer, v) in &self.layer_grad_norms {
            row.push(format!("grad_norm/{layer}"), *v);
        }
    }
}

impl Ppo {
    /// The metrics row of an iteration: episode statistics, then the update's columns.
    pub fn metrics_row(&self, stats: &UpdateStats) -> Row {
        let mut row = Row::default();
        row.push_opt("ep_return_mean", self.recent_return());
        row.push_opt("ep_length_mean", self.recent_length());
        row.push("learning_rate", self.actor_opt.config.lr);
        stats.write_to(&mut row);
        row
    }
}

/// Plain PPO on the environment's reward: how experts are trained.
impl Trainer for Ppo {
    fn iterate(&mut self) -> Result<Row> {
        self.collect()?;
        let rewards = self.rollout.env_rewards.clone();
        let stats = self.update(&rewards)?;
        Ok(self.metrics_row(&stats))
    }
    fn env_steps(&self) -> u64 {
        Ppo::env_steps(self)
    }
    fn checkpoint(&self) -> Result<Checkpoint> {
        Ppo::checkpoint(self)
    }
    fn restore(&mut self, ck: &Restore<'_>) -> Result<()> {
        Ppo::restore(self, ck)
    }
}

/// The last rollout as the tensors [`Ppo::update`] learns from.
struct UpdateBatch {
    obs: Tensor,
    acts: Tensor,
    old_logp: Tensor,
    adv: Tensor,
    ret: Tensor,
}

/// What one minibatch step of [`Ppo::update`] measured.
struct MinibatchStats {
    policy_loss: f64,
    value_loss: f64,
    entropy: f64,
    approx_kl: f64,
    clip_fraction: f64,
    actor_step: StepStats,
    critic_step: StepStats,
}

impl UpdateStats {
    /// Adds one minibatch's measurements to the sums, the per-layer gradient norms to
    /// `layer_sums`.
    fn add(&mut self, mb: &MinibatchStats, layer_sums: &mut Vec<(String, f64)>) {
        self.policy_loss += mb.policy_loss;
        self.value_loss += mb.value_loss;
        self.entropy += mb.entropy;
        self.approx_kl += mb.approx_kl;
        self.clip_fraction += mb.clip_fraction;
        self.actor_grad_norm += mb.actor_step.grad_norm;
        self.critic_grad_norm += mb.critic_step.grad_norm;
        accumulate(
            layer_sums,
            mb.actor_step
                .layer_norms
                .iter()
                .chain(&mb.critic_step.layer_norms),
        );
    }

    /// Turns the sums over `n_mb` minibatches into means (all but the explained variance).
    fn average(&mut self, layer_sums: Vec<(String, f64)>, n_mb: usize) {
        let k = n_mb.max(1) as f64;
        for v in [
            &mut self.policy_loss,
            &mut self.value_loss,
            &mut self.entropy,
            &mut self.approx_kl,
            &mut self.clip_fraction,
            &mut self.actor_grad_norm,
            &mut self.critic_grad_norm,
        ] {
            *v /= k;
        }
        self.layer_grad_norms = layer_sums.into_iter().map(|(n, s)| (n, s / k)).collect();
    }
}

/// A minibatch's advantages centred and divided by their sample standard deviation (`n - 1`
/// in the denominator) plus 1e-8; `n > 1` rows.
fn normalize_advantages(adv: &Tensor, n: usize) -> Result<Tensor> {
    let mean = adv.mean_all()?;
    let centred = adv.broadcast_sub(&mean)?;
    let std = (centred.sqr()?.sum_all()? / (n - 1) as f64)?.sqrt()?;
    Ok(centred.broadcast_div(&(std + 1e-8)?)?)
}

/// Diagnostics of the probability ratios, without gradients: the approximate KL
/// `mean((r - 1) - log r)` and the fraction of ratios outside `1 ± clip_range`.
fn ratio_diagnostics(ratio: &Tensor, log_ratio: &Tensor, clip_range: f64) -> Result<(f64, f64)> {
    let r = ratio.detach();
    let kl = ((&r - 1.0)? - log_ratio.detach())?.mean_all()?;
    let clip_frac = (&r - 1.0)?
        .abs()?
        .gt(clip_range)?
        .to_dtype(candle_core::DType::F32)?
        .mean_all()?;
    Ok((
        kl.to_scalar::<f32>()? as f64,
        clip_frac.to_scalar::<f32>()? as f64,
    ))
}

/// Adds per-layer values into running sums, keeping first-seen order.
pub(crate) fn accumulate<'a>(
    sums: &mut Vec<(String, f64)>,
    items: impl Iterator<Item = &'a (String, f64)>,
) {
    for (name, v) in items {
        match sums.iter_mut().find(|(n, _)| n == name) {
            Some((_, s)) => *s += v,
            None => sums.push((name.clone(), *v)),
        }
    }
}

/// Fisher-Yates shuffle with the learner's generator.
pub(crate) fn shuffle<T>(v: &mut [T], rng: &mut ChaCha8Rng) {
    for i in (1..v.len()).rev() {
        let j = rng.random_range(0..=i);
        v.swap(i, j);
    }
}

fn explained_variance(pred: &[f32], target: &[f32]) -> f64 {
    let n = target.len() as f64;
    let mt = target.iter().map(|&x| x as f64).sum::<f64>() / n;
    let var_t = target.iter().map(|&x| (x as f64 - mt).powi(2)).sum::<f64>() / n;
    let diff: Vec<f64> = target
        .iter()
        .zip(pred)
        .map(|(&t, &p)| (t - p) as f64)
        .collect();
    let md = diff.iter().sum::<f64>() / n;
    let var_d = diff.iter().map(|d| (d - md).powi(2)).sum::<f64>() / n;
    if var_t == 0.0 {
        f64::NAN
    } else {
        1.0 - var_d / var_t
    }
}
