//! `imitate reproduce FIGURE --tasks .. --methods ..`: only the runs asked for are made (here
//! AIRL on CartPole-v1 of Fig. 7, at the quick budget), the results directory's `COMMAND`
//! records the selection, and a task or method the figure does not have is refused before
//! anything is written.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;
use common::{fails, ok};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `imitate reproduce fig7 --budget quick --seeds 1 --baseline paper ARGS --out OUT`, run from
/// the repository (whose budgets name the committed experts by relative paths).
fn fig7(out: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_imitate"))
        .current_dir(root())
        .args(["reproduce", "fig7", "--budget", "quick", "--seeds", "1"])
        .args(["--baseline", "paper", "--jobs", "1"])
        .args(args)
        .arg("--out")
        .arg(out)
        .env("IMITATE_NO_PROGRESS", "1")
        .output()
        .expect("run")
}

#[test]
fn a_figure_reproduces_only_the_tasks_and_methods_asked_for() {
    let tmp = tempfile::tempdir().expect("tmp");
    let out = tmp.path().join("results");
    let refused = |args: &[&str]| {
        let e = fails(&fig7(&out, args));
        assert!(!out.exists(), "nothing written: {e}");
        e
    };
    let e = refused(&["--tasks", "LunarLander-v3"]);
    assert!(
        e.contains("--tasks: LunarLander-v3 is not a task of the figures asked for")
            && e.contains("CartPole-v1, HalfCheetah-v5, Humanoid-v5"),
        "{e}"
    );
    let e = refused(&["--methods", "dac"]);
    assert!(
        e.contains("--methods: dac is not a method of the figures asked for") && e.contains("airl"),
        "{e}"
    );

    ok(&fig7(
        &out,
        &["--tasks", "CartPole-v1", "--methods", "airl"],
    ));
    let runs = out.join("runs");
    let listing = |dir: &Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .expect("dir")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    assert_eq!(listing(&runs), ["CartPole-v1"]);
    assert_eq!(listing(&runs.join("CartPole-v1")), ["airl"]);
    let run = runs.join("CartPole-v1/airl/quick-seed0");
    let policy = std::fs::read_to_string(run.join("policy.json")).expect("finished");
    assert!(policy.contains("\"eval_return\": "), "{policy}");
    let command = std::fs::read_to_string(out.join("COMMAND")).expect("COMMAND");
    assert!(
        command.contains("imitate reproduce fig7 --seeds 1 --budget quick --baseline paper --tasks CartPole-v1 --methods airl"),
        "{command}"
    );
    let report = std::fs::read_to_string(out.join("REPORT.md")).expect("report");
    assert!(report.contains("| airl |"), "{report}");
}
