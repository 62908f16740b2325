//! What the library's integration tests share.
#![allow(dead_code)] // each test binary uses its own subset

use imitate_experiments::run;
use std::path::Path;

/// The lines of `dir`'s `metrics.csv` without its `wall_seconds` column, the only one the clock
/// decides: what two runs of one seed must agree on.
pub fn metrics_without_time(dir: &Path) -> Vec<String> {
    let path = dir.join(run::METRICS);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let header = text.lines().next().expect("a header");
    let col = header
        .split(',')
        .position(|h| h == "wall_seconds")
        .expect("a wall_seconds column");
    text.lines()
        .map(|l| {
            let mut cells: Vec<&str> = l.split(',').collect();
            cells.remove(col);
            cells.join(",")
        })
        .collect()
}
