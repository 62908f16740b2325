//! The library's error type.

use std::path::PathBuf;

/// Everything that can go wrong in the library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A tensor operation failed.
    #[error("tensor operation failed: {0}")]
    Candle(#[from] candle_core::Error),
    /// The environment refused something.
    #[error(transparent)]
    Env(#[from] imitate_envs::EnvError),
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A file exists but its content is wrong; the message names the field.
    #[error("{}: {msg}", path.display())]
    BadFile {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the field.
        msg: String,
    },
    /// A configuration value or combination is invalid; the message names it.
    #[error("invalid configuration: {0}")]
    Config(String),
    /// Training produced a NaN or infinity; training stops instead of continuing on it.
    #[error("non-finite value during training: {0}")]
    NonFinite(String),
    /// Training produced a finite value beyond a bound of the [`crate::divergence::DivergenceGuard`];
    /// training stops before any checkpoint holds it.
    #[error(
        "training diverged at {at}: {what} = {value:e} exceeds the bound {bound:e}; training \
         stopped before saving anything of it (a run keeps its checkpoint from before). Lower \
         the learning rate, or raise the bound ({field}) if the run is healthy"
    )]
    Diverged {
        /// What exceeded its bound (a loss column, the largest weight or reward).
        what: String,
        /// Its value.
        value: f64,
        /// The bound.
        bound: f64,
        /// Where in training (`iteration 7`, `epoch 3`).
        at: String,
        /// The configuration field of the bound and its flag
        /// (`divergence.max_loss, flag --max-loss`).
        field: String,
    },
    /// Training stopped on request ([`crate::interrupt`]: a signal to the CLI, Ctrl-C from
    /// Python) after saving its checkpoint.
    #[error("interrupted at {at}; {}", after_interruption(*checkpoint))]
    Interrupted {
        /// Where in training (`iteration 7`; in the off-policy reproduction, the run too:
        /// `HalfCheetah-v5 dac seed 1, iteration 7`).
        at: String,
        /// Whether a checkpoint was saved there (BC keeps none: it starts again).
        checkpoint: bool,
    },
    /// One run of a reproduction failed, as `source` says.
    #[error("{run}: {source}")]
    InRun {
        /// The run in words (`HalfCheetah-v5 dac seed 1`).
        run: String,
        /// How it failed.
        source: Box<Error>,
    },
    /// The output directory already holds a run.
    #[error("{} already holds a run; pass --force to overwrite it or --resume to continue it", .0.display())]
    RunExists(PathBuf),
    /// Another process holds the directory's lock (a run directory, or a results directory of
    /// `imitate reproduce`); `holder` names it (`pid 1234: imitate train ...`).
    #[error("{} is in use by another imitate process ({holder}); wait for it or stop it", path.display())]
    InUse {
        /// The directory.
        path: PathBuf,
        /// The process holding it, as its lock file names it.
        holder: String,
    },
}

/// The library's result type.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
    /// Bad content in `path`.
    pub fn bad_file(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        Error::BadFile {
            path: path.into(),
            msg: msg.into(),
        }
    }
}

/// What goes on after training stopped on request ([`Error::Interrupted`]), with or without a
/// checkpoint saved there.
fn after_interruption(checkpoint: bool) -> &'static str {
    if checkpoint {
        "the checkpoint saved then continues with --resume (Python: resume=True; a \
         reproduction: the same command again)"
    } else {
        "BC keeps no checkpoint, so the run starts again"
    }
}
