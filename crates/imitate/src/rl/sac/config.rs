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
    /// Each step's entropy bonus is `alpha (-log pi - H)` (`alpha` the current temperature,
    /// `H` the target entropy) instead of `-alpha log pi`: the Lagrangian of SAC's
    /// entropy-constrained objective, from which the tuned temperature comes (Haarnoja et al.
    /// 2018, "Soft Actor-Critic Algorithms and Applications", automating entropy adjustment).
    /// The two differ by a constant `-alpha H` a step, which drops out of the policy only
    /// where episodes never end: where the target entropy is negative (a box: `-dim(A)`) and
    /// the rewards small (SQIL's 0 and 1), it is a cost of every step survived, and ending an
    /// episode saves it; with this, a policy at its target entropy pays nothing and ending
    /// neither escapes a cost nor forfeits a bonus. The term goes into the next state's soft
    /// value (a terminal transition's target, which has none, is its reward), so the values
    /// stay those of the rewards and do not move with `alpha`. Off (Gymnasium's convention,
    /// CleanRL's and SB3's) by default; a configuration saved before the field existed reads
    /// as off.
    #[serde(default)]
    pub soft_terminal: bool,
    /// `[low, high]` into which the target networks' estimate `min_k Q'_k(s', a')` is clamped
    /// before it enters a TD target; `None` (the default, and what a configuration saved
    /// before the field existed reads as) clamps nothing. A discounted sum of rewards in
    /// `[r_min, r_max]` lies in `[r_min, r_max] / (1 - gamma)`, so a bound there keeps the
    /// Q-networks' extrapolation error from compounding through the bootstrap past any value a
    /// policy can have: SQIL's rewards of 0 and 1 at `gamma` 0.99 give `[0, 100]`, which holds
    /// the soft values too where `soft_terminal` is on and the policy keeps its target entropy.
    #[serde(default)]
    pub value_bounds: Option<[f64; 2]>,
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
            soft_terminal: false,
            value_bounds: None,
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

    /// The largest entropy a policy on `space` can have, the uniform distribution's:
    /// `sum ln(high - low)` for a box, `ln(n)` for `n` discrete actions.
    pub fn max_entropy(space: &imitate_envs::Space) -> f64 {
        match space {
            imitate_envs::Space::Box { low, high } => low
                .iter()
                .zip(high)
                .map(|(l, h)| ((h - l) as f64).ln())
                .sum(),
            imitate_envs::Space::Discrete { n } => (*n as f64).ln(),
        }
    }

    /// Refuses a tuned temperature whose target entropy no policy on `space` reaches (the
    /// temperature would grow without bound).
    pub fn check_target_entropy(&self, space: &imitate_envs::Space) -> Result<()> {
        let (target, max) = (self.target_entropy_for(space), Self::max_entropy(space));
        if self.autotune && target >= max {
            return Err(Error::Config(format!(
                "sac.target_entropy (--target-entropy): {target} is not below {max:.4}, the \
                 uniform policy's entropy on this action space, the largest any policy has; the \
                 tuned temperature would grow without bound"
            )));
        }
        Ok(())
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
        if self.soft_terminal && !(self.autotune && self.gamma < 1.0) {
            return bad(
                "soft_terminal",
                "needs a tuned temperature (autotune), which holds the target entropy it \
                 assumes, and gamma below 1",
            );
        }
        if let Some([low, high]) = self.value_bounds {
            limits::finite("sac.value_bounds", low)?;
            limits::finite("sac.value_bounds", high)?;
            if low >= high {
                return bad(
                    "value_bounds",
                    &format!("[{low}, {high}]: low must be below high"),
                );
            }
        }
        check_hidden("sac.hidden", &self.hidden)
    }

    /// [`SacConfig::value_bounds`] as the `f32` pair a TD target clamps into: unbounded when
    /// unset.
    pub(super) fn value_clamp(&self) -> (f32, f32) {
        match self.value_bounds {
            Some([low, high]) => (low as f32, high as f32),
            None => (f32::NEG_INFINITY, f32::INFINITY),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use imitate_envs::Space;

    /// Humanoid's box of side 0.8 in 17 dimensions: `17 ln 0.8`; 4 discrete actions: `ln 4`.
    #[test]
    fn the_largest_entropy_is_the_uniform_policys() {
        let humanoid = Space::Box {
            low: vec![-0.4; 17],
            high: vec![0.4; 17],
        };
        let h = SacConfig::max_entropy(&humanoid);
        assert!((h - 17.0 * 0.8f64.ln()).abs() < 1e-5, "{h}");
        let h = SacConfig::max_entropy(&Space::Discrete { n: 4 });
        assert!((h - 4f64.ln()).abs() < 1e-12, "{h}");
    }

    /// A tuned temperature aiming at or above the largest entropy is refused, a fixed one not;
    /// the default targets pass.
    #[test]
    fn an_unreachable_target_entropy_is_refused() {
        let box2 = Space::Box {
            low: vec![-1.0; 2],
            high: vec![1.0; 2],
        };
        let at = |t: Option<f64>, autotune: bool, space: &Space| {
            let c = SacConfig {
                target_entropy: t,
                autotune,
                ..SacConfig::default()
            };
            c.check_target_entropy(space)
        };
        let err = at(Some(1.5), true, &box2).expect_err("above 2 ln 2");
        assert!(err.to_string().contains("sac.target_entropy"), "{err}");
        assert!(err.to_string().contains("1.3863"), "{err}");
        assert!(at(Some(1.38), true, &box2).is_ok());
        assert!(
            at(Some(1.5), false, &box2).is_ok(),
            "a fixed temperature aims at nothing"
        );
        assert!(at(None, true, &box2).is_ok());
        assert!(at(None, true, &Space::Discrete { n: 2 }).is_ok());
        assert!(at(Some(1.0), true, &Space::Discrete { n: 2 }).is_err());
    }

    /// `soft_terminal` needs the tuned temperature and a discount below 1.
    #[test]
    fn soft_terminal_needs_autotune_and_a_discount() {
        let c = |autotune: bool, gamma: f64| SacConfig {
            soft_terminal: true,
            autotune,
            gamma,
            ..SacConfig::default()
        };
        assert!(c(true, 0.99).validate().is_ok());
        for bad in [c(false, 0.99), c(true, 1.0)] {
            let err = bad.validate().expect_err("refused");
            assert!(err.to_string().contains("sac.soft_terminal"), "{err}");
        }
    }

    /// Value bounds must be finite with `low` below `high`; unset, they clamp nothing.
    #[test]
    fn value_bounds_must_be_finite_and_ordered() {
        let c = |b: [f64; 2]| SacConfig {
            value_bounds: Some(b),
            ..SacConfig::default()
        };
        assert!(c([0.0, 100.0]).validate().is_ok());
        assert_eq!(c([0.0, 100.0]).value_clamp(), (0.0, 100.0));
        for bad in [
            [1.0, 1.0],
            [100.0, 0.0],
            [f64::NAN, 1.0],
            [0.0, f64::INFINITY],
        ] {
            let err = c(bad).validate().expect_err("refused");
            assert!(
                err.to_string().contains("sac.value_bounds"),
                "{bad:?}: {err}"
            );
        }
        let (low, high) = SacConfig::default().value_clamp();
        assert_eq!((low, high), (f32::NEG_INFINITY, f32::INFINITY));
        assert_eq!(1e30f32.clamp(low, high), 1e30);
    }
}
