//! SAC's parts: the tanh-squashed Gaussian against a numerical check, the replay buffer, the
//! configuration checks; with MuJoCo, exact resumption on HalfCheetah (learning is in
//! `mujoco_learning.rs`).

mod common;
use candle_core::{Device, Tensor};
use imitate::nn::Activation;
use imitate::policy::{Actor, ActorSpec};
use imitate::rl::{ReplayBuffer, SacConfig};
use imitate_envs::Space;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The error of something that must be refused.
fn refused<T>(r: imitate::Result<T>) -> imitate::Error {
    match r {
        Ok(_) => panic!("accepted"),
        Err(e) => e,
    }
}

fn squashed_actor(low: Vec<f32>, high: Vec<f32>, seed: u64) -> Actor {
    let spec = ActorSpec {
        obs_dim: 2,
        action_space: Space::Box { low, high },
        hidden: vec![8],
        activation: Activation::Relu,
        input_transform: false,
        squashed: true,
    };
    Actor::new(spec, &mut ChaCha8Rng::seed_from_u64(seed)).expect("actor")
}

/// The density of `a = scale * tanh(u) + bias` must integrate to 1 over the action interval:
/// this checks the change-of-variables correction `-log(scale (1 - tanh(u)^2))` numerically
/// (a wrong or missing correction integrates to something else).
#[test]
fn squashed_density_integrates_to_one() {
    let (low, high) = (-0.4f32, 1.2f32);
    let actor = squashed_actor(vec![low], vec![high], 3);
    let dev = Device::Cpu;
    for obs in [[0.3f32, -0.7], [1.5, 0.2], [-2.0, 2.0]] {
        let n = 200_000usize;
        let h = (high - low) as f64 / n as f64;
        // Midpoint rule over (low, high).
        let acts: Vec<f32> = (0..n)
            .map(|i| (low as f64 + (i as f64 + 0.5) * h) as f32)
            .collect();
        let o = Tensor::from_slice(&obs.repeat(n), (n, 2), &dev).expect("obs");
        let a = actor.action_tensor(&acts).expect("a");
        let lp = actor.evaluate(&o, &a).expect("eval").log_prob;
        let integral: f64 = lp
            .to_vec1::<f32>()
            .expect("v")
            .iter()
            .map(|&l| (l as f64).exp() * h)
            .sum();
        assert!((integral - 1.0).abs() < 2e-3, "obs {obs:?}: {integral}");
    }
}

/// The three ways to get `log pi(a|s)` agree: a reparameterised sample's, the sampler's, and
/// evaluating the sampled action afterwards; samples stay inside the bounds.
#[test]
fn squashed_sample_log_probs_agree_and_respect_bounds() {
    let (low, high) = (vec![-1.0f32, -0.4, 0.0], vec![1.0f32, 0.4, 2.0]);
    let spec = ActorSpec {
        obs_dim: 4,
        action_space: Space::Box {
            low: low.clone(),
            high: high.clone(),
        },
        hidden: vec![16],
        activation: Activation::Relu,
        input_transform: false,
        squashed: true,
    };
    let actor = Actor::new(spec, &mut ChaCha8Rng::seed_from_u64(9)).expect("actor");
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let obs: Vec<f32> = (0..40).map(|_| rng.random_range(-2.0..2.0)).collect();
    let o = Tensor::from_slice(&obs, (10, 4), &Device::Cpu).expect("obs");
    let noise: Vec<f32> = (0..30)
        .map(|_| rng.sample(rand_distr::StandardNormal))
        .collect();
    let noise_t = Tensor::from_slice(&noise, (10, 3), &Device::Cpu).expect("noise");
    let (a, lp) = actor.rsample(&o, &noise_t).expect("rsample");
    let a_rows: Vec<f32> = a.flatten_all().expect("a").to_vec1().expect("v");
    let lp = lp.to_vec1::<f32>().expect("v");
    let ev = actor
        .evaluate(&o, &actor.action_tensor(&a_rows).expect("t"))
        .expect("eval")
        .log_prob
        .to_vec1::<f32>()
        .expect("v");
    for i in 0..10 {
        assert!((lp[i] - ev[i]).abs() < 2e-3, "{i}: {} vs {}", lp[i], ev[i]);
    }
    // The sampler: same formula in f64 (its own noise, so compare via evaluate).
    let (acts, logps) = actor.act(&obs, Some(&mut rng)).expect("act");
    let ev = actor
        .evaluate(&o, &actor.action_tensor(&acts).expect("t"))
        .expect("eval")
        .log_prob
        .to_vec1::<f32>()
        .expect("v");
    for i in 0..10 {
        assert!(
            (logps[i] - ev[i]).abs() < 2e-3,
            "{i}: {} vs {}",
            logps[i],
            ev[i]
        );
        for j in 0..3 {
            let x = acts[i * 3 + j];
            assert!(x >= low[j] && x <= high[j], "{x} outside bounds {j}");
        }
    }
    // Greedy: the squashed mean.
    let (greedy, _) = actor.act(&obs, None).expect("greedy");
    let out = actor.logits(&o).expect("out").to_vec2::<f32>().expect("v");
    for i in 0..10 {
        for j in 0..3 {
            let scale = (high[j] - low[j]) as f64 / 2.0;
            let bias = (high[j] + low[j]) as f64 / 2.0;
            let want = scale * (out[i][j] as f64).tanh() + bias;
            assert!((greedy[i * 3 + j] as f64 - want).abs() < 1e-6);
        }
    }
}

#[test]
fn squashed_policies_need_finite_box_bounds() {
    let mk = |space: Space| {
        Actor::new(
            ActorSpec {
                obs_dim: 2,
                action_space: space,
                hidden: vec![4],
                activation: Activation::Relu,
                input_transform: false,
                squashed: true,
            },
            &mut ChaCha8Rng::seed_from_u64(0),
        )
    };
    let err = refused(mk(Space::Discrete { n: 2 }));
    assert!(err.to_string().contains("Box"), "{err}");
    let err = refused(mk(Space::Box {
        low: vec![f32::NEG_INFINITY],
        high: vec![1.0],
    }));
    assert!(err.to_string().contains("finite"), "{err}");
}

#[test]
fn replay_buffer_overwrites_the_oldest_and_round_trips() {
    let mut b = ReplayBuffer::new(3, 2, 1).expect("buffer");
    for k in 0..5 {
        let x = k as f32;
        b.push(&[x, x], &[x], x, &[x + 0.5, x + 0.5], k == 4);
    }
    assert_eq!(b.len(), 3);
    let (t, pos) = b.state_tensors("r/").expect("state");
    // Slots 0, 1, 2 held transitions 0, 1, 2; 3 and 4 overwrote slots 0 and 1.
    assert_eq!(pos, 2);
    let rewards = t["r/rewards"].to_vec1::<f32>().expect("v");
    assert_eq!(rewards, vec![3.0, 4.0, 2.0]);
    assert_eq!(
        t["r/dones"].to_vec1::<f32>().expect("v"),
        vec![0.0, 1.0, 0.0]
    );
    let mut c = ReplayBuffer::new(3, 2, 1).expect("buffer");
    c.load_state(&t, "r/", pos, std::path::Path::new("ckpt"))
        .expect("load");
    assert_eq!(b, c);
    // Sampling draws stored transitions: each reward matches its observation.
    let s = b
        .sample(64, &mut ChaCha8Rng::seed_from_u64(0))
        .expect("sample");
    let o = s.obs.to_vec2::<f32>().expect("o");
    let r = s.rewards.to_vec1::<f32>().expect("r");
    let no = s.next_obs.to_vec2::<f32>().expect("no");
    for i in 0..64 {
        assert!([2.0, 3.0, 4.0].contains(&r[i]));
        assert_eq!(o[i][0], r[i]);
        assert_eq!(no[i][1], r[i] + 0.5);
    }
    // A checkpoint whose tensors disagree is refused, naming the file.
    let mut bad = t.clone();
    bad.insert(
        "r/dones".into(),
        Tensor::new(&[0.0f32, 1.0], &Device::Cpu).expect("t"),
    );
    let err = c
        .load_state(&bad, "r/", pos, std::path::Path::new("ckpt.safetensors"))
        .expect_err("mismatch");
    assert!(err.to_string().contains("ckpt.safetensors"), "{err}");
}

#[test]
fn sac_configuration_errors_name_the_field() {
    let check = |f: fn(&mut SacConfig), field: &str| {
        let mut c = SacConfig::default();
        f(&mut c);
        let err = c.validate().expect_err("invalid");
        assert!(err.to_string().contains(field), "{field}: {err}");
    };
    check(|c| c.tau = 0.0, "sac.tau");
    check(|c| c.gamma = 1.5, "sac.gamma");
    check(|c| c.q_lr = f64::NAN, "sac.q_lr");
    check(|c| c.batch_size = 0, "batch_size");
    check(|c| c.policy_frequency = 0, "policy_frequency");
    check(|c| c.hidden = vec![], "sac.hidden");
    assert!(SacConfig::default().validate().is_ok());
    // The temperature's default aim: -dim(A) on a box, 0.89 ln(n) for n discrete actions.
    let c = SacConfig::default();
    let boxed = imitate_envs::Space::Box {
        low: vec![-1.0; 3],
        high: vec![1.0; 3],
    };
    assert_eq!(c.target_entropy_for(&boxed), -3.0);
    let h = c.target_entropy_for(&imitate_envs::Space::Discrete { n: 2 });
    assert!((h - 0.89 * 2f64.ln()).abs() < 1e-12, "{h}");
    let set = SacConfig {
        target_entropy: Some(0.1),
        ..c
    };
    assert_eq!(set.target_entropy_for(&boxed), 0.1);
}

#[cfg(feature = "mujoco")]
mod mujoco {
    use crate::common::metrics_without_time;
    use imitate::divergence::DivergenceGuard;
    use imitate::rl::{Sac, SacConfig};
    use imitate_experiments::run::{self, RunDir};

    fn small() -> SacConfig {
        SacConfig {
            learning_starts: 300,
            batch_size: 32,
            hidden: vec![32, 32],
            steps_per_iteration: 100,
            ..SacConfig::default()
        }
    }

    /// Stopped after 5 iterations and resumed in a new process's worth of objects: the same
    /// metrics and the same final state as one run straight through, so networks, optimisers,
    /// temperature, replay buffer, generator and the MuJoCo state all came back. `config`
    /// decides whether the checkpoint holds the replay buffer whole or as its actions.
    fn stopped_and_resumed_equals_straight_through(config: SacConfig) -> Sac {
        let tmp = tempfile::tempdir().expect("tmp");
        let total = 900;
        let straight = RunDir::open(&tmp.path().join("a"), false, false).expect("open");
        let mut a = Sac::new("HalfCheetah-v5", config.clone(), 7).expect("sac");
        run::train(
            &mut a,
            &straight,
            total,
            4,
            false,
            &DivergenceGuard::DEFAULT,
            &mut |_| {},
        )
        .expect("train");

        let path = tmp.path().join("b");
        let first = RunDir::open(&path, false, false).expect("open");
        let mut b = Sac::new("HalfCheetah-v5", config.clone(), 7).expect("sac");
        run::train(
            &mut b,
            &first,
            500,
            4,
            false,
            &DivergenceGuard::DEFAULT,
            &mut |_| {},
        )
        .expect("to 5");
        drop(first);
        let cont = RunDir::open(&path, false, true).expect("resume");
        let mut c = Sac::new("HalfCheetah-v5", config, 7).expect("sac");
        run::train(
            &mut c,
            &cont,
            total,
            4,
            true,
            &DivergenceGuard::DEFAULT,
            &mut |_| {},
        )
        .expect("rest");
        assert_eq!(
            metrics_without_time(&tmp.path().join("a")),
            metrics_without_time(&path)
        );
        assert!(a.replay == c.replay, "replay buffers differ");
        let (ta, sa) = a.checkpoint().expect("a").into_parts();
        let (tc, sc) = c.checkpoint().expect("c").into_parts();
        assert_eq!(sa, sc);
        for (k, t) in &ta {
            let x = t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
            let y = tc[k].flatten_all().unwrap().to_vec1::<f32>().unwrap();
            assert_eq!(x, y, "{k}");
        }
        c
    }

    /// Before the ring wraps, the checkpoint keeps only the actions and resuming regenerates
    /// every transition from them.
    #[test]
    fn sac_stopped_and_resumed_equals_straight_through() {
        let c = stopped_and_resumed_equals_straight_through(small());
        let (t, state) = c.checkpoint().expect("checkpoint").into_parts();
        assert_eq!(state["replay"], "actions");
        assert!(!t.contains_key("replay/obs"));
        assert_eq!(t["replay/actions"].dims(), &[900, 6]);
    }

    /// After the ring has wrapped (300 transitions, 500 steps before the stop), the checkpoint
    /// holds the buffer whole.
    #[test]
    fn sac_resumes_exactly_after_the_replay_ring_wraps() {
        let config = SacConfig {
            buffer_size: 300,
            ..small()
        };
        let c = stopped_and_resumed_equals_straight_through(config);
        let (t, state) = c.checkpoint().expect("checkpoint").into_parts();
        assert_eq!(state["replay"], "full");
        assert_eq!(t["replay/obs"].dims(), &[300, 17]);
    }

    /// Actions that do not lead where the checkpoint's environment ended are refused, naming
    /// the file: a wrong replay buffer is never trained on.
    #[test]
    fn regenerating_from_wrong_actions_is_refused() {
        let mut a = Sac::new("HalfCheetah-v5", small(), 7).expect("sac");
        for _ in 0..2 {
            imitate::trainer::Trainer::iterate(&mut a).expect("iterate");
        }
        let (mut t, state) = a.checkpoint().expect("checkpoint").into_parts();
        let file = std::path::Path::new("ckpt.safetensors");
        let mut fresh = Sac::new("HalfCheetah-v5", small(), 7).expect("sac");
        fresh
            .restore(&imitate::checkpoint::Restore::new(&t, &state, file))
            .expect("the right actions");
        assert!(fresh.replay == a.replay);

        let mut v = t["replay/actions"]
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        v[600] = -v[600];
        let bad = candle_core::Tensor::from_vec(v, (200, 6), &candle_core::Device::Cpu).unwrap();
        t.insert("replay/actions".into(), bad);
        let mut fresh = Sac::new("HalfCheetah-v5", small(), 7).expect("sac");
        let err = fresh
            .restore(&imitate::checkpoint::Restore::new(&t, &state, file))
            .expect_err("wrong actions");
        let msg = err.to_string();
        assert!(
            msg.contains("ckpt.safetensors") && msg.contains("did not reproduce"),
            "{msg}"
        );

        t.remove("replay/actions");
        let err = fresh
            .restore(&imitate::checkpoint::Restore::new(&t, &state, file))
            .expect_err("no actions");
        assert!(err.to_string().contains("replay/actions"), "{err}");
    }
}
