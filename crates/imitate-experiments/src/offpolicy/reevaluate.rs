//! A second, larger evaluation of each finished run of the comparison, beside the final
//! evaluation it trained with (its budgets file's `eval_episodes`, greedy, from
//! [`FINAL_EVAL_SEED`]): [`EPISODES`] episodes from [`SEED`], greedy and stochastic, the same
//! for every run, made by `imitate report --offpolicy --reevaluate` and kept in the run's
//! directory as [`REEVALUATION`]. It is bound to the policy it evaluated by the digest of its
//! weights, so a run trained on afterwards is re-evaluated again rather than reported stale.
//! Each task's expert gets the same evaluation ([`expert_dir`]): the score the demonstrations'
//! own policy reaches on those episodes, a method's ceiling under them.

use super::{run_dir, OffPolicyBudgets, OffPolicyKey, METHODS};
use crate::dir_lock::DirLock;
use crate::layout::offpolicy_dir;
use crate::layout::Budget;
use crate::pipeline::evaluate::{evaluate_policy, EvalReport, RANDOM_EPISODES};
#[cfg(doc)]
use crate::pipeline::FINAL_EVAL_SEED;
use crate::reproduce::finished_dir;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The file of a run's re-evaluation, in its run directory.
pub const REEVALUATION: &str = "reevaluation.json";
/// Episodes of each re-evaluation, greedy and stochastic: ten times the final evaluation's.
pub const EPISODES: usize = 100;
/// Seed of the first re-evaluation episode (episode `k` resets with `SEED + k`): neither a
/// training seed nor one of the final evaluation's, which start at [`FINAL_EVAL_SEED`].
pub const SEED: u64 = 20_000;
/// The name of the directory, beside a task's methods', that holds its expert's re-evaluation.
pub const EXPERT: &str = "expert";

/// Where the re-evaluation of `task`'s expert lives: `OUT/offpolicy/<task>/expert`, which holds
/// [`REEVALUATION`] alone (the expert's policy stays where the budgets file names it).
pub fn expert_dir(out: &Path, task: &str) -> PathBuf {
    offpolicy_dir(out).join(task).join(EXPERT)
}

/// A run's re-evaluation ([`REEVALUATION`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Reevaluation {
    /// SHA-256 of the evaluated policy's weights (`policy.safetensors`), as lowercase hex.
    pub policy_sha256: String,
    /// [`EPISODES`] greedy episodes from [`SEED`].
    pub greedy: EvalReport,
    /// The same episodes' starts, actions sampled from the policy.
    pub stochastic: EvalReport,
}

impl Reevaluation {
    /// The re-evaluation in `dir`, if it has one (whether current or not); an unreadable one
    /// is an error naming the file.
    pub fn load(dir: &Path) -> Result<Option<Self>> {
        let path = dir.join(REEVALUATION);
        if !path.exists() {
            return Ok(None);
        }
        imitate::io::read_json(&path).map(Some)
    }

    /// Whether it evaluated the policy now in the directory `policy`, with [`EPISODES`] from
    /// [`SEED`].
    pub fn is_current(&self, policy: &Path) -> Result<bool> {
        let same_plan = [&self.greedy, &self.stochastic]
            .iter()
            .all(|r| r.episodes == EPISODES && r.seed == SEED);
        Ok(same_plan && self.policy_sha256 == policy_digest(policy)?)
    }
}

/// SHA-256 of `dir`'s policy weights, as lowercase hex.
pub fn policy_digest(dir: &Path) -> Result<String> {
    use sha2::{Digest, Sha256};
    let path = dir.join(imitate::policy::POLICY_WEIGHTS);
    let bytes = std::fs::read(&path).map_err(|e| Error::io(&path, e))?;
    Ok(format!("{:x}", Sha256::digest(&bytes)))
}

/// What [`reevaluate_run`] did with a run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// Re-evaluated now.
    Made,
    /// Its re-evaluation was current already.
    Current,
    /// Another process holds its directory (training it on); named.
    Held(String),
    /// Its environment cannot run here (not built in); why.
    Unavailable(String),
}

/// Re-evaluates the finished run in `dir` unless its re-evaluation is current, under the run's
/// lock (a run another process holds is left to it); written atomically.
pub fn reevaluate_run(dir: &Path) -> Result<Outcome> {
    reevaluate(dir, dir)
}

/// Re-evaluates `task`'s expert (the policy directory `expert`) into [`expert_dir`] unless its
/// re-evaluation there is current.
pub fn reevaluate_expert(out: &Path, task: &str, expert: &Path) -> Result<Outcome> {
    reevaluate(expert, &expert_dir(out, task))
}

/// Evaluates the policy in the directory `policy` into `dir`'s [`REEVALUATION`] unless the one
/// there is current, under `dir`'s lock (created if missing; left to another process that
/// holds it); written atomically.
fn reevaluate(policy: &Path, dir: &Path) -> Result<Outcome> {
    let _lock = match DirLock::acquire(dir) {
        Ok(l) => l,
        Err(Error::InUse { holder, .. }) => return Ok(Outcome::Held(holder)),
        Err(e) => return Err(e),
    };
    if let Some(r) = Reevaluation::load(dir)? {
        if r.is_current(policy)? {
            return Ok(Outcome::Current);
        }
    }
    let policy_sha256 = policy_digest(policy)?;
    let random_episodes = RANDOM_EPISODES.min as usize;
    let run = |greedy: bool| evaluate_policy(policy, EPISODES, SEED, greedy, None, random_episodes);
    let r = Reevaluation {
        policy_sha256,
        greedy: run(true)?,
        stochastic: run(false)?,
    };
    imitate::io::write_json_atomic(&dir.join(REEVALUATION), &r)?;
    Ok(Outcome::Made)
}

/// Re-evaluates every finished run of the comparison on disk at `budget` (every task of
/// `budgets`, every method, whichever seeds have a directory), and the expert of each task
/// with one, reporting each (its label: `<task> expert`, or the run's [`OffPolicyKey::label`])
/// and what was done with it to `on_run` as it goes (those of a task that cannot run here are
/// reported as such, not evaluated); stops at the first error.
pub fn reevaluate_all(
    out: &Path,
    budgets: &OffPolicyBudgets,
    budget: Budget,
    on_run: &mut dyn FnMut(&str, &Outcome),
) -> Result<()> {
    for (task, t) in &budgets.tasks {
        let runs = finished_runs(out, task, budget);
        if runs.is_empty() {
            continue;
        }
        let unavailable = imitate_envs::make(task).err().map(|e| e.to_string());
        let label = format!("{task} {EXPERT}");
        let expert = || reevaluate_expert(out, task, &t.expert);
        on_run(&label, &outcome(&label, &unavailable, expert)?);
        for (key, dir) in runs {
            let label = key.label();
            on_run(
                &label,
                &outcome(&label, &unavailable, || reevaluate_run(&dir))?,
            );
        }
    }
    Ok(())
}

/// Every finished run of `task` on disk at `budget`, by method (in [`METHODS`]' order) and
/// seed, with its directory.
fn finished_runs(out: &Path, task: &str, budget: Budget) -> Vec<(OffPolicyKey, PathBuf)> {
    let mut runs = Vec::new();
    for method in METHODS {
        for seed in super::report::seeds_on_disk(out, task, method, budget) {
            let key = OffPolicyKey {
                task: task.to_string(),
                method,
                seed,
            };
            let dir = run_dir(out, &key, budget);
            if finished_dir(&dir) {
                runs.push((key, dir));
            }
        }
    }
    runs
}

/// `Unavailable` where the task cannot run here (`why`), else what `reevaluate` did, its error
/// naming `label`.
fn outcome(
    label: &str,
    unavailable: &Option<String>,
    reevaluate: impl FnOnce() -> Result<Outcome>,
) -> Result<Outcome> {
    match unavailable {
        Some(why) => Ok(Outcome::Unavailable(why.clone())),
        None => reevaluate().map_err(|e| crate::reproduce::of_run(label, e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A finished run of a task this build cannot make is reported unavailable, not evaluated
    /// and not an error; an unfinished run is passed over.
    #[test]
    fn runs_of_a_task_that_cannot_run_here_are_reported_not_evaluated() {
        let tmp = tempfile::tempdir().expect("tmp");
        let budgets = tmp.path().join("b.toml");
        std::fs::write(
            &budgets,
            "[tasks.\"NoSuch-v0\"]\nexpert = \"x\"\ngail_preset = \"lunar\"\neval_episodes = 2\n\
             full = { off_policy = 600, gail = 2_048, dagger_rounds = 1, dagger_round_steps = 300 }\n\
             quick = { off_policy = 600, gail = 2_048, dagger_rounds = 1, dagger_round_steps = 300 }\n",
        )
        .expect("write");
        let budgets = OffPolicyBudgets::load(&budgets).expect("budgets");
        let expert = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../experts/LunarLanderContinuous-v3")
            .join(imitate::policy::POLICY_META);
        let text = std::fs::read_to_string(expert).expect("expert");
        let mut meta: serde_json::Value = serde_json::from_str(&text).expect("json");
        meta["env_id"] = serde_json::json!("NoSuch-v0");
        meta["eval_return"] = serde_json::json!(1.0);
        let runs = tmp.path().join("offpolicy/NoSuch-v0/bc");
        for (seed, finished) in [(0, true), (1, false)] {
            let dir = runs.join(format!("quick-seed{seed}"));
            std::fs::create_dir_all(&dir).expect("dir");
            if finished {
                let path = dir.join(imitate::policy::POLICY_META);
                std::fs::write(path, meta.to_string()).expect("write");
            }
        }
        let mut seen = Vec::new();
        reevaluate_all(tmp.path(), &budgets, Budget::Quick, &mut |label, o| {
            seen.push((label.to_string(), o.clone()))
        })
        .expect("not an error");
        let labels: Vec<&str> = seen.iter().map(|s| s.0.as_str()).collect();
        assert_eq!(labels, ["NoSuch-v0 expert", "NoSuch-v0 bc seed 0"]);
        for (_, o) in &seen {
            assert!(
                matches!(o, Outcome::Unavailable(why) if why.contains("NoSuch-v0")),
                "{seen:?}"
            );
        }
        assert!(!runs.join("quick-seed0").join(REEVALUATION).exists());
        assert!(!expert_dir(tmp.path(), "NoSuch-v0").exists());
    }
}
