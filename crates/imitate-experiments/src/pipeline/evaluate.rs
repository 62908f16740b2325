//! `imitate eval`: a saved policy's return and normalized score.

use super::FINAL_EVAL_SEED;
use crate::{Error, Result};
use imitate::eval;
use imitate::limits::{self, Count};
use imitate::policy::Actor;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The answer of `imitate eval --json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EvalReport {
    /// Gymnasium id.
    pub env: String,
    /// Episodes run.
    pub episodes: usize,
    /// Seed of the first episode.
    pub seed: u64,
    /// Whether actions were greedy.
    pub deterministic: bool,
    /// Mean return.
    pub mean_return: f64,
    /// Standard deviation of returns.
    pub std_return: f64,
    /// Mean episode length.
    pub mean_length: f64,
    /// The expert's return (from the demonstrations' metadata, via the policy's).
    pub expert_return: f64,
    /// The uniform random policy's mean return: the task's zero ([`random_zero`]).
    pub random_return: f64,
    /// Episodes behind `random_return`.
    pub random_episodes: usize,
    /// Seed of the first of them: [`FINAL_EVAL_SEED`] whatever `seed` is (absent from reports
    /// written before it was recorded, whose baseline began at `seed`).
    #[serde(default)]
    pub random_seed: Option<u64>,
    /// `(mean - random) / (expert - random)`.
    pub normalized_score: f64,
    /// The policy directory.
    pub policy: PathBuf,
    /// How the policy was trained.
    pub algo: String,
    /// The return of each episode, in episode order (episode `k` reset with `seed + k`).
    #[serde(default)]
    pub episode_returns: Vec<f64>,
    /// The length of each episode, in episode order.
    #[serde(default)]
    pub episode_lengths: Vec<usize>,
}

/// Episodes of the random baseline a normalized score rests on ([`EvalReport::random_episodes`]):
/// at least 100, so that the score's zero is a stable figure; fewer are refused, not raised.
pub const RANDOM_EPISODES: Count = Count::new(100, 100_000);

/// The random baseline every normalized score in the project is scaled by (its zero): the
/// uniform random policy's summary over `episodes` episodes from [`FINAL_EVAL_SEED`], cached in
/// `cache`. It does not follow the scored policy's seed, so that a task has one zero: the one
/// the reports use, whatever seeds a policy is evaluated at.
pub fn random_zero(env_id: &str, episodes: usize, cache: &Path) -> Result<eval::EvalSummary> {
    eval::random_baseline(env_id, episodes, FINAL_EVAL_SEED, cache)
}

/// Evaluates the policy in `dir` and scales its score (expert = 1, random = 0). The expert's
/// return is `expert_return` if given, else the policy's metadata (the demonstrations' figure).
/// `episodes` must lie in [`eval::EPISODES`], `random_episodes` in [`RANDOM_EPISODES`], and the
/// expert's return must be finite; each is checked before any work.
pub fn evaluate_policy(
    dir: &Path,
    episodes: usize,
    seed: u64,
    deterministic: bool,
    expert_return: Option<f64>,
    random_episodes: usize,
) -> Result<EvalReport> {
    eval::EPISODES.check_usize("--episodes", episodes)?;
    RANDOM_EPISODES.check_usize("--random-episodes", random_episodes)?;
    if let Some(r) = expert_return {
        limits::finite("--expert-return", r)?;
    }
    let (actor, meta) = Actor::load(dir)?;
    let meta_file = || dir.join(imitate::policy::POLICY_META);
    let expert_return = match expert_return.or(meta.expert_return) {
        Some(r) if r.is_finite() => r,
        Some(r) => {
            let msg = format!("field `expert_return` is {r}; pass --expert-return");
            return Err(Error::bad_file(meta_file(), msg));
        }
        None => {
            let msg = "field `expert_return` is empty; pass --expert-return";
            return Err(Error::bad_file(meta_file(), msg));
        }
    };
    let eps = eval::evaluate_episodes(&actor, &meta.env_id, episodes, seed, deterministic)?;
    let s = eval::EvalSummary::of(&meta.env_id, seed, &eps);
    let random = random_zero(&meta.env_id, random_episodes, &eval::cache_dir())?;
    Ok(EvalReport {
        env: meta.env_id.clone(),
        episodes,
        seed,
        deterministic,
        mean_return: s.mean_return,
        std_return: s.std_return,
        mean_length: s.mean_length,
        expert_return,
        random_return: random.mean_return,
        random_episodes: random.episodes,
        random_seed: Some(FINAL_EVAL_SEED),
        normalized_score: eval::normalized_score(s.mean_return, expert_return, random.mean_return),
        policy: dir.to_path_buf(),
        algo: meta.algo,
        episode_returns: eps.returns,
        episode_lengths: eps.lengths,
    })
}
