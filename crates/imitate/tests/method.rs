//! The paper's two ideas, tested to the last number: residual state normalization (statistics,
//! guard, residual block) and the self-attention discriminator (against a naive loop, masking,
//! t = 0, finite-difference gradients).

use candle_core::{Device, Tensor};
use imitate::imitation::discriminator::{Batch, DiscKind, Discriminator, DiscriminatorSpec};
use imitate::imitation::residual_state_norm::{
    compute_stats, quantile, MidRange, NormMode, StateNormConfig,
};
use imitate::nn::Activation;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;

fn cfg(mode: NormMode) -> StateNormConfig {
    StateNormConfig {
        mode,
        ..StateNormConfig::default()
    }
}

#[test]
fn quantiles_follow_numpy_linear_interpolation() {
    // numpy.quantile([3, 1, 4, 1, 5], [.25, .5, .75]) = [1, 3, 4]
    let mut odd = vec![3.0, 1.0, 4.0, 1.0, 5.0];
    assert_eq!(quantile(&mut odd, 0.25), 1.0);
    assert_eq!(quantile(&mut odd, 0.5), 3.0);
    assert_eq!(quantile(&mut odd, 0.75), 4.0);
    // numpy.quantile([1, 2, 3, 4], [.25, .5, .75]) = [1.75, 2.5, 3.25]
    let mut even = vec![4.0, 2.0, 1.0, 3.0];
    assert_eq!(quantile(&mut even, 0.25), 1.75);
    assert_eq!(quantile(&mut even, 0.5), 2.5);
    assert_eq!(quantile(&mut even, 0.75), 3.25);
    // ties: numpy.quantile([2, 2, 2, 7], [.25, .5, .75]) = [2, 2, 3.25]
    let mut ties = vec![2.0, 7.0, 2.0, 2.0];
    assert_eq!(quantile(&mut ties, 0.25), 2.0);
    assert_eq!(quantile(&mut ties, 0.5), 2.0);
    assert_eq!(quantile(&mut ties, 0.75), 3.25);
    let mut one = vec![-3.5];
    assert_eq!(quantile(&mut one, 0.75), -3.5);
}

#[test]
fn statistics_match_hand_computations_in_every_mode() {
    // 4 states x 3 features. Feature 0: 1,2,3,4; feature 1: constant 5; feature 2: -4,-2,-1,-1.
    let s: Vec<f32> = vec![
        1.0, 5.0, -4.0, 2.0, 5.0, -2.0, 3.0, 5.0, -1.0, 4.0, 5.0, -1.0,
    ];
    let z = compute_stats(&s, 3, &cfg(NormMode::Zscore)).expect("z");
    assert_eq!(z.center, vec![2.5, 5.0, -2.0]);
    let std0 = (1.25f64).sqrt(); // population std of 1..4
    assert!((z.scale[0] - std0).abs() < 1e-12);
    assert_eq!(z.scale[1], 1.0, "constant feature: std 0 is guarded");
    assert!((z.scale[2] - 1.224744871391589).abs() < 1e-12); // std of -4,-2,-1,-1
    assert_eq!(z.midrange, vec![1.0; 3]);
    assert_eq!((z.guarded_scale, z.guarded_midrange, z.n), (1, 0, 4));

    let r = compute_stats(&s, 3, &cfg(NormMode::Robust)).expect("r");
    assert_eq!(r.center, vec![2.5, 5.0, -1.5]);
    assert_eq!(r.scale, vec![1.5, 1.0, 1.5]); // q75 - q25: 3.25 - 1.75; 0 -> guarded; -1 - -2.5
    assert_eq!(r.guarded_scale, 1);

    let p = compute_stats(&s, 3, &cfg(NormMode::Paper)).expect("p");
    assert_eq!(p.center, r.center);
    assert_eq!(p.scale, r.scale);
    // mid-ranges of the raw states: (1+4)/2, (5+5)/2, (-4-1)/2 (negative: kept, flips the sign)
    assert_eq!(p.midrange, vec![2.5, 5.0, -2.5]);
    let x = [3.0f32, 5.0, -2.0];
    let want = [(3.0 - 2.5) / 1.5 / 2.5, 0.0, (-2.0 + 1.5) / 1.5 / -2.5];
    for (g, w) in p.normalize(&x).iter().zip(want) {
        assert!((g - w).abs() < 1e-12, "{g} vs {w}");
    }

    let whole = StateNormConfig {
        midrange: MidRange::WholeSet,
        ..cfg(NormMode::Paper)
    };
    let w = compute_stats(&s, 3, &whole).expect("w");
    assert_eq!(
        w.midrange,
        vec![0.5; 3],
        "(min -4 + max 5) / 2 over the whole set"
    );

    let none = compute_stats(&s, 3, &cfg(NormMode::None)).expect("n");
    assert_eq!(none.normalize(&x), vec![3.0, 5.0, -2.0]);
}

#[test]
fn statistics_of_several_parts_equal_those_of_their_concatenation() {
    use imitate::imitation::residual_state_norm::compute_stats_of;
    let a: Vec<f32> = vec![1.0, 5.0, -4.0, 2.0, 5.0, -2.0];
    let b: Vec<f32> = vec![3.0, 5.0, -1.0, 4.0, 6.0, -1.0, 0.5, 2.0, 7.0];
    let all: Vec<f32> = a.iter().chain(&b).copied().collect();
    for mode in [NormMode::Zscore, NormMode::Robust, NormMode::Paper] {
        let whole = compute_stats(&all, 3, &cfg(mode)).expect("whole");
        let parts = compute_stats_of(&[&a, &b], 3, &cfg(mode)).expect("parts");
        assert_eq!(whole, parts, "{mode:?}");
    }
    let mut bad = b.clone();
    bad[4] = f32::NAN;
    let err = compute_stats_of(&[&a, &bad], 3, &cfg(NormMode::Paper)).expect_err("NaN");
    assert!(err.to_string().contains("state 3 feature 1"), "{err}");
}

#[test]
fn the_guard_replaces_tiny_divisors_by_one_and_counts_them() {
    // Feature 0 centred on 0 (mid-range 0), feature 1 mid-range 1e-9 (< eps), feature 2 fine.
    let s: Vec<f32> = vec![-1.0, -1e-9, 1.0, 1.0, 3e-9, 3.0];
    let p = compute_stats(&s, 3, &cfg(NormMode::Paper)).expect("p");
    assert_eq!(p.midrange[0], 1.0);
    assert_eq!(p.midrange[1], 1.0);
    assert_eq!(p.midrange[2], 2.0);
    assert_eq!(p.guarded_midrange, 2);
    // Feature 1's IQR (2e-9) is below eps too.
    assert_eq!(p.scale[1], 1.0);
    assert_eq!(p.guarded_scale, 1);
    let loose = StateNormConfig {
        eps: 0.0,
        ..cfg(NormMode::Paper)
    };
    let q = compute_stats(&s, 3, &loose).expect("q");
    assert_eq!(
        q.guarded_midrange, 1,
        "with eps 0 only the exact zero is guarded"
    );
    // single-sample buffer: IQR 0 and mid-range = the value itself
    let one = compute_stats(&[2.0, 0.0], 2, &cfg(NormMode::Paper)).expect("one");
    assert_eq!(one.center, vec![2.0, 0.0]);
    assert_eq!(one.scale, vec![1.0, 1.0]);
    assert_eq!(one.midrange, vec![2.0, 1.0]);
    assert!(compute_stats(&[], 2, &cfg(NormMode::Paper)).is_err());
    assert!(compute_stats(&[1.0, f32::NAN], 2, &cfg(NormMode::Paper)).is_err());
}

#[test]
fn residual_block_is_identity_without_normalization_and_plain_without_residual() {
    let s: Vec<f32> = vec![
        1.0, 5.0, -4.0, 2.0, 5.0, -2.0, 3.0, 6.0, -1.0, 4.0, 5.0, -1.0,
    ];
    let x = Tensor::new(&[[0.5f32, 4.0, -3.0], [2.0, 5.5, 0.25]], &Device::Cpu).expect("t");
    let xs = x.to_vec2::<f32>().expect("v");
    // norm replaced by zero (mode none): norm(s) + s = s.
    let none = compute_stats(&s, 3, &cfg(NormMode::None)).expect("n");
    let id = none.transform(true).expect("t");
    // With mode none, the statistics are the identity's, so the residual map is s + s - 0;
    // the learner never installs a transform in that mode. The block with norm = 0 is:
    let zero = imitate::nn::InputTransform::new(vec![1.0; 3], vec![0.0; 3]).expect("t");
    assert_eq!(zero.apply(&x).expect("a").to_vec2::<f32>().expect("v"), xs);
    assert_eq!(id.mul(), &[2.0, 2.0, 2.0]);
    for mode in [NormMode::Zscore, NormMode::Robust, NormMode::Paper] {
        let st = compute_stats(&s, 3, &cfg(mode)).expect("s");
        let plain = st
            .transform(false)
            .expect("t")
            .apply(&x)
            .expect("a")
            .to_vec2::<f32>()
            .expect("v");
        let resid = st
            .transform(true)
            .expect("t")
            .apply(&x)
            .expect("a")
            .to_vec2::<f32>()
            .expect("v");
        for r in 0..2 {
            let n = st.normalize(&xs[r]);
            for i in 0..3 {
                assert!((plain[r][i] as f64 - n[i]).abs() < 1e-5, "{mode:?} plain");
                assert!(
                    (resid[r][i] as f64 - (n[i] + xs[r][i] as f64)).abs() < 1e-5,
                    "{mode:?} residual"
                );
            }
        }
    }
}

fn attention_disc(activation: Activation, k: usize, seed: u64) -> Discriminator {
    let spec = DiscriminatorSpec {
        obs_dim: 3,
        n_actions: 2,
        discrete: true,
        hidden: vec![5],
        activation,
        kind: DiscKind::Attention,
        history: k,
        attn_dim: 4,
        airl: None,
        spectral_norm: false,
    };
    Discriminator::new(spec, &mut ChaCha8Rng::seed_from_u64(seed)).expect("disc")
}

fn random_batch(b: usize, k: usize, rng: &mut ChaCha8Rng) -> Batch {
    let mut batch = Batch::default();
    for i in 0..b {
        batch
            .obs
            .extend((0..3).map(|_| rng.random_range(-1.0..1.0f32)));
        batch.actions.push(rng.random_range(0..2) as f32);
        let len = i % (k + 1); // 0 ..= k real slots
        for slot in 0..k {
            let real = slot >= k - len;
            batch.hist_obs.extend((0..3).map(|_| {
                if real {
                    rng.random_range(-1.0..1.0f32)
                } else {
                    0.0
                }
            }));
            batch.hist_actions.push(if real {
                rng.random_range(0..2) as f32
            } else {
                0.0
            });
        }
        batch.hist_len.push(len);
    }
    batch
}

fn weights(d: &Discriminator) -> HashMap<String, Vec<Vec<f64>>> {
    d.params
        .tensors("")
        .into_iter()
        .map(|(k, t)| {
            let t = t.to_dtype(candle_core::DType::F64).expect("f64");
            let rows = if t.rank() == 1 {
                vec![t.to_vec1::<f64>().expect("v")]
            } else {
                t.to_vec2::<f64>().expect("v")
            };
            (k, rows)
        })
        .collect()
}

fn lin(w: &HashMap<String, Vec<Vec<f64>>>, name: &str, x: &[f64]) -> Vec<f64> {
    let (wt, b) = (
        &w[&format!("{name}.weight")],
        &w[&format!("{name}.bias")][0],
    );
    wt.iter()
        .zip(b)
        .map(|(row, bi)| row.iter().zip(x).map(|(a, c)| a * c).sum::<f64>() + bi)
        .collect()
}

/// Eq. (6) by explicit loops, in float64.
fn naive(d: &Discriminator, batch: &Batch, k: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
    let w = weights(d);
    let (mut logits, mut all_w) = (vec![], vec![]);
    let oh = |a: f32| {
        if a == 0.0 {
            vec![1.0, 0.0]
        } else {
            vec![0.0, 1.0]
        }
    };
    for i in 0..batch.len() {
        let s: Vec<f64> = batch.obs[i * 3..i * 3 + 3]
            .iter()
            .map(|&x| x as f64)
            .collect();
        let q = lin(&w, "disc.wq", &s);
        let len = batch.hist_len[i];
        let mut scores = vec![];
        let mut values = vec![];
        for slot in k - len..k {
            let hs: Vec<f64> = batch.hist_obs[(i * k + slot) * 3..(i * k + slot) * 3 + 3]
                .iter()
                .map(|&x| x as f64)
                .collect();
            let key = lin(&w, "disc.wk", &hs);
            scores.push(q.iter().zip(&key).map(|(a, b)| a * b).sum::<f64>() / 2.0); // sqrt(d_k = 4)
            values.push(lin(&w, "disc.wv", &oh(batch.hist_actions[i * k + slot])));
        }
        let mut att = vec![0.0; 4];
        let mut wrow = vec![0.0; k];
        if !scores.is_empty() {
            let m = scores.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let z: f64 = scores.iter().map(|s| (s - m).exp()).sum();
            for (j, sc) in scores.iter().enumerate() {
                let p = (sc - m).exp() / z;
                wrow[k - len + j] = p;
                for c in 0..4 {
                    att[c] += p * values[j][c];
                }
            }
        }
        let mut sa = s.clone();
        sa.extend(oh(batch.actions[i]));
        let pair: Vec<f64> = lin(&w, "disc.pair", &sa)
            .into_iter()
            .map(f64::tanh)
            .collect();
        let mut z = pair;
        z.extend(att);
        let h: Vec<f64> = lin(&w, "disc.hidden", &z)
            .into_iter()
            .map(f64::tanh)
            .collect();
        logits.push(lin(&w, "disc.out", &h)[0]);
        all_w.push(wrow);
    }
    (logits, all_w)
}

#[test]
fn attention_matches_a_naive_loop_implementation() {
    let k = 3;
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let d = attention_disc(Activation::Tanh, k, 5);
    let batch = random_batch(16, k, &mut rng);
    let (logits, w) = d.forward(&batch).expect("forward");
    let logits = logits.to_vec1::<f32>().expect("v");
    let w = w.expect("weights").to_vec2::<f32>().expect("v");
    let (want_l, want_w) = naive(&d, &batch, k);
    for i in 0..16 {
        assert!(
            (logits[i] as f64 - want_l[i]).abs() < 1e-5,
            "logit {i}: {} vs {}",
            logits[i],
            want_l[i]
        );
        for j in 0..k {
            assert!(
                (w[i][j] as f64 - want_w[i][j]).abs() < 1e-5,
                "weight {i},{j}"
            );
        }
    }
}

#[test]
fn masked_slots_get_exactly_zero_weight_and_cannot_matter_and_t0_is_defined() {
    let k = 4;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let d = attention_disc(Activation::Relu, k, 8);
    let batch = random_batch(10, k, &mut rng);
    let (l1, w1) = d.forward(&batch).expect("forward");
    let w1 = w1.expect("w").to_vec2::<f32>().expect("v");
    for (i, row) in w1.iter().enumerate() {
        let len = batch.hist_len[i];
        for (j, &x) in row.iter().enumerate() {
            if j < k - len {
                assert_eq!(x, 0.0, "masked slot {j} of pair {i}");
            }
        }
        let sum: f32 = row.iter().sum();
        if len == 0 {
            assert_eq!(sum, 0.0, "t = 0: no past, all weights 0");
        } else {
            assert!((sum - 1.0).abs() < 1e-5);
        }
    }
    // Changing masked inputs changes nothing.
    let mut changed = batch.clone();
    for i in 0..changed.len() {
        for slot in 0..k - changed.hist_len[i] {
            for c in 0..3 {
                changed.hist_obs[(i * k + slot) * 3 + c] = 1e3;
            }
            changed.hist_actions[i * k + slot] = 1.0;
        }
    }
    let (l2, _) = d.forward(&changed).expect("forward");
    assert_eq!(
        l1.to_vec1::<f32>().expect("v"),
        l2.to_vec1::<f32>().expect("v")
    );
    // t = 0 only: finite logits.
    let mut t0 = random_batch(3, k, &mut rng);
    t0.hist_len = vec![0; 3];
    t0.hist_obs.iter_mut().for_each(|x| *x = 0.0);
    let (l, _) = d.forward(&t0).expect("forward");
    assert!(l.to_vec1::<f32>().expect("v").iter().all(|x| x.is_finite()));
}

#[test]
fn attention_discriminator_gradients_match_finite_differences() {
    let k = 3;
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let d = attention_disc(Activation::Tanh, k, 2);
    let batch = random_batch(12, k, &mut rng);
    let coef: Vec<f32> = (0..12).map(|_| rng.random_range(-1.0..1.0)).collect();
    let coef = Tensor::from_slice(&coef, 12, &Device::Cpu).expect("t");
    let loss = |d: &Discriminator| -> f64 {
        let l = (d.logits(&batch).expect("l") * &coef)
            .expect("m")
            .sum_all()
            .expect("s");
        l.to_dtype(candle_core::DType::F64)
            .expect("f")
            .to_scalar::<f64>()
            .expect("s")
    };
    let l = (d.logits(&batch).expect("l") * &coef)
        .expect("m")
        .sum_all()
        .expect("s");
    let grads = l.backward().expect("backward");
    let mut checked = 0;
    for (name, var) in d.params.vars() {
        let g = grads
            .get(var.as_tensor())
            .expect("every parameter has a gradient");
        let g = g.flatten_all().expect("f").to_vec1::<f32>().expect("v");
        let base = var
            .as_tensor()
            .flatten_all()
            .expect("f")
            .to_vec1::<f32>()
            .expect("v");
        for j in (0..base.len()).step_by(3) {
            let h = 1e-2f32;
            let mut p = base.clone();
            p[j] = base[j] + h;
            var.set(&Tensor::from_vec(p.clone(), var.dims(), &Device::Cpu).expect("t"))
                .expect("set");
            let up = loss(&d);
            p[j] = base[j] - h;
            var.set(&Tensor::from_vec(p, var.dims(), &Device::Cpu).expect("t"))
                .expect("set");
            let down = loss(&d);
            var.set(&Tensor::from_vec(base.clone(), var.dims(), &Device::Cpu).expect("t"))
                .expect("set");
            let fd = (up - down) / (2.0 * h as f64);
            let tol = 2e-3 + 2e-2 * fd.abs();
            assert!(
                (g[j] as f64 - fd).abs() < tol,
                "{name}[{j}]: autodiff {} vs finite difference {fd}",
                g[j]
            );
            checked += 1;
        }
    }
    assert!(checked >= 40, "{checked} coordinates checked");
}

#[test]
fn invalid_method_combinations_are_rejected() {
    use imitate::imitation::gail::GailConfig;
    use imitate::imitation::Method;
    let gail_norm = || {
        Method::GailNorm
            .gail_config(imitate::rl::PpoConfig::default())
            .expect("adversarial")
    };
    let mut g = gail_norm();
    g.history = 0;
    let err = g.validate().expect_err("attention with history 0");
    assert!(err.to_string().contains("history"), "{err}");
    let g = GailConfig {
        history: 3,
        ..GailConfig::default()
    };
    assert!(g.validate().is_err(), "history without attention");
    assert!("median".parse::<NormMode>().is_err());
    assert_eq!("paper".parse::<NormMode>().expect("p"), NormMode::Paper);
    let spec = DiscriminatorSpec {
        obs_dim: 3,
        n_actions: 2,
        discrete: true,
        hidden: vec![5],
        activation: Activation::Relu,
        kind: DiscKind::Attention,
        history: 0,
        attn_dim: 4,
        airl: None,
        spectral_norm: false,
    };
    assert!(Discriminator::new(spec, &mut ChaCha8Rng::seed_from_u64(0)).is_err());
    // The registry's names (before it, `GailConfig::variant()` named configurations).
    assert_eq!(Method::from_name("gail"), Some(Method::Gail));
    assert_eq!(gail_norm().disc, DiscKind::Attention);
    assert_eq!(gail_norm().state_norm.mode, NormMode::Paper);
}
