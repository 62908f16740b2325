//! `imitate reproduce-run` and `imitate reproduce-offpolicy-run` (hidden): one run of a
//! reproduction (the paper's figures, or the off-policy comparison), exactly as `reproduce`'s
//! local executor runs it; what each task of the Ray executor runs, on whichever node it lands.

use super::reproduce::{BaselineArg, BudgetArg};
use anyhow::{Context, Result};
use imitate::imitation::Method;
use imitate_experiments::layout::{RunKey, TaskBudget};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The results directory (absolute: the task may run anywhere).
    #[arg(long)]
    out: PathBuf,
    /// Budget.
    #[arg(long, value_enum)]
    budget: BudgetArg,
    /// The run's task (Gymnasium id).
    #[arg(long)]
    task: String,
    /// The run's method.
    #[arg(long, value_enum)]
    method: Method,
    /// The run's seed.
    #[arg(long)]
    seed: u64,
    /// The discriminator settings it starts from.
    #[arg(long, value_enum, default_value = "paper")]
    baseline: BaselineArg,
    /// The task's budget, as JSON (an entry of the budgets file).
    #[arg(long)]
    task_budget: String,
    /// The commit that makes the run, for its COMMIT file.
    #[arg(long)]
    commit: String,
}

/// Runs `imitate reproduce-run`.
pub fn run(a: Args) -> Result<()> {
    let budget: TaskBudget =
        serde_json::from_str(&a.task_budget).context("--task-budget: not a task's budget")?;
    let key = RunKey {
        task: a.task,
        method: a.method,
        seed: a.seed,
        baseline: a.baseline.baselines()[0],
    };
    imitate_experiments::reproduce::run_one(&key, a.budget.into(), &a.out, &budget, &a.commit)
        .with_context(|| format!("{} {} seed {}", key.task, key.method.name(), key.seed))
}

/// `imitate reproduce-offpolicy-run`'s flags: one run of `imitate reproduce offpolicy`.
#[derive(clap::Args)]
pub struct OffPolicyArgs {
    /// The results directory (absolute: the task may run anywhere).
    #[arg(long)]
    out: PathBuf,
    /// Budget.
    #[arg(long, value_enum)]
    budget: BudgetArg,
    /// The run's task (Gymnasium id).
    #[arg(long)]
    task: String,
    /// The run's method.
    #[arg(long, value_enum)]
    method: Method,
    /// The run's seed.
    #[arg(long)]
    seed: u64,
    /// The task's budgets, as JSON (an entry of the off-policy budgets file).
    #[arg(long)]
    task_budget: String,
    /// The commit that makes the run, for its COMMIT file.
    #[arg(long)]
    commit: String,
}

/// Runs `imitate reproduce-offpolicy-run`.
pub fn run_offpolicy(a: OffPolicyArgs) -> Result<()> {
    use imitate_experiments::offpolicy::{run_one, OffPolicyKey, OffPolicyTask};
    let task: OffPolicyTask =
        serde_json::from_str(&a.task_budget).context("--task-budget: not a task's budgets")?;
    let key = OffPolicyKey {
        task: a.task,
        method: a.method,
        seed: a.seed,
    };
    run_one(&a.out, &key, &task, a.budget.into(), &a.commit)
        .with_context(|| format!("{} {} seed {}", key.task, key.method.name(), key.seed))
}
