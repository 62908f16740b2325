//! The report's figures: per figure, final scores as bars and training curves per task; and
//! per task, the diagnostics of the gradient claim (gradient norms, discriminator accuracy).

use super::curves::curves;
use super::scan::Results;
use super::tables::cell_seed;
use super::{Method, RESAMPLES};
use crate::layout::{Baseline, Figure};
use crate::plot::{self, Band, Bar};
use crate::Result;
use imitate::stats::{bootstrap_ci, mean};
use std::path::{Path, PathBuf};

/// The diagnostics: a column of `metrics.csv` and what it is.
const DIAGNOSTICS: [(&str, &str); 3] = [
    ("grad_norm_actor", "policy gradient norm"),
    ("grad_norm_disc", "discriminator gradient norm"),
    (
        "disc_acc_expert",
        "discriminator accuracy on expert samples",
    ),
];

/// Mean and 95% bootstrap band over runs at each point of `grid`.
fn band(label: &str, grid: &[f64], values: &[Vec<f64>]) -> Band {
    let points = grid
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let col: Vec<f64> = values.iter().map(|v| v[i]).collect();
            let (lo, hi) = bootstrap_ci(&col, mean, 1000, 0.05, i as u64);
            (x, mean(&col), lo, hi)
        })
        .collect();
    Band {
        label: label.to_string(),
        points,
    }
}

/// `fig`'s plots on `tasks`: the final scores (`<fig>_scores`), then each task's training
/// curves (`<fig>_<task>_curves`), named `tuned_...` for the tuned baseline's runs. Returns the
/// PNGs, each written with an SVG.
pub fn figure(out: &Path, fig: Figure, tasks: &[&str], results: &Results) -> Result<Vec<PathBuf>> {
    let (name, under) = match results.baseline {
        Baseline::Paper => (fig.name().to_string(), ""),
        Baseline::Tuned => (format!("tuned_{}", fig.name()), " (tuned baseline)"),
    };
    let mut bars = Vec::new();
    for (mi, &m) in fig.methods().iter().enumerate() {
        for (ti, t) in tasks.iter().enumerate() {
            let s = results.scores(t, m);
            if !s.is_empty() {
                let (lo, hi) = bootstrap_ci(&s, mean, RESAMPLES, 0.05, cell_seed(mi, ti));
                bars.push(Bar {
                    group: t.to_string(),
                    label: m.name().into(),
                    value: mean(&s),
                    lo,
                    hi,
                });
            }
        }
    }
    let stem = out.join(format!("{name}_scores"));
    plot::bars(
        &stem,
        &format!(
            "{}{under}: final normalized scores (mean, 95% CI)",
            fig.name()
        ),
        "normalized score",
        &bars,
    )?;
    let mut plots = vec![stem.with_extension("png")];
    for t in tasks {
        let s = results.scales[*t];
        let mut bands = Vec::new();
        for &m in fig.methods().iter().filter(|&&m| m != Method::Bc) {
            let rs = results.runs(t, m);
            if rs.is_empty() {
                continue;
            }
            let (grid, vals) = curves(&rs, "ep_return_mean", &|v| s.norm(v));
            bands.push(band(m.name(), &grid, &vals));
        }
        let stem = out.join(format!("{name}_{t}_curves"));
        plot::band_curves(
            &stem,
            &format!("{}{under}: {t}", fig.name()),
            "environment steps",
            "normalized training return",
            &bands,
        )?;
        plots.push(stem.with_extension("png"));
    }
    Ok(plots)
}

/// Per task with GAIL runs and per diagnostic, its curves for every GAIL method
/// (`diag_<task>_<column>`). Returns the PNGs, each written with an SVG.
pub fn diagnostics(out: &Path, results: &Results) -> Result<Vec<PathBuf>> {
    let mut plots = Vec::new();
    for t in results.scales.keys() {
        for (col, what) in DIAGNOSTICS {
            let mut bands = Vec::new();
            for m in Method::ALL.into_iter().filter(|m| m.is_adversarial()) {
                let rs = results.runs(t, m);
                if rs.is_empty() {
                    continue;
                }
                let (grid, vals) = curves(&rs, col, &|v| v);
                bands.push(band(m.name(), &grid, &vals));
            }
            if bands.is_empty() {
                continue;
            }
            let stem = out.join(format!("diag_{t}_{col}"));
            plot::band_curves(
                &stem,
                &format!("{t}: {what}"),
                "environment steps",
                what,
                &bands,
            )?;
            plots.push(stem.with_extension("png"));
        }
    }
    Ok(plots)
}
