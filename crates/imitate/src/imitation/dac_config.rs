//! DAC's hyperparameters: the SAC learner's and the discriminator's, as `config.json` holds
//! them.

use super::adversarial::RewardForm;
use super::gail_config::{DISC_BATCH_SIZE, DISC_UPDATES};
use super::residual_state_norm::NormMode;
use crate::limits::{self, Count};
use crate::nn::{check_hidden, Activation};
use crate::rl::SacConfig;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// DAC's hyperparameters (defaults: Kostrikov et al. 2019's choices where the paper gives them:
/// the gradient penalty of weight 10, absorbing states, the `logit` reward; SAC's are
/// CleanRL's, as for the experts).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DacConfig {
    /// The SAC learner.
    pub sac: SacConfig,
    /// Hidden widths of the discriminator.
    pub disc_hidden: Vec<usize>,
    /// Hidden non-linearity of the discriminator.
    pub disc_activation: Activation,
    /// Adam learning rate of the discriminator.
    pub disc_lr: f64,
    /// Policy pairs from the replay buffer (and as many expert pairs) per discriminator step.
    pub disc_batch_size: usize,
    /// Discriminator steps after every `disc_every` environment steps, once learning started.
    pub disc_updates: usize,
    /// Environment steps between discriminator updates.
    pub disc_every: u64,
    /// How the discriminator's logits become rewards.
    pub reward: RewardForm,
    /// Weight of the gradient penalty at points between policy and expert pairs (0: none).
    pub grad_penalty: f64,
    /// The input-gradient norm the penalty pulls towards.
    pub grad_penalty_target: f64,
    /// Spectral normalization of the discriminator's every layer (off, and in older files).
    #[serde(default)]
    pub spectral_norm: bool,
    /// Terminal transitions lead to an absorbing state that the discriminator scores.
    pub absorbing: bool,
    /// Normalization of the discriminator's states with the demonstrations' statistics, fixed
    /// for the run and without the residual connection (the observation normalization of
    /// Orsini et al. 2021); `none` (the default, and in older files) feeds raw states. SAC's
    /// networks see raw states either way.
    #[serde(default = "no_state_norm")]
    pub state_norm: NormMode,
}

fn no_state_norm() -> NormMode {
    NormMode::None
}

impl Default for DacConfig {
    fn default() -> Self {
        Self {
            sac: SacConfig::default(),
            // Ho & Ermon's discriminator size (two tanh layers of 100).
            disc_hidden: vec![100, 100],
            disc_activation: Activation::Tanh,
            disc_lr: 1e-3,
            disc_batch_size: 256,
            disc_updates: 1,
            disc_every: 1,
            reward: RewardForm::Logit,
            grad_penalty: 10.0,
            grad_penalty_target: 1.0,
            spectral_norm: false,
            absorbing: true,
            state_norm: NormMode::None,
        }
    }
}

/// Environment steps between discriminator updates ([`DacConfig::disc_every`]).
pub const DISC_EVERY: Count = Count::new(1, 1_000_000);

impl DacConfig {
    /// Checks every value, naming the first bad one with its flag.
    pub fn validate(&self) -> Result<()> {
        self.sac.validate()?;
        limits::positive("dac.disc_lr (--disc-lr)", self.disc_lr)?;
        DISC_BATCH_SIZE.check_usize("dac.disc_batch_size (--disc-batch)", self.disc_batch_size)?;
        DISC_UPDATES.check_usize("dac.disc_updates (--disc-updates)", self.disc_updates)?;
        DISC_EVERY.check("dac.disc_every (--disc-every)", self.disc_every)?;
        check_hidden("dac.disc_hidden", &self.disc_hidden)?;
        limits::non_negative("dac.grad_penalty (--grad-penalty)", self.grad_penalty)?;
        limits::non_negative(
            "dac.grad_penalty_target (--grad-penalty-target)",
            self.grad_penalty_target,
        )?;
        if self.absorbing && self.sac.gamma >= 1.0 {
            return Err(Error::Config(
                "dac.absorbing: an absorbing state's value r / (1 - gamma) needs sac.gamma below 1"
                    .into(),
            ));
        }
        Ok(())
    }
}
