//! Run directories: resolved config, `metrics.csv`, atomic checkpoints, resumption, and the
//! training loop shared by every iterative algorithm.
//!
//! ```text
//! RUN/config.json            the fully resolved configuration, with the CPUs it ran on
//!                            (`compute`) and the warnings about its setup (`warnings`)
//! RUN/metrics.csv            one row per iteration
//! RUN/checkpoint.safetensors weights, optimiser moments and (as metadata) counters, generators,
//!                            environment states: all a resume needs, in one atomically written file
//! RUN/policy.{safetensors,json}  the final policy, what `imitate eval` reads
//! RUN/.lock                  held by the process running it (see [`crate::dir_lock`])
//! ```

use crate::clocks::{Clocks, Spent, CPU_SECONDS, WALL_SECONDS};
use crate::dir_lock::DirLock;
use candle_core::Tensor;
use imitate::checkpoint::{Checkpoint, Restore};
use imitate::divergence::{At, DivergenceGuard};
use imitate::trainer::{Row, Trainer};
use imitate::{Error, Result};
use serde::Serialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// A run directory, locked ([`DirLock`]) for as long as this value lives.
pub struct RunDir {
    path: PathBuf,
    _lock: DirLock,
    /// The digest of the demonstrations bound by [`RunDir::bind_demos`].
    demos: std::cell::OnceCell<String>,
}

/// The file name of a run's configuration.
pub const CONFIG: &str = "config.json";
/// The key of `config.json` listing the CPUs and kernel paths a run ran on.
pub const COMPUTE: &str = "compute";
/// The key of `config.json` listing the warnings about the run's setup (demonstrations too
/// small to imitate from, ...), kept across resumes.
pub const WARNINGS: &str = "warnings";
/// The key of `config.json` holding the SHA-256 digest of the demonstrations an imitation run
/// trains on ([`imitate::imitation::Demonstrations::digest`]): recorded when it starts, checked
/// whenever it resumes ([`RunDir::bind_demos`]).
pub const DEMOS_DIGEST: &str = "demos_sha256";
/// The file name of a run's metrics.
pub const METRICS: &str = "metrics.csv";
/// The file name of a run's checkpoint.
pub const CHECKPOINT: &str = "checkpoint.safetensors";
/// The file name of behaviour cloning's report (epochs, best epoch, validation loss).
pub const BC_REPORT: &str = "bc_report.json";

/// Every file a run writes in its directory: what starting it afresh deletes.
const RUN_FILES: [&str; 8] = [
    CONFIG,
    METRICS,
    CHECKPOINT,
    BC_REPORT,
    imitate::policy::POLICY_WEIGHTS,
    imitate::policy::POLICY_META,
    crate::pipeline::ATTENTION_FILE,
    crate::layout::RUN_COMMIT,
];

/// What a run directory holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Holds {
    /// No run (none of `config.json`, a checkpoint, a policy).
    Nothing,
    /// A run stopped before its first checkpoint: a configuration, no checkpoint, no policy.
    Unstarted,
    /// A checkpoint to resume from (and perhaps a policy: a finished run).
    Checkpoint,
    /// A policy and no checkpoint (behaviour cloning, which has none).
    PolicyOnly,
}

impl Holds {
    fn of(path: &Path) -> Self {
        let has = |f: &str| path.join(f).exists();
        match (
            has(CONFIG),
            has(CHECKPOINT),
            has(imitate::policy::POLICY_META),
        ) {
            (_, true, _) => Holds::Checkpoint,
            (_, false, true) => Holds::PolicyOnly,
            (true, false, false) => Holds::Unstarted,
            (false, false, false) => Holds::Nothing,
        }
    }
}

/// The refusal of `--resume` on `path`, which holds `holds` and so nothing to resume.
fn nothing_to_resume(path: &Path, holds: Holds) -> Error {
    let p = path.display();
    Error::Config(match holds {
        Holds::Unstarted => format!(
            "--resume: {p} holds a run that stopped before its first checkpoint, so there is \
             nothing to resume; run the same command without --resume to start it again"
        ),
        Holds::PolicyOnly => format!(
            "--resume: {p} holds a finished run without a checkpoint (nothing to resume); \
             pass --force instead to train it again"
        ),
        _ => format!("--resume: {p} holds no run (no {CHECKPOINT}) to resume from"),
    })
}

/// Refuses a row whose columns are not those of `metrics.csv`'s header, which would shift
/// every value after the first difference under the wrong name.
fn check_header(p: &Path, row: &Row) -> Result<()> {
    use std::io::BufRead;
    let f = std::fs::File::open(p).map_err(|e| Error::io(p, e))?;
    let mut header = String::new();
    std::io::BufReader::new(f)
        .read_line(&mut header)
        .map_err(|e| Error::io(p, e))?;
    let names: Vec<&str> = row.0.iter().map(|(n, _)| n.as_str()).collect();
    if header.trim_end().split(',').eq(names.iter().copied()) {
        return Ok(());
    }
    Err(Error::bad_file(
        p,
        format!(
            "its header's columns differ from this run's row's ({}); was it written by another \
             configuration?",
            names.join(",")
        ),
    ))
}

/// The configuration saved in run directory `dir`, without [`COMPUTE`], [`WARNINGS`] and
/// [`DEMOS_DIGEST`] (what the run recorded about itself, not how it was configured).
pub fn read_config<T: serde::de::DeserializeOwned>(dir: &Path) -> Result<T> {
    let path = dir.join(CONFIG);
    let mut value: serde_json::Value = imitate::io::read_json(&path)?;
    if let serde_json::Value::Object(map) = &mut value {
        map.remove(COMPUTE);
        map.remove(WARNINGS);
        map.remove(DEMOS_DIGEST);
    }
    serde_json::from_value(value).map_err(|e| Error::bad_file(&path, e.to_string()))
}

impl RunDir {
    /// Opens `path` for a new run, or for resuming one, and locks it for the life of the
    /// value: a directory another process has open is refused ([`Error::InUse`]). Under the
    /// lock, temporaries that killed writers left are removed.
    ///
    /// A directory that already holds a run (a checkpoint or a policy) is refused unless `force`
    /// (its run files are deleted first) or `resume` (it must hold a checkpoint). One that holds
    /// a run stopped before its first checkpoint (a `config.json` alone: nothing to resume) is
    /// started again, with a warning, and refused with `resume`.
    pub fn open(path: &Path, force: bool, resume: bool) -> Result<Self> {
        if resume && !path.is_dir() {
            return Err(nothing_to_resume(path, Holds::Nothing));
        }
        let lock = DirLock::acquire(path)?;
        imitate::io::remove_stale_temporaries(path)?;
        let holds = Holds::of(path);
        match (resume, holds) {
            (true, Holds::Checkpoint) => {}
            (true, _) => return Err(nothing_to_resume(path, holds)),
            (false, Holds::Checkpoint | Holds::PolicyOnly) if !force => {
                return Err(Error::RunExists(path.to_path_buf()))
            }
            (false, _) => {
                if holds == Holds::Unstarted {
                    tracing::warn!(
                        "{} holds a run that stopped before its first checkpoint; starting it again",
                        path.display()
                    );
                }
                remove_run_files(path)?;
            }
        }
        Ok(Self {
            path: path.to_path_buf(),
            _lock: lock,
            demos: std::cell::OnceCell::new(),
        })
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes the resolved configuration, with [`COMPUTE`]: the CPUs and kernel paths the run
    /// has run on ([`imitate::nn::ComputeInfo`]), this process's added to those of earlier
    /// segments of a resumed run; and the [`WARNINGS`] recorded so far.
    pub fn write_config<T: Serialize>(&self, config: &T) -> Result<()> {
        let path = self.path.join(CONFIG);
        let mut compute = self.compute_history()?;
        let now = imitate::nn::ComputeInfo::current()?;
        if !compute.contains(&now) {
            compute.push(now);
        }
        let warnings = self.warnings()?;
        let demos = match self.demos.get() {
            Some(d) => Some(d.clone()),
            None => self.recorded_value::<String>(DEMOS_DIGEST)?,
        };
        let mut value = serde_json::to_value(config)
            .map_err(|e| Error::bad_file(&path, format!("cannot serialize: {e}")))?;
        if let serde_json::Value::Object(map) = &mut value {
            map.insert(COMPUTE.into(), serde_json::json!(compute));
            map.insert(WARNINGS.into(), serde_json::json!(warnings));
            if let Some(d) = demos {
                map.insert(DEMOS_DIGEST.into(), serde_json::json!(d));
            }
        }
        imitate::io::write_json_atomic(&path, &value)
    }

    /// Binds the run to the demonstrations `demos` (read from `file`), for
    /// [`Self::write_config`] to record their digest. A run that recorded another digest is
    /// refused, before anything is written: its demonstrations were replaced since it began.
    /// A resumed run that began before digests were kept gets the digest now, and a warning
    /// to record (its earlier segments may have trained on other demonstrations).
    pub fn bind_demos(
        &self,
        demos: &imitate::imitation::Demonstrations,
        file: &Path,
    ) -> Result<Option<String>> {
        let digest = demos.digest();
        let short = |d: &str| d.chars().take(12).collect::<String>();
        let warning = match self.recorded_value::<String>(DEMOS_DIGEST)? {
            Some(d) if d != digest => {
                return Err(Error::Config(format!(
                    "{}: the demonstrations in {} are not the ones this run began with \
                     (SHA-256 {}..., now {}...): put the original file back, or start the run \
                     afresh",
                    self.path.display(),
                    file.display(),
                    short(&d),
                    short(&digest)
                )))
            }
            Some(_) => None,
            None if self.path.join(CHECKPOINT).exists() => Some(format!(
                "the demonstrations' digest (SHA-256 {}...) was first recorded when this run \
                 resumed: it began before digests were kept, so its earlier segments may have \
                 trained on other demonstrations",
                short(&digest)
            )),
            None => None,
        };
        let _ = self.demos.set(digest);
        Ok(warning)
    }

    /// Reads the configuration back (for `--resume`): [`read_config`] of this directory.
    pub fn read_config<T: serde::de::DeserializeOwned>(&self) -> Result<T> {
        read_config(&self.path)
    }

    /// The [`COMPUTE`] list of the `config.json` there is (empty for a new run or one made
    /// before it was recorded).
    pub fn compute_history(&self) -> Result<Vec<imitate::nn::ComputeInfo>> {
        self.recorded(COMPUTE)
    }

    /// The [`WARNINGS`] of the `config.json` there is (empty for a new run or one made before
    /// they were recorded).
    pub fn warnings(&self) -> Result<Vec<String>> {
        self.recorded(WARNINGS)
    }

    /// Prints each of `new` on stderr (a `tracing` warning) and adds those not yet there to
    /// the [`WARNINGS`] of the `config.json` written by [`Self::write_config`].
    pub fn record_warnings(&self, new: &[String]) -> Result<()> {
        for w in new {
            tracing::warn!("{w}");
        }
        let mut all = self.warnings()?;
        let fresh: Vec<_> = new.iter().filter(|w| !all.contains(w)).cloned().collect();
        if fresh.is_empty() {
            return Ok(());
        }
        all.extend(fresh);
        let path = self.path.join(CONFIG);
        let mut value: serde_json::Value = imitate::io::read_json(&path)?;
        if let serde_json::Value::Object(map) = &mut value {
            map.insert(WARNINGS.into(), serde_json::json!(all));
        }
        imitate::io::write_json_atomic(&path, &value)
    }

    /// The list under `key` of the `config.json` there is (empty without the file or the key).
    fn recorded<T: serde::de::DeserializeOwned>(&self, key: &str) -> Result<Vec<T>> {
        Ok(self.recorded_value(key)?.unwrap_or_default())
    }

    /// The value under `key` of the `config.json` there is (`None` without the file or the
    /// key).
    fn recorded_value<T: serde::de::DeserializeOwned>(&self, key: &str) -> Result<Option<T>> {
        let path = self.path.join(CONFIG);
        if !path.exists() {
            return Ok(None);
        }
        let value: serde_json::Value = imitate::io::read_json(&path)?;
        match value.get(key) {
            None => Ok(None),
            Some(v) => serde_json::from_value(v.clone())
                .map(Some)
                .map_err(|e| Error::bad_file(&path, format!("`{key}`: {e}"))),
        }
    }

    /// Appends a row to `metrics.csv`, writing the header first when the file is new. Numbers
    /// are written as Rust's shortest round-trip form; NaN as an empty cell.
    pub fn append_metrics(&self, row: &Row) -> Result<()> {
        let p = self.path.join(METRICS);
        let new = !p.exists();
        if !new {
            check_header(&p, row)?;
        }
        let f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&p)
            .map_err(|e| Error::io(&p, e))?;
        let mut w = csv::WriterBuilder::new()
            .terminator(csv::Terminator::Any(b'\n'))
            .from_writer(f);
        let bad = |e: csv::Error| Error::bad_file(&p, format!("cannot write: {e}"));
        if new {
            w.write_record(row.0.iter().map(|(n, _)| n.as_str()))
                .map_err(bad)?;
        }
        let cell = |v: f64| {
            if v.is_nan() {
                String::new()
            } else {
                format!("{v}")
            }
        };
        w.write_record(row.0.iter().map(|(_, v)| cell(*v)))
            .map_err(bad)?;
        w.flush().map_err(|e| Error::io(&p, e))
    }

    /// Keeps the header and the first `rows` rows of `metrics.csv` (used when resuming from a
    /// checkpoint taken after `rows` iterations), atomically.
    pub fn truncate_metrics(&self, rows: usize) -> Result<()> {
        let p = self.path.join(METRICS);
        if !p.exists() {
            return Ok(());
        }
        let text = std::fs::read_to_string(&p).map_err(|e| Error::io(&p, e))?;
        let kept: Vec<&str> = text.lines().take(rows + 1).collect();
        imitate::io::write_atomic(&p, (kept.join("\n") + "\n").as_bytes())
    }

    /// Writes `ck` atomically: its tensors, and its JSON state as the file's metadata.
    pub fn save_checkpoint(&self, ck: Checkpoint) -> Result<()> {
        let (tensors, state) = ck.into_parts();
        let meta = HashMap::from([("state".to_string(), state.to_string())]);
        imitate::io::save_tensors(&self.path.join(CHECKPOINT), &tensors, Some(meta))
    }

    /// Reads the checkpoint.
    pub fn load_checkpoint(&self) -> Result<CheckpointFile> {
        let path = self.path.join(CHECKPOINT);
        let (tensors, meta) = imitate::io::load_tensors(&path)?;
        let state = meta
            .get("state")
            .ok_or_else(|| Error::bad_file(&path, "metadata lacks `state`"))?;
        let state: serde_json::Value = serde_json::from_str(state)
            .map_err(|e| Error::bad_file(&path, format!("metadata `state` is not JSON: {e}")))?;
        Ok(CheckpointFile {
            tensors,
            state,
            path,
        })
    }
}

/// A checkpoint file's contents.
pub struct CheckpointFile {
    /// Its tensors.
    pub tensors: HashMap<String, Tensor>,
    /// Its JSON state.
    pub state: serde_json::Value,
    /// Where it was read from.
    pub path: PathBuf,
}

impl CheckpointFile {
    /// A reader of it, naming the file in every error.
    pub fn reader(&self) -> Restore<'_> {
        Restore::new(&self.tensors, &self.state, &self.path)
    }
}

/// How [`train`] reports progress after each iteration.
pub struct Progress<'a> {
    /// Environment steps so far.
    pub env_steps: u64,
    /// The budget.
    pub total_steps: u64,
    /// The iteration's metrics.
    pub row: &'a Row,
}

/// Runs `trainer` until it has taken `total_steps` environment steps, appending a metrics row
/// per iteration (led by `iteration`, `env_steps`, `wall_seconds` and, for runs that log it,
/// `cpu_seconds`: [`crate::clocks`]) and checkpointing before the first iteration, every `checkpoint_every`
/// iterations and at the end.
/// With `resume`, it first restores the run's checkpoint (and drops metrics rows after it).
/// Every iteration's row and [`Trainer::vitals`] go through `guard` after the row is written
/// and before any checkpoint: a diverged iteration stops training with
/// [`Error::Diverged`], its row in `metrics.csv` and the checkpoint before it kept.
/// A stop requested through [`imitate::interrupt`] ends training after the current iteration,
/// with its checkpoint saved, as [`Error::Interrupted`].
/// Returns the rows of this invocation and what the whole run took.
pub fn train(
    trainer: &mut dyn Trainer,
    run: &RunDir,
    total_steps: u64,
    checkpoint_every: u64,
    resume: bool,
    guard: &DivergenceGuard,
    progress: &mut dyn FnMut(&Progress<'_>),
) -> Result<(Vec<Row>, Spent)> {
    let mut iteration = 0u64;
    let mut saved_state = None;
    if resume {
        let file = run.load_checkpoint()?;
        trainer.restore(&file.reader().nested("trainer")?)?;
        iteration = file
            .state
            .get("iteration")
            .and_then(|v| v.as_u64())
            .unwrap_or(0);
        saved_state = Some(file.state);
        run.truncate_metrics(iteration as usize)?;
    }
    let clocks = Clocks::start(saved_state.as_ref());
    let save = |it: u64, trainer: &dyn Trainer| -> Result<()> {
        let mut ck = Checkpoint::new();
        ck.set("iteration", it)?;
        ck.set(WALL_SECONDS, clocks.wall())?;
        if let Some(cpu) = clocks.cpu() {
            ck.set(CPU_SECONDS, cpu)?;
        }
        ck.nest("trainer", trainer.checkpoint()?);
        run.save_checkpoint(ck)
    };
    if !resume {
        // The initial state: the checkpoint a run that diverges in its first iterations keeps.
        save(0, trainer)?;
    }
    let mut rows = Vec::new();
    while trainer.env_steps() < total_steps {
        let mut row = trainer.iterate()?;
        iteration += 1;
        row.0.insert(0, ("iteration".into(), iteration as f64));
        row.0
            .insert(1, ("env_steps".into(), trainer.env_steps() as f64));
        row.0.insert(2, (WALL_SECONDS.into(), clocks.wall()));
        if let Some(cpu) = clocks.cpu() {
            row.0.insert(3, (CPU_SECONDS.into(), cpu));
        }
        run.append_metrics(&row)?;
        let at = At {
            unit: "iteration",
            n: iteration,
        };
        let vitals = trainer.vitals()?;
        tracing::debug!(iteration, ?vitals, "divergence guard");
        guard.check(&row, &vitals, at)?;
        progress(&Progress {
            env_steps: trainer.env_steps(),
            total_steps,
            row: &row,
        });
        rows.push(row);
        let stop = imitate::interrupt::requested();
        if stop || (checkpoint_every > 0 && iteration.is_multiple_of(checkpoint_every)) {
            save(iteration, trainer)?;
        }
        if stop {
            return Err(Error::Interrupted {
                at: format!("iteration {iteration}"),
                checkpoint: true,
            });
        }
    }
    save(iteration, trainer)?;
    Ok((rows, clocks.spent()))
}

/// Deletes the files of the run in `path` (those there are).
fn remove_run_files(path: &Path) -> Result<()> {
    for f in RUN_FILES {
        let p = path.join(f);
        if p.exists() {
            std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
        }
    }
    Ok(())
}

/// Reads `(env_steps, column)` pairs from a run's `metrics.csv`, skipping empty cells.
pub fn read_curve(metrics: &Path, column: &str) -> Result<Vec<(f64, f64)>> {
    let bad = |e: csv::Error| Error::bad_file(metrics, e.to_string());
    let mut r = csv::ReaderBuilder::new()
        .flexible(true)
        .from_path(metrics)
        .map_err(bad)?;
    let header = r.headers().map_err(bad)?.clone();
    let find = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| Error::bad_file(metrics, format!("no column `{name}`")))
    };
    let (xi, yi) = (find("env_steps")?, find(column)?);
    let mut out = Vec::new();
    for record in r.records() {
        let record = record.map_err(bad)?;
        if let (Some(x), Some(y)) = (record.get(xi), record.get(yi)) {
            if let (Ok(x), Ok(y)) = (x.parse::<f64>(), y.parse::<f64>()) {
                out.push((x, y));
            }
        }
    }
    Ok(out)
}
