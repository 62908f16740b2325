//! Proximal policy optimisation (Schulman et al., 2017), CleanRL-style, for categorical and
//! diagonal-Gaussian policies: every hyperparameter in [`PpoConfig`], the algorithm readable top to
//! bottom in [`Ppo`]; optional running observation normalization ([`super::RunningMeanStd`]).
//!
//! The reward is pluggable: [`Ppo::collect`] records the environment's rewards and
//! [`Ppo::update`] takes the rewards to learn from, so GAIL can relabel them in between.

//!
//! The networks run on the MLP engine ([`networks`]), the loss's gradient by hand
//! ([`update`]'s functions); candle copies of both ([`Ppo::actor`], [`Ppo::critic`]) are kept
//! current after every update, for saving and evaluation.

mod config;
pub mod networks;
pub mod update;

pub use config::{PpoConfig, PpoPreset};
pub use networks::{PolicyEval, PpoPolicy, ValueNet};

use super::recent::RecentEpisodes;
use super::running_norm::RunningMeanStd;
use super::{gae, Rollout};
use crate::checkpoint::{Checkpoint, Restore};
use crate::nn::engine::{self, Tape};
use crate::nn::{AdamConfig, InputTransform, MlpSpec, StepStats};
use crate::policy::EnvActions;
use crate::policy::{Actor, ActorSpec, Critic};
use crate::trainer::{Row, Trainer, Vitals};
use crate::{Error, Result};
use imitate_envs::VecEnv;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use update::{Batch, Loss, LossConfig};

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
    policy: PpoPolicy,
    value: ValueNet,
    /// Candle copies of the networks, current after every update.
    actor: Actor,
    critic: Critic,
    actor_opt: engine::Adam,
    critic_opt: engine::Adam,
    work: Work,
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

/// Fresh networks for `venv` (the candle policy's parameters drawn first, then the value
/// function's, from `rng`) and their engine copies.
fn networks(
    venv: &VecEnv,
    config: &PpoConfig,
    rng: &mut ChaCha8Rng,
) -> Result<(Actor, Critic, PpoPolicy, ValueNet)> {
    let spec = ActorSpec {
        obs_dim: venv.obs_dim(),
        action_space: venv.action_space().clone(),
        hidden: config.hidden.clone(),
        activation: config.activation,
        input_transform: false,
        squashed: false,
    };
    let actor = Actor::new(spec, rng)?;
    let critic = Critic::new(venv.obs_dim(), &config.hidden, config.activation, rng)?;
    let policy = PpoPolicy::from_actor(&actor)?;
    let value_spec = MlpSpec {
        input: venv.obs_dim(),
        hidden: config.hidden.clone(),
        output: 1,
        activation: config.activation,
    };
    let value = ValueNet::from_critic(&critic, &value_spec)?;
    Ok((actor, critic, policy, value))
}

/// Buffers of the engine passes, kept between rollouts and minibatches.
struct Work {
    pi_tape: Tape,
    v_tape: Tape,
    ev: PolicyEval,
    loss: Loss,
    mb: Batch,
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
        let (actor, critic, policy, value) = networks(&venv, &config, &mut rng)?;
        let adam = |lr| AdamConfig {
            eps: config.adam_eps,
            max_grad_norm: config.max_grad_norm,
            ..AdamConfig::with_lr(lr)
        };
        let actor_opt = engine::Adam::new(policy.param_shapes(), adam(config.actor_lr));
        let critic_opt = engine::Adam::for_nets(&[value.net()], adam(config.critic_lr));
        let work = Work {
            pi_tape: Tape::new(),
            v_tape: Tape::new(),
            ev: PolicyEval::default(),
            loss: Loss::new(&policy, &value),
            mb: Batch::default(),
        };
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
            policy,
            value,
            actor,
            critic,
            actor_opt,
            critic_opt,
            work,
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
            self.policy.set_input_transform(Some(t.clone()));
            self.value.set_input_transform(Some(t));
        }
        self.sync_candle()
    }

    /// Writes the engine networks' parameters and input maps into their candle copies.
    fn sync_candle(&mut self) -> Result<()> {
        self.policy.write_to(&mut self.actor)?;
        self.value.write_to(&mut self.critic)
    }

    /// Gives the policy (`policy`) and the value function (`value`) the map `t` of their
    /// observations, replacing any given before. Refused when the learner normalizes its
    /// observations itself (`normalize_obs`) and either would take it: the slot holds one map
    /// (a map for the discriminator alone, both false, leaves the learner as it is).
    pub fn set_input_transform(
        &mut self,
        t: InputTransform,
        policy: bool,
        value: bool,
    ) -> Result<()> {
        if !(policy || value) {
            return Ok(());
        }
        if let InputSlot::Running(_) = self.input {
            return Err(Error::Config(
                "the learner normalizes its observations with running statistics (normalize_obs); \
                 it cannot also take another map of them"
                    .into(),
            ));
        }
        if policy {
            self.policy.set_input_transform(Some(t.clone()));
        }
        if value {
            self.value.set_input_transform(Some(t));
        }
        self.input = InputSlot::Given;
        self.sync_candle()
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

    /// The policy as a candle [`Actor`] (a copy of the engine policy, current after every
    /// update).
    pub fn actor(&self) -> &Actor {
        &self.actor
    }

    /// The policy, keeping nothing else.
    pub fn into_actor(self) -> Actor {
        self.actor
    }

    /// The engine policy.
    pub fn policy(&self) -> &PpoPolicy {
        &self.policy
    }

    /// The value function as a candle [`Critic`] (a copy, current after every update).
    pub fn critic(&self) -> &Critic {
        &self.critic
    }

    /// The largest magnitude among the policy's and the value function's parameters.
    pub fn max_abs_weight(&self) -> f64 {
        self.policy.max_abs().max(self.value.net().max_abs())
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
            let w = &mut self.work;
            let (actions, log_probs) =
                self.policy
                    .act(&obs, Some(&mut self.rng), &mut w.pi_tape, &mut w.ev)?;
            let values = self.value.forward(&obs, &mut w.v_tape).to_vec();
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
                let v = self.value.forward(&fo, &mut self.work.v_tape);
                for (&i, &v) in truncated.iter().zip(v) {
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
        ro.last_values = self
            .value
            .forward(self.venv.obs(), &mut self.work.v_tape)
            .to_vec();
        self.env_steps += (n * self.config.n_steps) as u64;
        // The statistics take in this rollout now; the networks see them after the update.
        if let InputSlot::Running(rms) = &mut self.input {
            rms.update(&ro.obs);
        }
        self.rollout = ro;
        Ok(())
    }

    /// The current policy's `log pi(a|s)` of the pairs `obs`, `actions` (flat rows).
    pub fn log_probs(&mut self, obs: &[f32], actions: &[f32]) -> Result<Vec<f32>> {
        let w = &mut self.work;
        self.policy
            .evaluate(obs, actions, &mut w.pi_tape, &mut w.ev)?;
        Ok(w.ev.log_prob.clone())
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

    /// The last rollout as flat rows, with its advantages and returns under `rewards`; and the
    /// explained variance of those returns by the rollout's values.
    fn update_batch(&self, rewards: &[f32]) -> Result<(Batch, f64)> {
        let ro = &self.rollout;
        let (adv, ret) = gae(ro, rewards, self.config.gamma, self.config.gae_lambda);
        let ev = explained_variance(&ro.values, &ret);
        let batch = Batch {
            obs: ro.obs.clone(),
            acts: ro.actions.clone(),
            old_logp: ro.log_probs.clone(),
            adv,
            ret,
            obs_dim: ro.obs_dim,
            act_width: self.policy.action_width(),
        };
        Ok((batch, ev))
    }

    /// One gradient step of both networks on the rows `chunk` of `batch`: the clipped
    /// surrogate with the entropy bonus, plus the value MSE (gradients by hand, see
    /// [`update`]). Fails on a non-finite loss.
    fn minibatch_step(&mut self, batch: &Batch, chunk: &[u32]) -> Result<MinibatchStats> {
        let cfg = LossConfig {
            clip_range: self.config.clip_range,
            ent_coef: self.config.ent_coef,
            normalize_advantage: self.config.normalize_advantage,
        };
        let w = &mut self.work;
        w.mb.gather(batch, chunk);
        let lv = w
            .loss
            .compute(&self.policy, &mut self.value, &mut w.mb, &cfg)
            .map_err(|e| match e {
                Error::NonFinite(what) => {
                    Error::NonFinite(format!("{what} at update {}", self.iteration))
                }
                e => e,
            })?;
        let actor_step = self
            .actor_opt
            .step(self.policy.params_mut(), w.loss.policy_grads())?;
        let critic_step = self
            .critic_opt
            .step(self.value.params_mut(), w.loss.value_grads())?;
        Ok(MinibatchStats {
            policy_loss: lv.surrogate.policy_loss as f64,
            value_loss: lv.value_loss as f64,
            entropy: lv.entropy as f64,
            approx_kl: lv.surrogate.approx_kl as f64,
            clip_fraction: lv.surrogate.clip_fraction as f64,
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
        self.policy.load(&self.actor.params)?;
        self.value.load(&self.critic.params)?;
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
    /// The environment's rewards are not learned: only the weights are watched.
    fn vitals(&self) -> Result<Vitals> {
        Ok(Vitals {
            max_abs_weight: self.max_abs_weight(),
            max_abs_reward: None,
        })
    }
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
