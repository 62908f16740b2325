//! Exact numerics: GAE, the stable GAIL losses, Adam, the replay buffer, the normalised score.
#![allow(clippy::needless_range_loop)] // index loops mirror the hand computations

use candle_core::{Device, Tensor};
use imitate::eval::normalized_score;
use imitate::imitation::discriminator::Batch;
use imitate::imitation::discriminator::{bce_with_logits, reward_from_logits};
use imitate::imitation::replay::PairReplay;
use imitate::nn::{Adam, AdamConfig, ParamStore};
use imitate::rl::{gae, Rollout};
use rand::SeedableRng;

fn close(a: f32, b: f64, tol: f64) -> bool {
    ((a as f64) - b).abs() <= tol
}

#[test]
fn gae_matches_hand_computation_with_terminated_and_truncated_episodes() {
    // Two environments, four steps, time-major rows (t * 2 + env).
    // env 0: terminates after t=1, is truncated after t=3 with V(final_obs) = 0.7.
    // env 1: never ends; bootstraps from last_values = 2.0.
    let mut ro = Rollout::new(4, 2, 1, 1);
    let v0 = [0.5f32, 0.4, 0.3, 0.2];
    for t in 0..4 {
        ro.values.extend([v0[t], 0.0]);
        ro.terminated.extend([t == 1, false]);
        ro.truncated.extend([t == 3, false]);
        ro.final_values
            .extend([if t == 3 { 0.7 } else { 0.0 }, 0.0]);
        ro.actions.extend([0.0, 0.0]);
        ro.log_probs.extend([0.0, 0.0]);
    }
    ro.last_values = vec![9.0, 2.0]; // env 0's 9.0 must be ignored: its last step was truncated
    let rewards = [1.0f32, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 1.0];
    let (adv, ret) = gae(&ro, &rewards, 0.9, 0.8);
    // env 0 by hand (gamma*lambda = 0.72):
    // t3: 1 + 0.9*0.7 - 0.2 = 1.43            (truncated: bootstrap from the final obs, no carry)
    // t2: 1 + 0.9*0.2 - 0.3 + 0.72*1.43 = 1.9096
    // t1: 1 + 0 - 0.4 = 0.6                   (terminated: no bootstrap, no carry)
    // t0: 1 + 0.9*0.4 - 0.5 + 0.72*0.6 = 1.292
    let want0 = [1.292, 0.6, 1.9096, 1.43];
    // env 1: t3: 1 + 0.9*2 = 2.8; then 0.72 * previous.
    let want1 = [
        2.8 * 0.72f64.powi(3),
        2.8 * 0.72f64.powi(2),
        2.8 * 0.72,
        2.8,
    ];
    for t in 0..4 {
        assert!(
            close(adv[t * 2], want0[t], 1e-5),
            "env 0 t {t}: {} vs {}",
            adv[t * 2],
            want0[t]
        );
        assert!(close(ret[t * 2], want0[t] + v0[t] as f64, 1e-5));
        assert!(
            close(adv[t * 2 + 1], want1[t], 1e-5),
            "env 1 t {t}: {}",
            adv[t * 2 + 1]
        );
        assert!(close(ret[t * 2 + 1], want1[t], 1e-5));
    }
}

fn t(v: &[f32]) -> Tensor {
    Tensor::from_slice(v, v.len(), &Device::Cpu).expect("tensor")
}

#[test]
fn stable_bce_and_gail_reward_match_direct_formulas_and_survive_extremes() {
    let xs = [-8.0f32, -2.5, -0.3, 0.0, 0.7, 3.0, 9.0];
    for y in [0.0f32, 1.0] {
        let got = bce_with_logits(&t(&xs), &t(&vec![y; xs.len()]))
            .expect("bce")
            .to_vec1::<f32>()
            .expect("vec");
        for (x, g) in xs.iter().zip(&got) {
            let s = 1.0 / (1.0 + (-(*x as f64)).exp());
            let direct = -(y as f64 * s.ln() + (1.0 - y as f64) * (1.0 - s).ln());
            assert!(close(*g, direct, 1e-5), "x {x} y {y}: {g} vs {direct}");
        }
    }
    let r = reward_from_logits(&t(&xs))
        .expect("reward")
        .to_vec1::<f32>()
        .expect("vec");
    for (x, g) in xs.iter().zip(&r) {
        let direct = -(1.0 / (1.0 + (-(*x as f64)).exp())).ln();
        assert!(close(*g, direct, 1e-5), "x {x}: {g} vs {direct}");
        assert!(*g > 0.0);
    }
    // Where the naive forms give inf or NaN in float32.
    let big = bce_with_logits(&t(&[-120.0, 120.0]), &t(&[1.0, 0.0]))
        .expect("bce")
        .to_vec1::<f32>()
        .expect("vec");
    assert_eq!(big, vec![120.0, 120.0]);
    let big = reward_from_logits(&t(&[-120.0, 120.0]))
        .expect("r")
        .to_vec1::<f32>()
        .expect("v");
    assert_eq!(big[0], 120.0);
    assert!(big[1] >= 0.0 && big[1] < 1e-30);
}

#[test]
fn adam_matches_torch_update_rule() {
    let mut store = ParamStore::new();
    let w = store
        .insert("w", Tensor::new(&[1.0f32, -2.0], &Device::Cpu).expect("t"))
        .expect("insert");
    let c = Tensor::new(&[0.5f32, -3.0], &Device::Cpu).expect("t");
    let cfg = AdamConfig::with_lr(0.1);
    let mut opt = Adam::new(&store, cfg);
    // loss = sum(w * c) => grad = c at every step.
    let (mut p, mut m, mut v) = ([1.0f64, -2.0], [0.0f64; 2], [0.0f64; 2]);
    for step in 1..=3 {
        let loss = (&w * &c).expect("mul").sum_all().expect("sum");
        opt.step(&loss.backward().expect("grad")).expect("step");
        for j in 0..2 {
            let g = [0.5, -3.0][j];
            m[j] = 0.9 * m[j] + 0.1 * g;
            v[j] = 0.999 * v[j] + 0.001 * g * g;
            let mh = m[j] / (1.0 - 0.9f64.powi(step));
            let vh = v[j] / (1.0 - 0.999f64.powi(step));
            p[j] -= 0.1 * mh / (vh.sqrt() + 1e-8);
        }
        let got = store
            .vars()
            .next()
            .expect("var")
            .1
            .as_tensor()
            .to_vec1::<f32>()
            .expect("v");
        for j in 0..2 {
            assert!(
                close(got[j], p[j], 1e-5),
                "step {step} coord {j}: {} vs {}",
                got[j],
                p[j]
            );
        }
    }
}

#[test]
fn adam_flushes_subnormal_moments_without_changing_the_parameters() {
    // w0 gets one tiny gradient, then none (a dead unit); w1 keeps a gradient of 1. Its moments
    // decay through the subnormal range: m after ~200 steps, v after ~11k.
    let mut store = ParamStore::new();
    let w = store
        .insert("w", Tensor::new(&[0.75f32, -0.5], &Device::Cpu).expect("t"))
        .expect("insert");
    let cfg = AdamConfig::with_lr(1e-3);
    let mut opt = Adam::new(&store, cfg);
    let first = Tensor::new(&[1e-15f32, 1.0], &Device::Cpu).expect("t");
    let later = Tensor::new(&[0.0f32, 1.0], &Device::Cpu).expect("t");
    // The same update in f32 without flushing, written out as the optimiser computes it.
    let (b1, b2, eps) = (0.9f32, 0.999f32, 1e-8f32);
    let (mut p, mut m, mut v) = ([0.75f32, -0.5], [0.0f32; 2], [0.0f32; 2]);
    let mut saw_subnormal_reference = false;
    for t in 1..=12_000u64 {
        let c = if t == 1 { &first } else { &later };
        let loss = (&w * c).expect("mul").sum_all().expect("sum");
        opt.step(&loss.backward().expect("grad")).expect("step");
        let g = if t == 1 { [1e-15f32, 1.0] } else { [0.0, 1.0] };
        let step_size = (1e-3 / (1.0 - 0.9f64.powi(t as i32))) as f32;
        let bc2_sqrt = (1.0 - 0.999f64.powi(t as i32)).sqrt() as f32;
        for j in 0..2 {
            m[j] = b1 * m[j] + (1.0 - b1) * g[j];
            v[j] = b2 * v[j] + (1.0 - b2) * g[j] * g[j];
            p[j] -= step_size * m[j] / (v[j].sqrt() / bc2_sqrt + eps);
            saw_subnormal_reference |= m[j].is_subnormal() || v[j].is_subnormal();
        }
        if t % 500 == 0 || t < 300 {
            let got = w.to_vec1::<f32>().expect("v");
            assert_eq!(got, p.to_vec(), "parameters at step {t}");
        }
    }
    assert!(
        saw_subnormal_reference,
        "the case must reach subnormal moments"
    );
    let state = opt.state_tensors("").expect("state");
    for key in ["m.w", "v.w"] {
        let vals = state[key].to_vec1::<f32>().expect("v");
        assert!(
            vals.iter().all(|x| !x.is_subnormal()),
            "{key} holds a subnormal: {vals:?}"
        );
        assert_eq!(vals[0], 0.0, "{key} of the dead coordinate is flushed to 0");
        assert!(vals[1] > 0.0);
    }
}

#[test]
fn adam_clips_the_global_gradient_norm_and_refuses_nan_gradients() {
    let mut store = ParamStore::new();
    let w = store
        .insert("w", Tensor::new(&[0.0f32, 0.0], &Device::Cpu).expect("t"))
        .expect("i");
    let mut opt = Adam::new(
        &store,
        AdamConfig {
            max_grad_norm: Some(1.0),
            ..AdamConfig::with_lr(0.1)
        },
    );
    let c = Tensor::new(&[3.0f32, 4.0], &Device::Cpu).expect("t");
    let stats = opt
        .step(
            &(&w * &c)
                .expect("m")
                .sum_all()
                .expect("s")
                .backward()
                .expect("g"),
        )
        .expect("s");
    assert!(
        (stats.grad_norm - 5.0).abs() < 1e-6,
        "norm before clipping is reported"
    );
    let nan = Tensor::new(&[f32::NAN, 1.0], &Device::Cpu).expect("t");
    let before = w.to_vec1::<f32>().expect("v");
    let err = opt.step(
        &(&w * &nan)
            .expect("m")
            .sum_all()
            .expect("s")
            .backward()
            .expect("g"),
    );
    assert!(err.is_err(), "a NaN gradient is an error");
    assert_eq!(
        w.to_vec1::<f32>().expect("v"),
        before,
        "and changes nothing"
    );
}

fn pairs(obs: &[f32], actions: &[usize]) -> Batch {
    Batch {
        obs: obs.to_vec(),
        actions: actions.iter().map(|&a| a as f32).collect(),
        hist_len: vec![0; actions.len()],
        ..Default::default()
    }
}

#[test]
fn replay_buffer_is_fifo_with_capacity() {
    let mut r = PairReplay::new(3, 2, 0, 1);
    r.push(&pairs(&[0.0, 0.0, 1.0, 1.0], &[0, 1]));
    assert_eq!(r.len(), 2);
    r.push(&pairs(&[2.0, 2.0, 3.0, 3.0, 4.0, 4.0], &[2, 3, 4]));
    assert_eq!(r.len(), 3);
    let o = r.ordered();
    assert_eq!(
        o.actions,
        vec![2.0, 3.0, 4.0],
        "the two oldest were evicted"
    );
    assert_eq!(o.obs, vec![2.0, 2.0, 3.0, 3.0, 4.0, 4.0]);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let s = r.sample(50, &mut rng);
    assert_eq!(s.obs.len(), 100);
    assert!(s.actions.iter().all(|a| (2.0..=4.0).contains(a)));
    for (i, a) in s.actions.iter().enumerate() {
        assert_eq!(s.obs[2 * i], *a, "pairs stay together");
    }
    let (raw, head) = r.raw();
    let back = PairReplay::from_raw(3, 2, 0, 1, raw.clone(), head).expect("fits");
    assert_eq!(back.ordered(), r.ordered());
    assert!(
        PairReplay::from_raw(2, 2, 0, 1, raw.clone(), head).is_none(),
        "over capacity"
    );
}

#[test]
fn replay_buffer_keeps_windows_with_their_pairs() {
    // history 2, obs width 1: pair value v has window [v-2, v-1] and hist_len v.min(2).
    let mut r = PairReplay::new(4, 1, 2, 1);
    let mut b = Batch::default();
    for v in 0..6usize {
        b.obs.push(v as f32);
        b.actions.push(v as f32);
        b.hist_obs.extend([v as f32 - 2.0, v as f32 - 1.0]);
        b.hist_actions
            .extend([v.saturating_sub(2) as f32, v.saturating_sub(1) as f32]);
        b.hist_len.push(v.min(2));
    }
    r.push(&b);
    let o = r.ordered();
    assert_eq!(o.actions, vec![2.0, 3.0, 4.0, 5.0]);
    assert_eq!(o.hist_obs, vec![0.0, 1.0, 1.0, 2.0, 2.0, 3.0, 3.0, 4.0]);
    assert_eq!(o.hist_len, vec![2, 2, 2, 2]);
}

#[test]
fn normalized_score_maps_expert_to_one_and_random_to_zero() {
    assert_eq!(normalized_score(500.0, 500.0, 22.0), 1.0);
    assert_eq!(normalized_score(22.0, 500.0, 22.0), 0.0);
    assert!((normalized_score(261.0, 500.0, 22.0) - 0.5).abs() < 1e-12);
}

/// The matrix products under every network, with the kernels this build selects (AVX-512 where
/// the CPU has it: `gemm`'s `x86-v4` feature), against a float64 reference, for the shapes of
/// SAC's Humanoid layers (weights transposed as `Linear` uses them) and odd sizes that leave
/// partial SIMD tiles. f32 sums of k terms of size 1/4 are good to about k * 1e-7.
#[test]
fn matrix_products_agree_with_a_float64_reference() {
    use rand::Rng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let dev = Device::Cpu;
    for (m, k, n, transposed) in [
        (256, 365, 256, true),
        (256, 256, 256, true),
        (256, 256, 1, true),
        (1, 348, 256, true),
        (2048, 17, 64, true),
        (64, 2048, 64, false),
        (33, 65, 129, true),
        (5, 7, 3, false),
    ] {
        let a: Vec<f32> = (0..m * k).map(|_| rng.random::<f32>() - 0.5).collect();
        let b: Vec<f32> = (0..k * n).map(|_| rng.random::<f32>() - 0.5).collect();
        let at = Tensor::from_vec(a.clone(), (m, k), &dev).unwrap();
        let c = if transposed {
            // b holds (n, k), as a Linear weight, and enters transposed (a strided view).
            let bt = Tensor::from_vec(b.clone(), (n, k), &dev).unwrap();
            at.matmul(&bt.t().unwrap()).unwrap()
        } else {
            at.matmul(&Tensor::from_vec(b.clone(), (k, n), &dev).unwrap())
                .unwrap()
        };
        let c = c.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let tol = k as f64 * 1e-7;
        for i in 0..m {
            for j in 0..n {
                let exact: f64 = (0..k)
                    .map(|l| {
                        let bv = if transposed {
                            b[j * k + l]
                        } else {
                            b[l * n + j]
                        };
                        a[i * k + l] as f64 * bv as f64
                    })
                    .sum();
                assert!(
                    close(c[i * n + j], exact, tol),
                    "{m}x{k}x{n} at ({i}, {j}): {} vs {exact}",
                    c[i * n + j]
                );
            }
        }
    }
}
