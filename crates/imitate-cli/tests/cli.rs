//! The `imitate` binary end to end: the commands of the README, `eval --json`, and clear
//! errors with a non-zero exit status for bad input.

use std::path::Path;
use std::process::{Command, Output};

fn imitate(args: &[&str], cache: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_imitate"))
        .args(args)
        .env("IMITATE_CACHE_DIR", cache)
        .env("IMITATE_NO_PROGRESS", "1")
        .output()
        .expect("run imitate")
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "failed: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn fails(out: &Output) -> String {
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

#[test]
fn every_command_has_help() {
    let tmp = tempfile::tempdir().expect("tmp");
    for cmd in ["expert", "demos", "train", "eval", "pipeline", "bench"] {
        let out = ok(&imitate(&[cmd, "--help"], tmp.path()));
        assert!(out.contains("Usage"), "{cmd}: {out}");
    }
}

#[test]
fn expert_demos_bc_eval_json_and_bad_input() {
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    let p = |s: &str| tmp.path().join(s).display().to_string();
    ok(&imitate(
        &[
            "expert",
            "--env",
            "CartPole-v1",
            "--out",
            &p("expert"),
            "--steps",
            "2048",
            "--eval-episodes",
            "2",
        ],
        &cache,
    ));
    for f in [
        "policy.safetensors",
        "policy.json",
        "config.json",
        "metrics.csv",
        "checkpoint.safetensors",
    ] {
        assert!(tmp.path().join("expert").join(f).exists(), "{f}");
    }
    let meta: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(tmp.path().join("expert/policy.json")).expect("r"),
    )
    .expect("j");
    for k in [
        "env_id",
        "spec",
        "algo",
        "seed",
        "env_steps",
        "wall_seconds",
        "eval_return",
        "imitate_version",
    ] {
        assert!(meta.get(k).is_some(), "expert metadata has `{k}`");
    }
    ok(&imitate(
        &[
            "demos",
            "--expert",
            &p("expert"),
            "--episodes",
            "5",
            "--seed",
            "0",
            "--out",
            &p("demos.npz"),
        ],
        &cache,
    ));
    let refused = fails(&imitate(
        &["demos", "--expert", &p("expert"), "--out", &p("demos.npz")],
        &cache,
    ));
    assert!(refused.contains("--force"), "{refused}");

    ok(&imitate(
        &[
            "train",
            "--algo",
            "bc",
            "--env",
            "CartPole-v1",
            "--demos",
            &p("demos.npz"),
            "--seed",
            "0",
            "--out",
            &p("bc"),
            "--eval-episodes",
            "2",
        ],
        &cache,
    ));
    let json = ok(&imitate(
        &[
            "eval",
            "--policy",
            &p("bc"),
            "--episodes",
            "3",
            "--seed",
            "1",
            "--json",
        ],
        &cache,
    ));
    let v: serde_json::Value = serde_json::from_str(json.trim()).expect("one JSON object");
    for k in [
        "env",
        "episodes",
        "mean_return",
        "std_return",
        "expert_return",
        "random_return",
        "normalized_score",
    ] {
        assert!(v.get(k).is_some(), "eval --json has `{k}`: {json}");
    }
    assert_eq!(v["env"], "CartPole-v1");
    assert_eq!(v["episodes"], 3);
    assert!(v["random_episodes"].as_u64().expect("n") >= 100);
    let (m, e, r) = (
        v["mean_return"].as_f64().expect("m"),
        v["expert_return"].as_f64().expect("e"),
        v["random_return"].as_f64().expect("r"),
    );
    assert!((v["normalized_score"].as_f64().expect("s") - (m - r) / (e - r)).abs() < 1e-9);
    assert!(
        cache.join("random_returns.json").exists(),
        "random baseline cached"
    );

    // An output directory holding a run is refused, and left intact.
    let again = fails(&imitate(
        &[
            "train",
            "--algo",
            "bc",
            "--demos",
            &p("demos.npz"),
            "--out",
            &p("bc"),
        ],
        &cache,
    ));
    assert!(again.contains("--force") && again.contains("bc"), "{again}");
    assert!(tmp.path().join("bc/policy.json").exists());
    ok(&imitate(
        &[
            "train",
            "--algo",
            "bc",
            "--demos",
            &p("demos.npz"),
            "--out",
            &p("bc"),
            "--force",
            "--eval-episodes",
            "1",
        ],
        &cache,
    ));

    // Unknown environment.
    let err = fails(&imitate(
        &["expert", "--env", "Pong-v9", "--out", &p("pong")],
        &cache,
    ));
    assert!(
        err.contains("Pong-v9") && err.contains("CartPole-v1"),
        "{err}"
    );
    // A corrupt demonstrations file.
    std::fs::write(tmp.path().join("bad.npz"), b"PK\x03\x04 truncated").expect("w");
    let err = fails(&imitate(
        &[
            "train",
            "--algo",
            "gail",
            "--demos",
            &p("bad.npz"),
            "--out",
            &p("g"),
        ],
        &cache,
    ));
    assert!(err.contains("bad.npz"), "{err}");
    // Demonstrations of another environment.
    let mut d = imitate::imitation::Demonstrations::load(&tmp.path().join("demos.npz"), None)
        .expect("load");
    d.meta.env_id = "LunarLander-v3".into();
    d.save(&tmp.path().join("lunar.npz")).expect("save");
    let err = fails(&imitate(
        &[
            "train",
            "--algo",
            "bc",
            "--env",
            "CartPole-v1",
            "--demos",
            &p("lunar.npz"),
            "--out",
            &p("x"),
        ],
        &cache,
    ));
    assert!(
        err.contains("lunar.npz") && err.contains("env_id") && err.contains("LunarLander-v3"),
        "{err}"
    );
    // A missing policy.
    let err = fails(&imitate(&["eval", "--policy", &p("nowhere")], &cache));
    assert!(err.contains("nowhere"), "{err}");
    // Bad flag values are clap's errors (exit 2), never panics.
    let out = imitate(
        &["train", "--algo", "dagger", "--demos", "x", "--out", "y"],
        &cache,
    );
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn invalid_method_flags_are_rejected_with_a_clear_message() {
    let tmp = tempfile::tempdir().expect("tmp");
    let out = tmp.path().join("x").display().to_string();
    let base = ["train", "--demos", "d.npz", "--out", out.as_str()];
    let err = fails(&imitate(
        &[
            &base[..],
            &["--algo", "gail", "--disc", "attention", "--history", "0"],
        ]
        .concat(),
        tmp.path(),
    ));
    assert!(err.contains("history"), "{err}");
    let err = fails(&imitate(
        &[&base[..], &["--algo", "gail", "--history", "3"]].concat(),
        tmp.path(),
    ));
    assert!(err.contains("attention"), "{err}");
    for (flag, value) in [
        ("--disc-updates", "0"),
        ("--disc-batch", "0"),
        ("--replay-capacity", "0"),
        ("--disc-lr", "0"),
    ] {
        let err = fails(&imitate(
            &[&base[..], &["--algo", "gail", flag, value]].concat(),
            tmp.path(),
        ));
        assert!(err.contains(flag), "{flag}: {err}");
    }
    // The learner's running observation normalization and gail-norm's state normalization
    // cannot both map the policy's inputs: an explicit request is refused, naming the flag.
    let err = fails(&imitate(
        &[&base[..], &["--algo", "gail-norm", "--obs-norm", "true"]].concat(),
        tmp.path(),
    ));
    assert!(err.contains("--obs-norm"), "{err}");
    let bad_mode = imitate(
        &[&base[..], &["--algo", "gail", "--state-norm", "median"]].concat(),
        tmp.path(),
    );
    assert_eq!(bad_mode.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad_mode.stderr).contains("median"));
    assert!(!tmp.path().join("x").exists(), "nothing written");
}

#[test]
fn the_same_commands_work_on_lunar_lander_discrete_and_continuous() {
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    let p = |s: &str| tmp.path().join(s).display().to_string();
    for env in ["LunarLander-v3", "LunarLanderContinuous-v3"] {
        let (e, d, b, g) = (
            p(&format!("{env}-e")),
            p(&format!("{env}.npz")),
            p(&format!("{env}-bc")),
            p(&format!("{env}-g")),
        );
        ok(&imitate(
            &[
                "expert",
                "--env",
                env,
                "--preset",
                "lunar",
                "--steps",
                "16384",
                "--out",
                &e,
                "--eval-episodes",
                "2",
            ],
            &cache,
        ));
        ok(&imitate(
            &["demos", "--expert", &e, "--episodes", "2", "--out", &d],
            &cache,
        ));
        ok(&imitate(
            &[
                "train",
                "--algo",
                "bc",
                "--env",
                env,
                "--demos",
                &d,
                "--out",
                &b,
                "--eval-episodes",
                "1",
            ],
            &cache,
        ));
        ok(&imitate(
            &[
                "train",
                "--algo",
                "gail-norm",
                "--env",
                env,
                "--demos",
                &d,
                "--preset",
                "lunar",
                "--steps",
                "16384",
                "--out",
                &g,
                "--eval-episodes",
                "1",
                "--disc-updates",
                "2",
                "--disc-batch",
                "128",
                "--disc-lr",
                "5e-4",
                "--replay-capacity",
                "2048",
            ],
            &cache,
        ));
        let cfg: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(Path::new(&g).join("config.json")).expect("config"),
        )
        .expect("json");
        assert_eq!(cfg["gail"]["disc_updates"], 2);
        assert_eq!(cfg["gail"]["disc_batch_size"], 128);
        assert_eq!(cfg["gail"]["disc_lr"], 5e-4);
        assert_eq!(cfg["gail"]["replay_capacity"], 2048);
        let json = ok(&imitate(
            &["eval", "--policy", &g, "--episodes", "2", "--json"],
            &cache,
        ));
        let v: serde_json::Value = serde_json::from_str(json.trim()).expect("json");
        assert_eq!(v["env"], env);
        assert_eq!(v["algo"], "gail-norm");
        assert!(v["normalized_score"].as_f64().expect("score").is_finite());
    }
    // The method decides whether the learner normalizes its observations, whatever the preset
    // (the `mujoco` preset does for `imitate expert`): only gail-obsnorm does, as in `imitate
    // reproduce`; `--obs-norm` overrides. (Before the method registry, `--algo gail` took the
    // preset's value, so `gail` meant another method here than in `reproduce`.) Each run's
    // policy.json names the method asked for.
    let env = "LunarLanderContinuous-v3";
    let d = p(&format!("{env}.npz"));
    for (i, (algo, flag, want)) in [
        ("gail", None, false),
        ("gail", Some("true"), true),
        ("gail-obsnorm", None, true),
        ("gail-norm", None, false),
        ("gail-norm-robust", None, false),
    ]
    .into_iter()
    .enumerate()
    {
        let out = p(&format!("obs-norm-{i}"));
        let mut args = vec![
            "train",
            "--algo",
            algo,
            "--env",
            env,
            "--demos",
            &d,
            "--preset",
            "mujoco",
            "--steps",
            "2048",
            "--out",
            &out,
            "--eval-episodes",
            "1",
        ];
        if let Some(v) = flag {
            args.extend(["--obs-norm", v]);
        }
        ok(&imitate(&args, &cache));
        let cfg: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(Path::new(&out).join("config.json")).expect("config"),
        )
        .expect("json");
        assert_eq!(cfg["gail"]["ppo"]["normalize_obs"], want, "{algo} {flag:?}");
        assert_eq!(cfg["method"], algo);
        let policy: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(Path::new(&out).join("policy.json")).expect("policy"),
        )
        .expect("json");
        assert_eq!(
            policy["algo"], algo,
            "policy.json names the registry method"
        );
    }
}

#[test]
fn print_config_shows_the_methods_configuration_with_the_flags_applied() {
    let tmp = tempfile::tempdir().expect("tmp");
    let config = |args: &[&str]| -> serde_json::Value {
        let out = ok(&imitate(
            &[&["train", "--print-config"], args].concat(),
            tmp.path(),
        ));
        serde_json::from_str(&out).expect("json")
    };
    let g = config(&["--algo", "gail-norm-robust", "--preset", "lunar"]);
    assert_eq!(g["method"], "gail-norm-robust");
    assert_eq!(g["gail"]["state_norm"]["mode"], "robust");
    assert_eq!(g["gail"]["disc"], "attention");
    assert_eq!(g["gail"]["history"], 4);
    assert_eq!(g["gail"]["ppo"]["preset"], "lunar");
    assert_eq!(g["bc"], serde_json::Value::Null);
    // A flag overrides one field and leaves the method's others.
    let g = config(&[
        "--algo",
        "gail-norm",
        "--disc",
        "mlp",
        "--norm-eps",
        "0.001",
    ]);
    assert_eq!(g["gail"]["disc"], "mlp");
    assert_eq!(g["gail"]["history"], 0);
    assert_eq!(g["gail"]["state_norm"]["mode"], "paper");
    assert_eq!(g["gail"]["state_norm"]["eps"], 0.001);
    let g = config(&["--algo", "gail", "--disc", "attention"]);
    assert_eq!(
        g["gail"]["history"], 4,
        "--disc attention alone gets the usual window"
    );
    let b = config(&["--algo", "bc"]);
    assert!(b["bc"]["max_epochs"].as_u64().is_some());
    assert_eq!(b["gail"], serde_json::Value::Null);
    // BC takes no adversarial flags; nothing is written for a refused command.
    let out = tmp.path().join("x").display().to_string();
    let err = fails(&imitate(
        &[
            "train", "--algo", "bc", "--demos", "d.npz", "--out", &out, "--disc", "mlp",
        ],
        tmp.path(),
    ));
    assert!(err.contains("adversarial"), "{err}");
    assert!(!tmp.path().join("x").exists());
    let unknown = imitate(&["train", "--algo", "gail3", "--print-config"], tmp.path());
    assert_eq!(unknown.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&unknown.stderr).contains("gail-norm-robust"));
}

/// `train --algo dagger` labels with a committed expert, writes a run like every method's,
/// resumes to more rounds, prints its configuration, and refuses a missing or mismatched
/// expert, DAgger flags for another method and bad values before writing anything.
#[test]
fn dagger_trains_resumes_and_refuses_bad_input() {
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    let p = |s: &str| tmp.path().join(s).display().to_string();
    let expert = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experts/CartPole-v1");
    let expert = expert.display().to_string();
    let demos = p("demos.npz");
    ok(&imitate(
        &[
            "demos",
            "--expert",
            &expert,
            "--episodes",
            "2",
            "--out",
            &demos,
        ],
        &cache,
    ));
    let run = p("dagger");
    let common = [
        "train",
        "--algo",
        "dagger",
        "--env",
        "CartPole-v1",
        "--demos",
        &demos,
        "--eval-episodes",
        "2",
    ];
    let mut first = common.to_vec();
    first.extend(["--expert", &expert, "--out", &run, "--rounds", "1"]);
    first.extend(["--round-steps", "200", "--round-eval-episodes", "1"]);
    let out = ok(&imitate(&first, &cache));
    assert!(out.contains("200 env steps"), "{out}");
    let mut more = common.to_vec();
    more.extend(["--resume", &run, "--rounds", "2"]);
    let out = ok(&imitate(&more, &cache));
    assert!(out.contains("400 env steps"), "{out}");
    let read = |f: &str| std::fs::read_to_string(tmp.path().join("dagger").join(f)).expect(f);
    let meta: serde_json::Value = serde_json::from_str(&read("policy.json")).expect("json");
    assert_eq!(meta["algo"], "dagger");
    assert_eq!(meta["env_steps"], 400);
    let config: serde_json::Value = serde_json::from_str(&read("config.json")).expect("json");
    assert_eq!(config["dagger"]["rounds"], 2);
    assert_eq!(
        config["dagger"]["round_steps"], 200,
        "the saved configuration"
    );
    assert!(config["expert"]
        .as_str()
        .expect("expert")
        .ends_with("CartPole-v1"));
    let metrics = read("metrics.csv");
    let header = metrics.lines().next().expect("header");
    assert!(
        header.contains("round,beta,aggregate_size,action_mismatch"),
        "{header}"
    );
    assert_eq!(metrics.lines().count(), 1 + 3, "rounds 0, 1 and 2");

    let printed = ok(&imitate(
        &[
            "train",
            "--algo",
            "dagger",
            "--print-config",
            "--beta-decay",
            "0.5",
        ],
        &cache,
    ));
    let printed: serde_json::Value = serde_json::from_str(&printed).expect("json");
    assert_eq!(printed["dagger"]["beta"]["kind"], "exponential");
    assert_eq!(printed["dagger"]["beta"]["decay"], 0.5);

    let x = p("x");
    let refused = |extra: &[&str]| {
        let mut args = common.to_vec();
        args.extend(["--out", &x]);
        args.extend(extra);
        fails(&imitate(&args, &cache))
    };
    assert!(refused(&[]).contains("--expert"));
    let lunar = expert.replace("CartPole-v1", "LunarLander-v3");
    let err = refused(&["--expert", &lunar]);
    assert!(
        err.contains("--expert") && err.contains("do not match"),
        "{err}"
    );
    let err = refused(&["--expert", &expert, "--beta-decay", "1.5"]);
    assert!(err.contains("dagger.beta.decay"), "{err}");
    let err = refused(&["--expert", &expert, "--rounds", "0"]);
    assert!(err.contains("dagger.rounds"), "{err}");
    let err = fails(&imitate(
        &[
            "train", "--algo", "bc", "--demos", &demos, "--out", &x, "--expert", &expert,
        ],
        &cache,
    ));
    assert!(err.contains("--algo dagger"), "{err}");
    assert!(!tmp.path().join("x").exists(), "nothing written");
}

/// numpy opens the demonstrations (run where the set-up script provided a Python with numpy,
/// which it exports as IMITATE_PYTHON).
#[test]
fn numpy_opens_the_demonstrations() {
    let Some(python) = std::env::var_os("IMITATE_PYTHON") else {
        eprintln!("IMITATE_PYTHON is not set: scripts/test.sh sets it; skipping the numpy check");
        return;
    };
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    let p = |s: &str| tmp.path().join(s).display().to_string();
    ok(&imitate(
        &[
            "expert",
            "--out",
            &p("e"),
            "--steps",
            "1024",
            "--eval-episodes",
            "1",
        ],
        &cache,
    ));
    ok(&imitate(
        &[
            "demos",
            "--expert",
            &p("e"),
            "--episodes",
            "3",
            "--out",
            &p("d.npz"),
        ],
        &cache,
    ));
    let script = r#"
import json, sys, numpy as np
d = np.load(sys.argv[1])
n = d["actions"].shape[0]
assert d["obs"].dtype == np.float32 and d["obs"].shape == (n, 4)
assert d["next_obs"].shape == (n, 4)
assert d["actions"].dtype == np.int64
assert d["terminated"].dtype == np.bool_ and d["truncated"].dtype == np.bool_
assert d["episode_lengths"].sum() == n and d["episode_returns"].shape == (3,)
meta = json.loads(d["metadata"].tobytes())
assert meta["env_id"] == "CartPole-v1" and meta["episodes"] == 3
np.savez_compressed(sys.argv[2], **{k: d[k] for k in d.files})
print("ok", n)
"#;
    let out = Command::new(python)
        .args(["-c", script, &p("d.npz"), &p("c.npz")])
        .output()
        .expect("python");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // What numpy's `savez_compressed` wrote trains as the original does.
    ok(&imitate(
        &[
            "train",
            "--algo",
            "bc",
            "--demos",
            &p("c.npz"),
            "--out",
            &p("bc"),
            "--eval-episodes",
            "1",
        ],
        &cache,
    ));
}

/// A missing or unreadable file is named once, with the OS's reason once.
#[test]
fn file_errors_name_the_file_and_the_reason_once() {
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    let missing = tmp.path().join("missing.npz").display().to_string();
    let out = tmp.path().join("run").display().to_string();
    let train = |demos: &str| {
        fails(&imitate(
            &["train", "--algo", "bc", "--demos", demos, "--out", &out],
            &cache,
        ))
    };
    let err = train(&missing);
    assert!(err.contains("missing.npz"), "{err}");
    assert_eq!(err.matches("os error 2").count(), 1, "{err}");
    let err = train(&tmp.path().display().to_string());
    assert!(err.contains("is a directory"), "{err}");
    assert!(!err.contains("zip"), "{err}");
}

#[test]
fn expert_resume_dir_continues_a_run_to_a_larger_budget() {
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    let dir = tmp.path().join("expert").display().to_string();
    let common = ["--eval-episodes", "2", "--checkpoint-every", "2"];
    let mut first = vec!["expert", "--out", &dir, "--steps", "2048"];
    first.extend(common);
    ok(&imitate(&first, &cache));
    let mut more = vec!["expert", "--resume", &dir, "--steps", "4096"];
    more.extend(common);
    ok(&imitate(&more, &cache));
    let meta: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(tmp.path().join("expert/policy.json")).expect("policy.json"),
    )
    .expect("json");
    assert_eq!(meta["env_steps"], 4096);
    let rows = std::fs::read_to_string(tmp.path().join("expert/metrics.csv")).expect("metrics");
    assert_eq!(
        rows.lines().count(),
        1 + 4096 / 256,
        "no iteration lost or repeated"
    );

    let err = fails(&imitate(&["expert", "--steps", "10"], &cache));
    assert!(err.contains("--out"), "{err}");
    let other = tmp.path().join("other").display().to_string();
    let err = fails(&imitate(
        &["expert", "--out", &other, "--resume", &dir],
        &cache,
    ));
    assert!(err.contains("different directories"), "{err}");
    let err = fails(&imitate(&["expert", "--resume", &other], &cache));
    assert!(err.contains("no checkpoint"), "{err}");
    // SAC needs continuous actions and says what to use instead.
    let err = fails(&imitate(
        &["expert", "--algo", "sac", "--out", &other, "--steps", "10"],
        &cache,
    ));
    assert!(err.contains("--algo ppo"), "{err}");
    assert!(
        !tmp.path().join("other").exists(),
        "a refused run leaves nothing behind"
    );
}

/// `config.json` lists the CPU and kernel path of each segment of a run (a resumed one on
/// another path gets a second entry), and misspelt kernel paths are refused before any work.
#[test]
fn kernel_paths_are_recorded_and_bad_names_refused() {
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    let dir = tmp.path().join("expert").display().to_string();
    let common = ["--eval-episodes", "2", "--checkpoint-every", "2"];
    let mut first = vec!["--kernels", "reproducible", "expert", "--out", &dir];
    first.extend(["--steps", "512"]);
    first.extend(common);
    ok(&imitate(&first, &cache));
    let mut more = vec![
        "expert",
        "--resume",
        &dir,
        "--steps",
        "1024",
        "--kernels",
        "native",
    ];
    more.extend(common);
    ok(&imitate(&more, &cache));
    let config: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(tmp.path().join("expert/config.json")).expect("config"),
    )
    .expect("json");
    let compute = config["compute"].as_array().expect("compute list");
    let kernels: Vec<&str> = compute
        .iter()
        .map(|c| c["kernels"].as_str().expect("kernels"))
        .collect();
    assert_eq!(kernels, ["reproducible", "native"], "{compute:?}");
    for c in compute {
        assert!(!c["cpu"].as_str().expect("cpu").is_empty(), "{c}");
        let isa = c["isa"].as_str().expect("isa");
        assert!(["avx512f", "avx2+fma", "generic"].contains(&isa), "{c}");
    }

    let out = Command::new(env!("CARGO_BIN_EXE_imitate"))
        .args([
            "expert",
            "--out",
            &tmp.path().join("x").display().to_string(),
        ])
        .env("IMITATE_KERNELS", "reproducable")
        .env("IMITATE_CACHE_DIR", &cache)
        .output()
        .expect("run imitate");
    let err = fails(&out);
    assert!(
        err.contains("IMITATE_KERNELS") && err.contains("reproducible"),
        "{err}"
    );
    assert!(!tmp.path().join("x").exists(), "refused before any work");
    let out = imitate(
        &["--kernels", "fast", "eval", "--policy", "nowhere"],
        &cache,
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("native") && err.contains("reproducible"),
        "{err}"
    );
}

/// `--threads` and `IMITATE_ENGINE_THREADS` take a whole number from 1 to 64 and refuse anything
/// else before any work; a SAC expert trained with two threads has the numbers of one.
#[test]
fn threads_are_checked_and_change_no_numbers() {
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    let out = Command::new(env!("CARGO_BIN_EXE_imitate"))
        .args(["eval", "--policy", "nowhere"])
        .env("IMITATE_ENGINE_THREADS", "two")
        .env("IMITATE_CACHE_DIR", &cache)
        .output()
        .expect("run imitate");
    let err = fails(&out);
    assert!(err.contains("IMITATE_ENGINE_THREADS=`two`"), "{err}");
    let out = imitate(&["--threads", "0", "eval", "--policy", "nowhere"], &cache);
    assert!(!out.status.success());
    let metrics = |threads: &str| -> String {
        let dir = tmp.path().join(format!("sac-{threads}"));
        let d = dir.display().to_string();
        let args = [
            "--threads",
            threads,
            "expert",
            "--algo",
            "sac",
            "--env",
            "LunarLanderContinuous-v3",
            "--out",
            &d,
            "--steps",
            "6000",
            "--eval-episodes",
            "1",
        ];
        let out = imitate(&args, &cache);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = std::fs::read_to_string(dir.join("metrics.csv")).expect("metrics");
        // Every column but the wall time (the third).
        text.lines()
            .map(|l| {
                let c: Vec<&str> = l.split(',').collect();
                [&c[..2], &c[3..]].concat().join(",")
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(metrics("1"), metrics("2"));
}
