//! `imitate demos`: records expert demonstrations; and loading them for an environment.

use crate::{Error, Result};
use imitate::eval;
use imitate::imitation::Demonstrations;
use imitate::policy::Actor;
use std::path::Path;

/// Records `episodes` episodes of the policy in `expert` (greedy unless `stochastic`),
/// episode `k` seeded with `seed + k`, and writes them to `out` (refusing to overwrite unless
/// `force`). `episodes` must lie in [`eval::EPISODES`].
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
    let mut rng = rand::SeedableRng::seed_from_u64(seed ^ 0xde40);
    let eps = eval::run_episodes(&meta.env_id, episodes, seed, true, &mut |obs| {
        let r = if stochastic { Some(&mut rng) } else { None };
        Ok(actor.act(obs, r)?.0)
    })?;
    let demos = Demonstrations::from_episodes(
        &eps,
        &meta.env_id,
        actor.spec.obs_dim,
        actor.spec.action_space.clone(),
        seed,
        !stochastic,
        Some(expert.to_path_buf()),
    );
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
