//! AIRL's reward recovery on CartPole-v1 (seeds 0, 1 and 2; 50 demonstrations of the committed
//! expert): AIRL with absorbing states learns in 100k steps, and its learned reward, frozen,
//! trains a fresh PPO learner (default settings, 500k steps) to at least 0.8 normalized on a
//! majority of the seeds, judged by the environment's own reward.
//!
//! Measured on an AMD EPYC with the reproducible kernels (`imitate train --algo airl --absorbing
//! true --steps 100000`, then `imitate expert --reward RUN --reward-terms shaped --steps
//! 500000`): the shaped reward `f` scores 1.000 on seeds 0, 1 and 2; the base reward `g` 1.000,
//! 0.23 and 1.000. Without absorbing states neither transfers (0.14-0.58 on seed 0): CartPole's
//! expert never terminates, so without them ending an episode costs nothing the networks learn.

use imitate::imitation::learned_reward::RewardTerms;
use imitate::imitation::Method;
use imitate::rl::PpoConfig;
use imitate_experiments::pipeline::{self, ExpertConfig, OutputMode, RewardSource, TrainConfig};
use std::path::{Path, PathBuf};

const SEEDS: [u64; 3] = [0, 1, 2];

fn demos(dir: &Path) -> (PathBuf, f64, f64) {
    let expert = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experts/CartPole-v1");
    let path = dir.join("demos.npz");
    let d = pipeline::record_demos(&expert, 50, 0, false, &path, false).expect("demos");
    let random = imitate::eval::evaluate_random("CartPole-v1", 100, 1).expect("random");
    (path, d.meta.expert_return, random.mean_return)
}

/// AIRL's run into `out`; returns its policy's mean return.
fn airl(demos: &Path, seed: u64, out: &Path) -> f64 {
    let mut cfg = TrainConfig::for_method(
        Method::Airl,
        "CartPole-v1",
        demos.to_path_buf(),
        seed,
        100_000,
        PpoConfig::default(),
    );
    if let Some(g) = cfg.gail.as_mut() {
        g.absorbing = true;
    }
    cfg.checkpoint_every = 0;
    let o = pipeline::train_imitation(cfg, out, OutputMode::default(), &mut |_| {}).expect("airl");
    o.eval.mean_return
}

/// A fresh PPO learner on the reward saved in `run`; returns its mean true return.
fn retrained(run: &Path, seed: u64, out: &Path) -> f64 {
    let mut cfg = ExpertConfig::ppo("CartPole-v1", seed, 500_000, PpoConfig::default());
    cfg.checkpoint_every = 0;
    cfg.reward = Some(RewardSource {
        run: run.to_path_buf(),
        terms: RewardTerms::Shaped,
    });
    let o = pipeline::train_expert(cfg, out, OutputMode::default(), &mut |_| {}).expect("ppo");
    o.eval.mean_return
}

#[test]
fn airl_recovers_a_reward_that_trains_a_fresh_learner() {
    let tmp = tempfile::tempdir().expect("tmp");
    let (demos, expert, random) = demos(tmp.path());
    let score = |r: f64| imitate::eval::normalized_score(r, expert, random);
    let scores: Vec<(f64, f64)> = std::thread::scope(|s| {
        let handles: Vec<_> = SEEDS
            .iter()
            .map(|&seed| {
                let (demos, tmp) = (&demos, tmp.path());
                s.spawn(move || {
                    let run = tmp.join(format!("airl-{seed}"));
                    let a = airl(demos, seed, &run);
                    let r = retrained(&run, seed, &tmp.join(format!("ppo-{seed}")));
                    (score(a), score(r))
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("seed"))
            .collect()
    });
    eprintln!("AIRL, then PPO on its shaped reward (normalized): {scores:?}");
    let good = |f: fn(&(f64, f64)) -> f64, t: f64| scores.iter().filter(|s| f(s) >= t).count();
    assert!(
        2 * good(|s| s.0, 0.9) > SEEDS.len(),
        "AIRL itself: {scores:?}"
    );
    assert!(
        2 * good(|s| s.1, 0.8) > SEEDS.len(),
        "the recovered reward: {scores:?}"
    );
}
