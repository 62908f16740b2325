//! `imitate eval`: evaluates a saved policy and prints its normalized score.

use anyhow::{Context, Result};
use imitate::eval::EPISODES;
use imitate_experiments::pipeline::{self, evaluate::RANDOM_EPISODES};
use std::path::PathBuf;

#[derive(clap::Args)]
// A negative `--expert-return` is a value, not a flag.
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// Policy directory (an expert, BC or GAIL run).
    #[arg(long)]
    policy: PathBuf,
    #[arg(long, default_value_t = 100, help = format!(
        "Number of episodes, {} to {}", EPISODES.min, EPISODES.max))]
    episodes: usize,
    /// Seed of the first episode.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Sample actions instead of taking the most probable.
    #[arg(long)]
    stochastic: bool,
    /// The expert's return, a finite number (default: from the policy's metadata, i.e. the
    /// demonstrations).
    #[arg(long)]
    expert_return: Option<f64>,
    #[arg(long, default_value_t = RANDOM_EPISODES.min as usize, help = format!(
        "Episodes of the random baseline, {} to {} (fewer are refused: the score's zero needs a \
         stable figure); they start at seed {}, the reports' zero, whatever --seed is; cached",
        RANDOM_EPISODES.min, RANDOM_EPISODES.max, pipeline::FINAL_EVAL_SEED))]
    random_episodes: usize,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// Runs `imitate eval`.
pub fn run(a: Args) -> Result<()> {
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
