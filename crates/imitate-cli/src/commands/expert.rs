//! `imitate expert`: trains a PPO or SAC expert on the environment's reward, resumably.

use super::divergence::DivergenceArgs;
use super::output::{bar, out_dir, output_mode, print_outcome, ticker, OutputArgs};
use anyhow::{bail, Context, Result};
use imitate::rl::{PpoPreset, SacConfig};
use imitate_experiments::pipeline::{self, ExpertConfig};
use std::path::PathBuf;

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum ExpertAlgo {
    /// Proximal policy optimisation.
    Ppo,
    /// Soft actor-critic (CleanRL's settings).
    Sac,
}

#[derive(clap::Args)]
pub struct Args {
    /// Gymnasium environment id.
    #[arg(long, default_value = "CartPole-v1")]
    env: String,
    /// Learner: PPO, or SAC (continuous actions; the MuJoCo experts).
    #[arg(long, value_enum, default_value = "ppo")]
    algo: ExpertAlgo,
    /// Output directory (policy, config, metrics, checkpoint).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Environment-step budget [default: 150000]. With --resume it replaces the saved budget
    /// (larger: train on; smaller than what is done: stop there); without, the saved one holds.
    #[arg(long)]
    steps: Option<u64>,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// PPO hyperparameters (with --algo ppo).
    #[arg(long, value_enum, default_value = "default")]
    preset: PpoPreset,
    /// PPO: normalise observations with running statistics (saved with the policy).
    #[arg(long)]
    normalize_obs: bool,
    /// Episodes of the final evaluation.
    #[arg(long, default_value_t = 50)]
    eval_episodes: usize,
    #[command(flatten)]
    divergence: DivergenceArgs,
    #[command(flatten)]
    output: OutputArgs,
}

/// Runs `imitate expert`.
pub fn run(a: Args) -> Result<()> {
    let dir = out_dir(&a.out, &a.output)?;
    // On resume, 0 keeps the saved budget.
    let steps = match (a.steps, a.output.resume.is_some()) {
        (Some(n), _) => n,
        (None, true) => 0,
        (None, false) => 150_000,
    };
    let mut config = match a.algo {
        ExpertAlgo::Ppo => {
            let mut ppo = a.preset.config();
            ppo.normalize_obs |= a.normalize_obs;
            ExpertConfig::ppo(&a.env, a.seed, steps, ppo)
        }
        ExpertAlgo::Sac => {
            if a.normalize_obs {
                bail!("--normalize-obs is a PPO option; SAC learns from raw observations");
            }
            ExpertConfig::sac(&a.env, a.seed, steps, SacConfig::default())
        }
    };
    config.eval_episodes = a.eval_episodes;
    config.divergence = a
        .divergence
        .guard(false, "an expert learns the environment's")?;
    config.checkpoint_every = a.output.checkpoint_every;
    let pb = bar(&format!("expert ({})", config.algo().to_uppercase()));
    let out = pipeline::train_expert(
        config,
        &dir,
        output_mode(&a.output),
        &mut ticker(&pb, "return"),
    )
    .with_context(|| format!("training an expert in {}", dir.display()))?;
    pb.finish_and_clear();
    print_outcome("expert", &out);
    Ok(())
}
