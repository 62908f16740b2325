//! PPO on LunarLander-v3 (Box2D) improves clearly on the random policy within a CI-sized
//! budget (400k env steps, the `lunar` preset, seed 0).
//!
//! Not one lucky seed: on the reproducible kernels (the test suite's) seeds 0, 1 and 2 return
//! 217.4, 135.9 and 159.9 over 20 greedy episodes (`imitate --kernels reproducible expert --env
//! LunarLander-v3 --preset lunar --steps 400000 --seed S --eval-episodes 20`), against random's
//! -170 to -200 and the bound of random + 100.

use imitate::rl::PpoConfig;
use imitate_experiments::pipeline::{self, ExpertConfig, OutputMode};

#[test]
fn ppo_improves_on_random_on_lunar_lander() {
    let dir = tempfile::tempdir().expect("tmp");
    let cfg = ExpertConfig {
        env_id: "LunarLander-v3".into(),
        seed: 0,
        total_steps: 400_000,
        eval_episodes: 20,
        checkpoint_every: 0,
        ppo: Some(PpoConfig::lunar()),
        sac: None,
        divergence: Default::default(),
        reward: None,
        imitate_version: imitate::VERSION.into(),
    };
    let out =
        pipeline::train_expert(cfg, dir.path(), OutputMode::default(), &mut |_| {}).expect("train");
    let random = imitate::eval::evaluate_random("LunarLander-v3", 100, 1).expect("random");
    assert!(random.mean_return < -100.0, "{random:?}");
    assert!(
        out.eval.mean_return > random.mean_return + 100.0,
        "PPO {:?} vs random {:?}",
        out.eval,
        random
    );
}
