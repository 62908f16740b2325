//! Learning on HalfCheetah-v5 within CI budgets, fixed seeds: PPO (the `mujoco` preset, with
//! running observation normalization) and SAC each end clearly above a random policy (about
//! -280 per 1000-step episode). "Clearly" is fixed in advance: 500 return above random.
#![cfg(feature = "mujoco")]

use imitate::pipeline::{self, ExpertConfig, OutputMode, TrainOutcome};
use imitate::rl::{PpoConfig, SacConfig};

const MARGIN: f64 = 500.0;

fn check(name: &str, out: &TrainOutcome, cache: &std::path::Path) {
    let random = imitate::eval::random_baseline("HalfCheetah-v5", 5, 1, cache).expect("random");
    eprintln!(
        "{name}: greedy {:.1} +- {:.1} over {} episodes after {} steps; random {:.1}",
        out.eval.mean_return,
        out.eval.std_return,
        out.eval.episodes,
        out.env_steps,
        random.mean_return
    );
    assert!(
        out.eval.mean_return > random.mean_return + MARGIN,
        "{name} {:?} vs random {:?}",
        out.eval,
        random
    );
}

#[test]
fn ppo_learns_half_cheetah_within_100k_steps() {
    let tmp = tempfile::tempdir().expect("tmp");
    let mut cfg = ExpertConfig::ppo("HalfCheetah-v5", 0, 100_000, PpoConfig::mujoco());
    cfg.eval_episodes = 5;
    let out = pipeline::train_expert(
        cfg,
        &tmp.path().join("ppo"),
        OutputMode::default(),
        &mut |_| {},
    )
    .expect("ppo");
    check("PPO", &out, &tmp.path().join("cache"));
}

/// SAC with smaller networks than the expert's (128 instead of 256 units) to fit CI.
#[test]
fn sac_learns_half_cheetah_within_15k_steps() {
    let tmp = tempfile::tempdir().expect("tmp");
    let sac = SacConfig {
        learning_starts: 2_000,
        hidden: vec![128, 128],
        batch_size: 128,
        ..SacConfig::default()
    };
    let mut cfg = ExpertConfig::sac("HalfCheetah-v5", 0, 15_000, sac);
    cfg.eval_episodes = 3;
    let out = pipeline::train_expert(
        cfg,
        &tmp.path().join("sac"),
        OutputMode::default(),
        &mut |_| {},
    )
    .expect("sac");
    check("SAC", &out, &tmp.path().join("cache"));
}
