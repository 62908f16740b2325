//! GAIL's hyperparameters: the PPO learner's, the discriminator's, the replay buffer's and the
//! state normalization's, as `config.json` holds them (the adversarial base reads all but `ppo`).

use super::adversarial::RewardForm;
use super::discriminator::DiscKind;
use super::residual_state_norm::StateNormConfig;
use crate::limits::{self, Count};
use crate::nn::{check_hidden, Activation};
use crate::rl::PpoConfig;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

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
    /// How the discriminator's logits become rewards (files written before the option read as
    /// the paper's `-log D`).
    #[serde(default)]
    pub reward: RewardForm,
    /// Weight of the gradient penalty on the discriminator's input gradient at points between
    /// policy and expert pairs (0, the paper's and older files', is none; DAC uses 10).
    #[serde(default)]
    pub grad_penalty: f64,
    /// The input-gradient norm the penalty pulls towards (1, Gulrajani et al. 2017; 0 is the
    /// zero-centred penalty).
    #[serde(default = "one")]
    pub grad_penalty_target: f64,
    /// Spectral normalization of the discriminator's every layer (Miyato et al. 2018; the MLP
    /// discriminator only; off, the paper's and older files', by default).
    #[serde(default)]
    pub spectral_norm: bool,
    /// Terminal transitions lead to an absorbing state that the discriminator scores like any
    /// other (Kostrikov et al. 2019), so a reward of one sign no longer pays for ending or
    /// prolonging episodes (off, the paper's and older files', by default).
    #[serde(default)]
    pub absorbing: bool,
    /// AIRL's reward of the state alone, `g(s)` (the default, Fu et al.'s disentangled reward),
    /// rather than of the pair, `g(s, a)`; read by the AIRL discriminator only.
    #[serde(default = "yes")]
    pub airl_state_only: bool,
}

fn one() -> f64 {
    1.0
}

fn yes() -> bool {
    true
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
            reward: RewardForm::default(),
            grad_penalty: 0.0,
            grad_penalty_target: one(),
            spectral_norm: false,
            absorbing: false,
            airl_state_only: true,
        }
    }
}

/// Default attention window when `--history` is not given.
pub const DEFAULT_HISTORY: usize = 4;
/// Past steps the attention discriminator may attend to ([`GailConfig::history`]; each sample
/// holds that many states).
pub const HISTORY: Count = Count::new(1, 1_024);
/// Key/query/value width of the attention discriminator ([`GailConfig::attn_dim`]).
pub const ATTN_DIM: Count = Count::new(1, 1_024);
/// Policy samples per discriminator minibatch ([`GailConfig::disc_batch_size`]).
pub const DISC_BATCH_SIZE: Count = Count::new(1, 65_536);
/// Discriminator minibatch steps per iteration ([`GailConfig::disc_updates`]).
pub const DISC_UPDATES: Count = Count::new(1, 10_000);
/// Capacity of the replay buffer of policy samples ([`GailConfig::replay_capacity`]).
pub const REPLAY_CAPACITY: Count = Count::new(1, 1_000_000);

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
        limits::positive("gail.disc_lr (--disc-lr)", self.disc_lr)?;
        DISC_BATCH_SIZE.check_usize("gail.disc_batch_size (--disc-batch)", self.disc_batch_size)?;
        DISC_UPDATES.check_usize("gail.disc_updates (--disc-updates)", self.disc_updates)?;
        REPLAY_CAPACITY.check_usize(
            "gail.replay_capacity (--replay-capacity)",
            self.replay_capacity,
        )?;
        check_hidden("gail.disc_hidden", &self.disc_hidden)?;
        limits::non_negative("gail.grad_penalty (--grad-penalty)", self.grad_penalty)?;
        limits::non_negative(
            "gail.grad_penalty_target (--grad-penalty-target)",
            self.grad_penalty_target,
        )?;
        if self.disc == DiscKind::Attention && self.grad_penalty > 0.0 {
            return bad(
                "grad_penalty",
                "the gradient penalty is implemented for the MLP discriminator only",
            );
        }
        if self.absorbing && self.ppo.gamma >= 1.0 {
            return bad(
                "absorbing",
                "an absorbing state's value r / (1 - gamma) needs ppo.gamma below 1",
            );
        }
        if self.disc == DiscKind::Attention && self.spectral_norm {
            return bad(
                "spectral_norm (--spectral-norm)",
                "spectral normalization is implemented for the MLP discriminator only",
            );
        }
        if self.disc == DiscKind::Attention && self.absorbing {
            return bad(
                "absorbing",
                "absorbing states are implemented for the MLP discriminator only",
            );
        }
        if self.disc == DiscKind::Airl {
            self.validate_airl()?;
        }
        if self.disc == DiscKind::Attention {
            HISTORY.check_usize("gail.history (--history)", self.history)?;
            ATTN_DIM.check_usize("gail.attn_dim", self.attn_dim)?;
        }
        if self.disc != DiscKind::Attention && self.history != 0 {
            return bad(
                "history",
                "only the attention discriminator uses a history (--disc attention)",
            );
        }
        Ok(())
    }

    /// The options AIRL's discriminator does not implement (yet), refused by name.
    fn validate_airl(&self) -> Result<()> {
        let refuse = |f: &str, what: &str| {
            Err(Error::Config(format!(
                "gail.{f}: {what} is not implemented for the AIRL discriminator (--disc airl)"
            )))
        };
        if self.state_norm.enabled() {
            return refuse("state_norm (--state-norm)", "the state normalization");
        }
        if self.grad_penalty > 0.0 {
            return refuse("grad_penalty (--grad-penalty)", "the gradient penalty");
        }
        if self.spectral_norm {
            return refuse("spectral_norm (--spectral-norm)", "spectral normalization");
        }
        Ok(())
    }
}
