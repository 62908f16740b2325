//! The budgets of `imitate reproduce offpolicy` (`experiments/offpolicy.toml`): per task, the
//! expert, the evaluation and, per budget level, each method's environment steps.

use crate::layout::Budget;
use crate::{Error, Result};
use imitate::rl::PpoPreset;
use imitate::trainer::STEP_BUDGET;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One budget level of a task.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Steps {
    /// DAC's and SQIL's environment steps.
    pub off_policy: u64,
    /// SAC's random steps before it learns (SAC's default when absent).
    #[serde(default)]
    pub learning_starts: Option<u64>,
    /// GAIL's environment steps.
    pub gail: u64,
    /// DAgger's rounds after round 0.
    pub dagger_rounds: usize,
    /// DAgger's environment steps per round.
    pub dagger_round_steps: usize,
}

/// One task.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OffPolicyTask {
    /// Directory of the committed expert: the demonstrations' source and DAgger's labeller.
    pub expert: PathBuf,
    /// PPO preset of the GAIL learner.
    pub gail_preset: PpoPreset,
    /// Evaluation episodes at the end of each run.
    pub eval_episodes: usize,
    /// The full budgets.
    pub full: Steps,
    /// The scaled-down budgets (a smoke test).
    pub quick: Steps,
}

impl OffPolicyTask {
    /// The steps at `budget`.
    pub fn steps(&self, budget: Budget) -> &Steps {
        match budget {
            Budget::Full => &self.full,
            Budget::Quick => &self.quick,
        }
    }
}

/// The budgets file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OffPolicyBudgets {
    /// By Gymnasium id.
    pub tasks: BTreeMap<String, OffPolicyTask>,
}

impl OffPolicyBudgets {
    /// Reads and checks the budgets file, naming the first bad field.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let b: Self = toml::from_str(&text)
            .map_err(|e| Error::bad_file(path, format!("invalid budgets: {e}")))?;
        for (task, t) in &b.tasks {
            for (level, s) in [("full", &t.full), ("quick", &t.quick)] {
                let f = |name: &str| format!("tasks.\"{task}\".{level}.{name}");
                STEP_BUDGET
                    .check(&f("off_policy"), s.off_policy)
                    .and_then(|_| STEP_BUDGET.check(&f("gail"), s.gail))
                    .and_then(|_| {
                        imitate::eval::EPISODES.check_usize(
                            &format!("tasks.\"{task}\".eval_episodes"),
                            t.eval_episodes,
                        )
                    })
                    .map_err(|e| Error::bad_file(path, e.to_string()))?;
                if s.dagger_rounds == 0 || s.dagger_round_steps == 0 {
                    return Err(Error::bad_file(
                        path,
                        format!(
                            "{} and {} must be at least 1",
                            f("dagger_rounds"),
                            f("dagger_round_steps")
                        ),
                    ));
                }
            }
        }
        Ok(b)
    }
}
