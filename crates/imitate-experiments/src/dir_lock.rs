//! An exclusive lock on a directory (a run directory, a results directory), held by one process
//! at a time: an OS file lock on `DIR/.lock`, released when the [`DirLock`] is dropped or the
//! process ends, a crash (`kill -9`) included.
//!
//! The lock file stays in the directory (removing it would let two processes lock two different
//! files of the same name); while held it names its holder, its process id on the first line and
//! its command line on the second, for the error of a process that is refused.

use crate::{Error, Result};
use std::fs::{File, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// The lock file's name in a locked directory.
pub const LOCK_FILE: &str = ".lock";

/// A held lock on a directory; dropping it releases the lock.
#[derive(Debug)]
pub struct DirLock {
    /// The lock file, kept open: the OS lock lives as long as this handle.
    _file: File,
    dir: PathBuf,
}

impl DirLock {
    /// Locks `dir` (created if missing) for this process, or fails with [`Error::InUse`]
    /// naming the process that holds it.
    pub fn acquire(dir: &Path) -> Result<Self> {
        let (mut file, path) = open(dir)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                return Err(Error::InUse {
                    path: dir.to_path_buf(),
                    holder: holder(&mut file),
                })
            }
            Err(TryLockError::Error(e)) => return Err(Error::io(&path, e)),
        }
        Self::held(file, &path, dir)
    }

    /// Locks `dir` (created if missing) for this process, waiting while another holds it (a
    /// warning names the holder): for short work that two processes may both need, such as
    /// recording a task's demonstrations.
    pub fn wait(dir: &Path) -> Result<Self> {
        let (mut file, path) = open(dir)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                tracing::warn!(
                    "waiting for {} to let go of {}",
                    holder(&mut file),
                    dir.display()
                );
                file.lock().map_err(|e| Error::io(&path, e))?;
            }
            Err(TryLockError::Error(e)) => return Err(Error::io(&path, e)),
        }
        Self::held(file, &path, dir)
    }

    /// The lock on `dir` just taken through `file` (the lock file at `path`), its holder named.
    fn held(mut file: File, path: &Path, dir: &Path) -> Result<Self> {
        write_holder(&mut file).map_err(|e| Error::io(path, e))?;
        Ok(Self {
            _file: file,
            dir: dir.to_path_buf(),
        })
    }

    /// The locked directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The process holding `dir`'s lock (`pid 1234: imitate train ...`), if another holds it
    /// now; `None` if nobody does, or `dir` has no lock file yet. Creates nothing, takes nothing.
    pub fn holder_of(dir: &Path) -> Result<Option<String>> {
        let path = dir.join(LOCK_FILE);
        let mut file = match File::open(&path) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(Error::io(&path, e)),
        };
        match file.try_lock() {
            // Taken only to test it: dropping the handle lets go.
            Ok(()) => Ok(None),
            Err(TryLockError::WouldBlock) => Ok(Some(holder(&mut file))),
            Err(TryLockError::Error(e)) => Err(Error::io(&path, e)),
        }
    }
}

/// Opens the lock file of `dir` (creating both if missing), not locked yet.
fn open(dir: &Path) -> Result<(File, PathBuf)> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let path = dir.join(LOCK_FILE);
    // Not truncated on open: the holder's name must survive a refused open.
    let file = File::options()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(|e| Error::io(&path, e))?;
    Ok((file, path))
}

/// Writes this process's id and command line into the lock file it holds.
fn write_holder(file: &mut File) -> std::io::Result<()> {
    file.set_len(0)?;
    file.rewind()?;
    writeln!(file, "{}\n{}", std::process::id(), command_line())?;
    file.sync_all()
}

/// This process's command line, its program named by its file name (`imitate train ...`).
fn command_line() -> String {
    let mut args = std::env::args();
    let program = args
        .next()
        .map(|p| {
            Path::new(&p)
                .file_name()
                .map_or(p.clone(), |n| n.to_string_lossy().into_owned())
        })
        .unwrap_or_default();
    std::iter::once(program)
        .chain(args)
        .collect::<Vec<_>>()
        .join(" ")
}

/// The holder a lock file names: `pid 1234: imitate train ...`.
fn holder(file: &mut File) -> String {
    let mut text = String::new();
    if file.read_to_string(&mut text).is_err() {
        text.clear();
    }
    let mut lines = text.lines();
    match (lines.next().map(str::trim), lines.next()) {
        (Some(pid), Some(cmd)) if !pid.is_empty() => format!("pid {pid}: {cmd}"),
        (Some(pid), None) if !pid.is_empty() => format!("pid {pid}"),
        _ => "its process id not yet recorded".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_is_refused_naming_the_holder_until_the_first_is_dropped() -> Result<()> {
        let tmp = tempfile::tempdir().map_err(|e| Error::io("tempdir", e))?;
        let dir = tmp.path().join("run");
        let first = DirLock::acquire(&dir)?;
        assert_eq!(first.dir(), dir);
        let err = DirLock::acquire(&dir).err().map(|e| e.to_string());
        let err = err.unwrap_or_default();
        let pid = format!("pid {}: ", std::process::id());
        assert!(err.contains(&pid) && err.contains("in use"), "{err}");
        drop(first);
        DirLock::acquire(&dir).map(drop)
    }

    #[test]
    fn the_holder_of_a_lock_is_named_without_taking_it() -> Result<()> {
        let tmp = tempfile::tempdir().map_err(|e| Error::io("tempdir", e))?;
        let dir = tmp.path().join("run");
        assert_eq!(DirLock::holder_of(&dir)?, None, "no directory");
        assert!(!dir.exists(), "nothing created");
        let first = DirLock::acquire(&dir)?;
        let held = DirLock::holder_of(&dir)?.unwrap_or_default();
        assert!(
            held.starts_with(&format!("pid {}: ", std::process::id())),
            "{held}"
        );
        drop(first);
        assert_eq!(DirLock::holder_of(&dir)?, None, "released");
        DirLock::acquire(&dir).map(drop)
    }

    #[test]
    fn a_waiting_lock_is_taken_when_the_holder_lets_go() -> Result<()> {
        let tmp = tempfile::tempdir().map_err(|e| Error::io("tempdir", e))?;
        let dir = tmp.path().join("demos");
        let first = DirLock::acquire(&dir)?;
        let (tx, rx) = std::sync::mpsc::channel();
        let waiter = {
            let dir = dir.clone();
            std::thread::spawn(move || {
                let got = DirLock::wait(&dir).map(drop).is_ok();
                let _ = tx.send(got);
            })
        };
        let early = rx.recv_timeout(std::time::Duration::from_millis(300));
        assert!(early.is_err(), "it waits while the lock is held");
        drop(first);
        let got = rx.recv_timeout(std::time::Duration::from_secs(10));
        assert_eq!(got.ok(), Some(true), "then takes it");
        let _ = waiter.join();
        DirLock::acquire(&dir).map(drop)
    }
}
