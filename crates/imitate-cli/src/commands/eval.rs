//! `imitate eval`: evaluates a saved policy and prints its normalized score.

use anyhow::{bail, Context, Result};
use imitate_experiments::pipeline;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Policy directory (an expert, BC or GAIL run).
    #[arg(long)]
    policy: PathBuf,
    /// Number of episodes.
    #[arg(long, default_value_t = 100)]
    episodes: usize,
    /// Seed of the first episode.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Sample actions instead of taking the most probable.
    #[arg(long)]
    stochastic: bool,
    /// The expert's return (default: from the policy's metadata, i.e. the demonstrations).
    #[arg(long)]
    expert_return: Option<f64>,
    /// Episodes of the random baseline (at least 100; cached).
    #[arg(long, default_value_t = 100)]
    random_episodes: usize,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// Runs `imitate eval`.
pub fn run(a: Args) -> Result<()> {
    if a.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let r = pipeline::evaluate_policy(
        &a.policy,
        a.episodes,
        a.seed,
        !a.stochastic,
        a.expert_return,
        a.random_episodes,
    )
    .with_context(|| format!("evaluating {}", a.policy.display()))?;
    if a.json {
        println!("{}", serde_json::to_string(&r)?);
    } else {
        println!(
        "{} ({}) on {}: {:.1} +- {:.1} over {} episodes; expert {:.1}, random {:.1}; normalized score {:.3}",
        r.policy.display(),
        r.algo,
        r.env,
        r.mean_return,
        r.std_return,
        r.episodes,
        r.expert_return,
        r.random_return,
        r.normalized_score
    );
    }
    Ok(())
}
