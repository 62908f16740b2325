//! `imitate bench`: throughput figures (printed, never asserted).

use anyhow::Result;

/// Options of `imitate bench`.
#[derive(clap::Args)]
pub struct BenchArgs {}

/// Runs the benchmarks.
pub fn run(_a: BenchArgs) -> Result<()> {
    Ok(())
}
