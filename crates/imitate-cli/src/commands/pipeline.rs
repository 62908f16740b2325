//! `imitate pipeline`: the whole pipeline on one task: expert, demonstrations, BC, GAIL, evaluation, a plot.

use super::output::bar;
use anyhow::{Context, Result};
use imitate_experiments::pipeline::{self, Tick};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Output directory.
    #[arg(long, default_value = "runs/cartpole")]
    out: PathBuf,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Replace results already in the output directory.
    #[arg(long)]
    force: bool,
}

/// Runs `imitate pipeline`.
pub fn run(a: Args) -> Result<()> {
    let config = pipeline::PipelineConfig {
        seed: a.seed,
        ..Default::default()
    };
    let pb = std::cell::RefCell::new(bar("starting"));
    let mut on_stage = |name: &str| {
        let mut b = pb.borrow_mut();
        b.finish_and_clear();
        *b = bar(name);
        eprintln!("== {name}");
    };
    let mut on_tick = |t: Tick| {
        let b = pb.borrow();
        b.set_length(t.total);
        b.set_position(t.done.min(t.total));
        if let Some(v) = t.latest {
            b.set_message(format!("latest {v:.2}"));
        }
    };
    let s = pipeline::run_pipeline(&config, &a.out, a.force, &mut on_stage, &mut on_tick)
        .with_context(|| format!("running the pipeline in {}", a.out.display()))?;
    pb.borrow().finish_and_clear();
    println!(
        "{:<8} {:>10} {:>8} {:>10}",
        "policy", "return", "std", "normalized"
    );
    for r in &s.results {
        println!(
            "{:<8} {:>10.1} {:>8.1} {:>10.3}",
            r.algo, r.mean_return, r.std_return, r.normalized_score
        );
    }
    println!(
        "expert return {:.1}, random return {:.1} ({} episodes)",
        s.results[0].expert_return, s.results[0].random_return, s.results[0].random_episodes
    );
    let total: f64 = s.stage_seconds.iter().map(|(_, t)| t).sum();
    println!(
        "stages: {}",
        s.stage_seconds
            .iter()
            .map(|(n, t)| format!("{n} {t:.1}s"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "total {total:.1} s; summary in {}",
        a.out.join("summary.json").display()
    );
    println!("learning curves: {}", s.plot.display());
    Ok(())
}
