//! `imitate train --algo dagger`'s flags: the expert that labels and DAgger's schedule, each
//! overriding one field of [`DaggerConfig::default`].

use anyhow::{bail, Context, Result};
use imitate::imitation::dagger::{BetaSchedule, DaggerConfig};
use imitate::imitation::Method;
use std::path::PathBuf;

/// A flag's help with its default from [`DaggerConfig::default`].
fn default(what: &str, value: impl std::fmt::Display) -> String {
    format!("{what} [default: {value}]")
}

/// The default linear schedule's rounds.
fn default_rampdown() -> usize {
    match DaggerConfig::default().beta {
        BetaSchedule::Linear { rampdown_rounds } => rampdown_rounds,
        BetaSchedule::Exponential { .. } => 0,
    }
}

#[derive(clap::Args)]
pub struct DaggerArgs {
    /// DAgger: the saved policy (a directory, e.g. experts/CartPole-v1) that labels every state
    /// with its greedy action.
    #[arg(long, value_name = "DIR")]
    expert: Option<PathBuf>,
    #[arg(long, help = default(
        "DAgger: rounds after round 0 (BC on the demonstrations); the budget is rounds x \
         --round-steps environment steps (--steps is not used); with --resume, the new budget",
        DaggerConfig::default().rounds,
    ))]
    rounds: Option<usize>,
    #[arg(long, help = default(
        "DAgger: environment steps rolled out per round", DaggerConfig::default().round_steps))]
    round_steps: Option<usize>,
    #[arg(long, conflicts_with = "beta_decay", help = default(
        "DAgger: the expert acts with probability beta_i = max(0, 1 - i / N) in round i",
        default_rampdown(),
    ))]
    beta_rampdown: Option<usize>,
    /// DAgger: beta_i = P^i instead of the linear schedule.
    #[arg(long, value_name = "P")]
    beta_decay: Option<f64>,
    #[arg(long, help = default(
        "DAgger: greedy evaluation episodes of the learner after each round (0: none)",
        DaggerConfig::default().eval_episodes,
    ))]
    round_eval_episodes: Option<usize>,
}

impl DaggerArgs {
    /// Whether any flag was given.
    fn any(&self) -> bool {
        self.expert.is_some()
            || self.rounds.is_some()
            || self.round_steps.is_some()
            || self.beta_rampdown.is_some()
            || self.beta_decay.is_some()
            || self.round_eval_episodes.is_some()
    }

    /// The expert directory given.
    pub fn expert(&self) -> Option<PathBuf> {
        self.expert.clone()
    }

    /// `--rounds`, the budget of a resumed DAgger run.
    pub fn rounds(&self) -> Option<usize> {
        self.rounds
    }

    /// DAgger's configuration for `algo = dagger` (none for any other method, which takes none
    /// of these flags).
    pub fn config(&self, algo: Method) -> Result<Option<DaggerConfig>> {
        if algo != Method::Dagger {
            if self.any() {
                bail!("--expert, --rounds, --round-steps, --beta-* and --round-eval-episodes are for --algo dagger");
            }
            return Ok(None);
        }
        let mut d = DaggerConfig::default();
        d.rounds = self.rounds.unwrap_or(d.rounds);
        d.round_steps = self.round_steps.unwrap_or(d.round_steps);
        d.eval_episodes = self.round_eval_episodes.unwrap_or(d.eval_episodes);
        if let Some(rampdown_rounds) = self.beta_rampdown {
            d.beta = BetaSchedule::Linear { rampdown_rounds };
        }
        if let Some(decay) = self.beta_decay {
            d.beta = BetaSchedule::Exponential { decay };
        }
        d.validate().context("invalid DAgger flags")?;
        Ok(Some(d))
    }
}
