//! The results directory that `imitate reproduce` fills and `imitate report` reads, and the
//! budgets file both take.
//!
//! ```text
//! OUT/demos/<task>.npz                       50 episodes of the committed expert, seed 0
//! OUT/runs/<task>/<method>/<budget>-seed<k>/ one run directory per run (imitate train's layout)
//! OUT/runs/<task>/<method>/tuned-<budget>-seed<k>/  the same run on the tuned baseline
//! OUT/runs/.../COMMIT                        the commit that made the run (RUN_COMMIT)
//! OUT/runs.csv, OUT/REPORT.md, OUT/*.png|svg the report (`imitate report OUT` rebuilds it)
//! OUT/.lock                                  held by the `reproduce` or `report` using it
//! ```

use crate::dir_lock::DirLock;
use crate::{Error, Result};
use imitate::imitation::Method;
use imitate::rl::PpoPreset;
use imitate::trainer::STEP_BUDGET;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One task's budget (`experiments/budgets.toml`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskBudget {
    /// Directory of the committed expert.
    pub expert: PathBuf,
    /// PPO preset of the GAIL learner.
    pub preset: PpoPreset,
    /// Environment steps per run, full budget.
    pub full: u64,
    /// Environment steps per run, quick budget.
    pub quick: u64,
    /// Evaluation episodes at the end of each run.
    pub eval_episodes: usize,
}

impl TaskBudget {
    /// Environment steps per run at `budget`.
    pub fn steps(&self, budget: Budget) -> u64 {
        match budget {
            Budget::Full => self.full,
            Budget::Quick => self.quick,
        }
    }
}

/// The budgets file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Budgets {
    /// By Gymnasium id.
    pub tasks: BTreeMap<String, TaskBudget>,
}

impl Budgets {
    /// Reads and checks the budgets file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let b: Budgets = toml::from_str(&text)
            .map_err(|e| Error::bad_file(path, format!("invalid budgets: {e}")))?;
        for (task, t) in &b.tasks {
            let field = |f: &str| format!("tasks.\"{task}\".{f}");
            STEP_BUDGET
                .check(&field("full"), t.full)
                .and_then(|_| STEP_BUDGET.check(&field("quick"), t.quick))
                .and_then(|_| {
                    imitate::eval::EPISODES.check_usize(&field("eval_episodes"), t.eval_episodes)
                })
                .map_err(|e| Error::bad_file(path, e.to_string()))?;
        }
        Ok(b)
    }
}

/// Which budget.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Budget {
    /// The full budgets.
    Full,
    /// The scaled-down budgets.
    Quick,
}

impl Budget {
    /// `full` or `quick`.
    pub fn name(self) -> &'static str {
        match self {
            Budget::Full => "full",
            Budget::Quick => "quick",
        }
    }
}

/// Why a task cannot run here, if it cannot.
pub fn unavailable(task: &str, budgets: &Budgets) -> Option<String> {
    let Some(b) = budgets.tasks.get(task) else {
        return Some("no budget in the budgets file".into());
    };
    if let Err(e) = imitate_envs::make(task) {
        return Some(e.to_string());
    }
    if !b.expert.join(imitate::policy::POLICY_META).exists() {
        return Some(format!("no committed expert at {}", b.expert.display()));
    }
    None
}

/// The demonstrations of `task` in a results directory.
pub fn demos_path(out: &Path, task: &str) -> PathBuf {
    out.join("demos").join(format!("{task}.npz"))
}

/// Locks the paper's figures in the results directory `out` (created if missing) for
/// `reproduce` or `report` ([`DirLock`] on `out`: refused while another process holds it), and
/// removes the temporaries that killed writers left in it and in `out/demos`. Each run directory
/// below has its own lock; the off-policy comparison has [`lock_offpolicy`].
pub fn lock_results(out: &Path) -> Result<DirLock> {
    let lock = DirLock::acquire(out)?;
    imitate::io::remove_stale_temporaries(out)?;
    imitate::io::remove_stale_temporaries(&out.join("demos"))?;
    Ok(lock)
}

/// The off-policy comparison's directory in the results directory `out`.
pub fn offpolicy_dir(out: &Path) -> PathBuf {
    out.join("offpolicy")
}

/// Locks the off-policy comparison's report in `out` ([`offpolicy_dir`], created if missing) for
/// `report --offpolicy`, refused while another process holds it, and removes the temporaries of
/// killed writers there and in `out/demos`. Its runs are not under it (each run directory has
/// its own lock), so reproductions of different runs go on side by side, and beside the paper's
/// figures ([`lock_results`]).
pub fn lock_offpolicy(out: &Path) -> Result<DirLock> {
    offpolicy_lock(out, DirLock::acquire)
}

/// [`lock_offpolicy`], waiting while another process holds it: for the report that closes a
/// reproduction (another's report takes seconds).
pub fn wait_offpolicy(out: &Path) -> Result<DirLock> {
    offpolicy_lock(out, DirLock::wait)
}

fn offpolicy_lock(out: &Path, take: fn(&Path) -> Result<DirLock>) -> Result<DirLock> {
    let dir = offpolicy_dir(out);
    let lock = take(&dir)?;
    imitate::io::remove_stale_temporaries(&dir)?;
    imitate::io::remove_stale_temporaries(&out.join("demos"))?;
    Ok(lock)
}

/// The demonstrations of `task` in `out` ([`demos_path`]), recorded first from `expert` (50
/// episodes, seed 0) if missing; under a lock on `out/demos` held while it records, so that the
/// paper's reproduction and the off-policy one starting together record them once.
pub fn ensure_demos(out: &Path, task: &str, expert: &Path) -> Result<PathBuf> {
    let path = demos_path(out, task);
    if path.exists() {
        return Ok(path);
    }
    let _lock = DirLock::wait(&out.join("demos"))?;
    if !path.exists() {
        crate::pipeline::record_demos(expert, 50, 0, false, &path, false)?;
    }
    Ok(path)
}

/// The file in a run's directory that names the commit it was made at.
pub const RUN_COMMIT: &str = "COMMIT";

/// The commit this code was built from (`git rev-parse --short HEAD` at build time, `-dirty`
/// when its sources differed from it, `unknown` when built outside a repository; `build.rs`):
/// the code that makes a run, even when the checkout has moved on since the build.
pub fn commit() -> String {
    env!("IMITATE_BUILD_COMMIT").to_string()
}

/// The version and the commit it was built from, as `imitate --version` prints them.
pub const VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (",
    env!("IMITATE_BUILD_COMMIT"),
    ")"
);

/// A figure of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Figure {
    /// GAIL against GAIL-norm learning curves on LunarLander.
    Fig6,
    /// BC, GAIL and GAIL-norm on CartPole, HalfCheetah and Humanoid (and AIRL, not the
    /// paper's).
    Fig7,
    /// The ablation GAIL-1, GAIL-2 and the full model on the same tasks.
    Fig8,
    /// Not in the paper: which normalization helps GAIL, on every task: the paper's
    /// (GAIL-norm), the paper's without its mid-range step (which is what breaks it on CartPole;
    /// see the README), or the learner's running observation normalization.
    Normalization,
}

impl Figure {
    /// The paper's three figures and the normalization check.
    pub const ALL: [Figure; 4] = [
        Figure::Fig6,
        Figure::Fig7,
        Figure::Fig8,
        Figure::Normalization,
    ];

    /// `fig6`, `fig7`, `fig8`, `normalization`.
    pub fn name(self) -> &'static str {
        match self {
            Figure::Fig6 => "fig6",
            Figure::Fig7 => "fig7",
            Figure::Fig8 => "fig8",
            Figure::Normalization => "normalization",
        }
    }

    /// The tasks it covers.
    pub fn tasks(self) -> &'static [&'static str] {
        match self {
            Figure::Fig6 => &["LunarLander-v3"],
            Figure::Fig7 | Figure::Fig8 => &["CartPole-v1", "HalfCheetah-v5", "Humanoid-v5"],
            Figure::Normalization => &[
                "CartPole-v1",
                "LunarLander-v3",
                "HalfCheetah-v5",
                "Humanoid-v5",
            ],
        }
    }

    /// The methods it compares (GAIL appears in Fig. 8 as the reference of the ablation).
    pub fn methods(self) -> &'static [Method] {
        match self {
            Figure::Fig6 => &[Method::Gail, Method::GailNorm],
            Figure::Fig7 => &[Method::Bc, Method::Gail, Method::GailNorm, Method::Airl],
            Figure::Fig8 => &[Method::Gail, Method::Gail1, Method::Gail2, Method::GailNorm],
            Figure::Normalization => &[
                Method::Gail,
                Method::GailNorm,
                Method::GailNormRobust,
                Method::GailObsNorm,
            ],
        }
    }
}

/// The discriminator settings the adversarial methods of a reproduction start from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Baseline {
    /// The paper's Table 1 settings (each method's registry configuration).
    Paper,
    /// The settings a committed sweep chose for the task
    /// ([`imitate::imitation::tuned`]), with each method's own normalization and
    /// discriminator architecture on top: GAIL-norm, GAIL-1 and GAIL-2 are the tuned GAIL plus
    /// the paper's ideas. Tasks without a sweep are skipped; BC, which has no discriminator, is
    /// the same run under both.
    Tuned,
}

impl Baseline {
    /// Both, the paper's first.
    pub const ALL: [Baseline; 2] = [Baseline::Paper, Baseline::Tuned];

    /// `paper` or `tuned`.
    pub fn name(self) -> &'static str {
        match self {
            Baseline::Paper => "paper",
            Baseline::Tuned => "tuned",
        }
    }

    /// Why `task` has no runs under this baseline, if it has none.
    pub fn skips_task(self, task: &str) -> Option<String> {
        match (self, imitate::imitation::tuned::for_task(task)) {
            (Baseline::Tuned, Err(_)) => Some(format!(
                "no tuned discriminator preset for {task} (no committed sweep; \
                 scripts/sweep_tuned_gail.sh makes one)"
            )),
            _ => None,
        }
    }

    /// Why `method` has no run of its own under this baseline, if it has none: BC (no
    /// discriminator: the paper's run stands for both) and AIRL (its own discriminator; the
    /// tuned settings are GAIL's) under the tuned one.
    pub fn skips_method(self, method: Method) -> Option<&'static str> {
        match self {
            Baseline::Paper => None,
            Baseline::Tuned if !method.is_adversarial() => {
                Some("no discriminator: the paper's run stands for both")
            }
            Baseline::Tuned if method == Method::Airl => {
                Some("AIRL has its own discriminator; the tuned settings are GAIL's")
            }
            Baseline::Tuned => None,
        }
    }

    /// `method`'s configuration of the adversarial learner under this baseline on `task`,
    /// `ppo` its learner's.
    pub fn gail_config(
        self,
        task: &str,
        method: Method,
        ppo: imitate::rl::PpoConfig,
    ) -> Result<Option<imitate::imitation::gail::GailConfig>> {
        let g = method.gail_config(ppo);
        match (self, g) {
            (Baseline::Tuned, Some(g)) => {
                Ok(Some(imitate::imitation::tuned::for_task(task)?.apply(g)))
            }
            (_, g) => Ok(g),
        }
    }
}

/// One run.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct RunKey {
    /// Gymnasium id.
    pub task: String,
    /// Method.
    pub method: Method,
    /// Seed.
    pub seed: u64,
    /// The discriminator settings it starts from.
    pub baseline: Baseline,
}

impl RunKey {
    /// The run in words, for messages: `CartPole-v1 gail-norm seed 0 (paper baseline)`.
    pub fn label(&self) -> String {
        format!(
            "{} {} seed {} ({} baseline)",
            self.task,
            self.method,
            self.seed,
            self.baseline.name()
        )
    }
}

/// Where a run lives (the paper's baseline where runs always lived; the tuned one beside it).
pub fn run_dir(out: &Path, key: &RunKey, budget: Budget) -> PathBuf {
    let prefix = match key.baseline {
        Baseline::Paper => "",
        Baseline::Tuned => "tuned-",
    };
    out.join("runs")
        .join(&key.task)
        .join(key.method.name())
        .join(format!("{prefix}{}-seed{}", budget.name(), key.seed))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn git(args: &[&str]) -> Option<String> {
        let o = std::process::Command::new("git")
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(args)
            .output()
            .ok()?;
        o.status
            .success()
            .then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
    }

    /// The built-in commit is the checkout's HEAD (the build reruns when HEAD moves), marked
    /// dirty only if something tracked differs; outside a repository both are unknown.
    #[test]
    fn the_commit_is_the_one_the_code_was_built_from() {
        let built = commit();
        let Some(head) = git(&["rev-parse", "--short", "HEAD"]) else {
            assert_eq!(built, "unknown");
            return;
        };
        assert_eq!(built.trim_end_matches("-dirty"), head);
        let clean = git(&["status", "--porcelain", "--untracked-files=no"]) == Some(String::new());
        if clean {
            assert_eq!(built, head, "a clean checkout is not dirty");
        }
    }
}
