//! `runs.csv` and the tables of `REPORT.md`: the header, the tasks, and one table of final
//! scores per figure with the raw numbers under it.

use super::scan::{Results, RunResult};
use super::RESAMPLES;
use crate::layout::Figure;
use crate::layout::{unavailable, Budget, Budgets};
use crate::{Error, Result};
use imitate::stats::{bootstrap_ci, iqm, mean};
use std::fmt::Write as _;
use std::path::Path;

/// The columns of `runs.csv`.
const CSV_HEADER: [&str; 10] = [
    "task",
    "method",
    "seed",
    "budget",
    "baseline",
    "env_steps",
    "eval_return",
    "normalized_score",
    "wall_seconds",
    "commit",
];

/// Writes every finished run (of either budget) to `path`, one row each.
pub fn write_runs_csv(path: &Path, runs: &[RunResult]) -> Result<()> {
    let bad = |e: csv::Error| Error::bad_file(path, format!("cannot write CSV: {e}"));
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(CSV_HEADER).map_err(bad)?;
    for r in runs {
        w.write_record([
            r.key.task.clone(),
            r.key.method.name().to_string(),
            r.key.seed.to_string(),
            r.budget.clone(),
            r.key.baseline.name().to_string(),
            r.env_steps.to_string(),
            r.eval_return.to_string(),
            r.score.to_string(),
            r.wall_seconds.to_string(),
            r.commit.clone(),
        ])
        .map_err(bad)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::bad_file(path, format!("cannot write CSV: {e}")))?;
    imitate::io::write_atomic(path, &bytes)
}

/// The warning, right under the header, that runs whose files disagree were left out (nothing
/// where there are none).
pub fn inconsistent(md: &mut String, runs: &[super::Inconsistent]) {
    if runs.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "\n## WARNING: {} inconsistent run(s) left out\n\n\
         These finished runs have files that disagree (two runs written into one directory, or \
         files of another configuration); they are in no table, plot or claim below. Delete \
         their `policy.json` and run `imitate reproduce` again to redo them.\n",
        runs.len()
    );
    for r in runs {
        let _ = writeln!(md, "- `{}`: {}", r.dir.display(), r.problems.join("; "));
    }
}

/// The title and the paragraph on how the report was made and how to read it.
pub fn header(md: &mut String, out: &Path, results: &Results, commands: &str, commit: &str) {
    let command = commands
        .lines()
        .map(str::trim)
        .filter(|c| !c.is_empty())
        .map(|c| format!("`{c}`"))
        .collect::<Vec<_>>()
        .join(", then ");
    let budget = results.budget.name();
    let _ = writeln!(
        md,
        "# Reproduction of the paper's Figures 6, 7 and 8, and a check of its mid-range step\n"
    );
    let _ = writeln!(
        md,
        "Made by {command} (rebuild with `imitate report {}`); report built at commit `{commit}`, \
         each run's commit in `runs.csv`; `{budget}` budget. \
         Scores are normalized: expert = 1, uniform random policy = 0, from the final evaluation \
         (greedy actions, seeds 10000+k). Each cell: mean [95% percentile-bootstrap CI over seeds, \
         {RESAMPLES} resamples], the interquartile mean, and the mean raw evaluation return. Raw \
         numbers: `runs.csv`.\n",
        out.display()
    );
    if results.budget == Budget::Quick {
        let _ = writeln!(
            md,
            "**Quick budget: a smoke test of the pipeline, not a test of the paper's claims.**\n"
        );
    }
}

/// Every task of the budgets file: its scale and budget, or why it was skipped.
pub fn tasks(md: &mut String, results: &Results, budgets: &Budgets) {
    let _ = writeln!(md, "## Tasks\n\n| task | expert return | random return | env steps per run | skipped |\n|---|---|---|---|---|");
    for (task, b) in &budgets.tasks {
        let steps = b.steps(results.budget);
        match (results.scales.get(task), unavailable(task, budgets)) {
            (Some(s), _) => {
                let _ = writeln!(
                    md,
                    "| {task} | {:.1} | {:.1} | {steps} | |",
                    s.expert, s.random
                );
            }
            (None, why) => {
                let why = why.unwrap_or_else(|| "not run".into());
                let _ = writeln!(md, "| {task} | - | - | {steps} | {why} |");
            }
        }
    }
}

/// The seed of the bootstrap of the cell of a figure's `mi`-th method on its `ti`-th task (the
/// table's and the bar plot's).
pub fn cell_seed(mi: usize, ti: usize) -> u64 {
    (mi * 31 + ti) as u64
}

/// A figure's section: final scores by method and task (those of `tasks` that ran), then the
/// raw evaluation returns.
pub fn figure(md: &mut String, fig: Figure, tasks: &[&str], results: &Results) {
    let _ = writeln!(md, "\n## {}{}\n", fig.name(), under(results));
    if tasks.is_empty() {
        let _ = writeln!(md, "No task of this figure could run here (see Tasks).");
        return;
    }
    let _ = write!(md, "| method |");
    for t in tasks {
        let _ = write!(md, " {t} |");
    }
    let _ = writeln!(md, "\n|---|{}", "---|".repeat(tasks.len()));
    for (mi, &m) in fig.methods().iter().enumerate() {
        let _ = write!(md, "| {} |", m.name());
        for (ti, t) in tasks.iter().enumerate() {
            let returns: Vec<f64> = results.runs(t, m).iter().map(|r| r.eval_return).collect();
            let cell = match (returns.is_empty(), results.baseline.skips_method(m)) {
                (true, Some(why)) => format!("not run under it: {why}"),
                _ => fmt_cell(&results.scores(t, m), &returns, cell_seed(mi, ti)),
            };
            let _ = write!(md, " {cell} |");
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(
        md,
        "\nRaw evaluation returns by seed, env steps, wall time:\n"
    );
    for t in tasks {
        for &m in fig.methods() {
            let rs = results.runs(t, m);
            if rs.is_empty() {
                continue;
            }
            let rets: Vec<String> = rs.iter().map(|r| format!("{:.1}", r.eval_return)).collect();
            let wall: f64 = rs.iter().map(|r| r.wall_seconds).sum::<f64>() / rs.len() as f64;
            let _ = writeln!(
                md,
                "- {t} / {}: [{}]; {} steps; {:.0} s per run",
                m.name(),
                rets.join(", "),
                rs[0].env_steps,
                wall
            );
        }
    }
}

/// What a section's title adds under the tuned baseline (nothing under the paper's).
pub fn under(results: &Results) -> &'static str {
    match results.baseline {
        crate::layout::Baseline::Paper => "",
        crate::layout::Baseline::Tuned => " (tuned baseline)",
    }
}

/// `mean [lo, hi] IQM iqm (n=k); return r` of normalized scores `xs` and their raw mean
/// return, `-` without values.
fn fmt_cell(xs: &[f64], returns: &[f64], seed: u64) -> String {
    if xs.is_empty() {
        return "-".into();
    }
    let (lo, hi) = bootstrap_ci(xs, mean, RESAMPLES, 0.05, seed);
    format!(
        "{:.3} [{:.3}, {:.3}] IQM {:.3} (n={}); return {:.1}",
        mean(xs),
        lo,
        hi,
        iqm(xs),
        xs.len(),
        mean(returns)
    )
}

/// A list of files by name, one a line, each as `line` makes it.
pub fn file_list(md: &mut String, files: &[std::path::PathBuf], line: &dyn Fn(&str) -> String) {
    for p in files {
        let name = p
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let _ = writeln!(md, "{}", line(&name));
    }
}
