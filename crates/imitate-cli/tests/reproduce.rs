//! `imitate reproduce all --budget quick --seeds 2` end to end (both baselines), and resuming a
//! results directory recomputes nothing that was finished.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn reproduce(out: &Path) -> (String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_imitate"))
        .current_dir(root())
        .args([
            "reproduce",
            "all",
            "--budget",
            "quick",
            "--seeds",
            "2",
            "--out",
        ])
        .arg(out)
        .env("IMITATE_NO_PROGRESS", "1")
        .output()
        .expect("run");
    let (so, se) = (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    );
    assert!(o.status.success(), "{so}\n{se}");
    (so, se)
}

/// MuJoCo tasks that run here: built with the feature and with a committed expert.
fn mujoco_tasks() -> Vec<&'static str> {
    ["HalfCheetah-v5", "Humanoid-v5"]
        .into_iter()
        .filter(|t| {
            cfg!(feature = "mujoco") && root().join("experts").join(t).join("policy.json").exists()
        })
        .collect()
}

#[test]
fn quick_reproduction_writes_the_report_and_resumes_without_recomputing() {
    let tmp = tempfile::tempdir().expect("tmp");
    let out = tmp.path().join("results");
    let (_, err) = reproduce(&out);
    // The paper's baseline: CartPole: bc, gail, gail-1, gail-2, gail-norm, gail-norm-robust,
    // gail-obsnorm, airl; LunarLander: gail, gail-norm, gail-norm-robust, gail-obsnorm; each
    // MuJoCo task with an expert: the eight of CartPole. The tuned baseline: CartPole's,
    // LunarLander's and HalfCheetah's adversarial methods but AIRL (Humanoid has no sweep).
    // 2 seeds.
    let cheetah = mujoco_tasks().contains(&"HalfCheetah-v5") as usize;
    let total = 24 + 20 + 16 * mujoco_tasks().len() + 12 * cheetah;
    assert!(
        err.contains(&format!("0 runs already finished, {total} to run")),
        "{err}"
    );
    let csv = std::fs::read_to_string(out.join("runs.csv")).expect("runs.csv");
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(
        rows[0],
        "task,method,seed,budget,baseline,env_steps,eval_return,normalized_score,wall_seconds,commit"
    );
    assert_eq!(rows.len(), total + 1, "{csv}");
    for (task, method) in [
        ("CartPole-v1", "bc"),
        ("CartPole-v1", "gail-norm"),
        ("CartPole-v1", "gail-2"),
        ("LunarLander-v3", "gail"),
        ("LunarLander-v3", "gail-norm-robust"),
        ("LunarLander-v3", "gail-obsnorm"),
        ("CartPole-v1", "airl"),
    ] {
        for seed in 0..2 {
            assert!(
                rows.iter()
                    .any(|r| r.starts_with(&format!("{task},{method},{seed},quick,paper,"))),
                "{task} {method} {seed}"
            );
        }
    }
    for (task, method) in [
        ("CartPole-v1", "gail"),
        ("CartPole-v1", "gail-2"),
        ("LunarLander-v3", "gail-norm"),
    ] {
        assert!(
            rows.iter()
                .any(|r| r.starts_with(&format!("{task},{method},1,quick,tuned,"))),
            "{task} {method} tuned"
        );
    }
    let tuned: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            out.join("runs/LunarLander-v3/gail/tuned-quick-seed0/config.json"),
        )
        .expect("config"),
    )
    .expect("json");
    assert_eq!(
        tuned["gail"]["disc_updates"], 64,
        "LunarLander's tuned settings"
    );
    if cheetah == 1 {
        let c: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(
                out.join("runs/HalfCheetah-v5/gail-norm/tuned-quick-seed1/config.json"),
            )
            .expect("config"),
        )
        .expect("json");
        assert_eq!(c["gail"]["reward"], "logit", "HalfCheetah's tuned settings");
        assert_eq!(c["gail"]["ppo"]["ent_coef"], 0.01, "with the entropy bonus");
    }
    assert!(
        !rows
            .iter()
            .any(|r| r.contains(",tuned,") && r.contains(",airl,")),
        "AIRL has no tuned run"
    );
    for task in mujoco_tasks() {
        for method in [
            "bc",
            "gail",
            "gail-1",
            "gail-2",
            "gail-norm",
            "gail-norm-robust",
            "gail-obsnorm",
        ] {
            assert!(
                rows.iter()
                    .any(|r| r.starts_with(&format!("{task},{method},1,quick,"))),
                "{task} {method}"
            );
        }
    }
    // Each row names the commit its run was made at, as the run's COMMIT file recorded it.
    let commit = std::fs::read_to_string(out.join("runs/CartPole-v1/gail/quick-seed0/COMMIT"))
        .expect("COMMIT")
        .trim()
        .to_string();
    assert!(!commit.is_empty() && commit != "unrecorded");
    assert!(
        rows[1..].iter().all(|r| r.ends_with(&format!(",{commit}"))),
        "{csv}"
    );
    let report = std::fs::read_to_string(out.join("REPORT.md")).expect("REPORT.md");
    for needle in [
        "## fig6",
        "## fig7",
        "## fig8",
        "## normalization",
        "| gail-norm |",
        "| gail-norm-robust |",
        "Beyond the paper",
        "gail-norm-robust beats GAIL on LunarLander-v3",
        "gail-obsnorm beats GAIL on CartPole-v1",
        "IQM",
        "; return ",
        "The paper's claims",
        "HalfCheetah-v5",
        "Quick budget",
        "| airl |",
        "# The tuned baseline",
        "## fig6 (tuned baseline)",
        "## The paper's claims (tuned baseline)",
        "no tuned baseline run (no committed sweep)",
        "| airl | not run under it: AIRL has its own discriminator; the tuned settings are GAIL's |",
        "[tuned_fig7_scores.png](tuned_fig7_scores.png)",
    ] {
        assert!(report.contains(needle), "REPORT.md lacks {needle}");
    }
    for plot in [
        "fig6_scores",
        "fig7_scores",
        "fig8_scores",
        "normalization_scores",
        "normalization_LunarLander-v3_curves",
        "fig6_LunarLander-v3_curves",
        "fig7_CartPole-v1_curves",
        "diag_CartPole-v1_grad_norm_actor",
        "tuned_fig6_scores",
        "tuned_fig7_CartPole-v1_curves",
    ] {
        for ext in ["png", "svg"] {
            let p = out.join(format!("{plot}.{ext}"));
            assert!(
                std::fs::metadata(&p)
                    .map(|m| m.len() > 1000)
                    .unwrap_or(false),
                "{}",
                p.display()
            );
        }
    }

    // Everything finished: nothing is recomputed.
    let metrics = out.join("runs/CartPole-v1/gail/quick-seed0/metrics.csv");
    let before = std::fs::metadata(&metrics)
        .and_then(|m| m.modified())
        .expect("mtime");
    let (_, err) = reproduce(&out);
    assert!(
        err.contains(&format!("{total} runs already finished, 0 to run")),
        "{err}"
    );
    assert_eq!(
        std::fs::metadata(&metrics)
            .and_then(|m| m.modified())
            .expect("mtime"),
        before
    );

    // A half-finished directory: only the unfinished run is redone.
    std::fs::remove_file(out.join("runs/CartPole-v1/gail-1/quick-seed1/policy.json")).expect("rm");
    let (_, err) = reproduce(&out);
    assert!(
        err.contains(&format!("{} runs already finished, 1 to run", total - 1)),
        "{err}"
    );
    assert!(out
        .join("runs/CartPole-v1/gail-1/quick-seed1/policy.json")
        .exists());

    // The same command three times is recorded once.
    let commands = std::fs::read_to_string(out.join("COMMAND")).expect("COMMAND");
    assert_eq!(commands.lines().count(), 1, "{commands}");
    assert!(commands.starts_with("imitate reproduce all --seeds 2 --budget quick --baseline both "));

    // A run without a COMMIT file (made before runs recorded it) is `unrecorded`, not today's.
    std::fs::remove_file(out.join("runs/CartPole-v1/bc/quick-seed0/COMMIT")).expect("rm");
    let o = Command::new(env!("CARGO_BIN_EXE_imitate"))
        .current_dir(root())
        .arg("report")
        .arg(&out)
        .output()
        .expect("report");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("runs.csv")).expect("runs.csv");
    assert!(
        csv.lines()
            .any(|r| r.starts_with("CartPole-v1,bc,0,quick,") && r.ends_with(",unrecorded")),
        "{csv}"
    );
    let report = std::fs::read_to_string(out.join("REPORT.md")).expect("REPORT.md");
    assert!(
        report.contains("Made by `imitate reproduce all --seeds 2 --budget quick "),
        "{report}"
    );
    assert_eq!(
        std::fs::metadata(&metrics)
            .and_then(|m| m.modified())
            .expect("mtime"),
        before
    );
}
