//! Learning on CartPole-v1 with fixed seeds (the budgets and thresholds): a PPO expert
//! reaches 475 within 150k steps; BC and GAIL from its 50 demonstrations reach 0.9 normalised,
//! GAIL within 200k steps.

use imitate::pipeline::{self, Algo, ExpertConfig, OutputMode, TrainConfig};
use imitate::rl::PpoConfig;

#[test]
fn ppo_expert_then_bc_and_gail_from_50_demonstrations() {
    let dir = tempfile::tempdir().expect("temp dir");
    let cache = dir.path().join("cache");
    let expert_dir = dir.path().join("expert");
    let cfg = ExpertConfig {
        env_id: "CartPole-v1".into(),
        seed: 0,
        total_steps: 150_000,
        eval_episodes: 50,
        checkpoint_every: 100,
        ppo: Some(PpoConfig::default()),
        sac: None,
        imitate_version: imitate::VERSION.into(),
    };
    let out = pipeline::train_expert(cfg, &expert_dir, OutputMode::default(), &mut |_| {})
        .expect("expert");
    assert!(out.env_steps <= 150_000 + 256, "stays within the budget");
    assert!(out.eval.mean_return >= 475.0, "PPO expert: {:?}", out.eval);

    let demos_path = dir.path().join("demos.npz");
    let demos =
        pipeline::record_demos(&expert_dir, 50, 0, false, &demos_path, false).expect("demos");
    assert_eq!(demos.meta.episodes, 50);

    let random = imitate::eval::random_baseline("CartPole-v1", 100, 1, &cache).expect("random");
    assert!(
        random.mean_return > 10.0 && random.mean_return < 40.0,
        "{random:?}"
    );
    let base = TrainConfig {
        algo: Algo::Bc,
        env_id: "CartPole-v1".into(),
        demos: demos_path.clone(),
        seed: 0,
        total_steps: 200_000,
        eval_episodes: 100,
        checkpoint_every: 100,
        bc: Some(Default::default()),
        gail: None,
        imitate_version: imitate::VERSION.into(),
    };
    let score = |mean: f64| {
        imitate::eval::normalized_score(mean, demos.meta.expert_return, random.mean_return)
    };

    let bc = pipeline::train_imitation(
        base.clone(),
        &dir.path().join("bc"),
        OutputMode::default(),
        &mut |_| {},
    )
    .expect("bc");
    assert!(score(bc.eval.mean_return) >= 0.9, "BC: {:?}", bc.eval);

    let gail_cfg = TrainConfig {
        algo: Algo::Gail,
        bc: None,
        gail: Some(Default::default()),
        ..base
    };
    let gail = pipeline::train_imitation(
        gail_cfg,
        &dir.path().join("gail"),
        OutputMode::default(),
        &mut |_| {},
    )
    .expect("gail");
    assert!(gail.env_steps <= 200_000 + 256);
    assert!(score(gail.eval.mean_return) >= 0.9, "GAIL: {:?}", gail.eval);
}
