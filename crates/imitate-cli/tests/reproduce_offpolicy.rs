//! `imitate reproduce offpolicy --budget quick` end to end on LunarLanderContinuous-v3 (Box2D,
//! its committed expert): BC, DAgger, GAIL, DAC and SQIL each run once, the report has every
//! method's row and both plots, a second call recomputes nothing, a finished run trained with
//! other settings than planned is refused (and left out of the report), a run another process
//! holds is left to it, and bad budgets are refused.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{checkpoint_iteration, fails, imitate, ok, signal, wait_for_rows};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The repository's budgets of LunarLanderContinuous-v3 alone, with `quick` as given, in
/// `dir/name`.
fn budgets(dir: &Path, name: &str, quick: &str) -> PathBuf {
    let p = dir.join(name);
    let text = format!(
        "[tasks.\"LunarLanderContinuous-v3\"]\nexpert = \"{}\"\ngail_preset = \"lunar\"\n\
         eval_episodes = 2\nfull = {{ off_policy = 300_000, gail = 2_000_000, dagger_rounds = 20, \
         dagger_round_steps = 5_000 }}\nquick = {quick}\n",
        root().join("experts/LunarLanderContinuous-v3").display()
    );
    std::fs::write(&p, text).expect("write");
    p
}

/// `imitate reproduce offpolicy --budget quick EXTRA` into `out` with the budgets `config`, not
/// started yet.
fn reproduction(out: &Path, config: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_imitate"));
    c.current_dir(root())
        .args(["reproduce", "offpolicy", "--budget", "quick"])
        .args(extra)
        .arg("--out")
        .arg(out)
        .arg("--offpolicy-config")
        .arg(config)
        .env("IMITATE_NO_PROGRESS", "1");
    c
}

/// [`reproduction`] with `--seeds 1 EXTRA` run to its end; asserts it succeeded.
fn reproduce_with(out: &Path, config: &Path, extra: &[&str]) -> (String, String) {
    let args = [&["--seeds", "1"][..], extra].concat();
    let o = reproduction(out, config, &args).output().expect("run");
    let (so, se) = (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    );
    assert!(o.status.success(), "{so}\n{se}");
    (so, se)
}

/// The `quick` budget of the tests' runs: every method once, in minutes.
const QUICK: &str = "{ off_policy = 600, learning_starts = 200, gail = 2_048, dagger_rounds = 1, \
                     dagger_round_steps = 300 }";

fn reproduce(out: &Path, config: &Path) -> (String, String) {
    reproduce_with(out, config, &["--jobs", "2"])
}

#[test]
fn the_off_policy_comparison_runs_reports_and_resumes() {
    let tmp = tempfile::tempdir().expect("tmp");
    let config = budgets(tmp.path(), "offpolicy.toml", QUICK);
    let out = tmp.path().join("results");
    let (_, err) = reproduce(&out, &config);
    assert!(err.contains("0 runs already finished, 5 to run"), "{err}");
    let dir = out.join("offpolicy");
    let report = std::fs::read_to_string(dir.join("REPORT.md")).expect("report");
    assert!(report.contains("## LunarLanderContinuous-v3"), "{report}");
    for method in ["bc", "dagger", "gail", "dac", "sqil"] {
        assert!(
            report.contains(&format!("| {method} | 0 | ")),
            "{method} row in {report}"
        );
        let run = dir
            .join("LunarLanderContinuous-v3")
            .join(method)
            .join("quick-seed0");
        assert!(run.join("policy.json").exists(), "{method}");
        assert!(run.join("COMMIT").exists(), "{method}");
    }
    for plot in ["steps", "hours"] {
        let p = dir.join(format!("LunarLanderContinuous-v3_{plot}.png"));
        assert!(p.exists(), "{}", p.display());
    }
    let cfg = |m: &str| -> serde_json::Value {
        let p = dir
            .join("LunarLanderContinuous-v3")
            .join(m)
            .join("quick-seed0/config.json");
        serde_json::from_str(&std::fs::read_to_string(p).expect("config")).expect("json")
    };
    assert_eq!(cfg("dac")["dac"]["sac"]["learning_starts"], 200);
    assert_eq!(cfg("dagger")["dagger"]["round_steps"], 300);
    assert!(cfg("dagger")["expert"]
        .as_str()
        .expect("expert")
        .ends_with("LunarLanderContinuous-v3"));
    assert_eq!(cfg("gail")["gail"]["ppo"]["preset"], "lunar");
    let (_, again) = reproduce(&out, &config);
    assert!(
        again.contains("5 runs already finished, 0 to run"),
        "{again}"
    );

    // A finished run trained with other settings than planned (SQIL with absorbing states, as
    // a changed default would leave it) is refused rather than averaged with runs made now.
    let saved = dir.join("LunarLanderContinuous-v3/sqil/quick-seed0/config.json");
    let text = std::fs::read_to_string(&saved).expect("config");
    let mut old: serde_json::Value = serde_json::from_str(&text).expect("json");
    old["sqil"]["absorbing"] = serde_json::json!(true);
    std::fs::write(&saved, old.to_string()).expect("write");
    let o = reproduction(&out, &config, &["--seeds", "1"])
        .output()
        .expect("run");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(
        err.contains("sqil seed 0: the finished run")
            && err.contains("sqil.absorbing: true in the run, false planned")
            && err.contains("move it away"),
        "{err}"
    );

    // The report covers the seeds on disk, whatever --seeds said: a finished run at seed 3 is
    // in the table, an unfinished run (metrics, no final evaluation) is named with its
    // progress; `imitate report --offpolicy` rebuilds it without running anything. The SQIL
    // run with other settings is left out of it, named with the difference.
    let task = dir.join("LunarLanderContinuous-v3");
    let seed3 = task.join("bc/quick-seed3");
    std::fs::create_dir_all(&seed3).expect("mkdir");
    std::fs::copy(
        task.join("bc/quick-seed0/policy.json"),
        seed3.join("policy.json"),
    )
    .expect("copy");
    // Seed 0's settings as seed 3's (a copy still saying seed 0 would be left out).
    let bc0 = std::fs::read_to_string(task.join("bc/quick-seed0/config.json")).expect("config");
    let mut bc3: serde_json::Value = serde_json::from_str(&bc0).expect("json");
    bc3["seed"] = serde_json::json!(3);
    std::fs::write(seed3.join("config.json"), bc3.to_string()).expect("write");
    let running = task.join("dac/quick-seed1");
    std::fs::create_dir_all(&running).expect("mkdir");
    std::fs::write(
        running.join("metrics.csv"),
        "iteration,env_steps,wall_seconds,ep_return_mean\n1,1000,2.5,-50.5\n",
    )
    .expect("write");
    let out_s = out.display().to_string();
    let cfg_s = config.display().to_string();
    let so = ok(&imitate(
        &[
            "report",
            &out_s,
            "--offpolicy",
            "--budget",
            "quick",
            "--offpolicy-config",
            &cfg_s,
        ],
        tmp.path(),
    ));
    assert!(so.contains("5 finished runs"), "{so}");
    let report = std::fs::read_to_string(dir.join("REPORT.md")).expect("report");
    assert!(report.contains("| bc | 0,3 | "), "{report}");
    assert!(report.contains("| sqil | none yet |"), "{report}");
    assert!(
        report.contains(
            "Left out: sqil seed 0, trained with other settings than planned \
             (sqil.absorbing: true in the run, false planned)"
        ),
        "{report}"
    );
    std::fs::write(&saved, text).expect("restore");
    assert!(
        report.contains(
            "Unfinished (it resumes): dac seed 1 at 1000 env steps, recent training return -50.5"
        ),
        "{report}"
    );
    assert!(
        !out.join("REPORT.md").exists(),
        "the paper's report is not written"
    );

    // A task of the budgets with no run yet (a second task, LunarLander-v3, not selected) is
    // reported as such; a method not run has an empty row.
    let text = std::fs::read_to_string(&config).expect("config");
    let two = tmp.path().join("two.toml");
    let lunar = text.replace("LunarLanderContinuous-v3", "LunarLander-v3");
    std::fs::write(&two, format!("{text}{lunar}")).expect("write");
    let fresh = tmp.path().join("fresh");
    let only = ["--methods", "bc", "--tasks", "LunarLanderContinuous-v3"];
    // A run that another process is running (its directory's lock held) is left to it, named;
    // the others go on, and the next reproduction takes it up.
    let bc0 = fresh.join("offpolicy/LunarLanderContinuous-v3/bc/quick-seed0");
    let held = imitate_experiments::dir_lock::DirLock::acquire(&bc0).expect("lock");
    let (_, err) = reproduce_with(&fresh, &two, &only);
    let me = format!("pid {}: ", std::process::id());
    assert!(
        err.contains("skipping LunarLanderContinuous-v3 bc seed 0: another process is running it")
            && err.contains(&me)
            && err.contains("0 runs already finished, 0 to run"),
        "{err}"
    );
    assert!(!bc0.join("policy.json").exists(), "left to its holder");
    drop(held);
    let (_, err) = reproduce_with(&fresh, &two, &only);
    assert!(err.contains("0 runs already finished, 1 to run"), "{err}");
    let report = std::fs::read_to_string(fresh.join("offpolicy/REPORT.md")).expect("report");
    assert!(report.contains("| bc | 0 | "), "{report}");
    assert!(report.contains("| dac | none yet | | |"), "{report}");
    assert!(
        report.contains("## LunarLander-v3\n\nNo run yet."),
        "{report}"
    );

    let bad = budgets(
        tmp.path(),
        "bad.toml",
        "{ off_policy = 0, gail = 2_048, dagger_rounds = 1, dagger_round_steps = 300 }",
    );
    let args = [
        "reproduce",
        "offpolicy",
        "--budget",
        "quick",
        "--offpolicy-config",
    ];
    let mut a: Vec<&str> = args.to_vec();
    let bad_s = bad.display().to_string();
    let out_s = tmp.path().join("x").display().to_string();
    a.extend([bad_s.as_str(), "--out", out_s.as_str()]);
    let e = fails(&imitate(&a, tmp.path()));
    assert!(e.contains("quick.off_policy"), "{e}");
    let mut b: Vec<&str> = vec!["reproduce", "offpolicy", "--offpolicy-config"];
    let good_s = config.display().to_string();
    b.extend([good_s.as_str(), "--out", out_s.as_str()]);
    let e = fails(&imitate(
        &[&b[..], &["--tasks", "Walker2d-v5"]].concat(),
        tmp.path(),
    ));
    assert!(e.contains("--tasks: Walker2d-v5"), "{e}");
    let e = fails(&imitate(
        &[&b[..], &["--methods", "gail-norm"]].concat(),
        tmp.path(),
    ));
    assert!(e.contains("--methods: gail-norm"), "{e}");
    assert!(!tmp.path().join("x").exists(), "nothing written");
    a.extend(["--executor", "ray", "--address", "127.0.0.1:1"]);
    let e = fails(&imitate(&a, tmp.path()));
    assert!(
        e.contains("cannot reach the Ray cluster at 127.0.0.1:1"),
        "{e}"
    );
    assert!(!tmp.path().join("x").exists(), "nothing written");
}

/// SIGTERM (a scheduler's preemption) to `reproduce offpolicy` stops every run it has going after
/// its current iteration, each with its checkpoint saved there, and exits 130 naming one; the
/// same command again continues them all, keeping the rows they had.
#[test]
fn a_signal_stops_every_run_of_a_reproduction_with_its_checkpoint_and_rerunning_continues() {
    let tmp = tempfile::tempdir().expect("tmp");
    // A budget nothing finishes here: only the signal ends these runs.
    let quick = "{ off_policy = 100_000_000, learning_starts = 200, gail = 2_048, \
                 dagger_rounds = 1, dagger_round_steps = 300 }";
    let config = budgets(tmp.path(), "offpolicy.toml", quick);
    let out = tmp.path().join("results");
    let runs: Vec<PathBuf> = (0..2)
        .map(|s| {
            out.join(format!(
                "offpolicy/LunarLanderContinuous-v3/dac/quick-seed{s}"
            ))
        })
        .collect();
    let rows = |run: &Path| -> Vec<String> {
        let text = std::fs::read_to_string(run.join("metrics.csv")).unwrap_or_default();
        text.lines().map(str::to_string).collect()
    };
    let mut before: Vec<Vec<String>> = vec![Vec::new(); runs.len()];
    for round in 0..2 {
        let args = ["--methods", "dac", "--seeds", "2", "--jobs", "2"];
        let child = reproduction(&out, &config, &args)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("spawn");
        for (run, had) in runs.iter().zip(&before) {
            // Header and one row more than it had: both runs are going.
            wait_for_rows(run, had.len().max(1));
        }
        signal(child.id(), "TERM");
        let o = child.wait_with_output().expect("wait");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(130), "round {round}: {err}");
        assert!(
            err.contains("interrupted at LunarLanderContinuous-v3 dac seed ")
                && err.contains("a reproduction: the same command again"),
            "round {round}: {err}"
        );
        for (run, had) in runs.iter().zip(before.iter_mut()) {
            let now = rows(run);
            assert!(now.len() > had.len().max(1), "round {round}: {now:?}");
            assert_eq!(now[..had.len()], had[..], "round {round}: rows kept");
            let at = checkpoint_iteration(run);
            assert_eq!(
                at as usize,
                now.len() - 1,
                "round {round}: saved at the stop"
            );
            assert!(!run.join("policy.json").exists(), "round {round}");
            *had = now;
        }
    }
}

/// `imitate report --offpolicy --reevaluate` evaluates each finished run's policy again over
/// 100 episodes from seed 20000, greedy and sampled, as `imitate eval` would; keeps it in the
/// run's directory; does the same for the task's expert (into `offpolicy/<task>/expert`, its
/// row first in the table); makes it once per policy (again when the policy changed, which the
/// report says meanwhile); leaves a run another process holds; and goes only with
/// `--offpolicy`.
#[test]
fn reevaluation_is_made_once_per_policy_and_reported() {
    let tmp = tempfile::tempdir().expect("tmp");
    let config = budgets(tmp.path(), "offpolicy.toml", QUICK);
    let out = tmp.path().join("results");
    reproduce_with(&out, &config, &["--methods", "bc"]);
    let run = out.join("offpolicy/LunarLanderContinuous-v3/bc/quick-seed0");
    let (out_s, cfg_s) = (out.display().to_string(), config.display().to_string());
    let report = |extra: &[&str]| {
        let base = [
            "report",
            &out_s,
            "--offpolicy",
            "--budget",
            "quick",
            "--offpolicy-config",
            &cfg_s,
        ];
        let o = imitate(&[&base[..], extra].concat(), tmp.path());
        ok(&o);
        let md = std::fs::read_to_string(out.join("offpolicy/REPORT.md")).expect("report");
        (String::from_utf8_lossy(&o.stderr).into_owned(), md)
    };
    let (err, md) = report(&["--reevaluate"]);
    assert!(
        err.contains("re-evaluated LunarLanderContinuous-v3 expert\n")
            && err.contains("re-evaluated LunarLanderContinuous-v3 bc seed 0"),
        "{err}"
    );
    let file = run.join("reevaluation.json");
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).expect("file")).expect("json");
    for (kind, greedy) in [("greedy", true), ("stochastic", false)] {
        let r = &saved[kind];
        assert_eq!(r["episodes"], 100, "{kind}");
        assert_eq!(r["seed"], 20000, "{kind}");
        assert_eq!(r["deterministic"], greedy, "{kind}");
        assert_eq!(r["episode_returns"].as_array().map(Vec::len), Some(100));
    }
    // The same figures as `imitate eval` with the same episodes.
    let run_s = run.display().to_string();
    let eval = ok(&imitate(
        &[
            "eval",
            "--policy",
            &run_s,
            "--episodes",
            "100",
            "--seed",
            "20000",
            "--json",
        ],
        tmp.path(),
    ));
    let eval: serde_json::Value = serde_json::from_str(eval.trim()).expect("json");
    assert_eq!(eval["episode_returns"], saved["greedy"]["episode_returns"]);
    let score = eval["normalized_score"].as_f64().expect("score");
    // The expert's, the same as `imitate eval` of the committed expert, on the same scale.
    let expert = root().join("experts/LunarLanderContinuous-v3");
    let expert_eval = ok(&imitate(
        &[
            "eval",
            "--policy",
            &expert.display().to_string(),
            "--episodes",
            "100",
            "--seed",
            "20000",
            "--expert-return",
            &eval["expert_return"].to_string(),
            "--json",
        ],
        tmp.path(),
    ));
    let expert_eval: serde_json::Value = serde_json::from_str(expert_eval.trim()).expect("json");
    let expert_file = out.join("offpolicy/LunarLanderContinuous-v3/expert/reevaluation.json");
    let expert_saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(expert_file).expect("file")).expect("json");
    assert_eq!(
        expert_eval["episode_returns"],
        expert_saved["greedy"]["episode_returns"]
    );
    let expert_score = expert_eval["normalized_score"].as_f64().expect("score");
    assert!(
        md.contains(&format!(
            "|---|\n| expert | - | {expert_score:.3} | - | - | "
        )),
        "{md}"
    );
    assert!(
        md.contains("Re-evaluated (`imitate report --offpolicy --reevaluate`)")
            && md.contains(&format!(
                "| bc | 0 | {score:.3} | [{score:.3}, {score:.3}] | "
            )),
        "{md}"
    );

    // Current: nothing is made again.
    let (err, _) = report(&["--reevaluate"]);
    assert!(!err.contains("re-evaluated"), "{err}");
    // Of another policy (trained on since): reported out of date, not in the table, and made
    // again by the next --reevaluate.
    let mut stale = saved.clone();
    stale["policy_sha256"] = serde_json::json!("0".repeat(64));
    std::fs::write(&file, stale.to_string()).expect("write");
    let (_, md) = report(&[]);
    let bc_row = format!("| bc | 0 | {score:.3} | [{score:.3}, {score:.3}] | ");
    assert!(
        md.contains(
            "Re-evaluation out of date (the policy changed since; not in the table): bc seed 0."
        ) && !md.contains(&bc_row),
        "{md}"
    );
    let held = imitate_experiments::dir_lock::DirLock::acquire(&run).expect("lock");
    let (err, _) = report(&["--reevaluate"]);
    assert!(
        err.contains("not re-evaluated: LunarLanderContinuous-v3 bc seed 0 (another process"),
        "{err}"
    );
    drop(held);
    let (err, md) = report(&["--reevaluate"]);
    assert!(
        err.contains("re-evaluated LunarLanderContinuous-v3 bc seed 0"),
        "{err}"
    );
    assert!(md.contains(&bc_row), "{md}");

    let o = imitate(&["report", &out_s, "--reevaluate"], tmp.path());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--offpolicy"), "{err}");
}
