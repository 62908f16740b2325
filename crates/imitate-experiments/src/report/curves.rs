//! Training curves of several runs on one grid of environment steps, and what the claims
//! read from them.

use super::scan::{RunResult, Scale};
use crate::run::read_curve;
use imitate::stats::mean;

/// Points of every curve: evenly spaced up to the longest run.
pub const CURVE_POINTS: usize = 40;

/// Values of `column` of `metrics.csv` at [`CURVE_POINTS`] evenly spaced steps (the last logged
/// value at or before each, through `transform`), one vector per run with any, plus the grid.
pub fn curves(
    runs: &[&RunResult],
    column: &str,
    transform: &dyn Fn(f64) -> f64,
) -> (Vec<f64>, Vec<Vec<f64>>) {
    let per_run: Vec<Vec<(f64, f64)>> = runs
        .iter()
        .map(|r| read_curve(&r.dir.join(crate::run::METRICS), column).unwrap_or_default())
        .collect();
    let max_x = per_run
        .iter()
        .filter_map(|c| c.last().map(|p| p.0))
        .fold(0.0f64, f64::max);
    let grid: Vec<f64> = (1..=CURVE_POINTS)
        .map(|i| max_x * i as f64 / CURVE_POINTS as f64)
        .collect();
    let values = per_run
        .iter()
        .filter(|c| !c.is_empty())
        .map(|c| {
            grid.iter()
                .map(|&x| {
                    let v = c
                        .iter()
                        .take_while(|p| p.0 <= x)
                        .last()
                        .map_or(c[0].1, |p| p.1);
                    transform(v)
                })
                .collect()
        })
        .collect();
    (grid, values)
}

/// The normalized training return (`ep_return_mean`) of each run on the grid.
pub fn training_returns(runs: &[&RunResult], scale: Scale) -> Vec<Vec<f64>> {
    curves(runs, "ep_return_mean", &|v| scale.norm(v)).1
}

/// Per run, the mean normalized training return over the first quarter of the budget.
pub fn early_training(runs: &[&RunResult], scale: Scale) -> Vec<f64> {
    training_returns(runs, scale)
        .iter()
        .map(|v| mean(&v[..CURVE_POINTS / 4]))
        .collect()
}

/// Per run, the standard deviation of the normalized training return over the second half.
pub fn late_wobble(runs: &[&RunResult], scale: Scale) -> Vec<f64> {
    training_returns(runs, scale)
        .iter()
        .map(|v| {
            let h = &v[CURVE_POINTS / 2..];
            let mu = mean(h);
            (h.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / h.len() as f64).sqrt()
        })
        .collect()
}
