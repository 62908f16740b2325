//! The `imitate` binary end to end: the commands of the README, `eval --json`, and clear
//! errors with a non-zero exit status for bad input.

use std::path::Path;
use std::process::Command;

mod common;
use common::{checkpoint_iteration, fails, imitate, ok, wait_for_rows};

/// A run's `policy.json`.
fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("json")
}

/// `policy.json` records the training thread's CPU seconds: some, and no more than the wall
/// clock's.
fn took_cpu_time(meta: &serde_json::Value) {
    let (wall, cpu) = (meta["wall_seconds"].as_f64(), meta["cpu_seconds"].as_f64());
    let (Some(wall), Some(cpu)) = (wall, cpu) else {
        panic!("wall and CPU seconds in {meta}");
    };
    assert!(cpu > 0.0 && cpu <= wall + 0.01, "{meta}");
}

#[test]
fn every_command_has_help() {
    let tmp = tempfile::tempdir().expect("tmp");
    for cmd in ["expert", "demos", "train", "eval", "pipeline", "bench"] {
        let out = ok(&imitate(&[cmd, "--help"], tmp.path()));
        assert!(out.contains("Usage"), "{cmd}: {out}");
    }
}

/// The discriminator flags whose default differs for DAC say both defaults (they once showed the
/// on-policy methods' alone: `--absorbing [default: false]` where DAC's is `true`), and
/// `--absorbing` SQIL's as well.
#[test]
fn train_help_names_dac_and_sqil_defaults() {
    let tmp = tempfile::tempdir().expect("tmp");
    let help = ok(&imitate(&["train", "--help"], tmp.path())).replace('\n', " ");
    let help = help.split_whitespace().collect::<Vec<_>>().join(" ");
    for (flag, both) in [
        ("--reward-form", "[default: minus-log-d; --algo dac: logit]"),
        ("--grad-penalty <", "[default: 0; --algo dac: 10]"),
        (
            "--absorbing",
            "[default: false; --algo dac: true; --algo sqil: false]",
        ),
        ("--bc-hidden", "[default: [64, 64]]"),
        ("--bc-activation", "[default: tanh]"),
    ] {
        let at = help.find(flag).unwrap_or_else(|| panic!("{flag} missing"));
        let entry = &help[at..(at + 400).min(help.len())];
        assert!(entry.contains(both), "{flag}: {entry}");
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
        "cpu_seconds",
        "eval_return",
        "imitate_version",
    ] {
        assert!(meta.get(k).is_some(), "expert metadata has `{k}`");
    }
    took_cpu_time(&meta);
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
    took_cpu_time(&read_json(&tmp.path().join("bc/policy.json")));
    let eval_json = |seed: &str| {
        let args = [
            "eval",
            "--policy",
            &p("bc"),
            "--episodes",
            "3",
            "--seed",
            seed,
            "--json",
        ];
        let json = ok(&imitate(&args, &cache));
        let v: serde_json::Value = serde_json::from_str(json.trim()).expect("one JSON object");
        (json, v)
    };
    let (json, v) = eval_json("1");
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
    // The score's zero is the task's, not the evaluation seed's: another --seed keeps it.
    assert_eq!(v["random_seed"], 10_000, "{json}");
    let (other, w) = eval_json("7");
    assert_eq!(w["seed"], 7);
    assert_eq!(w["random_return"], v["random_return"], "{other}");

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
    // A learned reward that is not there, and reward terms without one.
    let err = fails(&imitate(
        &["expert", "--reward", &p("expert"), "--out", &p("rewarded")],
        &cache,
    ));
    assert!(
        err.contains("reward.json") && err.contains("--algo airl"),
        "{err}"
    );
    assert!(!tmp.path().join("rewarded").exists(), "nothing written");
    let usage = imitate(
        &[
            "expert",
            "--reward-terms",
            "shaped",
            "--out",
            &p("rewarded"),
        ],
        &cache,
    );
    assert_eq!(usage.status.code(), Some(2), "a usage error");
    let err = String::from_utf8_lossy(&usage.stderr);
    assert!(err.contains("--reward <REWARD>"), "{err}");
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
        &[
            "train",
            "--algo",
            "no-such-method",
            "--demos",
            "x",
            "--out",
            "y",
        ],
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
    assert_eq!(g["gail"]["reward"], "minus-log-d", "the paper's form");
    assert_eq!(g["gail"]["grad_penalty"], 0.0);
    assert_eq!(g["gail"]["grad_penalty_target"], 1.0);
    assert_eq!(g["gail"]["absorbing"], false);
    assert_eq!(g["gail"]["spectral_norm"], false);
    let g = config(&["--algo", "gail-norm", "--reward-form", "logit"]);
    assert_eq!(g["gail"]["reward"], "logit");
    assert_eq!(g["gail"]["state_norm"]["mode"], "paper");
    let g = config(&[
        "--algo",
        "gail",
        "--grad-penalty",
        "10",
        "--grad-penalty-target",
        "0",
        "--absorbing",
        "true",
        "--spectral-norm",
        "true",
    ]);
    assert_eq!(g["gail"]["grad_penalty"], 10.0);
    assert_eq!(g["gail"]["grad_penalty_target"], 0.0);
    assert_eq!(g["gail"]["absorbing"], true);
    assert_eq!(g["gail"]["spectral_norm"], true);
    let g = config(&["--algo", "gail", "--ent-coef", "0.01"]);
    assert_eq!(g["gail"]["ppo"]["ent_coef"], 0.01);
    assert!(
        g["gail"]["state_norm"].get("source").is_none(),
        "the paper's"
    );
    let g = config(&[
        "--algo",
        "gail",
        "--state-norm",
        "zscore",
        "--norm-stats",
        "expert",
        "--preset",
        "imitation",
    ]);
    assert_eq!(g["gail"]["state_norm"]["source"], "expert");
    assert_eq!(g["gail"]["ppo"]["preset"], "imitation");
    assert_eq!(g["gail"]["ppo"]["n_envs"], 8);
    // The tuned preset of a swept task, with a flag overriding one of its fields.
    let lunar = [
        "--algo",
        "gail",
        "--env",
        "LunarLander-v3",
        "--disc-preset",
        "tuned",
    ];
    let g = config(&[&lunar[..], &["--disc-lr", "0.0003"]].concat());
    assert_eq!(g["gail"]["disc_updates"], 64);
    assert_eq!(g["gail"]["reward"], "log-one-minus-d");
    assert_eq!(g["gail"]["disc_lr"], 0.0003);
    let g = config(&[&lunar[..], &["--disc-updates", "8"]].concat());
    assert_eq!(g["gail"]["disc_updates"], 8, "a flag beats the preset");
    let refused = |args: &[&str]| {
        fails(&imitate(
            &[&["train", "--print-config"], args].concat(),
            tmp.path(),
        ))
    };
    let err = refused(&[
        "--algo",
        "gail",
        "--env",
        "Humanoid-v5",
        "--disc-preset",
        "tuned",
    ]);
    assert!(
        err.contains("no tuned discriminator preset for Humanoid-v5"),
        "{err}"
    );
    let err = refused(&["--algo", "bc", "--disc-preset", "tuned"]);
    assert!(
        err.contains("--disc-preset is for adversarial methods"),
        "{err}"
    );
    // AIRL: its discriminator and the logit reward; the state-only reward unless told.
    let g = config(&["--algo", "airl", "--absorbing", "true"]);
    assert_eq!(g["method"], "airl");
    assert_eq!(g["gail"]["disc"], "airl");
    assert_eq!(g["gail"]["reward"], "logit");
    assert_eq!(g["gail"]["airl_state_only"], true);
    assert_eq!(g["gail"]["absorbing"], true);
    let g = config(&["--algo", "airl", "--airl-state-only", "false"]);
    assert_eq!(g["gail"]["airl_state_only"], false);
    let err = refused(&["--algo", "airl", "--state-norm", "zscore"]);
    assert!(err.contains("not implemented for the AIRL"), "{err}");
    let err = refused(&["--algo", "gail", "--ent-coef", "-1"]);
    assert!(err.contains("ppo.ent_coef (--ent-coef)"), "{err}");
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
    first.extend(["--bc-hidden", "16,8", "--bc-activation", "relu"]);
    let out = ok(&imitate(&first, &cache));
    assert!(out.contains("200 env steps"), "{out}");
    // The BC fit's flags are the run's: a resume may not change them.
    let mut changed = vec!["train", "--resume", &run, "--bc-hidden", "32"];
    changed.extend(["--rounds", "2"]);
    let err = fails(&imitate(&changed, &cache));
    assert!(err.contains("--bc-hidden"), "{err}");
    // At --resume only the budget (--rounds) and the evaluation settings may be given.
    let more = [
        "train",
        "--resume",
        &run,
        "--rounds",
        "2",
        "--eval-episodes",
        "2",
    ];
    let out = ok(&imitate(&more, &cache));
    assert!(out.contains("400 env steps"), "{out}");
    let read = |f: &str| std::fs::read_to_string(tmp.path().join("dagger").join(f)).expect(f);
    let meta: serde_json::Value = serde_json::from_str(&read("policy.json")).expect("json");
    assert_eq!(meta["algo"], "dagger");
    assert_eq!(meta["env_steps"], 400);
    let config: serde_json::Value = serde_json::from_str(&read("config.json")).expect("json");
    assert_eq!(config["dagger"]["rounds"], 2);
    assert_eq!(config["dagger"]["bc"]["hidden"], serde_json::json!([16, 8]));
    assert_eq!(config["dagger"]["bc"]["activation"], "relu");
    assert_eq!(meta["spec"]["hidden"], serde_json::json!([16, 8]), "{meta}");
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
    let bc = [
        "train",
        "--algo",
        "bc",
        "--print-config",
        "--bc-batch",
        "32",
    ];
    let printed = ok(&imitate(&[&bc[..], &["--bc-lr", "0.01"]].concat(), &cache));
    let printed: serde_json::Value = serde_json::from_str(&printed).expect("json");
    assert_eq!(printed["bc"]["batch_size"], 32);
    assert_eq!(printed["bc"]["lr"], 0.01);
    assert_eq!(
        printed["bc"]["hidden"],
        serde_json::json!([64, 64]),
        "BC's default"
    );
    let err = fails(&imitate(&[&bc[..], &["--bc-hidden", "0"]].concat(), &cache));
    assert!(err.contains("bc.hidden"), "{err}");
    let gail = [
        "train",
        "--algo",
        "gail",
        "--print-config",
        "--bc-hidden",
        "8",
    ];
    let err = fails(&imitate(&gail, &cache));
    assert!(err.contains("--algo bc and --algo dagger"), "{err}");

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

/// The committed CartPole expert, which records demonstrations in a second.
fn committed_expert() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../experts/CartPole-v1")
        .display()
        .to_string()
}

/// Records `episodes` demonstrations of [`committed_expert`] into `dir/d.npz`, its path.
fn committed_demos(dir: &Path, episodes: usize, cache: &Path) -> String {
    let out = dir.join("d.npz").display().to_string();
    let n = episodes.to_string();
    let expert = committed_expert();
    let args = [
        "demos",
        "--expert",
        &expert,
        "--episodes",
        &n,
        "--out",
        &out,
    ];
    ok(&imitate(&args, cache));
    out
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
    // SAC learns from raw observations and says so.
    let err = fails(&imitate(
        &[
            "expert",
            "--algo",
            "sac",
            "--out",
            &other,
            "--steps",
            "10",
            "--normalize-obs",
        ],
        &cache,
    ));
    assert!(err.contains("--normalize-obs is a PPO option"), "{err}");
    assert!(
        !tmp.path().join("other").exists(),
        "a refused run leaves nothing behind"
    );
}

/// `--normalize-obs false` and `--ent-coef` override the PPO preset (the learner GAIL uses, on
/// the true reward); a bad coefficient and SAC are refused before anything is written.
#[test]
fn expert_ppo_flags_override_the_preset() {
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    let p = |s: &str| tmp.path().join(s).display().to_string();
    let ppo = |dir: &str| -> serde_json::Value {
        let text = std::fs::read_to_string(tmp.path().join(dir).join("config.json")).expect("r");
        serde_json::from_str::<serde_json::Value>(&text).expect("json")["ppo"].clone()
    };
    let base = ["expert", "--steps", "2048", "--eval-episodes", "1"];
    let run = |out: &str, extra: &[&str]| {
        let mut args: Vec<&str> = base.to_vec();
        args.extend(["--out", out]);
        args.extend(extra);
        imitate(&args, &cache)
    };
    // The `mujoco` preset normalizes observations and has no entropy bonus.
    ok(&run(&p("preset"), &["--preset", "mujoco"]));
    assert_eq!(ppo("preset")["normalize_obs"], true);
    assert_eq!(ppo("preset")["ent_coef"], 0.0);
    let flags = [
        "--preset",
        "mujoco",
        "--normalize-obs",
        "false",
        "--ent-coef",
        "0.01",
    ];
    ok(&run(&p("gail-learner"), &flags));
    assert_eq!(ppo("gail-learner")["normalize_obs"], false);
    assert_eq!(ppo("gail-learner")["ent_coef"], 0.01);
    // Alone, the flag still means on.
    ok(&run(&p("on"), &["--normalize-obs"]));
    assert_eq!(ppo("on")["normalize_obs"], true);

    let err = fails(&run(&p("negative"), &["--ent-coef", "-0.5"]));
    assert!(err.contains("--ent-coef"), "{err}");
    let err = fails(&run(&p("sac"), &["--algo", "sac", "--ent-coef", "0.01"]));
    assert!(err.contains("--ent-coef is a PPO option"), "{err}");
    for refused in ["negative", "sac"] {
        assert!(
            !tmp.path().join(refused).exists(),
            "{refused}: nothing written"
        );
    }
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
        // Every column but the clocks.
        imitate_experiments::clocks::without_clocks(&text).join("\n")
    };
    assert_eq!(metrics("1"), metrics("2"));
}

/// Every count is checked before any allocation or training: an oversized one is refused at
/// once with exit 1 (not an allocation abort, 134), naming its flag and range; so are
/// `--steps 0`, a NaN `--expert-return`, `--random-episodes` below 100 and `--disc-lr -1`
/// (a value that reaches the checks, not an argument clap does not know).
#[test]
fn bounded_counts_and_bad_numbers_are_refused_naming_the_flag() {
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    let p = |s: &str| tmp.path().join(s).display().to_string();
    let (e, d, out) = (
        committed_expert(),
        committed_demos(tmp.path(), 2, &cache),
        p("run"),
    );
    let huge = "1000000000000";
    let budgets = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../experiments/budgets.toml"
    );
    let train = |algo: &'static str| -> Vec<&str> {
        vec!["train", "--algo", algo, "--demos", &d, "--out", &out]
    };
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["eval", "--policy", &e, "--episodes", huge],
            "--episodes 1000000000000: expected 1 to 100000",
        ),
        (
            vec!["demos", "--expert", &e, "--out", &out, "--episodes", huge],
            "--episodes 1000000000000",
        ),
        (
            [
                train("gail"),
                vec!["--disc", "attention", "--history", huge],
            ]
            .concat(),
            "--history) 1000000000000: expected 1 to",
        ),
        (
            [train("gail"), vec!["--eval-episodes", huge]].concat(),
            "--eval-episodes) 1000000000000",
        ),
        (
            [train("bc"), vec!["--eval-episodes", huge]].concat(),
            "--eval-episodes) 1000000000000",
        ),
        (
            [train("gail"), vec!["--steps", "1000000000000000"]].concat(),
            "--steps) 1000000000000000: expected 1 to",
        ),
        (
            [train("gail"), vec!["--disc-batch", huge]].concat(),
            "--disc-batch) 1000000000000",
        ),
        (
            [train("gail"), vec!["--disc-updates", huge]].concat(),
            "--disc-updates) 1000000000000",
        ),
        (
            [train("gail"), vec!["--replay-capacity", huge]].concat(),
            "--replay-capacity) 1000000000000",
        ),
        (
            [train("gail"), vec!["--steps", "0"]].concat(),
            "--steps) 0: expected 1 to",
        ),
        (
            [train("gail"), vec!["--disc-lr", "-1"]].concat(),
            "--disc-lr) -1: expected a finite number above 0",
        ),
        (
            [train("gail"), vec!["--norm-eps", "-1"]].concat(),
            "--norm-eps) -1",
        ),
        (
            vec!["expert", "--out", &out, "--steps", "0"],
            "--steps) 0: expected 1 to",
        ),
        (
            vec!["expert", "--out", &out, "--eval-episodes", huge],
            "--eval-episodes) 1000000000000",
        ),
        (
            vec!["eval", "--policy", &e, "--expert-return", "NaN"],
            "--expert-return NaN: expected a finite number",
        ),
        (
            vec!["eval", "--policy", &e, "--random-episodes", "5"],
            "--random-episodes 5: expected 100 to",
        ),
        (
            vec!["eval", "--policy", &e, "--random-episodes", huge],
            "--random-episodes 1000000000000",
        ),
        (
            vec![
                "reproduce",
                "fig6",
                "--out",
                &out,
                "--config",
                budgets,
                "--seeds",
                huge,
            ],
            "--seeds 1000000000000",
        ),
    ];
    for (args, want) in cases {
        let t = std::time::Instant::now();
        let err = fails(&imitate(&args, &cache));
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(
            t.elapsed().as_secs() < 10,
            "{args:?} refused before any work"
        );
    }
    assert!(
        !tmp.path().join("run").exists(),
        "nothing written for a refused command"
    );
    // A negative expert return is a value (Pendulum's returns are negative).
    let json = ok(&imitate(
        &[
            "eval",
            "--policy",
            &e,
            "--episodes",
            "1",
            "--expert-return",
            "-5",
            "--json",
        ],
        &cache,
    ));
    assert!(json.contains("\"expert_return\":-5"), "{json}");
}

/// A resumed run takes new evaluation settings and a new budget (recorded in config.json) and
/// refuses flags that would change its training; a run whose training finished but whose policy
/// is missing (its final evaluation failed) writes the policy and evaluates on `--resume`,
/// training no further, and with a larger `--steps` trains on.
#[test]
fn resume_changes_evaluation_only_and_saves_a_finished_runs_policy() {
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    let p = |s: &str| tmp.path().join(s).display().to_string();
    ok(&imitate(
        &[
            "expert",
            "--out",
            &p("e"),
            "--steps",
            "256",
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
            "2",
            "--out",
            &p("d.npz"),
        ],
        &cache,
    ));
    let g = tmp.path().join("g");
    let gs = g.display().to_string();
    ok(&imitate(
        &[
            "train",
            "--algo",
            "gail",
            "--demos",
            &p("d.npz"),
            "--out",
            &gs,
            "--steps",
            "512",
            "--eval-episodes",
            "1",
        ],
        &cache,
    ));
    let metrics = std::fs::read_to_string(g.join("metrics.csv")).expect("metrics");
    for f in ["policy.json", "policy.safetensors"] {
        std::fs::remove_file(g.join(f)).expect("rm");
    }
    let out = ok(&imitate(
        &["train", "--resume", &gs, "--eval-episodes", "3"],
        &cache,
    ));
    assert!(out.contains("evaluation over 3 episodes"), "{out}");
    assert!(g.join("policy.json").exists(), "the policy is written");
    let after = std::fs::read_to_string(g.join("metrics.csv")).expect("metrics");
    assert_eq!(after, metrics, "no further training");
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(g.join("config.json")).expect("config"))
            .expect("json");
    assert_eq!(config["eval_episodes"], 3, "the new setting is recorded");
    assert_eq!(config["total_steps"], 512, "the training settings are kept");
    for (flag, value) in [("--seed", "5"), ("--disc-lr", "0.01")] {
        let err = fails(&imitate(&["train", "--resume", &gs, flag, value], &cache));
        assert!(
            err.contains(flag) && err.contains("--resume") && err.contains("--eval-episodes"),
            "{flag}: {err}"
        );
    }
    // A new budget: refused as DAgger's rounds, taken as steps, and the finished run trains on.
    let more = [
        "train",
        "--resume",
        &gs,
        "--steps",
        "1024",
        "--eval-episodes",
        "1",
    ];
    let err = fails(&imitate(&[&more[..], &["--rounds", "2"]].concat(), &cache));
    assert!(err.contains("--rounds and --steps cannot both"), "{err}");
    let err = fails(&imitate(
        &["train", "--resume", &gs, "--rounds", "2"],
        &cache,
    ));
    assert!(err.contains("--rounds is for DAgger runs"), "{err}");
    ok(&imitate(&more, &cache));
    let longer = std::fs::read_to_string(g.join("metrics.csv")).expect("metrics");
    assert!(
        longer.starts_with(&metrics) && longer.len() > metrics.len(),
        "{longer}"
    );
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(g.join("config.json")).expect("config"))
            .expect("json");
    assert_eq!(config["total_steps"], 1024, "the new budget is recorded");
    let err = fails(&imitate(
        &["train", "--resume", &gs, "--eval-episodes", "1000000000000"],
        &cache,
    ));
    assert!(err.contains("--eval-episodes) 1000000000000"), "{err}");
    let err = fails(&imitate(
        &["expert", "--resume", &p("e"), "--seed", "3"],
        &cache,
    ));
    assert!(err.contains("--seed") && err.contains("--steps"), "{err}");
}

/// `--disc-lr 1e6` blows the discriminator up: training stops with an error naming what
/// diverged, its bound and the field to change, writes no policy, and keeps the checkpoint of
/// the iteration before (here the initial one, written before the first iteration), which
/// restores into a learner.
#[test]
fn a_diverging_run_stops_and_keeps_the_checkpoint_before() {
    use imitate::trainer::Trainer;
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    let p = |s: &str| tmp.path().join(s).display().to_string();
    committed_demos(tmp.path(), 2, &cache);
    let err = fails(&imitate(
        &[
            "train",
            "--algo",
            "gail",
            "--demos",
            &p("d.npz"),
            "--disc-lr",
            "1e6",
            "--steps",
            "20480",
            "--checkpoint-every",
            "1",
            "--eval-episodes",
            "1",
            "--out",
            &p("gail"),
        ],
        &cache,
    ));
    assert!(
        err.contains("diverged") && err.contains("exceeds the bound"),
        "{err}"
    );
    assert!(
        err.contains("divergence.max_") && err.contains("flag --max-"),
        "{err}"
    );
    let at: u64 = err
        .split("at iteration ")
        .nth(1)
        .and_then(|s| s.split(':').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("names the iteration: {err}"));
    let dir = tmp.path().join("gail");
    assert!(
        !dir.join("policy.safetensors").exists(),
        "no policy of a diverged run"
    );

    let run = imitate_experiments::run::RunDir::open(&dir, false, true).expect("resumable");
    let file = run.load_checkpoint().expect("the checkpoint reads");
    assert_eq!(
        file.state["iteration"],
        at - 1,
        "the checkpoint before divergence"
    );
    let config: imitate_experiments::pipeline::TrainConfig = run.read_config().expect("config");
    let d = imitate::imitation::Demonstrations::load(&config.demos, None).expect("demos");
    let g = config.adversarial().expect("gail");
    let mut gail = imitate::imitation::gail::Gail::new(&config.env_id, &d, g, config.seed, 20480)
        .expect("learner");
    let trainer = file.reader().nested("trainer").expect("trainer");
    gail.restore(&trainer).expect("restores");
    let vitals = gail.vitals().expect("vitals");
    let bound = config.divergence;
    assert!(vitals.max_abs_weight <= bound.max_abs_weight, "{vitals:?}");
}

/// Demonstrations of one transition train GAIL, with a warning printed and recorded in
/// `config.json`, once, and kept when the run is resumed; bounds that make no sense are
/// refused.
#[test]
fn too_few_demonstrations_are_warned_about_and_recorded() {
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    let p = |s: &str| tmp.path().join(s).display().to_string();
    committed_demos(tmp.path(), 1, &cache);
    let mut d =
        imitate::imitation::Demonstrations::load(&tmp.path().join("d.npz"), None).expect("load");
    let (od, w) = (d.obs_dim(), d.act_width());
    d.obs.truncate(od);
    d.next_obs.truncate(od);
    d.actions.truncate(w);
    d.rewards.truncate(1);
    d.terminated.truncate(1);
    d.truncated = vec![true];
    d.episode_lengths = vec![1];
    d.episode_returns = vec![f64::from(d.rewards[0])];
    d.save(&tmp.path().join("one.npz")).expect("save");

    let train = |extra: &[&str]| {
        let base = ["train", "--algo", "gail", "--demos", &p("one.npz")];
        let tail = ["--steps", "256", "--eval-episodes", "1"];
        imitate(&[&base[..], extra, &tail[..]].concat(), &cache)
    };
    let out = train(&["--out", &p("g")]);
    ok(&out);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("1 transition(s)") && stderr.contains("--disc-batch"),
        "{stderr}"
    );
    let warnings = || -> Vec<serde_json::Value> {
        let text = std::fs::read_to_string(tmp.path().join("g/config.json")).expect("config");
        let v: serde_json::Value = serde_json::from_str(&text).expect("json");
        v["warnings"].as_array().cloned().unwrap_or_default()
    };
    let first = warnings();
    assert_eq!(first.len(), 1, "{first:?}");
    assert!(
        first[0].as_str().is_some_and(|w| w.contains("one.npz")),
        "{first:?}"
    );
    ok(&imitate(
        &["train", "--resume", &p("g"), "--eval-episodes", "1"],
        &cache,
    ));
    assert_eq!(warnings(), first, "kept, once, on resume");

    for bad in ["0", "-1", "NaN", "inf"] {
        let out = train(&["--out", &p("x"), &format!("--max-loss={bad}")]);
        assert_eq!(out.status.code(), Some(2), "--max-loss {bad} refused");
        assert!(String::from_utf8_lossy(&out.stderr).contains("positive"));
    }
    let err = fails(&imitate(
        &[
            "train",
            "--algo",
            "bc",
            "--demos",
            &p("d.npz"),
            "--out",
            &p("bc"),
        ]
        .into_iter()
        .chain(["--max-abs-reward", "10"])
        .collect::<Vec<_>>(),
        &cache,
    ));
    assert!(err.contains("--max-abs-reward"), "{err}");
}

/// A 512-step CartPole expert in `dir` (two PPO iterations: seconds).
fn tiny_expert(dir: &Path, cache: &Path) {
    let d = dir.display().to_string();
    ok(&imitate(
        &[
            "expert",
            "--out",
            &d,
            "--steps",
            "512",
            "--eval-episodes",
            "1",
        ],
        cache,
    ));
}

/// The budgets file of the repository, for `reproduce` and `report`.
fn budgets() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../experiments/budgets.toml")
        .display()
        .to_string()
}

/// Waits until `dir/.lock` names process `pid` (it has taken the lock).
fn wait_for_lock(dir: &Path, pid: u32) {
    let want = format!("{pid}\n");
    for _ in 0..600 {
        let text = std::fs::read_to_string(dir.join(".lock")).unwrap_or_default();
        if text.starts_with(&want) {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    panic!("process {pid} never locked {}", dir.display());
}

/// Polls until `path` exists (at most 30 s).
fn wait_for_file(path: &Path) {
    for _ in 0..600 {
        if path.exists() {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    panic!("{} never appeared", path.display());
}

/// `imitate expert --out RUN` started with a budget it will not finish (CartPole-v1), no
/// checkpoint after its initial one, and its standard error to `stderr`.
fn endless_expert(run: &Path, cache: &Path, stderr: std::process::Stdio) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_imitate"))
        .args(["expert", "--out"])
        .arg(run)
        .args(["--steps", "100000000", "--checkpoint-every", "0"])
        .args(["--eval-episodes", "1"])
        .env("IMITATE_CACHE_DIR", cache)
        .env("IMITATE_NO_PROGRESS", "1")
        .stdout(std::process::Stdio::null())
        .stderr(stderr)
        .spawn()
        .expect("spawn")
}

/// A second process on a run directory is refused naming the first (`--force` too, deleting
/// nothing); `kill -9` of the first frees it, and its initial checkpoint (written before the first
/// iteration) resumes to a new budget, without the temporary a killed write left. A run killed
/// before even that checkpoint has nothing to resume and a plain rerun starts it again.
#[test]
fn a_run_directory_is_locked_by_its_process_until_it_ends_even_by_kill_9() {
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    let run = tmp.path().join("run");
    let d = run.display().to_string();
    let mut first = endless_expert(&run, &cache, std::process::Stdio::null());
    wait_for_lock(&run, first.id());
    let holder = format!("pid {}: imitate expert --out {d}", first.id());
    for extra in [&[][..], &["--force"][..]] {
        let args = [
            &["expert", "--out", d.as_str(), "--steps", "512"][..],
            extra,
        ]
        .concat();
        let err = fails(&imitate(&args, &cache));
        assert!(err.contains("is in use") && err.contains(&holder), "{err}");
    }
    assert!(run.join("config.json").exists(), "--force deleted nothing");
    wait_for_file(&run.join("checkpoint.safetensors"));
    first.kill().expect("kill -9");
    first.wait().expect("wait");

    let stale = run.join(format!(".checkpoint.safetensors.tmp-{}", first.id()));
    std::fs::write(&stale, b"half a checkpoint").expect("write");
    let resumed = imitate(
        &[
            "expert",
            "--resume",
            &d,
            "--steps",
            "1024",
            "--eval-episodes",
            "1",
        ],
        &cache,
    );
    ok(&resumed);
    let said = String::from_utf8_lossy(&resumed.stderr);
    assert!(
        said.contains("interrupted write") && !stale.exists(),
        "{said}"
    );
    assert!(run.join("policy.json").exists());

    // Killed before its initial checkpoint: nothing to resume, and a plain rerun starts again.
    for f in [
        "checkpoint.safetensors",
        "policy.json",
        "policy.safetensors",
    ] {
        std::fs::remove_file(run.join(f)).expect("remove");
    }
    let err = fails(&imitate(&["expert", "--resume", &d], &cache));
    assert!(
        err.contains("before its first checkpoint") && err.contains("without --resume"),
        "{err}"
    );
    let again = imitate(
        &[
            "expert",
            "--out",
            &d,
            "--steps",
            "512",
            "--eval-episodes",
            "1",
        ],
        &cache,
    );
    ok(&again);
    let said = String::from_utf8_lossy(&again.stderr);
    assert!(said.contains("starting it again"), "{said}");
    let rows = std::fs::read_to_string(run.join("metrics.csv")).expect("metrics");
    assert_eq!(
        rows.lines().count(),
        1 + 2,
        "only the new run's rows: {rows}"
    );
}

/// Ctrl-C (SIGINT), SIGTERM or SIGHUP stops a training command after its current iteration:
/// it saves its checkpoint there (the run has no other after its initial one), ends with status
/// 130 saying how to go on, and `--resume` continues from that iteration.
#[test]
fn a_signal_stops_training_after_its_iteration_with_a_checkpoint_there() {
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    for signal in ["INT", "TERM", "HUP"] {
        let run = tmp.path().join(signal);
        let d = run.display().to_string();
        let child = endless_expert(&run, &cache, std::process::Stdio::piped());
        let metrics = run.join("metrics.csv");
        wait_for_rows(&run, 2);
        common::signal(child.id(), signal);
        let out = child.wait_with_output().expect("wait");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(130), "{signal}: {err}");
        assert!(err.contains("continues with --resume"), "{signal}: {err}");
        let at: u64 = err
            .split("interrupted at iteration ")
            .nth(1)
            .and_then(|r| r.split(';').next())
            .and_then(|n| n.trim().parse().ok())
            .unwrap_or_else(|| panic!("{signal}: {err}"));
        let rows = std::fs::read_to_string(&metrics).expect("metrics");
        assert!(at >= 2, "{signal}: stopped at {at}");
        assert_eq!(rows.lines().count() as u64, 1 + at, "{signal}: {rows}");
        assert_eq!(checkpoint_iteration(&run), at, "{signal}");
        assert!(!run.join("policy.json").exists(), "{signal}: not finished");

        let per_iteration: u64 = rows
            .lines()
            .nth(1)
            .expect("row 1")
            .split(',')
            .nth(1)
            .and_then(|s| s.parse::<f64>().ok())
            .expect("env_steps") as u64;
        let steps = (per_iteration * (at + 1)).to_string();
        let resumed = [
            "expert",
            "--resume",
            &d,
            "--steps",
            &steps,
            "--eval-episodes",
            "1",
        ];
        ok(&imitate(&resumed, &cache));
        let after = std::fs::read_to_string(&metrics).expect("metrics");
        assert_eq!(after.lines().count() as u64, 2 + at, "{signal}: {after}");
        let kept: Vec<&str> = after.lines().take(1 + at as usize).collect();
        assert_eq!(
            kept,
            rows.lines().collect::<Vec<_>>(),
            "{signal}: rows kept as written"
        );
        assert!(run.join("policy.json").exists(), "{signal}");
    }
}

/// Every command that opens a run directory refuses a bad configuration before writing a file.
#[test]
fn a_refused_run_leaves_nothing_behind() {
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    let p = |s: &str| tmp.path().join(s).display().to_string();
    tiny_expert(&tmp.path().join("expert"), &cache);
    let one = ["demos", "--expert", &p("expert"), "--episodes", "1"];
    ok(&imitate(
        &[&one[..], &["--out", &p("one.npz")]].concat(),
        &cache,
    ));
    let err = fails(&imitate(
        &[
            "train",
            "--algo",
            "bc",
            "--demos",
            &p("one.npz"),
            "--out",
            &p("bc"),
        ],
        &cache,
    ));
    assert!(err.contains("at least 2 episodes"), "{err}");
    assert!(!tmp.path().join("bc").exists(), "nothing written");
    // No final evaluation: refused before training, not after it.
    let no_eval = [
        "--eval-episodes",
        "0",
        "--steps",
        "256",
        "--out",
        &p("noeval"),
    ];
    for cmd in [
        &["train", "--algo", "gail", "--demos", &p("one.npz")][..],
        &["expert"][..],
    ] {
        let err = fails(&imitate(&[cmd, &no_eval[..]].concat(), &cache));
        assert!(err.contains("--eval-episodes"), "{err}");
        assert!(!tmp.path().join("noeval").exists(), "nothing written");
    }
    let err = fails(&imitate(
        &[
            "expert",
            "--algo",
            "sac",
            "--out",
            &p("sac"),
            "--steps",
            "10",
            "--normalize-obs",
        ],
        &cache,
    ));
    assert!(err.contains("--normalize-obs is a PPO option"), "{err}");
    assert!(!tmp.path().join("sac").exists(), "nothing written");
}

/// `reproduce` and `report` hold their results directory: each is refused while another
/// process holds it, naming that process; the killed writers' temporaries there go.
#[test]
fn reproduce_and_report_refuse_a_results_directory_in_use() {
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    let out = tmp.path().join("results");
    let o = out.display().to_string();
    let held = imitate_experiments::layout::lock_results(&out).expect("lock");
    let me = format!("pid {}: ", std::process::id());
    let reproduce = [
        "reproduce",
        "fig6",
        "--budget",
        "quick",
        "--seeds",
        "1",
        "--out",
        &o,
    ];
    for args in [
        &["report", o.as_str(), "--config", &budgets()][..],
        &[&reproduce[..], &["--config", &budgets()]].concat()[..],
    ] {
        let err = fails(&imitate(args, &cache));
        assert!(err.contains("is in use") && err.contains(&me), "{err}");
    }
    assert!(!out.join("runs").exists() && !out.join("demos").exists());
    drop(held);
    let stale = out.join(".REPORT.md.tmp-999999999");
    std::fs::write(&stale, b"half a report").expect("write");
    let empty = imitate(&["report", &o, "--config", &budgets()], &cache);
    assert_eq!(empty.status.code(), Some(1));
    let err = String::from_utf8_lossy(&empty.stderr);
    assert!(
        err.contains("interrupted write") && !stale.exists(),
        "{err}"
    );
    assert!(
        err.contains("error: ") && err.contains("no finished run"),
        "{err}"
    );
}

/// The paper's figures and the off-policy comparison lock apart: while one is held the other's
/// `report` still runs (to the paper's "no finished run", to an empty off-policy table), and what
/// the held one guards is refused.
#[test]
fn the_paper_and_offpolicy_reports_lock_apart() {
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    let out = tmp.path().join("results");
    let o = out.display().to_string();
    let offpolicy_config = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../experiments/offpolicy.toml")
        .display()
        .to_string();
    let paper = ["report", o.as_str(), "--config", &budgets()];
    let offpolicy = [
        "report",
        o.as_str(),
        "--offpolicy",
        "--offpolicy-config",
        &offpolicy_config,
    ];
    let me = format!("pid {}: ", std::process::id());
    let in_use = |args: &[&str]| {
        let err = fails(&imitate(args, &cache));
        (err.contains("is in use") && err.contains(&me), err)
    };
    let held = imitate_experiments::layout::lock_offpolicy(&out).expect("lock");
    assert!(held.dir().ends_with("offpolicy"));
    let (refused, err) = in_use(&offpolicy);
    assert!(refused, "{err}");
    let (refused, err) = in_use(&paper);
    assert!(!refused && err.contains("no finished run"), "{err}");
    drop(held);
    let held = imitate_experiments::layout::lock_results(&out).expect("lock");
    let (refused, err) = in_use(&paper);
    assert!(refused, "{err}");
    let said = ok(&imitate(&offpolicy, &cache));
    assert!(said.contains("0 finished runs"), "{said}");
    assert!(out.join("offpolicy/REPORT.md").exists());
    drop(held);
}

/// `report` leaves out, and names in its output and in REPORT.md, a run whose `metrics.csv`
/// holds two runs' rows interleaved.
#[test]
fn report_flags_a_run_with_interleaved_metrics() {
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    let out = tmp.path().join("results");
    let p = |s: &str| out.join(s).display().to_string();
    tiny_expert(&tmp.path().join("expert"), &cache);
    let expert = tmp.path().join("expert").display().to_string();
    std::fs::create_dir_all(out.join("demos")).expect("mkdir");
    ok(&imitate(
        &[
            "demos",
            "--expert",
            &expert,
            "--episodes",
            "3",
            "--out",
            &p("demos/CartPole-v1.npz"),
        ],
        &cache,
    ));
    let runs = out.join("runs/CartPole-v1/gail");
    for seed in ["0", "1"] {
        let dir = runs.join(format!("quick-seed{seed}")).display().to_string();
        let demos = p("demos/CartPole-v1.npz");
        let train = [
            "train", "--algo", "gail", "--demos", &demos, "--steps", "512",
        ];
        let this = ["--seed", seed, "--out", &dir, "--eval-episodes", "1"];
        ok(&imitate(&[&train[..], &this[..]].concat(), &cache));
    }
    let report = |cache: &Path| imitate(&["report", &p(""), "--config", &budgets()], cache);
    let clean = ok(&report(&cache));
    assert!(clean.starts_with("2 runs;"), "{clean}");

    // Both seeds' rows in seed 0's metrics, interleaved, as two runs into one directory wrote.
    let read = |s: &str| std::fs::read_to_string(runs.join(s).join("metrics.csv")).expect("m");
    let (a, b) = (read("quick-seed0"), read("quick-seed1"));
    let mut mixed: Vec<&str> = vec![a.lines().next().expect("header")];
    for (x, y) in a.lines().skip(1).zip(b.lines().skip(1)) {
        mixed.extend([x, y]);
    }
    std::fs::write(
        runs.join("quick-seed0/metrics.csv"),
        mixed.join("\n") + "\n",
    )
    .expect("w");
    let flagged = report(&cache);
    let stdout = ok(&flagged);
    assert!(
        stdout.starts_with("1 runs (1 inconsistent, left out);"),
        "{stdout}"
    );
    let stderr = String::from_utf8_lossy(&flagged.stderr);
    assert!(
        stderr.contains("quick-seed0") && stderr.contains("row 2 has iteration 1"),
        "{stderr}"
    );
    let md = std::fs::read_to_string(out.join("REPORT.md")).expect("REPORT.md");
    assert!(
        md.contains("WARNING: 1 inconsistent run(s) left out"),
        "{md}"
    );
    assert!(
        md.contains("quick-seed0`: metrics.csv row 2 has iteration 1"),
        "{md}"
    );
    let csv = std::fs::read_to_string(out.join("runs.csv")).expect("runs.csv");
    assert_eq!(csv.lines().count(), 2, "seed 0 left out: {csv}");
}

/// `train --algo dac|sqil`: the SAC and discriminator flags land in their configuration (SQIL
/// takes `--absorbing` alone of the latter), the flags of other methods are refused naming them, and a discrete environment is refused
/// before anything is written.
#[test]
fn dac_and_sqil_take_their_flags_and_refuse_others() {
    let tmp = tempfile::tempdir().expect("tmp");
    let print = |args: &[&str]| -> serde_json::Value {
        let mut a = vec![
            "train",
            "--env",
            "LunarLanderContinuous-v3",
            "--print-config",
        ];
        a.extend(args);
        serde_json::from_str(&ok(&imitate(&a, tmp.path()))).expect("json")
    };
    let dac = print(&[
        "--algo",
        "dac",
        "--sac-hidden",
        "64,32",
        "--learning-starts",
        "700",
        "--disc-every",
        "4",
        "--grad-penalty",
        "5",
        "--absorbing",
        "false",
        "--reward-form",
        "minus-log-d",
        "--spectral-norm",
        "true",
        "--state-norm",
        "zscore",
    ]);
    let d = &dac["dac"];
    assert_eq!(d["spectral_norm"], true);
    assert_eq!(d["state_norm"], "zscore");
    assert_eq!(d["sac"]["hidden"], serde_json::json!([64, 32]));
    assert_eq!(d["sac"]["learning_starts"], 700);
    assert_eq!(d["disc_every"], 4);
    assert_eq!(d["grad_penalty"], 5.0);
    assert_eq!(d["absorbing"], false);
    assert_eq!(d["reward"], "minus-log-d");
    assert!(dac.get("gail").is_none_or(|g| g.is_null()), "{dac}");
    let sqil = print(&[
        "--algo",
        "sqil",
        "--expert-fraction",
        "0.25",
        "--sac-batch",
        "64",
        "--absorbing",
        "true",
        "--target-entropy",
        "-1.5",
        "--soft-terminal",
        "true",
        "--value-bounds",
        "-1,100",
    ]);
    assert_eq!(sqil["sqil"]["expert_fraction"], 0.25);
    assert_eq!(
        sqil["sqil"]["sac"]["value_bounds"],
        serde_json::json!([-1.0, 100.0])
    );
    assert_eq!(sqil["sqil"]["sac"]["target_entropy"], -1.5);
    assert_eq!(sqil["sqil"]["sac"]["soft_terminal"], true);
    assert_eq!(sqil["sqil"]["sac"]["batch_size"], 64);
    assert_eq!(sqil["sqil"]["absorbing"], true);
    let sqil = print(&["--algo", "sqil"]);
    assert_eq!(sqil["sqil"]["absorbing"], false, "SQIL's default");
    assert!(sqil["sqil"]["sac"]["target_entropy"].is_null(), "{sqil}");
    assert_eq!(sqil["sqil"]["sac"]["soft_terminal"], false, "SAC's default");
    assert!(
        sqil["sqil"]["sac"]["value_bounds"].is_null(),
        "unbounded by default"
    );
    let dac = print(&["--algo", "dac", "--target-entropy", "0"]);
    assert_eq!(dac["dac"]["sac"]["target_entropy"], 0.0);

    let refused = |args: &[&str]| {
        let mut a = vec![
            "train",
            "--env",
            "LunarLanderContinuous-v3",
            "--print-config",
        ];
        a.extend(args);
        fails(&imitate(&a, tmp.path()))
    };
    let err = refused(&["--algo", "dac", "--no-residual"]);
    assert!(
        err.contains("--residual/--no-residual") && err.contains("--algo dac"),
        "{err}"
    );
    let err = refused(&["--algo", "sqil", "--disc-every", "2"]);
    assert!(err.contains("--disc-every is for --algo dac"), "{err}");
    let err = refused(&["--algo", "sqil", "--grad-penalty", "2"]);
    assert!(err.contains("adversarial methods"), "{err}");
    let err = refused(&["--algo", "gail", "--sac-hidden", "8"]);
    assert!(err.contains("--algo dac and --algo sqil"), "{err}");
    let err = refused(&["--algo", "airl", "--spectral-norm", "true"]);
    assert!(err.contains("--spectral-norm"), "{err}");
    let err = refused(&["--algo", "dac", "--norm-stats", "expert"]);
    assert!(err.contains("--norm-stats"), "{err}");
    let err = refused(&["--algo", "sqil", "--expert-fraction", "1"]);
    assert!(err.contains("sqil.expert_fraction"), "{err}");
    let err = refused(&["--algo", "sqil", "--target-entropy", "NaN"]);
    assert!(err.contains("sac.target_entropy"), "{err}");
    let err = refused(&["--algo", "sqil", "--value-bounds", "100,0"]);
    assert!(err.contains("sac.value_bounds"), "{err}");
    let usage = imitate(
        &[
            "train",
            "--algo",
            "sqil",
            "--env",
            "LunarLanderContinuous-v3",
            "--print-config",
            "--value-bounds",
            "0,100,5",
        ],
        tmp.path(),
    );
    assert_eq!(usage.status.code(), Some(2), "a usage error");
    assert!(String::from_utf8_lossy(&usage.stderr).contains("LOW,HIGH"));
    let err = refused(&["--algo", "gail", "--value-bounds", "0,100"]);
    assert!(err.contains("--value-bounds"), "{err}");
    let err = refused(&["--algo", "bc", "--target-entropy", "-2"]);
    assert!(err.contains("--target-entropy"), "{err}");

    let demos = committed_demos(tmp.path(), 2, tmp.path());
    let out = tmp.path().join("x");
    let err = fails(&imitate(
        &[
            "train",
            "--algo",
            "dac",
            "--env",
            "LunarLanderContinuous-v3",
            "--demos",
            &demos,
            "--out",
            out.to_str().unwrap(),
        ],
        tmp.path(),
    ));
    assert!(
        err.contains("demonstrations are for `CartPole-v1`, not `LunarLanderContinuous-v3`"),
        "{err}"
    );
    assert!(!out.exists(), "nothing written");
    // Discrete SAC's entropy cannot reach 1 on CartPole's 2 actions (ln 2 = 0.6931).
    let err = fails(&imitate(
        &[
            "train",
            "--algo",
            "sqil",
            "--env",
            "CartPole-v1",
            "--demos",
            &demos,
            "--target-entropy",
            "1",
            "--out",
            out.to_str().unwrap(),
        ],
        tmp.path(),
    ));
    assert!(
        err.contains("uniform policy's entropy") && err.contains("0.6931"),
        "{err}"
    );
}
