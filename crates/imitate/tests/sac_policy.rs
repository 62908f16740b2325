//! SAC's engine policy against the candle [`Actor`] it replaces: the same initial parameters
//! from the same seed, and the same reparameterised samples, log-probabilities and parameter
//! gradients (candle's autodiff of `L = sum_b c_b log pi(a_b|s_b) + sum R * a`), on both
//! kernel paths.

use candle_core::{Device, Tensor};
use imitate::nn::engine::Tape;
use imitate::nn::{set_kernel_path, Activation, KernelPath};
use imitate::policy::{Actor, ActorSpec};
use imitate::rl::sac::{PolicySample, SquashedPolicy};
use imitate_envs::Space;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn spec() -> ActorSpec {
    ActorSpec {
        obs_dim: 5,
        action_space: Space::Box {
            low: vec![-1.0, -0.4, 0.0],
            high: vec![1.0, 0.4, 2.0],
        },
        hidden: vec![16, 16],
        activation: Activation::Relu,
        input_transform: false,
        squashed: true,
    }
}

fn flat(t: &Tensor) -> Vec<f32> {
    t.flatten_all()
        .expect("flat")
        .to_vec1::<f32>()
        .expect("vec")
}

fn close(a: &[f32], b: &[f32], tol: f32, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}");
    for (i, (&x, &y)) in a.iter().zip(b).enumerate() {
        let e = (x - y).abs() / y.abs().max(1e-2);
        assert!(e < tol, "{what}[{i}]: {x} vs {y} ({e})");
    }
}

#[test]
fn samples_log_probs_and_gradients_match_the_candle_actor() {
    for path in [KernelPath::Reproducible, KernelPath::Native] {
        set_kernel_path(path);
        let actor = Actor::new(spec(), &mut ChaCha8Rng::seed_from_u64(4)).expect("actor");
        let policy =
            SquashedPolicy::new(spec(), &mut ChaCha8Rng::seed_from_u64(4)).expect("policy");
        let saved = policy.actor().expect("as actor");
        for (k, v) in actor.params.vars() {
            let (_, w) = saved
                .params
                .vars()
                .find(|(n, _)| *n == k)
                .expect("same names");
            assert_eq!(
                flat(v.as_tensor()),
                flat(w.as_tensor()),
                "{k}: same initialisation"
            );
        }
        let (batch, d) = (12, 3);
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        // Large observations push some units into saturation (|u| > 3, raw tanh near ±1).
        let obs: Vec<f32> = (0..batch * 5)
            .map(|_| rng.random_range(-4.0..4.0))
            .collect();
        let noise: Vec<f32> = (0..batch * d)
            .map(|_| rng.sample(rand_distr::StandardNormal))
            .collect();
        let c: Vec<f32> = (0..batch).map(|_| rng.random_range(-1.0..1.0)).collect();
        let r: Vec<f32> = (0..batch * d)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();

        let dev = Device::Cpu;
        let o = Tensor::from_slice(&obs, (batch, 5), &dev).expect("obs");
        let n = Tensor::from_slice(&noise, (batch, d), &dev).expect("noise");
        let (a, lp) = actor.rsample(&o, &n).expect("rsample");
        let ct = Tensor::from_slice(&c, batch, &dev).expect("c");
        let rt = Tensor::from_slice(&r, (batch, d), &dev).expect("r");
        let loss = ((&lp * &ct).expect("mul").sum_all().expect("sum")
            + (&a * &rt).expect("mul").sum_all().expect("sum"))
        .expect("add");
        let grads = loss.backward().expect("backward");

        let mut tape = Tape::new();
        let mut s = PolicySample::default();
        policy.rsample(&obs, &noise, &mut tape, &mut s);
        close(&s.actions, &flat(&a), 1e-5, "actions");
        close(&s.log_prob, &flat(&lp), 1e-5, "log-probabilities");
        let mut g = policy.net().grads();
        policy.backward(&obs, &mut tape, &mut s, &c, &r, &mut g);
        for ((name, _, _), got) in policy.net().named().iter().zip(g.slices()) {
            let (_, var) = actor.params.vars().find(|(k, _)| *k == name).expect("name");
            let want = flat(grads.get(var.as_tensor()).expect("grad"));
            close(got, &want, 1e-4, &format!("{path:?} {name}"));
        }
    }
}

/// Acting draws as the candle actor draws: the same actions from the same generator, and the
/// squashed mean without one.
#[test]
fn acting_matches_the_candle_actor() {
    let actor = Actor::new(spec(), &mut ChaCha8Rng::seed_from_u64(6)).expect("actor");
    let policy = SquashedPolicy::new(spec(), &mut ChaCha8Rng::seed_from_u64(6)).expect("policy");
    let obs: Vec<f32> = (0..4 * 5).map(|i| (i as f32 * 0.37).sin()).collect();
    let mut tape = Tape::new();
    for seed in [Some(1u64), None] {
        let mut r1 = seed.map(ChaCha8Rng::seed_from_u64);
        let mut r2 = seed.map(ChaCha8Rng::seed_from_u64);
        let (want, _) = actor.act(&obs, r1.as_mut()).expect("candle");
        let got = policy.act(&obs, r2.as_mut(), &mut tape).expect("engine");
        close(&got, &want, 1e-5, "actions");
    }
    let bad = vec![f32::NAN; 5];
    assert!(matches!(
        policy.act(&bad, None, &mut tape),
        Err(imitate::Error::NonFinite(_))
    ));
}
