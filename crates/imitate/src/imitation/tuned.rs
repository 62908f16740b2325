//! Tuned discriminator settings per task (`imitate train --disc-preset tuned`; with the learner's
//! entropy bonus where the sweep changed it), each chosen by a
//! sweep whose runs are committed under `results/sweeps/` (`scripts/sweep_tuned_gail.sh`), on
//! seeds that no reported run uses. The paper's settings stay every method's default; a task
//! without a sweep has no tuned preset (asking for one is an error, not a guess).

use super::adversarial::RewardForm;
use super::gail_config::GailConfig;
use crate::{Error, Result};

/// The discriminator settings a sweep chose for one task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TunedDisc {
    /// The Gymnasium id the sweep ran on.
    pub task: &'static str,
    /// `gail.reward`.
    pub reward: RewardForm,
    /// `gail.disc_updates`.
    pub disc_updates: usize,
    /// `gail.grad_penalty`.
    pub grad_penalty: f64,
    /// `gail.absorbing`.
    pub absorbing: bool,
    /// `gail.ppo.ent_coef`, the learner's entropy bonus, where the sweep changed it (`None`:
    /// the method's, from its PPO preset).
    pub ent_coef: Option<f64>,
    /// Where the sweep's runs and summary are, from the repository's root.
    pub sweep: &'static str,
}

/// Every tuned preset. Among configurations tied at the best score, the one nearest the
/// paper's settings.
pub const TUNED: &[TunedDisc] = &[
    // 200k steps, seeds 100-101: 16 of the 24 configurations score 1.000 on both, the paper's
    // settings among them, so they stay.
    TunedDisc {
        task: "CartPole-v1",
        reward: RewardForm::MinusLogD,
        disc_updates: 1,
        grad_penalty: 0.0,
        absorbing: false,
        ent_coef: None,
        sweep: "results/sweeps/CartPole-v1/stage1-200k",
    },
    // Stage 2 (2M steps, seeds 100-101) chose 32 updates (0.975 and 0.994; every 8-update
    // configuration <= 0.529, the paper's 1 update 0.085 in stage 1); stage 3 (2M steps, seeds
    // 100-104) found 32 failing on two of five seeds (0.752 [0.537, 0.967]) and 64 not (0.980
    // [0.964, 0.994]), with spectral normalization 0.27-0.29 at either.
    TunedDisc {
        task: "LunarLander-v3",
        reward: RewardForm::LogOneMinusD,
        disc_updates: 64,
        grad_penalty: 0.0,
        absorbing: false,
        ent_coef: None,
        sweep: "results/sweeps/LunarLander-v3/stage3-2M",
    },
    // Stage 1 (1M steps, seed 100): the logit reward with 1 update best; stage 2 (5M steps,
    // seeds 100-101): with the entropy bonus 0.01, 0.762 against 0.351 without it (the
    // policy's entropy collapses while the discriminator is right 95-99% of the time).
    TunedDisc {
        task: "HalfCheetah-v5",
        reward: RewardForm::Logit,
        disc_updates: 1,
        grad_penalty: 0.0,
        absorbing: false,
        ent_coef: Some(0.01),
        sweep: "results/sweeps/HalfCheetah-v5/stage2-5M",
    },
];

/// The tuned preset of `task`, or an error naming the tasks that have one.
pub fn for_task(task: &str) -> Result<&'static TunedDisc> {
    TUNED.iter().find(|t| t.task == task).ok_or_else(|| {
        let have: Vec<&str> = TUNED.iter().map(|t| t.task).collect();
        Error::Config(format!(
            "no tuned discriminator preset for {task}: a sweep chose one for {} only \
             (scripts/sweep_tuned_gail.sh makes one)",
            have.join(", ")
        ))
    })
}

impl TunedDisc {
    /// `g` with this preset's settings (everything else, the rest of the learner's included,
    /// unchanged).
    pub fn apply(&self, mut g: GailConfig) -> GailConfig {
        g.ppo.ent_coef = self.ent_coef.unwrap_or(g.ppo.ent_coef);
        GailConfig {
            reward: self.reward,
            disc_updates: self.disc_updates,
            grad_penalty: self.grad_penalty,
            absorbing: self.absorbing,
            ..g
        }
    }
}
