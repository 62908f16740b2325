//! The divergence guard's flags, shared by the commands that train (`train`, `expert`): bounds
//! on losses, weights and learned rewards beyond which training stops
//! ([`imitate::divergence::DivergenceGuard`]).

use anyhow::{bail, Result};
use imitate::divergence::DivergenceGuard;

/// A flag's help with its default, read from [`DivergenceGuard::DEFAULT`].
fn help(what: &str, default: f64) -> String {
    format!("{what}; training stops with an error above it [default: {default:e}]")
}

/// A bound: a positive finite number.
fn positive(s: &str) -> std::result::Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v > 0.0 && v.is_finite() => Ok(v),
        _ => Err("expected a positive finite number (such as 1e14)".into()),
    }
}

#[derive(clap::Args)]
pub struct DivergenceArgs {
    #[arg(long, value_parser = positive, help = help(
        "Bound on the magnitude of every loss", DivergenceGuard::DEFAULT.max_loss))]
    max_loss: Option<f64>,
    #[arg(long, value_parser = positive, help = help(
        "Bound on the largest magnitude of a trained weight",
        DivergenceGuard::DEFAULT.max_abs_weight,
    ))]
    max_abs_weight: Option<f64>,
    #[arg(long, value_parser = positive, help = help(
        "Bound on the largest magnitude of a learned (discriminator) reward; adversarial methods",
        DivergenceGuard::DEFAULT.max_abs_reward,
    ))]
    max_abs_reward: Option<f64>,
}

impl DivergenceArgs {
    /// The guard: the defaults with the flags given applied. `learns_reward` says whether the
    /// method learns its reward; `--max-abs-reward` is refused where it does not, saying `why`.
    pub fn guard(&self, learns_reward: bool, why: &str) -> Result<DivergenceGuard> {
        if self.max_abs_reward.is_some() && !learns_reward {
            bail!("--max-abs-reward bounds the rewards a discriminator learns: {why}");
        }
        let d = DivergenceGuard::DEFAULT;
        Ok(DivergenceGuard {
            max_loss: self.max_loss.unwrap_or(d.max_loss),
            max_abs_weight: self.max_abs_weight.unwrap_or(d.max_abs_weight),
            max_abs_reward: self.max_abs_reward.unwrap_or(d.max_abs_reward),
        })
    }
}
