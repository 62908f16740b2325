//! The results directory that `imitate reproduce` fills and `imitate report` reads, and the
//! budgets file both take.
//!
//! ```text
//! OUT/demos/<task>.npz                       50 episodes of the committed expert, seed 0
//! OUT/runs/<task>/<method>/<budget>-seed<k>/ one run directory per run (imitate train's layout)
//! OUT/runs/.../COMMIT                        the commit that made the run (RUN_COMMIT)
//! OUT/runs.csv, OUT/REPORT.md, OUT/*.png|svg the report (`imitate report OUT` rebuilds it)
//! ```

use crate::{Error, Result};
use imitate::rl::PpoConfig;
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
    pub preset: String,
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
            if t.full == 0 || t.quick == 0 || t.eval_episodes == 0 {
                return Err(Error::bad_file(
                    path,
                    format!("tasks.\"{task}\": budgets and eval_episodes must be at least 1"),
                ));
            }
            PpoConfig::preset(&t.preset)
                .map_err(|e| Error::bad_file(path, format!("tasks.\"{task}\".preset: {e}")))?;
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

/// The file in a run's directory that names the commit it was made at.
pub const RUN_COMMIT: &str = "COMMIT";

/// The repository's commit now (`git rev-parse --short HEAD`), `unknown` outside a repository.
pub fn commit() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}
