//! PPO on LunarLander-v3 (Box2D) improves clearly on the random policy within a CI-sized
//! budget (400k env steps, the `lunar` preset, seed 0).

use imitate::pipeline::{self, ExpertConfig, OutputMode};
use imitate::rl::PpoConfig;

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
