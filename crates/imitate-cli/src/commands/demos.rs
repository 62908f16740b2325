//! `imitate demos`: records expert demonstrations into a `.npz` file.

use anyhow::{Context, Result};
use imitate_experiments::pipeline;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Directory of the expert policy.
    #[arg(long)]
    expert: PathBuf,
    #[arg(long, default_value_t = 50, help = format!(
        "Number of episodes, {} to {}", imitate::eval::EPISODES.min, imitate::eval::EPISODES.max))]
    episodes: usize,
    /// Seed of the first episode (episode k uses seed + k).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output .npz file.
    #[arg(long)]
    out: PathBuf,
    /// Sample the expert's actions instead of taking the most probable.
    #[arg(long)]
    stochastic: bool,
    /// Overwrite an existing file.
    #[arg(long)]
    force: bool,
}

/// Runs `imitate demos`.
pub fn run(a: Args) -> Result<()> {
    let d = pipeline::record_demos(&a.expert, a.episodes, a.seed, a.stochastic, &a.out, a.force)
        .with_context(|| format!("recording demonstrations from {}", a.expert.display()))?;
    println!(
        "{} episodes ({} transitions) of {} written to {}: mean return {:.1} +- {:.1}",
        d.meta.episodes,
        d.len(),
        d.meta.env_id,
        a.out.display(),
        d.meta.expert_return,
        d.meta.expert_return_std
    );
    Ok(())
}
