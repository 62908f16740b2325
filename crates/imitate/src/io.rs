//! Files: atomic writes, JSON, safetensors.
//!
//! Every file is written to a sibling temporary and renamed into place, so a crash or a full
//! disk never leaves a half-written file where a good one was.

use crate::{Error, Result};
use candle_core::Tensor;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The temporary that [`write_atomic`] writes `path` to: `.NAME.tmp-PID`.
fn tmp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// The process id in a temporary's name (`.NAME.tmp-PID`), if `name` is one.
fn tmp_owner(name: &str) -> Option<u32> {
    let (stem, pid) = name.strip_prefix('.')?.rsplit_once(".tmp-")?;
    if stem.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    pid.parse().ok()
}

/// Whether the process `pid` that named a temporary may still be writing it. On Linux, whether it
/// is running (`/proc/PID`; a reused id keeps a leftover, which is harmless); elsewhere, whether it
/// is this process.
fn may_be_writing(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    cfg!(target_os = "linux") && Path::new("/proc").join(pid.to_string()).exists()
}

/// Removes the temporaries of [`write_atomic`] that processes killed mid-write left in `dir`
/// (directly in it, not below), warning about each; returns them. A temporary whose writer is
/// still running is kept (on Linux; elsewhere call it only where no other process can be writing
/// into `dir`, under the directory's lock).
pub fn remove_stale_temporaries(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = match std::fs::read_dir(dir) {
        Ok(it) => it,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(Error::io(dir, e)),
    };
    let mut removed = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let stale = tmp_owner(&name).is_some_and(|pid| !may_be_writing(pid));
        if stale && entry.file_type().is_ok_and(|t| t.is_file()) {
            let p = entry.path();
            std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
            tracing::warn!(
                "removed {}, a temporary file left by an interrupted write",
                p.display()
            );
            removed.push(p);
        }
    }
    removed.sort();
    Ok(removed)
}

/// Writes `bytes` to `path` atomically (temporary file `.NAME.tmp-PID`, fsync, rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    }
    let tmp = tmp_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(())
}

/// Writes `value` as pretty JSON, atomically.
pub fn write_json_atomic<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let mut text = serde_json::to_string_pretty(value)
        .map_err(|e| Error::bad_file(path, format!("cannot serialise: {e}")))?;
    text.push('\n');
    write_atomic(path, text.as_bytes())
}

/// Reads JSON from `path`, naming the file (and serde's field path) in errors.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| Error::bad_file(path, format!("invalid JSON: {e}")))
}

/// Saves tensors (and optional string metadata) as safetensors, atomically.
pub fn save_tensors(
    path: &Path,
    tensors: &HashMap<String, Tensor>,
    metadata: Option<HashMap<String, String>>,
) -> Result<()> {
    let bytes = safetensors::serialize(tensors.iter().map(|(k, v)| (k.as_str(), v)), metadata)
        .map_err(|e| Error::bad_file(path, format!("cannot serialise tensors: {e}")))?;
    write_atomic(path, &bytes)
}

/// Loads every tensor of a safetensors file, and its metadata.
pub fn load_tensors(path: &Path) -> Result<(HashMap<String, Tensor>, HashMap<String, String>)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let (_, meta) = safetensors::SafeTensors::read_metadata(&bytes)
        .map_err(|e| Error::bad_file(path, format!("not a safetensors file: {e}")))?;
    let tensors = candle_core::safetensors::load_buffer(&bytes, &crate::nn::device())
        .map_err(|e| Error::bad_file(path, format!("cannot read tensors: {e}")))?;
    Ok((tensors, meta.metadata().clone().unwrap_or_default()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporaries_are_recognised_by_their_name() {
        assert_eq!(tmp_owner(".checkpoint.safetensors.tmp-1234"), Some(1234));
        assert_eq!(tmp_owner(".COMMAND.tmp-7"), Some(7));
        for other in [
            "checkpoint.safetensors",
            ".lock",
            ".tmp-12",
            ".x.tmp-",
            ".x.tmp-1a",
        ] {
            assert_eq!(tmp_owner(other), None, "{other}");
        }
        let name = tmp_path(Path::new("d/metrics.csv"));
        let name = name.file_name().map(|n| n.to_string_lossy().into_owned());
        assert_eq!(
            tmp_owner(&name.unwrap_or_default()),
            Some(std::process::id())
        );
    }

    #[test]
    fn stale_temporaries_are_removed_and_nothing_else() -> Result<()> {
        let tmp = tempfile::tempdir().map_err(|e| Error::io("tempdir", e))?;
        let dir = tmp.path();
        let stale = dir.join(".checkpoint.safetensors.tmp-999999999");
        let own = tmp_path(&dir.join("metrics.csv"));
        for p in [&stale, &own, &dir.join("config.json"), &dir.join(".lock")] {
            std::fs::write(p, b"x").map_err(|e| Error::io(p, e))?;
        }
        assert_eq!(remove_stale_temporaries(dir)?, vec![stale.clone()]);
        assert!(!stale.exists());
        assert!(
            own.exists(),
            "this process's own temporaries are left alone"
        );
        assert!(dir.join("config.json").exists() && dir.join(".lock").exists());
        assert!(remove_stale_temporaries(&dir.join("missing"))?.is_empty());
        Ok(())
    }

    /// A live writer's temporary stays (a second process writing into the same directory); a
    /// finished one's goes.
    #[cfg(target_os = "linux")]
    #[test]
    fn a_running_writers_temporary_is_kept() -> Result<()> {
        let tmp = tempfile::tempdir().map_err(|e| Error::io("tempdir", e))?;
        let dir = tmp.path();
        let mut live = std::process::Command::new("sleep")
            .arg("30")
            .spawn()
            .map_err(|e| Error::io("sleep", e))?;
        let mut done = std::process::Command::new("true")
            .spawn()
            .map_err(|e| Error::io("true", e))?;
        done.wait().map_err(|e| Error::io("true", e))?;
        let live_tmp = dir.join(format!(".demos.npz.tmp-{}", live.id()));
        let dead_tmp = dir.join(format!(".demos.npz.tmp-{}", done.id()));
        for p in [&live_tmp, &dead_tmp] {
            std::fs::write(p, b"x").map_err(|e| Error::io(p, e))?;
        }
        let removed = remove_stale_temporaries(dir);
        let _ = live.kill();
        let _ = live.wait();
        assert_eq!(removed?, vec![dead_tmp]);
        assert!(
            live_tmp.exists(),
            "a running writer's temporary is left alone"
        );
        Ok(())
    }
}
