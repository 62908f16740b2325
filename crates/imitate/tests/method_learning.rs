//! Every GAIL variant of the paper on CartPole-v1, seed 0, 50 demonstrations of the committed
//! expert, the same 200k-step budget as plain GAIL (see `learning.rs`).
//!
//! Variants whose normalization has no mid-range step (attention only, z-score, robust) must
//! reach 0.9 normalised. The paper's `paper` mode (Eq. 5 divides by the mid-range
//! `(min + max) / 2`) cannot on CartPole: its features are centred on 0, so mid-ranges of
//! 1e-3..1e-5 blow network inputs up to 1e4..1e6, the policy saturates (entropy -> 0) and the
//! pole falls at once. Those tests pin that behaviour and its cause from the logged statistics,
//! rather than a threshold; the paper itself reports GAIL-2 lower on CartPole.

use imitate::imitation::discriminator::DiscKind;
use imitate::imitation::gail::{GailConfig, DEFAULT_HISTORY};
use imitate::imitation::residual_state_norm::{NormMode, StateNormConfig};
use imitate::pipeline::{self, Algo, OutputMode, TrainConfig, TrainOutcome};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn expert_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experts/CartPole-v1")
}

struct Shared {
    _dir: tempfile::TempDir,
    demos: PathBuf,
    expert_return: f64,
    random_return: f64,
}

fn shared() -> &'static Shared {
    static S: OnceLock<Shared> = OnceLock::new();
    S.get_or_init(|| {
        let dir = tempfile::tempdir().expect("tmp");
        let demos = dir.path().join("demos.npz");
        let d = pipeline::record_demos(&expert_dir(), 50, 0, false, &demos, false).expect("demos");
        let random = imitate::eval::evaluate_random("CartPole-v1", 100, 1).expect("random");
        Shared {
            expert_return: d.meta.expert_return,
            random_return: random.mean_return,
            demos,
            _dir: dir,
        }
    })
}

fn train(gail: GailConfig) -> (f64, TrainOutcome, tempfile::TempDir) {
    let s = shared();
    let out = tempfile::tempdir().expect("tmp");
    let cfg = TrainConfig {
        algo: Algo::Gail,
        env_id: "CartPole-v1".into(),
        demos: s.demos.clone(),
        seed: 0,
        total_steps: 200_000,
        eval_episodes: 100,
        checkpoint_every: 0,
        bc: None,
        gail: Some(gail),
        imitate_version: imitate::VERSION.into(),
    };
    let o = pipeline::train_imitation(cfg, out.path(), OutputMode::default(), &mut |_| {})
        .expect("train");
    let score =
        imitate::eval::normalized_score(o.eval.mean_return, s.expert_return, s.random_return);
    (score, o, out)
}

fn with_norm(mode: NormMode) -> GailConfig {
    GailConfig {
        state_norm: StateNormConfig {
            mode,
            ..StateNormConfig::default()
        },
        ..GailConfig::default()
    }
}

fn last_row(dir: &Path) -> std::collections::HashMap<String, f64> {
    let text = std::fs::read_to_string(dir.join("metrics.csv")).expect("metrics");
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(String::from)
        .collect();
    let last = lines.last().expect("rows");
    header
        .into_iter()
        .zip(last.split(','))
        .filter_map(|(h, v)| v.parse::<f64>().ok().map(|v| (h, v)))
        .collect()
}

#[test]
fn gail_1_attention_only_learns() {
    let g = GailConfig {
        disc: DiscKind::Attention,
        history: DEFAULT_HISTORY,
        ..GailConfig::default()
    };
    let (score, o, dir) = train(g);
    assert!(score >= 0.9, "GAIL-1: {score} ({:?})", o.eval);
    assert!(
        dir.path().join(pipeline::ATTENTION_FILE).exists(),
        "attention weights exported"
    );
}

#[test]
fn residual_zscore_normalization_learns() {
    let (score, o, _d) = train(with_norm(NormMode::Zscore));
    assert!(score >= 0.9, "zscore: {score} ({:?})", o.eval);
}

#[test]
fn residual_robust_normalization_learns() {
    let (score, o, _d) = train(with_norm(NormMode::Robust));
    assert!(score >= 0.9, "robust: {score} ({:?})", o.eval);
}

/// The pinned failure and its mechanism: a tiny mid-range, huge inputs, a collapsed policy.
fn assert_paper_mode_collapses(score: f64, dir: &Path) {
    let row = last_row(dir);
    assert!(
        score < 0.5,
        "paper mode was expected to fail on CartPole, scored {score}: revisit the note"
    );
    assert!(row["norm_min_abs_midrange"] < 1e-2, "{row:?}");
    assert!(row["norm_input_absmax"] > 1e3, "{row:?}");
    // Saturated: a near-deterministic policy (entropy < 0.1 nats, i.e. p > 0.98; uniform is
    // ln 2 = 0.69) whose pole falls at once (the expert's episodes last 500 steps). Seed 0
    // ended at entropy 0.069 and 0.051, episodes of 9 steps (after the fast tanh kernel;
    // below 0.05 with libm's tanh, the bound the test had until then).
    assert!(row["entropy"] < 0.1, "the policy saturated: {row:?}");
    assert!(
        row["ep_length_mean"] < 20.0,
        "the pole falls at once: {row:?}"
    );
}

#[test]
fn gail_2_paper_normalization_collapses_on_cartpole() {
    let (score, _o, d) = train(with_norm(NormMode::Paper));
    assert_paper_mode_collapses(score, d.path());
}

#[test]
fn gail_norm_full_method_collapses_on_cartpole() {
    let (score, _o, d) = train(GailConfig::gail_norm());
    assert_paper_mode_collapses(score, d.path());
}
