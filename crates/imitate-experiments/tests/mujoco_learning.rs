//! Learning on HalfCheetah-v5 within CI budgets: PPO (the `mujoco` preset, with running
//! observation normalization) on a majority of seeds 0-2, and SAC at seed 0, each end clearly
//! above a random policy (about -230 per 1000-step episode). "Clearly" is fixed in advance: 500
//! return above random.
//!
//! The budgets are set so that the margin is met across seeds, not just at seed 0: changing the
//! order in which the matrix products sum (candle's AVX-512 kernels instead of AVX2) moved
//! PPO at 100k steps and SAC at 15k from passing to failing at seed 0. Measured over seeds 0-3
//! (greedy return, 5 episodes, `cargo run --release -p imitate-experiments --features mujoco --example
//! mujoco_learning_seeds -- ppo 300000 0 1 2 3`), native kernels on an Intel Xeon: PPO at 100k
//! steps -83, 548, -69, 329 and at 300k 1968, 393, 1386, 1417; SAC at 15k steps 40, 147, 814, 397
//! and at 30k 897, 3591, 3053, 3522; after the fast tanh kernel (`nn/tanh.rs`; it changes PPO's
//! numbers, not SAC's ReLU networks), PPO at 300k 1930, 1264, 1276, 1945. On the reproducible
//! kernels (the test suite's, `IMITATE_KERNELS=reproducible`): PPO at 300k 1235, 1304, -232,
//! 1571, so one seed in four fails and the PPO test asks a majority of three seeds; SAC at 30k
//! 3279, 2028, 2355 (seeds 0-2), so SAC stays at seed 0. After acting's log-probabilities moved
//! to the formula training uses (`distributions/`, rounding of about 1e-7), this test's own runs
//! (reproducible kernels, Intel Xeon, 3 greedy episodes): PPO at 300k 2550, 2101, 1121 (seeds
//! 0-2); SAC at 30k 3284. After SAC moved to the MLP engine (`nn/engine/`, rounding of about
//! 1e-8 relative per step): SAC at 30k 3938 (seed 0, reproducible kernels, Intel Xeon).
#![cfg(feature = "mujoco")]

use imitate::rl::{PpoConfig, SacConfig};
use imitate_experiments::pipeline::{self, ExpertConfig, OutputMode, TrainOutcome};

const MARGIN: f64 = 500.0;

/// Whether `out` ends `MARGIN` above random (and says so on stderr).
fn clears_margin(name: &str, out: &TrainOutcome, cache: &std::path::Path) -> bool {
    let random = imitate::eval::random_baseline("HalfCheetah-v5", 5, 1, cache).expect("random");
    eprintln!(
        "{name}: greedy {:.1} +- {:.1} over {} episodes after {} steps; random {:.1}",
        out.eval.mean_return,
        out.eval.std_return,
        out.eval.episodes,
        out.env_steps,
        random.mean_return
    );
    out.eval.mean_return > random.mean_return + MARGIN
}

#[test]
fn ppo_learns_half_cheetah_within_300k_steps_on_most_seeds() {
    let tmp = tempfile::tempdir().expect("tmp");
    let cache = tmp.path().join("cache");
    // Warm the random-return cache once, before the seeds run side by side.
    imitate::eval::random_baseline("HalfCheetah-v5", 5, 1, &cache).expect("random");
    let outcomes: Vec<TrainOutcome> = std::thread::scope(|scope| {
        let runs: Vec<_> = [0u64, 1, 2]
            .into_iter()
            .map(|seed| {
                let dir = tmp.path().join(format!("ppo-{seed}"));
                scope.spawn(move || {
                    let mut cfg =
                        ExpertConfig::ppo("HalfCheetah-v5", seed, 300_000, PpoConfig::mujoco());
                    cfg.eval_episodes = 5;
                    pipeline::train_expert(cfg, &dir, OutputMode::default(), &mut |_| {})
                        .expect("ppo")
                })
            })
            .collect();
        runs.into_iter()
            .map(|h| h.join().expect("a seed's run panicked"))
            .collect()
    });
    let passed = outcomes
        .iter()
        .enumerate()
        .filter(|(seed, o)| clears_margin(&format!("PPO seed {seed}"), o, &cache))
        .count();
    assert!(passed >= 2, "PPO: {passed} of 3 seeds clear the margin");
}

/// SAC with smaller networks than the expert's (128 instead of 256 units) to fit CI.
#[test]
fn sac_learns_half_cheetah_within_30k_steps() {
    let tmp = tempfile::tempdir().expect("tmp");
    let sac = SacConfig {
        learning_starts: 2_000,
        hidden: vec![128, 128],
        batch_size: 128,
        ..SacConfig::default()
    };
    let mut cfg = ExpertConfig::sac("HalfCheetah-v5", 0, 30_000, sac);
    cfg.eval_episodes = 3;
    let out = pipeline::train_expert(
        cfg,
        &tmp.path().join("sac"),
        OutputMode::default(),
        &mut |_| {},
    )
    .expect("sac");
    assert!(
        clears_margin("SAC", &out, &tmp.path().join("cache")),
        "SAC {:?}",
        out.eval
    );
}
