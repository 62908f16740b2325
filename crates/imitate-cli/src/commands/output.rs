//! What the commands that write a run directory share: `--force`, `--resume`,
//! `--checkpoint-every`, the progress bar.

use anyhow::{bail, Result};
use clap::parser::ValueSource;
use clap::ArgMatches;
use imitate_experiments::pipeline::{OutputMode, ResumeOverrides, Tick, TrainOutcome};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct OutputArgs {
    /// Overwrite a run already in the output directory.
    #[arg(long, conflicts_with = "resume")]
    pub force: bool,
    /// Continue the run in DIR (default: --out) from its last checkpoint, with its saved
    /// configuration; only --eval-episodes and --checkpoint-every may be given with it, and a new
    /// budget (--steps; DAgger's --rounds), which a finished run trains on to. A run whose
    /// training finished, with no larger budget, only saves and evaluates its policy.
    #[arg(long, value_name = "DIR", num_args = 0..=1)]
    pub resume: Option<Option<PathBuf>>,
    /// Iterations between checkpoints (one is also written before the first iteration and at
    /// the end; 0: only those).
    #[arg(long, default_value_t = imitate_experiments::pipeline::CHECKPOINT_EVERY)]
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

/// The long names of the flags of `A` given on the command line (`m`: its command's matches).
pub fn given_flags<A: clap::Args>(m: &ArgMatches) -> Vec<String> {
    A::augment_args(clap::Command::new("flags"))
        .get_arguments()
        .filter(|a| m.value_source(a.get_id().as_str()) == Some(ValueSource::CommandLine))
        .filter_map(|a| a.get_long().map(str::to_string))
        .collect()
}

/// Flags a resumed run takes besides those naming its directory: its evaluation settings.
const RESUME_FLAGS: [&str; 2] = ["eval-episodes", "checkpoint-every"];

/// At `--resume` of the run in `dir`: refuses every flag of `given` that would change its
/// training (all but `--out`, `--resume`, [`RESUME_FLAGS`] and `extra`), and returns the
/// evaluation settings given (`eval_episodes` and `o`'s), which replace the saved ones.
pub fn resume_overrides(
    given: &[String],
    extra: &[&str],
    eval_episodes: usize,
    o: &OutputArgs,
    dir: &Path,
) -> Result<ResumeOverrides> {
    let takes = |f: &str| ["out", "resume"].contains(&f) || RESUME_FLAGS.contains(&f);
    if let Some(f) = given
        .iter()
        .find(|f| !takes(f) && !extra.contains(&f.as_str()))
    {
        let mut may: Vec<String> = RESUME_FLAGS
            .iter()
            .chain(extra)
            .map(|f| format!("--{f}"))
            .collect();
        let last = may.pop().unwrap_or_default();
        bail!(
            "--{f} cannot be given with --resume: the run in {} trains on with the configuration \
             saved in its config.json; at --resume only {} and {last} may change",
            dir.display(),
            may.join(", ")
        );
    }
    let has = |f: &str| given.iter().any(|g| g == f);
    Ok(ResumeOverrides {
        eval_episodes: has("eval-episodes").then_some(eval_episodes),
        checkpoint_every: has("checkpoint-every").then_some(o.checkpoint_every),
    })
}
