//! PPO's hyperparameters and their named presets.

use crate::limits::{self, Count};
use crate::nn::{check_hidden, Activation};
use crate::{Error, Result};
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
    /// `imitation` 1.0's tuned HalfCheetah GAIL learner: 8 environments (MuJoCo).
    Imitation,
}

impl PpoPreset {
    /// Its name in flags, budgets files and `policy.json`.
    pub fn name(self) -> &'static str {
        match self {
            PpoPreset::Default => "default",
            PpoPreset::Paper => "paper",
            PpoPreset::Lunar => "lunar",
            PpoPreset::Mujoco => "mujoco",
            PpoPreset::Imitation => "imitation",
        }
    }

    /// Its hyperparameters.
    pub fn config(self) -> PpoConfig {
        match self {
            PpoPreset::Default => PpoConfig::default(),
            PpoPreset::Paper => PpoConfig::paper(),
            PpoPreset::Lunar => PpoConfig::lunar(),
            PpoPreset::Mujoco => PpoConfig::mujoco(),
            PpoPreset::Imitation => PpoConfig::imitation(),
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

    /// `imitation` 1.0's tuned HalfCheetah GAIL learner
    /// (`tuned_hps/gail_seals_half_cheetah_best_hp_eval.json`): 8 environments x 512 steps, 5
    /// epochs of minibatches of 64, gamma 0.95, lambda 0.95, clip 0.1, entropy 4e-6, lr 2.625e-4
    /// (constant, as SB3's), gradient norm 0.8, two tanh layers of 32, running observation
    /// normalization. Its `vf_coef` 0.115 has no counterpart: the value function has its own
    /// optimiser here, and Adam is invariant to the loss's scale.
    pub fn imitation() -> Self {
        Self {
            preset: PpoPreset::Imitation,
            n_envs: 8,
            n_steps: 512,
            n_epochs: 5,
            minibatch_size: 64,
            gamma: 0.95,
            gae_lambda: 0.95,
            clip_range: 0.1,
            ent_coef: 4e-6,
            actor_lr: 2.625e-4,
            critic_lr: 2.625e-4,
            anneal_lr: false,
            max_grad_norm: Some(0.8),
            hidden: vec![32, 32],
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
        N_ENVS.check_usize("ppo.n_envs", self.n_envs)?;
        N_STEPS.check_usize("ppo.n_steps", self.n_steps)?;
        N_EPOCHS.check_usize("ppo.n_epochs", self.n_epochs)?;
        ROLLOUT.check_usize("ppo.n_envs * ppo.n_steps", self.batch_size())?;
        Count::new(1, self.batch_size() as u64).check_usize(
            "ppo.minibatch_size (at most n_envs * n_steps)",
            self.minibatch_size,
        )?;
        if !(0.0..=1.0).contains(&self.gamma) {
            return bad("gamma", "must be in [0, 1]");
        }
        if !(0.0..=1.0).contains(&self.gae_lambda) {
            return bad("gae_lambda", "must be in [0, 1]");
        }
        if self.clip_range.is_nan() || self.clip_range <= 0.0 {
            return bad("clip_range", "must be positive");
        }
        limits::non_negative("ppo.ent_coef (--ent-coef)", self.ent_coef)?;
        limits::positive("ppo.actor_lr", self.actor_lr)?;
        limits::positive("ppo.critic_lr", self.critic_lr)?;
        check_hidden("ppo.hidden", &self.hidden)
    }
}

/// Parallel environments a PPO learner may step ([`PpoConfig::n_envs`]).
pub const N_ENVS: Count = Count::new(1, 256);
/// Steps per environment per rollout ([`PpoConfig::n_steps`]).
pub const N_STEPS: Count = Count::new(1, 100_000);
/// Passes over each rollout ([`PpoConfig::n_epochs`]).
pub const N_EPOCHS: Count = Count::new(1, 1_000);
/// Transitions per rollout, `n_envs * n_steps` ([`PpoConfig::batch_size`]): the rollout buffer
/// holds them all.
pub const ROLLOUT: Count = Count::new(1, 1 << 20);
