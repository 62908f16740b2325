//! `imitate eval`: a saved policy's return and normalized score.

use crate::{Error, Result};
use imitate::eval;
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
    /// The uniform random policy's mean return.
    pub random_return: f64,
    /// Episodes behind `random_return`.
    pub random_episodes: usize,
    /// `(mean - random) / (expert - random)`.
    pub normalized_score: f64,
    /// The policy directory.
    pub policy: PathBuf,
    /// How the policy was trained.
    pub algo: String,
}

/// Evaluates the policy in `dir` and scales its score (expert = 1, random = 0). The expert's
/// return is `expert_return` if given, else the policy's metadata (the demonstrations' figure).
pub fn evaluate_policy(
    dir: &Path,
    episodes: usize,
    seed: u64,
    deterministic: bool,
    expert_return: Option<f64>,
    random_episodes: usize,
) -> Result<EvalReport> {
    let (actor, meta) = Actor::load(dir)?;
    let expert_return = expert_return.or(meta.expert_return).ok_or_else(|| {
        Error::bad_file(
            dir.join(imitate::policy::POLICY_META),
            "field `expert_return` is empty; pass --expert-return",
        )
    })?;
    let s = eval::evaluate(&actor, &meta.env_id, episodes, seed, deterministic)?;
    let random = eval::random_baseline(
        &meta.env_id,
        random_episodes.max(100),
        seed,
        &eval::cache_dir(),
    )?;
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
        normalized_score: eval::normalized_score(s.mean_return, expert_return, random.mean_return),
        policy: dir.to_path_buf(),
        algo: meta.algo,
    })
}
