//! The action distributions: log-probabilities and entropies against hand computations, the
//! draws their samplers make, central finite-difference checks of the gradients of the
//! formulas written here, and the policy's acting log-probabilities against its training ones,
//! bit for bit.

use candle_core::{DType, Device, Tensor, Var};
use imitate::distributions::{
    Categorical, DiagGaussian, Squash, SquashedGaussian, HALF_LN_2PI, LOG_STD_MAX, LOG_STD_MIN,
};
use imitate::nn::Activation;
use imitate::policy::{Actor, ActorSpec};
use imitate_envs::Space;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The two precisions the tensor formulas are checked in, with the tolerance of each.
const PRECISIONS: [(DType, f64); 2] = [(DType::F32, 1e-6), (DType::F64, 1e-12)];

fn tensor(v: &[f64], shape: (usize, usize), dt: DType) -> Tensor {
    Tensor::from_slice(v, shape, &Device::Cpu)
        .and_then(|t| t.to_dtype(dt))
        .expect("tensor")
}

fn values(t: &Tensor) -> Vec<f64> {
    t.to_dtype(DType::F64)
        .and_then(|t| t.flatten_all())
        .and_then(|t| t.to_vec1::<f64>())
        .expect("values")
}

fn assert_close(got: &[f64], want: &[f64], tol: f64, what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= tol,
            "{what} {i}: {g} vs {w} (tolerance {tol})"
        );
    }
}

/// The box `[-1, 3] x [0, 1]`: `scale = (2, 0.5)`, `bias = (1, 0.5)`.
fn box2() -> Space {
    Space::Box {
        low: vec![-1.0, 0.0],
        high: vec![3.0, 1.0],
    }
}

#[test]
fn categorical_log_prob_and_entropy_by_hand() {
    // Row 0: probabilities (1, 2, 3) / 6; row 1: uniform.
    let (l2, l3) = (2f64.ln(), 3f64.ln());
    for (dt, tol) in PRECISIONS {
        let d = Categorical::new(&tensor(&[0.0, l2, l3, 1.0, 1.0, 1.0], (2, 3), dt)).expect("d");
        let a = Tensor::new(&[2u32, 0], &Device::Cpu).expect("a");
        let lp = values(&d.log_prob(&a).expect("lp"));
        assert_close(&lp, &[(0.5f64).ln(), -l3], tol, "log-prob");
        let p = [1.0 / 6.0, 1.0 / 3.0, 0.5f64];
        let h0: f64 = -p.iter().map(|p| p * p.ln()).sum::<f64>();
        assert_close(&values(&d.entropy().expect("h")), &[h0, l3], tol, "entropy");
        let all = values(d.log_probs());
        assert_close(&all[..3], &p.map(f64::ln), tol, "log-probs");
    }
}

#[test]
fn categorical_samples_by_inversion_with_one_uniform_draw_per_state() {
    let (l2, l3) = (2f32.ln(), 3f32.ln());
    let logits: Vec<f32> = [0.0, l2, l3].repeat(200);
    let d = Categorical::new(&Tensor::from_slice(&logits, (200, 3), &Device::Cpu).expect("t"))
        .expect("d");
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut copy = rng.clone();
    let got = d.sample(&mut rng).expect("sample");
    for (i, &a) in got.iter().enumerate() {
        let u: f32 = copy.random();
        // The cumulative probabilities 1/6, 1/2, 1 (rounding moves a bound by an ulp at most).
        let want = if u < 1.0 / 6.0 {
            0.0
        } else if u < 0.5 {
            1.0
        } else {
            2.0
        };
        if (u - 1.0 / 6.0).abs() > 1e-6 && (u - 0.5).abs() > 1e-6 {
            assert_eq!(a, want, "state {i}, u = {u}");
        }
    }
    assert!(rng == copy, "one draw per state");
    assert_eq!(d.mode().expect("mode"), vec![2.0; 200]);
}

#[test]
fn diag_gaussian_log_prob_and_entropy_by_hand() {
    // sigma = (1, 2); row 0: z = (1, 0); row 1: z = (0.5, -0.25).
    let (l2, c) = (2f64.ln(), HALF_LN_2PI);
    for (dt, tol) in PRECISIONS {
        let mean = tensor(&[0.0, 1.0, 2.0, -1.0], (2, 2), dt);
        let log_std = tensor(&[0.0, l2], (1, 2), dt).squeeze(0).expect("ls");
        let d = DiagGaussian::new(&mean, &log_std);
        let lp = values(
            &d.log_prob(&tensor(&[1.0, 1.0, 2.5, -1.5], (2, 2), dt))
                .expect("lp"),
        );
        let want = [-0.5 - l2 - 2.0 * c, -0.125 - 0.03125 - l2 - 2.0 * c];
        assert_close(&lp, &want, tol, "log-prob");
        let h = 2.0 * (0.5 + c) + l2;
        assert_close(&values(&d.entropy().expect("h")), &[h, h], tol, "entropy");
    }
}

#[test]
fn diag_gaussian_draws_one_normal_per_dimension_in_order() {
    let mean: Vec<f32> = (0..60).map(|i| i as f32 / 7.0 - 3.0).collect();
    let ls = [0.3f32, -0.5, 1.0];
    let dev = Device::Cpu;
    let d = DiagGaussian::new(
        &Tensor::from_slice(&mean, (20, 3), &dev).expect("m"),
        &Tensor::new(&ls, &dev).expect("ls"),
    );
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut copy = rng.clone();
    let got = d.sample(&mut rng).expect("sample");
    let want: Vec<f32> = (0..60)
        .map(|k| {
            let z: f64 = copy.sample(rand_distr::StandardNormal);
            (mean[k] as f64 + (ls[k % 3] as f64).exp() * z) as f32
        })
        .collect();
    assert_eq!(got, want);
    assert!(rng == copy, "one draw per dimension");
    assert_eq!(d.mode().expect("mode"), mean);
}

/// The hand value of a squashed Gaussian's `log pi(a|s)` at `u`, `y = tanh(u)`, from the network
/// output `(mu, raw)` of one dimension and the box's `scale`.
fn squashed_by_hand(mu: f64, raw: f64, u: f64, scale: f64) -> f64 {
    let log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (raw.tanh() + 1.0);
    let z = (u - mu) / log_std.exp();
    let y = u.tanh();
    -0.5 * z * z - log_std - HALF_LN_2PI - (scale * (1.0 - y * y)).ln()
}

#[test]
fn squashed_log_prob_by_hand() {
    let sq = Squash::new(&box2()).expect("squash");
    assert_eq!(
        (sq.scale(), sq.bias()),
        (&[2.0f32, 0.5][..], &[1.0f32, 0.5][..])
    );
    assert!((sq.log_scale_sum() - 0.0).abs() < 1e-15, "ln 2 + ln 0.5");
    // Row 0: y = (0.5, 0.5); row 1: y = (-0.25, 0.8).
    let out = [0.25, -0.5, 0.125, 0.5, -0.1, 0.75, -0.25, 0.3];
    let acts = [2.0, 0.75, 0.5, 0.9];
    let ys = [0.5f64, 0.5, -0.25, 0.8];
    for (dt, tol) in PRECISIONS {
        let d = SquashedGaussian::new(&tensor(&out, (2, 4), dt), &sq).expect("d");
        let lp = values(&d.log_prob(&tensor(&acts, (2, 2), dt)).expect("lp"));
        let want: Vec<f64> = (0..2)
            .map(|r| {
                (0..2)
                    .map(|i| {
                        let o = &out[4 * r..4 * r + 4];
                        squashed_by_hand(o[i], o[2 + i], ys[2 * r + i].atanh(), [2.0, 0.5][i])
                    })
                    .sum()
            })
            .collect();
        assert_close(&lp, &want, tol, "log-prob");
    }
}

#[test]
fn squashed_rsample_by_hand_and_stable_far_in_the_tails() {
    let sq = Squash::new(&box2()).expect("squash");
    // u = mu + sigma * noise reaches 20 in the second dimension, where `1 - tanh(u)^2` is 0 in
    // single precision: the stable form gives the finite `2 (ln 2 - |u|)` there.
    let out = [0.25, 19.0, 0.125, 0.0];
    let noise = [0.5, 1.0];
    let ls: Vec<f64> = [0.125f64, 0.0]
        .iter()
        .map(|r| LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (r.tanh() + 1.0))
        .collect();
    let u: Vec<f64> = (0..2).map(|i| out[i] + ls[i].exp() * noise[i]).collect();
    for (dt, tol) in [(DType::F32, 1e-5), (DType::F64, 1e-12)] {
        let d = SquashedGaussian::new(&tensor(&out, (1, 4), dt), &sq).expect("d");
        assert_close(&values(d.log_std()), &ls, tol, "log-std");
        assert_close(&values(d.mean()), &out[..2], 0.0, "mean");
        let (a, lp) = d.rsample(&tensor(&noise, (1, 2), dt)).expect("rsample");
        let want_a = [2.0 * u[0].tanh() + 1.0, 0.5 * u[1].tanh() + 0.5];
        assert_close(&values(&a), &want_a, tol, "action");
        // ln(scale (1 - tanh(u)^2)) in the stable form, in f64.
        let log_jac = |u: f64, s: f64| s.ln() + 2.0 * (2f64.ln() - u - (-2.0 * u).exp().ln_1p());
        let want: f64 = (0..2)
            .map(|i| -0.5 * noise[i] * noise[i] - ls[i] - HALF_LN_2PI)
            .sum::<f64>()
            - log_jac(u[0], 2.0)
            - log_jac(u[1], 0.5);
        // Relative: the log-probability is about 37 here.
        assert_close(&values(&lp), &[want], tol * want.abs(), "log-prob");
    }
}

#[test]
fn squashed_draws_one_normal_per_dimension_in_order_inside_the_box() {
    let sq = Squash::new(&box2()).expect("squash");
    let mut gen = ChaCha8Rng::seed_from_u64(2);
    let out: Vec<f32> = (0..80).map(|_| gen.random_range(-3.0..3.0)).collect();
    let d = SquashedGaussian::new(
        &Tensor::from_slice(&out, (20, 4), &Device::Cpu).expect("t"),
        &sq,
    )
    .expect("d");
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut copy = rng.clone();
    let got = d.sample(&mut rng).expect("sample");
    let half = 0.5 * (LOG_STD_MAX - LOG_STD_MIN);
    let (scale, bias) = ([2.0f64, 0.5], [1.0f64, 0.5]);
    let draw = |r: Option<&mut ChaCha8Rng>| -> Vec<f32> {
        let mut r = r;
        let mut v = Vec::new();
        for row in out.chunks(4) {
            for i in 0..2 {
                let log_std = LOG_STD_MIN + half * ((row[2 + i] as f64).tanh() + 1.0);
                let z: f64 = match r.as_deref_mut() {
                    Some(r) => r.sample(rand_distr::StandardNormal),
                    None => 0.0,
                };
                let u = row[i] as f64 + log_std.exp() * z;
                v.push((scale[i] * u.tanh() + bias[i]) as f32);
            }
        }
        v
    };
    assert_eq!(got, draw(Some(&mut copy)));
    assert!(rng == copy, "one draw per dimension");
    assert_eq!(d.mode().expect("mode"), draw(None));
    for (k, a) in got.iter().enumerate() {
        let (lo, hi) = ([-1.0f32, 0.0][k % 2], [3.0f32, 1.0][k % 2]);
        assert!((lo..=hi).contains(a), "{a} outside [{lo}, {hi}]");
    }
}

/// Checks the gradient of the scalar `f` at `x0` (a vector, `f64`) against central finite
/// differences with step `1e-5`.
fn check_gradient(x0: &[f64], f: impl Fn(&Tensor) -> Tensor, what: &str) {
    let dev = Device::Cpu;
    let var = Var::from_slice(x0, x0.len(), &dev).expect("var");
    let grads = f(var.as_tensor()).backward().expect("backward");
    let g = values(grads.get(var.as_tensor()).expect("gradient"));
    let h = 1e-5;
    for i in 0..x0.len() {
        let at = |dx: f64| {
            let mut x = x0.to_vec();
            x[i] += dx;
            let t = Tensor::from_slice(&x, x.len(), &dev).expect("x");
            f(&t).to_scalar::<f64>().expect("scalar")
        };
        let fd = (at(h) - at(-h)) / (2.0 * h);
        assert!(
            (g[i] - fd).abs() <= 1e-6 * (1.0 + fd.abs()),
            "{what}: d/dx{i}: autograd {} vs finite difference {fd}",
            g[i]
        );
    }
}

/// Network outputs `(3, 4)` for the box [`box2`]: means and raw log-stds of every size.
const SQUASHED_OUT: [f64; 12] = [
    0.3, -1.2, 0.4, -0.8, 1.5, 0.2, -1.7, 2.5, -0.6, 2.2, 0.05, -0.3,
];

#[test]
fn squashed_log_prob_gradient_matches_finite_differences() {
    let sq = Squash::new(&box2()).expect("squash");
    let acts = tensor(&[2.5, 0.1, -0.9, 0.97, 1.2, 0.5], (3, 2), DType::F64);
    check_gradient(
        &SQUASHED_OUT,
        |x| {
            let d = SquashedGaussian::new(&x.reshape((3, 4)).expect("r"), &sq).expect("d");
            d.log_prob(&acts).expect("lp").sum_all().expect("sum")
        },
        "log_prob",
    );
}

#[test]
fn squashed_rsample_gradient_matches_finite_differences() {
    let sq = Squash::new(&box2()).expect("squash");
    let noise = tensor(&[0.7, -1.1, 0.2, 1.9, -0.4, 0.0], (3, 2), DType::F64);
    // Through the sample too: SAC's actor loss differentiates both.
    check_gradient(
        &SQUASHED_OUT,
        |x| {
            let d = SquashedGaussian::new(&x.reshape((3, 4)).expect("r"), &sq).expect("d");
            let (a, lp) = d.rsample(&noise).expect("rsample");
            let cos = a.cos().expect("cos").sum_all().expect("sum");
            (lp.sum_all().expect("sum") + cos).expect("loss")
        },
        "rsample",
    );
}

#[test]
fn gaussian_and_categorical_gradients_match_finite_differences() {
    // Means (3, 2), then the log-std (2,).
    let x0 = [0.3, -1.2, 0.4, -0.8, 1.5, 0.2, 0.3, -0.5];
    let acts = tensor(&[1.0, -1.0, 0.0, 0.5, 2.0, -0.3], (3, 2), DType::F64);
    check_gradient(
        &x0,
        |x| {
            let mean = x
                .narrow(0, 0, 6)
                .and_then(|m| m.reshape((3, 2)))
                .expect("m");
            let d = DiagGaussian::new(&mean, &x.narrow(0, 6, 2).expect("ls"));
            let lp = d.log_prob(&acts).expect("lp").sum_all().expect("sum");
            let h = d.entropy().expect("h").sum_all().expect("sum");
            (lp + (h * 0.7).expect("scaled")).expect("loss")
        },
        "gaussian",
    );
    let idx = Tensor::new(&[1u32, 0, 3], &Device::Cpu).expect("idx");
    check_gradient(
        &[
            0.3, -1.2, 0.4, -0.8, 1.5, 0.2, 0.3, -0.5, 2.0, 0.0, 0.1, -0.1,
        ],
        |x| {
            let d = Categorical::new(&x.reshape((3, 4)).expect("r")).expect("d");
            let lp = d.log_prob(&idx).expect("lp").sum_all().expect("sum");
            let h = d.entropy().expect("h").sum_all().expect("sum");
            (lp + (h * 0.7).expect("scaled")).expect("loss")
        },
        "categorical",
    );
}

fn actor(action_space: Space, squashed: bool, seed: u64) -> Actor {
    let spec = ActorSpec {
        obs_dim: 3,
        action_space,
        hidden: vec![16],
        activation: Activation::Tanh,
        input_transform: false,
        squashed,
    };
    let actor = Actor::new(spec, &mut ChaCha8Rng::seed_from_u64(seed)).expect("actor");
    if let Some((_, log_std)) = actor
        .params
        .vars()
        .find(|(k, _)| k.as_str() == "actor.log_std")
    {
        let t = Tensor::new(&[0.3f32, -0.5], &Device::Cpu).expect("t");
        log_std.set(&t).expect("set");
    }
    actor
}

/// `Actor::act`'s log-probabilities are `Actor::evaluate`'s on the same observations and actions,
/// bit for bit, sampled or greedy, for every head.
#[test]
fn acting_log_probs_are_the_training_ones_bit_for_bit() {
    let heads = [
        ("categorical", Space::Discrete { n: 4 }, false),
        ("gaussian", box2(), false),
        ("squashed", box2(), true),
    ];
    for (name, space, squashed) in heads {
        let actor = actor(space, squashed, 11);
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        // Large observations too, so that squashed actions reach the bounds.
        let obs: Vec<f32> = (0..3 * 256)
            .map(|_| rng.random_range(-40.0..40.0))
            .collect();
        let o = Tensor::from_slice(&obs, (256, 3), &Device::Cpu).expect("obs");
        for sampled in [true, false] {
            let (acts, logp) = actor.act(&obs, sampled.then_some(&mut rng)).expect("act");
            let ev = actor
                .evaluate(&o, &actor.action_tensor(&acts).expect("a"))
                .expect("evaluate")
                .log_prob
                .to_vec1::<f32>()
                .expect("v");
            assert_eq!(logp.len(), 256);
            for (i, (a, b)) in logp.iter().zip(&ev).enumerate() {
                assert!(a.is_finite(), "{name} {i}: {a}");
                assert_eq!(a.to_bits(), b.to_bits(), "{name} (sampled {sampled}) {i}");
            }
        }
    }
}
