//! `imitate expert`: trains a PPO or SAC expert on the environment's reward, resumably, or PPO
//! on a reward AIRL learned (`--reward RUN`).

use super::divergence::DivergenceArgs;
use super::output::{
    bar, given_flags, out_dir, output_mode, print_outcome, resume_overrides, ticker, OutputArgs,
};
use anyhow::{bail, Context, Result};
use clap::ArgMatches;
use imitate::eval::EPISODES;
use imitate::imitation::learned_reward::RewardTerms;
use imitate::rl::{PpoPreset, SacConfig};
use imitate::trainer::STEP_BUDGET;
use imitate_experiments::pipeline::{self, ExpertConfig, RewardSource, EXPERT_STEPS};
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum ExpertAlgo {
    /// Proximal policy optimisation.
    Ppo,
    /// Soft actor-critic (CleanRL's settings).
    Sac,
}

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// Gymnasium environment id.
    #[arg(long, default_value = "CartPole-v1")]
    env: String,
    /// Learner: PPO, or SAC (the MuJoCo experts; discrete SAC on a discrete action space).
    #[arg(long, value_enum, default_value = "ppo")]
    algo: ExpertAlgo,
    /// Output directory (policy, config, metrics, checkpoint).
    #[arg(long)]
    out: Option<PathBuf>,
    #[arg(long, help = format!(
        "Environment-step budget, {} to {} [default: {EXPERT_STEPS}]; 0 is refused. With \
         --resume it replaces the saved budget (larger: train on; smaller than what is done: \
         stop there); without, the saved one holds", STEP_BUDGET.min, STEP_BUDGET.max))]
    steps: Option<u64>,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// PPO hyperparameters (with --algo ppo).
    #[arg(long, value_enum, default_value = "default")]
    preset: PpoPreset,
    /// PPO: normalise observations with running statistics (saved with the policy); alone it
    /// means `true`, `--normalize-obs false` turns off a preset's [default: the --preset's].
    #[arg(long, num_args = 0..=1, default_missing_value = "true")]
    normalize_obs: Option<bool>,
    /// PPO: the entropy bonus coefficient, 0 or more [default: the --preset's].
    #[arg(long)]
    ent_coef: Option<f64>,
    /// Learn from the reward an AIRL run learned (its directory, with `reward.json`) instead of
    /// the environment's, which is still what is logged and evaluated (PPO only).
    #[arg(long)]
    reward: Option<PathBuf>,
    /// With --reward: `base`, AIRL's recovered reward g, or `shaped`, f = g + gamma h(s') - h(s).
    #[arg(long, value_enum, requires = "reward")]
    reward_terms: Option<RewardTerms>,
    #[arg(long, default_value_t = 50, help = format!(
        "Episodes of the final evaluation, {} to {} (may change at --resume)",
        EPISODES.min, EPISODES.max))]
    eval_episodes: usize,
    #[command(flatten)]
    divergence: DivergenceArgs,
    #[command(flatten)]
    output: OutputArgs,
}

/// Runs `imitate expert`; `m` is its matches (a resumed run refuses the flags that would
/// change its training).
pub fn run(a: Args, m: &ArgMatches) -> Result<()> {
    let dir = out_dir(&a.out, &a.output)?;
    if a.output.resume.is_some() {
        return resume(&a, m, &dir);
    }
    let steps = a.steps.unwrap_or(EXPERT_STEPS);
    let mut config = match a.algo {
        ExpertAlgo::Ppo => {
            let mut ppo = a.preset.config();
            ppo.normalize_obs = a.normalize_obs.unwrap_or(ppo.normalize_obs);
            ppo.ent_coef = a.ent_coef.unwrap_or(ppo.ent_coef);
            ExpertConfig::ppo(&a.env, a.seed, steps, ppo)
        }
        ExpertAlgo::Sac => {
            if a.normalize_obs.is_some() {
                bail!("--normalize-obs is a PPO option; SAC learns from raw observations");
            }
            if a.ent_coef.is_some() {
                bail!("--ent-coef is a PPO option; SAC tunes its temperature");
            }
            ExpertConfig::sac(&a.env, a.seed, steps, SacConfig::default())
        }
    };
    config.reward = a.reward.clone().map(|run| RewardSource {
        run,
        terms: a.reward_terms.unwrap_or_default(),
    });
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

/// `imitate expert --resume`: the saved run continues, to `--steps` if given, with the
/// evaluation settings given.
fn resume(a: &Args, m: &ArgMatches, dir: &Path) -> Result<()> {
    let given = given_flags::<Args>(m);
    let overrides = resume_overrides(&given, &["steps"], a.eval_episodes, &a.output, dir)?;
    let pb = bar("expert (resumed)");
    let out = pipeline::resume_expert(dir, a.steps, overrides, &mut ticker(&pb, "return"))
        .with_context(|| format!("resuming the expert in {}", dir.display()))?;
    pb.finish_and_clear();
    print_outcome("expert", &out);
    Ok(())
}
