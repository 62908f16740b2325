//! DAgger with the committed CartPole expert as the labeller: it learns from two demonstrations,
//! a run resumed after a round equals an uninterrupted one bit for bit, and bad input is refused
//! before any run directory is made.

use imitate::eval;
use imitate::imitation::bc::BcConfig;
use imitate::imitation::dagger::{BetaSchedule, DaggerConfig};
use imitate::imitation::Method;
use imitate_experiments::pipeline::{self, OutputMode, TrainConfig, TrainOutcome};
use std::path::{Path, PathBuf};

const ENV: &str = "CartPole-v1";

fn experts(env: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../experts")
        .join(env)
}

/// Two greedy episodes of the committed expert.
fn two_demos(dir: &Path) -> PathBuf {
    let path = dir.join("demos.npz");
    pipeline::record_demos(&experts(ENV), 2, 0, false, &path, false).expect("demos");
    path
}

fn config(demos: &Path, dagger: DaggerConfig) -> TrainConfig {
    TrainConfig {
        method: Method::Dagger,
        env_id: ENV.into(),
        demos: demos.to_path_buf(),
        seed: 0,
        total_steps: dagger.total_steps(),
        eval_episodes: 10,
        checkpoint_every: 1,
        bc: None,
        gail: None,
        dagger: Some(dagger),
        dac: None,
        sqil: None,
        expert: Some(experts(ENV)),
        divergence: Default::default(),
        imitate_version: imitate::VERSION.into(),
    }
}

fn train(cfg: TrainConfig, out: &Path, resume: bool) -> imitate::Result<TrainOutcome> {
    let mode = OutputMode {
        force: false,
        resume,
    };
    pipeline::train_imitation(cfg, out, mode, &mut |_| {})
}

/// A small, fast configuration: `rounds` rounds of 300 steps, BC capped at 30 epochs.
fn small(rounds: usize) -> DaggerConfig {
    DaggerConfig {
        bc: BcConfig {
            max_epochs: 30,
            ..BcConfig::default()
        },
        rounds,
        round_steps: 300,
        beta: BetaSchedule::Exponential { decay: 0.5 },
        eval_episodes: 1,
    }
}

/// From 2 demonstrations (1000 transitions), plain BC (`--algo bc`, the same data and seed)
/// returns 126 +- 100 over 20 evaluation episodes, about 0.22 normalized; DAgger, with the same
/// BC on the aggregate, reaches at least 0.9 within 3 rounds of 1000 steps (measured: 500 in
/// each of rounds 1-3, in 3 s).
#[test]
fn dagger_learns_cartpole_from_two_demonstrations() {
    let tmp = tempfile::tempdir().expect("tmp");
    let demos = two_demos(tmp.path());
    let dagger = DaggerConfig {
        rounds: 3,
        round_steps: 1000,
        eval_episodes: 2,
        ..DaggerConfig::default()
    };
    let out = train(config(&demos, dagger), &tmp.path().join("run"), false).expect("dagger");
    let random = eval::evaluate_random(ENV, 20, 0)
        .expect("random")
        .mean_return;
    let score = eval::normalized_score(out.eval.mean_return, 500.0, random);
    assert!(
        score >= 0.9,
        "normalized {score} (return {})",
        out.eval.mean_return
    );
    assert_eq!(out.env_steps, 3000, "3 rounds of 1000 steps");
    let meta: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(tmp.path().join("run/policy.json")).expect("policy.json"),
    )
    .expect("json");
    assert_eq!(meta["algo"], "dagger");
    let metrics = std::fs::read_to_string(tmp.path().join("run/metrics.csv")).expect("metrics");
    let header = metrics.lines().next().expect("header");
    for col in [
        "round",
        "beta",
        "env_steps",
        "aggregate_size",
        "action_mismatch",
        "val_loss",
        "learner_return",
    ] {
        assert!(header.split(',').any(|c| c == col), "{col} in {header}");
    }
    assert_eq!(metrics.lines().count(), 1 + 4, "rounds 0 to 3");
}

/// The rows of `metrics.csv` without the clock columns.
fn metrics_without_wall(run: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(run.join("metrics.csv")).expect("metrics");
    imitate_experiments::clocks::without_clocks(&text)
}

#[test]
fn a_run_resumed_after_a_round_equals_an_uninterrupted_one() {
    let tmp = tempfile::tempdir().expect("tmp");
    let demos = two_demos(tmp.path());
    let (straight, split) = (tmp.path().join("straight"), tmp.path().join("split"));
    train(config(&demos, small(3)), &straight, false).expect("straight");
    train(config(&demos, small(1)), &split, false).expect("first segment");
    let err = train(config(&demos, small(3)), &split, false).expect_err("exists");
    assert!(err.to_string().contains("--resume"), "{err}");
    // Resuming takes the saved configuration, with the new number of rounds (its budget is
    // rounds, not steps).
    let resume = |b| pipeline::resume_imitation(&split, b, Default::default(), &mut |_| {});
    let err = resume(pipeline::NewBudget::Steps(900)).expect_err("steps");
    assert!(err.to_string().contains("its budget is --rounds"), "{err}");
    let out = resume(pipeline::NewBudget::Rounds(3)).expect("resumed");
    assert_eq!(out.env_steps, 900);
    let (a, b) = (
        metrics_without_wall(&straight),
        metrics_without_wall(&split),
    );
    assert_eq!(a.len(), 1 + 4, "rounds 0 to 3");
    assert_eq!(a, b, "the same metrics, round for round");
    let weights = |d: &Path| std::fs::read(d.join("policy.safetensors")).expect("weights");
    assert!(
        weights(&straight) == weights(&split),
        "the same policy bytes"
    );
}

#[test]
fn bad_input_is_refused_before_any_run_directory() {
    let tmp = tempfile::tempdir().expect("tmp");
    let demos = two_demos(tmp.path());
    let out = tmp.path().join("out");
    let refused = |cfg: TrainConfig| train(cfg, &out, false).expect_err("refused").to_string();

    let no_expert = TrainConfig {
        expert: None,
        ..config(&demos, small(1))
    };
    assert!(refused(no_expert).contains("--expert"));
    let other_env = TrainConfig {
        expert: Some(experts("LunarLander-v3")),
        ..config(&demos, small(1))
    };
    let err = refused(other_env);
    assert!(
        err.contains("--expert") && err.contains("do not match"),
        "{err}"
    );
    let bc_config = TrainConfig {
        bc: Some(BcConfig::default()),
        ..config(&demos, small(1))
    };
    assert!(refused(bc_config).contains("`dagger` configuration only"));
    let bad = [
        (
            DaggerConfig {
                rounds: 0,
                ..small(1)
            },
            "dagger.rounds",
        ),
        (
            DaggerConfig {
                round_steps: 0,
                ..small(1)
            },
            "dagger.round_steps",
        ),
        (
            DaggerConfig {
                beta: BetaSchedule::Exponential { decay: 1.5 },
                ..small(1)
            },
            "dagger.beta.decay",
        ),
        (
            DaggerConfig {
                beta: BetaSchedule::Linear { rampdown_rounds: 0 },
                ..small(1)
            },
            "dagger.beta.rampdown_rounds",
        ),
    ];
    for (d, field) in bad {
        let err = refused(config(&demos, d));
        assert!(err.contains(field), "{field}: {err}");
    }
    let lunar = TrainConfig {
        env_id: "LunarLander-v3".into(),
        expert: Some(experts("LunarLander-v3")),
        ..config(&demos, small(1))
    };
    assert!(refused(lunar).contains("--demos"));
    assert!(!out.exists(), "nothing written");
}
