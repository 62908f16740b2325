//! SAC's hyperparameters, with their checks.

use crate::limits::{self, Count};
use crate::nn::check_hidden;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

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
    /// Target entropy; `None` means `-dim(A)` for a box, and
    /// [`DISCRETE_TARGET_ENTROPY_SCALE`]` * ln(n)` for `n` discrete actions.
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

/// Replay capacity in transitions ([`SacConfig::buffer_size`]; the default is 10^6).
pub const BUFFER_SIZE: Count = Count::new(1, 10_000_000);
/// Minibatch size of a gradient step ([`SacConfig::batch_size`]).
pub const BATCH_SIZE: Count = Count::new(1, 65_536);
/// Environment steps per iteration ([`SacConfig::steps_per_iteration`]).
pub const STEPS_PER_ITERATION: Count = Count::new(1, 1_000_000);
/// Steps between delayed policy and target updates ([`SacConfig::policy_frequency`],
/// [`SacConfig::target_network_frequency`]).
pub const FREQUENCY: Count = Count::new(1, 1_000);

/// The fraction of the uniform policy's entropy `ln(n)` that discrete SAC's temperature aims
/// at by default (CleanRL's `sac_atari.py`, `target_entropy_scale`; Christodoulou 2019 used
/// 0.98).
pub const DISCRETE_TARGET_ENTROPY_SCALE: f64 = 0.89;

impl SacConfig {
    /// The entropy the temperature aims at on `space`: `target_entropy` if set, else the
    /// default of its kind.
    pub fn target_entropy_for(&self, space: &imitate_envs::Space) -> f64 {
        self.target_entropy.unwrap_or_else(|| match space {
            imitate_envs::Space::Box { low, .. } => -(low.len() as f64),
            imitate_envs::Space::Discrete { n } => DISCRETE_TARGET_ENTROPY_SCALE * (*n as f64).ln(),
        })
    }

    /// Checks every value, naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        let bad = |f: &str, why: &str| Err(Error::Config(format!("sac.{f}: {why}")));
        BUFFER_SIZE.check_usize("sac.buffer_size", self.buffer_size)?;
        BATCH_SIZE.check_usize("sac.batch_size", self.batch_size)?;
        STEPS_PER_ITERATION.check_usize("sac.steps_per_iteration", self.steps_per_iteration)?;
        FREQUENCY.check("sac.policy_frequency", self.policy_frequency)?;
        FREQUENCY.check(
            "sac.target_network_frequency",
            self.target_network_frequency,
        )?;
        if !(0.0..=1.0).contains(&self.gamma) {
            return bad("gamma", "must be in [0, 1]");
        }
        if !(self.tau > 0.0 && self.tau <= 1.0) {
            return bad("tau", "must be in (0, 1]");
        }
        limits::positive("sac.policy_lr", self.policy_lr)?;
        limits::positive("sac.q_lr", self.q_lr)?;
        limits::positive("sac.alpha", self.alpha)?;
        if let Some(t) = self.target_entropy {
            limits::finite("sac.target_entropy", t)?;
        }
        check_hidden("sac.hidden", &self.hidden)
    }
}
