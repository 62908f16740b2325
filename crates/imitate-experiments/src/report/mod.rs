//! `imitate report`: tables with bootstrap confidence intervals and IQMs, the paper's claims
//! with verdicts, `runs.csv`, and plots, rebuilt from the finished runs of a results directory
//! ([`crate::layout`]).
//!
//! * `consistency`: whether a finished run's files agree (inconsistent runs are left out, and
//!   listed at the top of `REPORT.md`).
//! * `scan`: the finished runs, each task's expert and random returns, the budget reported.
//! * `curves`: training curves of several runs on one grid.
//! * `tables`: `runs.csv`, the header, the tasks and the figures' tables.
//! * `settings`: the GAIL settings, from the runs' `config.json`.
//! * `plots`: the figures' plots and the diagnostics.
//! * `claims`: the claims as a table of rows, and the one function that evaluates a row.

mod claims;
mod consistency;
mod curves;
mod plots;
pub(crate) mod scan;
mod settings;
mod tables;

pub use scan::{Inconsistent, RunResult, Scale};

use crate::layout::{Baseline, Figure};
use crate::Result;
use std::path::{Path, PathBuf};

/// The methods, from the core's registry: the report's one import of them.
use imitate::imitation::Method;

/// Resamples of every confidence interval of the tables and claims.
const RESAMPLES: usize = 10_000;

/// What [`report`] wrote.
#[derive(Debug, Clone)]
pub struct ReportSummary {
    /// `REPORT.md`.
    pub report: PathBuf,
    /// `runs.csv`.
    pub csv: PathBuf,
    /// The plots.
    pub plots: Vec<PathBuf>,
    /// Runs found (and reported).
    pub runs: usize,
    /// Finished runs whose files disagree, left out of the report.
    pub inconsistent: Vec<Inconsistent>,
}

/// The figures' tables and the claims again, on the runs of the tuned baseline (`results` its
/// view): each claim gets a verdict under both. Returns the figures' plots (`tuned_...`).
fn tuned_sections(md: &mut String, out: &Path, results: &scan::Results) -> Result<Vec<PathBuf>> {
    md.push_str(
        "\n# The tuned baseline\n\n\
         The same figures and claims with every adversarial method started from the \
         discriminator settings a committed sweep chose for the task (`--disc-preset tuned`; \
         `crates/imitate/src/imitation/tuned.rs`): GAIL is the tuned GAIL, and GAIL-norm, GAIL-1 \
         and GAIL-2 add the paper's normalization and/or attention to it. Tasks without a sweep \
         are not run; BC has no discriminator, so its runs are the paper's.\n",
    );
    let mut plots = Vec::new();
    for fig in Figure::ALL {
        let tasks = results.tasks_of(fig);
        tables::figure(md, fig, &tasks, results);
        if !tasks.is_empty() {
            plots.extend(plots::figure(out, fig, &tasks, results)?);
        }
    }
    claims::sections(md, results);
    Ok(plots)
}

/// Rebuilds `REPORT.md`, `runs.csv` and the plots of `out` from its finished runs whose files
/// agree (the others are listed at the top of `REPORT.md` and in the summary). `commands`
/// are the `imitate reproduce` commands that made them, one a line, oldest first.
pub fn report(
    out: &Path,
    budgets: &crate::layout::Budgets,
    commands: &str,
) -> Result<ReportSummary> {
    let results = scan::Results::scan(out)?;
    let csv_path = out.join("runs.csv");
    tables::write_runs_csv(&csv_path, &results.all)?;

    let mut md = String::new();
    tables::header(&mut md, out, &results, commands, &crate::layout::commit());
    tables::inconsistent(&mut md, &results.inconsistent);
    tables::tasks(&mut md, &results, budgets);
    let mut plots = Vec::new();
    for fig in Figure::ALL {
        let tasks = results.tasks_of(fig);
        tables::figure(&mut md, fig, &tasks, &results);
        if !tasks.is_empty() {
            plots.extend(plots::figure(out, fig, &tasks, &results)?);
        }
    }
    settings::gail_settings(&mut md, &results)?;
    md.push_str("\n## Gradients and the discriminator\n\n");
    let diagnostics = plots::diagnostics(out, &results)?;
    tables::file_list(&mut md, &diagnostics, &|name| format!("- `{name}`"));
    plots.extend(diagnostics);
    claims::sections(&mut md, &results);
    if results.any_under(Baseline::Tuned) {
        plots.extend(tuned_sections(
            &mut md,
            out,
            &results.under(Baseline::Tuned),
        )?);
    }
    md.push_str(
        "\n## Plots\n\nThe paper's settings, then the tuned baseline's (`tuned_...`); the \
         diagnostics are the paper's settings' runs.\n\n",
    );
    tables::file_list(&mut md, &plots, &|name| {
        format!("- [{name}]({name}) (and `.svg`)")
    });

    let report_path = out.join("REPORT.md");
    imitate::io::write_atomic(&report_path, md.as_bytes())?;
    Ok(ReportSummary {
        report: report_path,
        csv: csv_path,
        plots,
        runs: results.all.len(),
        inconsistent: results.inconsistent,
    })
}
