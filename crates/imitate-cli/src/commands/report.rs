//! `imitate report`: rebuilds `REPORT.md`, `runs.csv` and the plots of a results directory.

use anyhow::{bail, Context, Result};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Results directory.
    #[arg(default_value = "results")]
    out: PathBuf,
    /// Budgets per task.
    #[arg(long, default_value = "experiments/budgets.toml")]
    config: PathBuf,
    /// Rebuild the off-policy comparison's report (`OUT/offpolicy/REPORT.md`, from every run
    /// of `imitate reproduce offpolicy` on disk) instead of the paper's.
    #[arg(long)]
    offpolicy: bool,
    /// With --offpolicy: the budgets of `reproduce offpolicy` (its tasks).
    #[arg(long, default_value = "experiments/offpolicy.toml")]
    offpolicy_config: PathBuf,
    /// With --offpolicy: which budget's runs.
    #[arg(long, value_enum, default_value = "full")]
    budget: super::reproduce::BudgetArg,
    /// With --offpolicy: first re-evaluate every finished run whose policy has no current
    /// re-evaluation (100 episodes from seed 20000, greedy and sampled; kept in its directory
    /// as reevaluation.json), and the expert of each task with one (into
    /// OUT/offpolicy/<task>/expert), for the report's second table.
    #[arg(long, requires = "offpolicy")]
    reevaluate: bool,
}

/// Runs `imitate report`.
pub fn run(a: Args) -> Result<()> {
    if !a.out.is_dir() {
        bail!(
            "{} is not a results directory: it does not exist",
            a.out.display()
        );
    }
    if a.offpolicy {
        // Refused while `imitate reproduce offpolicy` (or another such report) writes into it.
        let _lock = imitate_experiments::layout::lock_offpolicy(&a.out)?;
        return offpolicy(&a);
    }
    // Refused while `imitate reproduce` (or another report) is writing into it.
    let _lock = imitate_experiments::layout::lock_results(&a.out)?;
    let budgets = imitate_experiments::layout::Budgets::load(&a.config)?;
    // The commands that made the runs, as `reproduce` recorded them.
    let command = std::fs::read_to_string(a.out.join("COMMAND"))
        .unwrap_or_else(|_| "imitate reproduce (command not recorded)".into());
    let r = imitate_experiments::report::report(&a.out, &budgets, &command)
        .with_context(|| format!("reporting on {}", a.out.display()))?;
    print_summary(&r);
    Ok(())
}

/// `imitate report --offpolicy`: the off-policy comparison's report from the runs on disk.
fn offpolicy(a: &Args) -> Result<()> {
    use imitate_experiments::offpolicy::{report, OffPolicyBudgets};
    let budgets = OffPolicyBudgets::load(&a.offpolicy_config)?;
    if a.reevaluate {
        reevaluate(a, &budgets)?;
    }
    let r = report::report(&a.out, &budgets, a.budget.into()).with_context(|| {
        format!(
            "reporting on {}",
            imitate_experiments::layout::offpolicy_dir(&a.out).display()
        )
    })?;
    println!("{} finished runs; report in {}", r.runs, r.report.display());
    Ok(())
}

/// `--reevaluate`: each finished run's re-evaluation, made where it is not current.
fn reevaluate(a: &Args, budgets: &imitate_experiments::offpolicy::OffPolicyBudgets) -> Result<()> {
    use imitate_experiments::offpolicy::reevaluate::{reevaluate_all, Outcome};
    let mut on_run = |label: &str, o: &Outcome| match o {
        Outcome::Made => eprintln!("re-evaluated {label}"),
        Outcome::Current => {}
        Outcome::Held(holder) => {
            eprintln!("not re-evaluated: {label} (another process holds it: {holder})")
        }
        Outcome::Unavailable(why) => eprintln!("not re-evaluated: {label} ({why})"),
    };
    reevaluate_all(&a.out, budgets, a.budget.into(), &mut on_run)
        .with_context(|| format!("re-evaluating the runs in {}", a.out.display()))
}

/// Prints what a report wrote, and (on stderr) each run it left out as inconsistent.
pub fn print_summary(r: &imitate_experiments::report::ReportSummary) {
    for bad in &r.inconsistent {
        eprintln!(
            "warning: {} left out of the report, its files disagree: {}",
            bad.dir.display(),
            bad.problems.join("; ")
        );
    }
    let left_out = match r.inconsistent.len() {
        0 => String::new(),
        n => format!(" ({n} inconsistent, left out)"),
    };
    println!(
        "{} runs{left_out}; report: {}; raw numbers: {}",
        r.runs,
        r.report.display(),
        r.csv.display()
    );
}
