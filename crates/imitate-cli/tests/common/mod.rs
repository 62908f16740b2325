//! What the command-line tests share: running the binary and reading its outcome.
#![allow(dead_code)] // each test binary uses its own subset

use std::path::Path;
use std::process::{Command, Output};

/// Runs `imitate ARGS` with its cache in `cache` and no progress bars.
pub fn imitate(args: &[&str], cache: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_imitate"))
        .args(args)
        .env("IMITATE_CACHE_DIR", cache)
        .env("IMITATE_NO_PROGRESS", "1")
        .output()
        .expect("run imitate")
}

/// Asserts the command succeeded; returns its standard output.
pub fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "failed: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Asserts the command failed as an error (exit 1, `error:` first, no panic); returns its
/// standard error.
pub fn fails(out: &Output) -> String {
    assert!(
        !out.status.success(),
        "should fail: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert_eq!(out.status.code(), Some(1), "an error, not a crash");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(err.starts_with("error:"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

/// The `iteration` a run's `checkpoint.safetensors` was saved at (from its header's state).
pub fn checkpoint_iteration(run: &Path) -> u64 {
    let bytes = std::fs::read(run.join("checkpoint.safetensors")).expect("checkpoint");
    let n = u64::from_le_bytes(bytes[..8].try_into().expect("8 bytes")) as usize;
    let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n]).expect("header");
    let state = header["__metadata__"]["state"].as_str().expect("state");
    let state: serde_json::Value = serde_json::from_str(state).expect("state json");
    state["iteration"].as_u64().expect("iteration")
}

/// Waits (up to 2 minutes) until the run in `run` has logged `rows` metrics rows.
pub fn wait_for_rows(run: &Path, rows: usize) {
    for _ in 0..2400 {
        let text = std::fs::read_to_string(run.join("metrics.csv")).unwrap_or_default();
        if text.lines().count() > rows {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
}

/// Sends `signal` (`TERM`, `INT`, ...) to process `pid`.
pub fn signal(pid: u32, signal: &str) {
    let sent = Command::new("kill")
        .args(["-s", signal, &pid.to_string()])
        .status();
    assert!(sent.expect("kill").success(), "{signal}");
}
