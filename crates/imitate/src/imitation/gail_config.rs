//! GAIL's hyperparameters: the PPO learner's, the discriminator's, the replay buffer's and the
//! state normalization's, as `config.json` holds them (the adversarial base reads all but `ppo`).

use super::discriminator::DiscKind;
use super::residual_state_norm::StateNormConfig;
use crate::nn::Activation;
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
