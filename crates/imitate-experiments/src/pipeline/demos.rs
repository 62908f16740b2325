//! `imitate demos`: records expert demonstrations; and loading them for an environment.

use crate::{Error, Result};
use imitate::eval;
use imitate::imitation::Demonstrations;
use imitate::policy::Actor;
use std::path::Path;

/// Records `episodes` episodes of the policy in `expert` (greedy unless `stochastic`),
/// episode `k` seeded with `seed + k`, and writes them to `out` (refusing to overwrite unless
/// `force`). `episodes` must lie in [`eval::EPISODES`]. The expert acts on the reproducible
/// kernels, so the file is the same on every CPU ([`Demonstrations::record`]).
pub fn record_demos(
    expert: &Path,
    episodes: usize,
    seed: u64,
    stochastic: bool,
    out: &Path,
    force: bool,
) -> Result<Demonstrations> {
    eval::EPISODES.check_usize("--episodes", episodes)?;
    if out.exists() && !force {
        return Err(Error::Config(format!(
            "{} already exists; pass --force to overwrite it",
            out.display()
        )));
    }
    let (actor, meta) = Actor::load(expert)?;
    let expert_dir = Some(expert.to_path_buf());
    let demos = Demonstrations::record(
        &actor,
        &meta.env_id,
        episodes,
        seed,
        !stochastic,
        expert_dir,
    )?;
    demos.save(out)?;
    Ok(demos)
}

/// Loads demonstrations for `env_id` and checks them against the environment's spaces.
pub fn load_demos_for(path: &Path, env_id: &str) -> Result<Demonstrations> {
    let env = imitate_envs::make(env_id)?;
    let demos = Demonstrations::load(path, Some(env_id))?;
    demos.check_env(env.observation_space().flat_dim(), env.action_space(), path)?;
    Ok(demos)
}
