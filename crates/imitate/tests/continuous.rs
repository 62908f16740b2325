//! Continuous actions: the diagonal Gaussian policy against closed forms, clipping, Box
//! demonstrations.

use candle_core::{Device, Tensor};
use imitate::eval::{Episodes, Transition};
use imitate::imitation::Demonstrations;
use imitate::nn::Activation;
use imitate::policy::{Actor, ActorSpec, EnvActions};
use imitate_envs::Space;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn box2() -> Space {
    Space::Box {
        low: vec![-1.0, -2.0],
        high: vec![1.0, 2.0],
    }
}

fn gaussian_actor() -> Actor {
    let spec = ActorSpec {
        obs_dim: 3,
        action_space: box2(),
        hidden: vec![8],
        activation: Activation::Tanh,
        input_transform: false,
        squashed: false,
    };
    let actor = Actor::new(spec, &mut ChaCha8Rng::seed_from_u64(4)).expect("actor");
    let (_, log_std) = actor
        .params
        .vars()
        .find(|(k, _)| k.as_str() == "actor.log_std")
        .expect("log_std");
    log_std
        .set(&Tensor::new(&[0.3f32, -0.5], &Device::Cpu).expect("t"))
        .expect("set");
    actor
}

#[test]
fn gaussian_log_prob_and_entropy_match_closed_forms() {
    let actor = gaussian_actor();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let obs: Vec<f32> = (0..15).map(|_| rng.random_range(-1.0..1.0)).collect();
    let acts: Vec<f32> = (0..10).map(|_| rng.random_range(-2.0..2.0)).collect();
    let o = Tensor::from_slice(&obs, (5, 3), &Device::Cpu).expect("t");
    let ev = actor
        .evaluate(&o, &actor.action_tensor(&acts).expect("a"))
        .expect("eval");
    let mean = actor.logits(&o).expect("mean").to_vec2::<f32>().expect("v");
    let lp = ev.log_prob.to_vec1::<f32>().expect("v");
    let ent = ev.entropy.to_vec1::<f32>().expect("v");
    let sigma = [0.3f64.exp(), (-0.5f64).exp()];
    for i in 0..5 {
        let mut want = 0.0;
        for j in 0..2 {
            let z = (acts[i * 2 + j] as f64 - mean[i][j] as f64) / sigma[j];
            want += -0.5 * z * z - sigma[j].ln() - 0.5 * (2.0 * std::f64::consts::PI).ln();
        }
        assert!(
            (lp[i] as f64 - want).abs() < 1e-5,
            "log-prob {i}: {} vs {want}",
            lp[i]
        );
        // H = sum_j 1/2 ln(2 pi e sigma_j^2)
        let h: f64 = sigma
            .iter()
            .map(|s| 0.5 * (2.0 * std::f64::consts::PI * std::f64::consts::E * s * s).ln())
            .sum();
        assert!((ent[i] as f64 - h).abs() < 1e-5, "entropy {}: {h}", ent[i]);
    }
}

#[test]
fn sampled_actions_carry_their_log_probability_and_the_mode_is_the_mean() {
    let actor = gaussian_actor();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let obs: Vec<f32> = (0..12).map(|_| rng.random_range(-1.0..1.0)).collect();
    let (acts, logp) = actor.act(&obs, Some(&mut rng)).expect("act");
    assert_eq!(acts.len(), 8);
    let o = Tensor::from_slice(&obs, (4, 3), &Device::Cpu).expect("t");
    let ev = actor
        .evaluate(&o, &actor.action_tensor(&acts).expect("a"))
        .expect("eval");
    for (a, b) in logp.iter().zip(ev.log_prob.to_vec1::<f32>().expect("v")) {
        assert!((a - b).abs() < 1e-4, "{a} vs {b}");
    }
    let (mode, _) = actor.act(&obs, None).expect("act");
    let mean: Vec<f32> = actor
        .logits(&o)
        .expect("m")
        .flatten_all()
        .expect("f")
        .to_vec1()
        .expect("v");
    assert_eq!(mode, mean);
}

#[test]
fn continuous_actions_are_clipped_to_the_box_for_stepping_only() {
    let rows = [1.5f32, -3.0, -0.5, 0.25];
    match EnvActions::from_rows(&box2(), &rows) {
        EnvActions::Continuous(a) => assert_eq!(a, vec![1.0, -2.0, -0.5, 0.25]),
        other => panic!("{other:?}"),
    }
    match EnvActions::from_rows(&Space::Discrete { n: 4 }, &[3.0, 0.0]) {
        EnvActions::Discrete(a) => assert_eq!(a, vec![3, 0]),
        other => panic!("{other:?}"),
    }
}

#[test]
fn box_demonstrations_round_trip_and_reject_out_of_bounds_actions() {
    let mut eps = Episodes::default();
    let mut ep = Vec::new();
    for t in 0..4 {
        ep.push(Transition {
            obs: vec![t as f32; 3],
            action: vec![0.5, -1.5 + t as f32],
            reward: -1.0,
            next_obs: vec![t as f32 + 1.0; 3],
            terminated: t == 3,
            truncated: false,
        });
    }
    eps.returns.push(-4.0);
    eps.lengths.push(4);
    eps.transitions.push(ep);
    let d =
        Demonstrations::from_episodes(&eps, "LunarLanderContinuous-v3", 3, box2(), 0, true, None);
    let dir = tempfile::tempdir().expect("tmp");
    let p = dir.path().join("c.npz");
    d.save(&p).expect("save");
    assert_eq!(Demonstrations::load(&p, None).expect("load"), d);
    let mut bad = d.clone();
    bad.actions[3] = 2.5; // outside [-2, 2]
    let q = dir.path().join("bad.npz");
    bad.save(&q).expect("save");
    let err = Demonstrations::load(&q, None)
        .expect_err("out of bounds")
        .to_string();
    assert!(
        err.contains("`actions`") && err.contains("bad.npz"),
        "{err}"
    );
}
