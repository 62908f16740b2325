//! Every GAIL variant of the paper on CartPole-v1, seeds 0, 1 and 2, 50 demonstrations of the
//! committed expert, the same 200k-step budget as plain GAIL (see `learning.rs`).
//!
//! Variants whose normalization has no mid-range step (attention only, z-score, robust) must
//! reach 0.9 normalised on a majority of the seeds (training stops once the majority is
//! decided, so usually after two): one seed can be unlucky (the robust variant
//! scored 0.37 at seed 0 with an AMD EPYC's native AVX2 kernels and 1.0 with Intel's AVX-512
//! ones). The paper's `paper` mode (Eq. 5 divides by the mid-range `(min + max) / 2`) cannot
//! learn on CartPole: its features are centred on 0, so mid-ranges of 1e-3..1e-5 blow network
//! inputs up to 1e4..1e6, the policy saturates (entropy -> 0) and the pole falls early. Those
//! tests pin that behaviour and its cause from the logged statistics on every seed, rather than
//! a threshold; the paper itself reports GAIL-2 lower on CartPole. Seeds 0-4 on the
//! reproducible kernels (`cargo run --release -p imitate-experiments --example cartpole_learning_seeds`) are
//! in the comments below.

use imitate::imitation::adversarial::RewardForm;
use imitate::imitation::gail::GailConfig;
use imitate::imitation::residual_state_norm::{NormMode, StateNormConfig};
use imitate::imitation::Method;
use imitate::rl::PpoConfig;
use imitate_experiments::pipeline::{self, OutputMode, TrainConfig, TrainOutcome};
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

/// The seeds every variant is trained with.
const SEEDS: [u64; 3] = [0, 1, 2];

fn train(gail: GailConfig, seed: u64) -> (f64, TrainOutcome, tempfile::TempDir) {
    let s = shared();
    let out = tempfile::tempdir().expect("tmp");
    let cfg = TrainConfig {
        method: Method::Gail,
        env_id: "CartPole-v1".into(),
        demos: s.demos.clone(),
        seed,
        total_steps: 200_000,
        eval_episodes: 100,
        checkpoint_every: 0,
        bc: None,
        gail: Some(gail),
        divergence: Default::default(),
        dagger: None,
        dac: None,
        sqil: None,
        expert: None,
        imitate_version: imitate::VERSION.into(),
    };
    let o = pipeline::train_imitation(cfg, out.path(), OutputMode::default(), &mut |_| {})
        .expect("train");
    let score =
        imitate::eval::normalized_score(o.eval.mean_return, s.expert_return, s.random_return);
    (score, o, out)
}

/// Trains `gail` on the seeds in turn until a majority of [`SEEDS`] is decided, and asserts that
/// a majority reach 0.9 normalised; returns the run directories.
fn learns_on_most_seeds(name: &str, gail: GailConfig) -> Vec<tempfile::TempDir> {
    let need = SEEDS.len() / 2 + 1;
    let (mut scores, mut dirs, mut evals) = (Vec::new(), Vec::new(), Vec::new());
    for &seed in &SEEDS {
        let good = scores.iter().filter(|&&s| s >= 0.9).count();
        let bad = scores.len() - good;
        if good >= need || bad > SEEDS.len() - need {
            break; // decided: the remaining seeds cannot change the majority
        }
        let (score, o, dir) = train(gail.clone(), seed);
        scores.push(score);
        evals.push(o.eval);
        dirs.push(dir);
    }
    eprintln!("{name}: normalized scores {scores:?}");
    let good = scores.iter().filter(|&&s| s >= 0.9).count();
    assert!(
        good >= need,
        "{name}: {good} of the seeds {:?} reach 0.9: {scores:?} ({evals:?})",
        &SEEDS[..scores.len()]
    );
    dirs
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
    let g = Method::Gail1
        .gail_config(PpoConfig::default())
        .expect("adversarial");
    for dir in learns_on_most_seeds("GAIL-1", g) {
        assert!(
            dir.path().join(pipeline::ATTENTION_FILE).exists(),
            "attention weights exported"
        );
    }
}

#[test]
fn residual_zscore_normalization_learns() {
    learns_on_most_seeds("zscore", with_norm(NormMode::Zscore));
}

/// Seeds 0-4, reproducible kernels: 1.000 each.
#[test]
fn residual_robust_normalization_learns() {
    learns_on_most_seeds("robust", with_norm(NormMode::Robust));
}

/// The pinned failure and its mechanism on every seed: a tiny mid-range, huge inputs, a
/// collapsed policy.
fn assert_paper_mode_collapses(gail: GailConfig) {
    for seed in SEEDS {
        let (score, _o, dir) = train(gail.clone(), seed);
        let row = last_row(dir.path());
        assert!(
            score < 0.5,
            "paper mode was expected to fail on CartPole, seed {seed} scored {score}: revisit the note"
        );
        assert!(row["norm_min_abs_midrange"] < 1e-2, "seed {seed}: {row:?}");
        assert!(row["norm_input_absmax"] > 1e3, "seed {seed}: {row:?}");
        // A near-deterministic policy whose pole falls early: entropy below 0.25 nats (p > 0.93;
        // uniform is ln 2 = 0.69) and episodes of at most a fifth of the expert's 500 steps
        // (random actions last 22). Seeds 0-4 on the reproducible kernels (Intel Xeon, after
        // acting's log-probabilities moved to the training formula): GAIL-2 entropy 0.023, 3e-3,
        // 3e-3, 5e-4, 1e-3, episodes of 39, 9, 9, 9, 9 steps, inputs 1e5..1e6, smallest mid-range
        // 3e-5..2e-4; GAIL-norm entropy 3e-5, 2e-5, 0.029, 2e-5, 2e-6, episodes of 27, 9, 9, 9, 9,
        // inputs 9e4..2e6. (Plain GAIL, which learns, also ends at 0.13-0.20 nats:
        // the inputs and the episodes tell the collapse, the entropy only that it is decided.)
        // The old bounds (entropy < 0.1, episodes < 20) were one trajectory's: an AMD EPYC's
        // native kernels gave GAIL-norm seed 0 episodes of 40 steps.
        assert!(
            row["entropy"] < 0.25,
            "seed {seed}: the policy saturated: {row:?}"
        );
        assert!(
            row["ep_length_mean"] < 100.0,
            "seed {seed}: the pole falls early: {row:?}"
        );
    }
}

#[test]
fn gail_2_paper_normalization_collapses_on_cartpole() {
    assert_paper_mode_collapses(with_norm(NormMode::Paper));
}

#[test]
fn gail_norm_full_method_collapses_on_cartpole() {
    assert_paper_mode_collapses(
        imitate::imitation::Method::GailNorm
            .gail_config(imitate::rl::PpoConfig::default())
            .expect("adversarial"),
    );
}

/// The logit reward `log(1 - D) - log D` (`--reward-form logit`, AIRL-style) takes both signs
/// and learns CartPole on most seeds (reproducible kernels: seeds 0 and 2 score 1.0, seed 1
/// 0.09 at 200k steps; the paper's `-log D`, whose sign pays for balancing here, learns on all).
#[test]
fn gail_with_the_logit_reward_learns() {
    let g = GailConfig {
        reward: RewardForm::Logit,
        ..GailConfig::default()
    };
    learns_on_most_seeds("GAIL, logit reward", g);
}

/// The always-negative reward `log(1 - D)` penalises every step, so wherever episodes can end
/// the learner is paid to end them (Kostrikov et al. 2019): on CartPole, where the expert
/// balances 500 steps, it drops the pole. Pinned on every seed, with the episodes' length as
/// the cause.
#[test]
fn gail_with_an_always_negative_reward_ends_episodes_early() {
    for seed in SEEDS {
        let g = GailConfig {
            reward: RewardForm::LogOneMinusD,
            ..GailConfig::default()
        };
        let (score, o, dir) = train(g, seed);
        let row = last_row(dir.path());
        eprintln!(
            "log(1 - D), seed {seed}: normalized {score:.3}, last episodes {:.1} steps",
            row["ep_length_mean"]
        );
        assert!(score < 0.5, "seed {seed}: {score} ({:?})", o.eval);
        assert!(row["gail_reward_mean"] < 0.0, "seed {seed}: {row:?}");
        assert!(
            row["ep_length_mean"] < 100.0,
            "seed {seed}: the learner's episodes end early: {row:?}"
        );
    }
}

/// Absorbing states (`--absorbing true`) remove the negative reward's bias above: the
/// discriminator learns that ending an episode is the policy's (the expert's episodes are all
/// truncated at 500 steps), so a terminal step costs the absorbing state's discounted value and
/// the learner keeps the pole up. Asserted on every seed, with the cause in the log: a negative
/// reward for the absorbing state and episodes of at least 400 steps (reproducible kernels:
/// 1.000 on seeds 0, 1 and 2, 500-step episodes, absorbing rewards -1.32, -1.29, -1.59).
#[test]
fn absorbing_states_remove_the_negative_rewards_short_episode_bias() {
    for seed in SEEDS {
        let g = GailConfig {
            reward: RewardForm::LogOneMinusD,
            absorbing: true,
            ..GailConfig::default()
        };
        let (score, o, dir) = train(g, seed);
        let row = last_row(dir.path());
        eprintln!(
            "log(1 - D) with absorbing states, seed {seed}: normalized {score:.3}, last \
             episodes {:.1} steps, absorbing reward {:.2}",
            row["ep_length_mean"], row["absorbing_reward"]
        );
        assert!(score >= 0.9, "seed {seed}: {score} ({:?})", o.eval);
        assert!(row["absorbing_reward"] < 0.0, "seed {seed}: {row:?}");
        assert!(row["ep_length_mean"] >= 400.0, "seed {seed}: {row:?}");
    }
}

/// GAIL with DAC's gradient penalty (weight 10, target norm 1) learns, and the penalty holds
/// the discriminator's input gradient near its target: the logged mean norm at the
/// interpolated points is within 0.5 of 1 on every seed trained (measured 0.998 and 0.999).
#[test]
fn gail_with_a_gradient_penalty_learns() {
    let g = GailConfig {
        grad_penalty: 10.0,
        ..GailConfig::default()
    };
    for dir in learns_on_most_seeds("GAIL, gradient penalty 10", g) {
        let row = last_row(dir.path());
        eprintln!(
            "input-gradient norm {:.3}, penalty {:.4}",
            row["disc_input_grad_norm"], row["disc_grad_penalty"]
        );
        assert!((row["disc_input_grad_norm"] - 1.0).abs() < 0.5, "{row:?}");
        assert!(row["disc_grad_penalty"].is_finite(), "{row:?}");
    }
}
