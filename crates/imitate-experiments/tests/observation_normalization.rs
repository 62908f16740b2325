//! PPO's running observation normalization: the statistics against exact ones, clipping, exact
//! resumption, and the saved policy carrying its statistics.

use candle_core::{Device, Tensor};
use imitate::policy::Actor;
use imitate::rl::{Ppo, PpoConfig, RunningMeanStd};
use imitate_experiments::pipeline::{self, ExpertConfig, OutputMode};
use std::path::Path;

#[test]
fn running_statistics_equal_the_exact_ones_with_the_prior() {
    // Two batches of a 2-feature stream; SB3's prior is mean 0, var 1 with weight 1e-4.
    let a = [1.0f32, 10.0, 2.0, 20.0, 4.0, 40.0];
    let b = [8.0f32, -80.0];
    let mut rms = RunningMeanStd::new(2);
    rms.update(&a);
    rms.update(&b);
    let all = [[1.0, 2.0, 4.0, 8.0], [10.0, 20.0, 40.0, -80.0]];
    let (k, n) = (1e-4f64, 4.0f64);
    for (f, xs) in all.iter().enumerate() {
        let m = xs.iter().sum::<f64>() / n;
        let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n;
        // Pool {prior: mean 0, var 1, weight k} with {data: mean m, var v, weight n}.
        let mean = m * n / (n + k);
        let var = (k * 1.0 + n * v + m * m * k * n / (n + k)) / (n + k);
        assert!((rms.mean[f] - mean).abs() < 1e-9, "mean {f}");
        assert!((rms.var[f] - var).abs() < 1e-9 * var, "var {f}");
    }
    assert!((rms.count - (n + k)).abs() < 1e-12);

    // The map standardises, then clips at 10.
    let t = rms.transform().expect("map");
    assert_eq!(t.clip(), Some(10.0));
    let x = Tensor::new(&[[3.75f32, -2.5], [1e6, -1e6]], &Device::Cpu).expect("x");
    let y = t.apply(&x).expect("y").to_vec2::<f32>().expect("v");
    for (f, (&got, &raw)) in y[0].iter().zip(&[3.75f32, -2.5]).enumerate() {
        let want = (raw as f64 - rms.mean[f]) / (rms.var[f] + 1e-8).sqrt();
        assert!((got as f64 - want).abs() < 1e-4, "{got} vs {want}");
    }
    assert_eq!(y[1], vec![10.0, -10.0]);
}

fn normalized() -> PpoConfig {
    PpoConfig {
        normalize_obs: true,
        ..PpoConfig::default()
    }
}

#[test]
fn normalized_ppo_resumes_exactly_and_saves_its_statistics() {
    let tmp = tempfile::tempdir().expect("tmp");
    let mut a = Ppo::new("CartPole-v1", normalized(), 2, 10_000).expect("ppo");
    for _ in 0..3 {
        a.collect().expect("collect");
        let r = a.rollout().env_rewards.clone();
        a.update(&r).expect("update");
    }
    let rms = a.obs_rms().cloned().expect("statistics");
    assert!(rms.count > 3.0 * 256.0, "took in every observation");
    assert_eq!(
        a.actor().input_transform(),
        Some(&rms.transform().expect("map")),
        "the policy sees the current statistics"
    );
    let (t, s) = a.checkpoint().expect("checkpoint").into_parts();
    let mut b = Ppo::new("CartPole-v1", normalized(), 99, 10_000).expect("ppo");
    b.restore(&imitate::checkpoint::Restore::new(&t, &s, Path::new("mem")))
        .expect("restore");
    assert_eq!(b.obs_rms(), a.obs_rms());
    for p in [&mut a, &mut b] {
        p.collect().expect("collect");
    }
    assert_eq!(a.rollout().actions, b.rollout().actions);
    assert_eq!(a.rollout().values, b.rollout().values);

    // The expert saved by `imitate expert` acts on raw observations through its statistics.
    let dir = tmp.path().join("expert");
    let mut cfg = ExpertConfig::ppo("CartPole-v1", 0, 4096, normalized());
    cfg.eval_episodes = 2;
    pipeline::train_expert(cfg, &dir, OutputMode::default(), &mut |_| {}).expect("expert");
    let (loaded, _) = Actor::load(&dir).expect("load");
    let map = loaded.input_transform().expect("saved statistics");
    assert_eq!(map.clip(), Some(10.0));
    assert!(
        map.mul().iter().any(|&m| (m - 1.0).abs() > 1e-3),
        "not the identity"
    );
}

#[test]
fn gail_refuses_two_normalizations_of_the_same_inputs() {
    let mut cfg = imitate::imitation::Method::GailNorm
        .gail_config(imitate::rl::PpoConfig::default())
        .expect("adversarial");
    cfg.ppo.normalize_obs = true;
    cfg.state_norm.inputs.policy = true;
    let err = cfg.validate().expect_err("conflict");
    assert!(err.to_string().contains("normalize_obs"), "{err}");
}
