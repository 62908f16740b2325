//! Generative adversarial imitation learning (Ho & Ermon, 2016) with a PPO learner, as in the
//! paper's Algorithm 1: the adversarial base ([`super::adversarial`]) over [`Ppo`], with GAIL's
//! reward `-log D(s, a)`, and the paper's two additions as options of [`GailConfig`]: residual
//! state normalization (`state_norm`) and the self-attention discriminator (`disc`, `history`).

pub use super::gail_config::{GailConfig, DEFAULT_HISTORY};

use super::adversarial::Adversarial;
use super::Demonstrations;
use crate::rl::Ppo;
use crate::Result;

/// GAIL with a PPO learner: the adversarial base over [`Ppo`].
pub type Gail = Adversarial<Ppo>;

impl Adversarial<Ppo> {
    /// A GAIL learner imitating `demos` on `config.ppo.n_envs` copies of `env_id`, seeded with
    /// `seed`, for a budget of `total_steps` environment steps.
    pub fn new(
        env_id: &str,
        demos: &Demonstrations,
        config: GailConfig,
        seed: u64,
        total_steps: u64,
    ) -> Result<Self> {
        config.validate()?;
        let ppo = Ppo::new(env_id, config.ppo.clone(), seed, total_steps)?;
        Self::with_generator(ppo, demos, config)
    }
}
