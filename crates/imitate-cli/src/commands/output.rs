//! What the commands that write a run directory share: `--force`, `--resume`,
//! `--checkpoint-every`, the progress bar.

use anyhow::{bail, Result};
use imitate_experiments::pipeline::{OutputMode, Tick, TrainOutcome};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct OutputArgs {
    /// Overwrite a run already in the output directory.
    #[arg(long, conflicts_with = "resume")]
    pub force: bool,
    /// Continue the run in DIR (default: --out) from its last checkpoint, with its saved
    /// configuration (an expert's --steps, if given, becomes its budget).
    #[arg(long, value_name = "DIR", num_args = 0..=1)]
    pub resume: Option<Option<PathBuf>>,
    /// Iterations between checkpoints (one is also written before the first iteration and at
    /// the end; 0: only those).
    #[arg(long, default_value_t = 50)]
    pub checkpoint_every: u64,
}

pub fn bar(label: &str) -> ProgressBar {
    let pb = if std::env::var_os("IMITATE_NO_PROGRESS").is_some() {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(0)
    };
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix:>18} [{bar:30}] {pos}/{len} {per_sec} ETA {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    pb.set_prefix(label.to_string());
    pb
}

pub fn ticker<'a>(pb: &'a ProgressBar, what: &'static str) -> impl FnMut(Tick) + 'a {
    move |t: Tick| {
        pb.set_length(t.total);
        pb.set_position(t.done.min(t.total));
        if let Some(v) = t.latest {
            pb.set_message(format!("{what} {v:.2}"));
        }
    }
}

pub fn output_mode(o: &OutputArgs) -> OutputMode {
    OutputMode {
        force: o.force,
        resume: o.resume.is_some(),
    }
}

/// The run directory: `--out`, or the directory given to `--resume`.
pub fn out_dir(out: &Option<PathBuf>, o: &OutputArgs) -> Result<PathBuf> {
    match (out, &o.resume) {
        (Some(a), Some(Some(b))) if a != b => bail!(
            "--out {} and --resume {} name different directories; give one",
            a.display(),
            b.display()
        ),
        (Some(a), _) => Ok(a.clone()),
        (None, Some(Some(b))) => Ok(b.clone()),
        (None, _) => bail!("--out DIR is required (or --resume DIR to continue a run)"),
    }
}

/// Prints where a training job saved `what` (`expert`, `policy`) and its evaluation.
pub fn print_outcome(what: &str, out: &TrainOutcome) {
    println!(
        "{what} saved in {}: {} env steps in {:.1} s; evaluation over {} episodes: {:.1} +- {:.1}",
        out.dir.display(),
        out.env_steps,
        out.wall_seconds,
        out.eval.episodes,
        out.eval.mean_return,
        out.eval.std_return
    );
}
