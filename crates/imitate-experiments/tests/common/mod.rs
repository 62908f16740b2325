//! What the library's integration tests share.
#![allow(dead_code)] // each test binary uses its own subset

use imitate_experiments::{clocks, run};
use std::path::Path;

/// The lines of `dir`'s `metrics.csv` without its clock columns (wall and CPU seconds): what
/// two runs of one seed must agree on.
pub fn metrics_without_time(dir: &Path) -> Vec<String> {
    let path = dir.join(run::METRICS);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        text.starts_with("iteration,env_steps,wall_seconds,cpu_seconds,"),
        "{text}"
    );
    clocks::without_clocks(&text)
}
