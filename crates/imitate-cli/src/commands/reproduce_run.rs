//! `imitate reproduce-run` and `imitate reproduce-offpolicy-run` (hidden): one run of a
//! reproduction (the paper's figures, or the off-policy comparison), exactly as `reproduce`'s
//! local executor runs it; what each task of the Ray executor runs, on whichever node it lands.

use super::reproduce::{BaselineArg, BudgetArg};
use anyhow::{Context, Result};
use imitate::imitation::Method;
use imitate_experiments::layout::{RunKey, TaskBudget};
use std::path::PathBuf;

/// What names one run of either reproduction, and where it goes.
#[derive(clap::Args)]
pub struct RunArgs {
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
    /// The task's entry of the budgets file, as JSON.
    #[arg(long)]
    task_budget: String,
    /// The commit that makes the run, for its COMMIT file.
    #[arg(long)]
    commit: String,
}

/// `imitate reproduce-run`'s flags: one run of the paper's figures.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    run: RunArgs,
    /// The discriminator settings it starts from.
    #[arg(long, value_enum, default_value = "paper")]
    baseline: BaselineArg,
}

/// Runs `imitate reproduce-run`.
pub fn run(a: Args) -> Result<()> {
    let r = a.run;
    let budget: TaskBudget =
        serde_json::from_str(&r.task_budget).context("--task-budget: not a task's budget")?;
    let key = RunKey {
        task: r.task,
        method: r.method,
        seed: r.seed,
        baseline: a.baseline.baselines()[0],
    };
    imitate_experiments::reproduce::run_one(&key, r.budget.into(), &r.out, &budget, &r.commit)
        .with_context(|| key.label())
}

/// Runs `imitate reproduce-offpolicy-run`: one run of `imitate reproduce offpolicy`.
pub fn run_offpolicy(r: RunArgs) -> Result<()> {
    use imitate_experiments::offpolicy::{run_one, OffPolicyKey, OffPolicyTask};
    let task: OffPolicyTask =
        serde_json::from_str(&r.task_budget).context("--task-budget: not a task's budgets")?;
    let key = OffPolicyKey {
        task: r.task,
        method: r.method,
        seed: r.seed,
    };
    run_one(&r.out, &key, &task, r.budget.into(), &r.commit).with_context(|| key.label())
}
