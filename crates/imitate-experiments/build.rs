//! Records the commit this crate is built from as `IMITATE_BUILD_COMMIT` (`layout::commit`):
//! `git rev-parse --short HEAD`, with `-dirty` when the built sources (each crate's `src`,
//! `build.rs` and `Cargo.toml`, the Python package, the workspace's manifest and lock file)
//! differ from it, `unknown` outside a repository. Built into the binary, it names the code
//! that made a run even when the checkout has moved on since the build.

use std::path::{Path, PathBuf};
use std::process::Command;

fn git(root: &Path, args: &[&str]) -> Option<String> {
    // No optional locks: `status` must not rewrite the index it watches (a rebuild each time).
    let o = Command::new("git")
        .arg("--no-optional-locks")
        .arg("-C")
        .arg(root)
        .args(args)
        .output()
        .ok()?;
    o.status
        .success()
        .then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

/// The sources built into the binaries, relative to the workspace root, those that exist.
fn sources(root: &Path) -> Vec<String> {
    let mut paths = vec![
        "Cargo.toml".to_string(),
        "Cargo.lock".into(),
        "python/imitate".into(),
    ];
    let crates = std::fs::read_dir(root.join("crates")).into_iter().flatten();
    for entry in crates.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        for part in ["src", "build.rs", "Cargo.toml"] {
            paths.push(format!("crates/{name}/{part}"));
        }
    }
    paths.retain(|p| root.join(p).exists());
    paths
}

fn main() {
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    let root = manifest.join("../..");
    let sources = sources(&root);
    let commit = git(&root, &["rev-parse", "--short", "HEAD"]);
    let mut status = vec!["status", "--porcelain", "--untracked-files=no", "--"];
    status.extend(sources.iter().map(String::as_str));
    let dirty = commit.is_some() && git(&root, &status).is_some_and(|s| !s.is_empty());
    let name = match commit {
        Some(c) if dirty => format!("{c}-dirty"),
        Some(c) => c,
        None => "unknown".into(),
    };
    println!("cargo:rustc-env=IMITATE_BUILD_COMMIT={name}");
    // Run again when HEAD moves (a commit, a checkout), the index changes or a source does.
    let mut refs = vec!["HEAD".to_string(), "index".into(), "packed-refs".into()];
    refs.extend(git(&root, &["symbolic-ref", "-q", "HEAD"]));
    for r in refs {
        if let Some(p) = git(
            &root,
            &["rev-parse", "--path-format=absolute", "--git-path", &r],
        ) {
            if Path::new(&p).exists() {
                println!("cargo:rerun-if-changed={p}");
            }
        }
    }
    for p in sources {
        println!("cargo:rerun-if-changed={}", root.join(p).display());
    }
}
