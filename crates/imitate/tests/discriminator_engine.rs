//! The MLP discriminator on the engine against candle: the same parameters from the same seed
//! as a candle MLP, and a training step (stable BCE, Adam) that moves the parameters as candle's
//! autodiff and `nn::Adam` move them, within 1e-5 relative, with and without a state transform,
//! for discrete and continuous actions.

use candle_core::{Device, Tensor};
use imitate::checkpoint::Checkpoint;
use imitate::imitation::discriminator::{
    bce_with_logits, Batch, DiscKind, Discriminator, DiscriminatorSpec,
};
use imitate::nn::{
    set_kernel_path, Activation, Adam, AdamConfig, InputTransform, KernelPath, Mlp, MlpSpec,
    ParamStore,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

fn spec(discrete: bool) -> DiscriminatorSpec {
    DiscriminatorSpec {
        obs_dim: 4,
        n_actions: 3,
        discrete,
        hidden: vec![16, 16],
        activation: Activation::Tanh,
        kind: DiscKind::Mlp,
        history: 0,
        attn_dim: 0,
        airl: None,
        spectral_norm: false,
    }
}

fn batch(n: usize, discrete: bool, rng: &mut ChaCha8Rng) -> Batch {
    let mut b = Batch::default();
    for _ in 0..n {
        b.obs.extend((0..4).map(|_| rng.random_range(-3.0..3.0f32)));
        if discrete {
            b.actions.push(rng.random_range(0..3) as f32);
        } else {
            b.actions
                .extend((0..3).map(|_| rng.random_range(-1.0..1.0f32)));
        }
        b.hist_len.push(0);
    }
    b
}

/// Candle's input `[T(s) | enc(a)]` of `b`.
fn candle_input(b: &Batch, discrete: bool, t: Option<&InputTransform>) -> Tensor {
    let n = b.len();
    let dev = Device::Cpu;
    let mut s = Tensor::from_slice(&b.obs, (n, 4), &dev).expect("s");
    if let Some(t) = t {
        s = t.apply(&s).expect("transform");
    }
    let a: Vec<f32> = if discrete {
        b.actions
            .iter()
            .flat_map(|&a| (0..3).map(move |j| if j == a as usize { 1.0 } else { 0.0 }))
            .collect()
    } else {
        b.actions.clone()
    };
    let a = Tensor::from_vec(a, (n, 3), &dev).expect("a");
    Tensor::cat(&[&s, &a], 1).expect("cat")
}

fn flat(t: &Tensor) -> Vec<f32> {
    t.flatten_all().expect("f").to_vec1::<f32>().expect("v")
}

#[test]
fn a_training_step_moves_the_parameters_as_candle_does() {
    set_kernel_path(KernelPath::Reproducible);
    for discrete in [true, false] {
        for transform in [false, true] {
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            let mut disc = Discriminator::new(spec(discrete), &mut rng.clone()).expect("disc");
            let mut store = ParamStore::new();
            let mlp_spec = MlpSpec {
                input: 7,
                hidden: vec![16, 16],
                output: 1,
                activation: Activation::Tanh,
            };
            let reference = Mlp::new(&mut store, "disc", &mlp_spec, 1.0, &mut rng).expect("candle");
            let t = transform.then(|| {
                InputTransform::new(vec![0.5, 2.0, 1.0, 0.1], vec![0.1, -0.2, 0.0, 0.3])
                    .expect("t")
                    .with_clip(2.5)
                    .expect("clip")
            });
            disc.set_input_transform(t.clone());
            let config = AdamConfig::with_lr(1e-2);
            let mut opt = disc.optimizer(config);
            let mut candle_opt = Adam::new(&store, config);
            let labels: Vec<f32> = (0..20).map(|i| if i < 10 { 1.0 } else { 0.0 }).collect();
            for _ in 0..3 {
                let b = batch(20, discrete, &mut rng);
                let step = disc.train_step(&mut opt, &b, &labels).expect("step");
                let x = reference
                    .forward(&candle_input(&b, discrete, t.as_ref()))
                    .expect("fwd")
                    .squeeze(1)
                    .expect("sq");
                let y = Tensor::from_slice(&labels, 20, &Device::Cpu).expect("y");
                let loss = bce_with_logits(&x, &y)
                    .expect("bce")
                    .mean_all()
                    .expect("mean");
                let l = loss.to_scalar::<f32>().expect("l") as f64;
                assert!(
                    (step.loss - l).abs() < 1e-6 * l.abs().max(1.0),
                    "loss {} vs {l}",
                    step.loss
                );
                let st = candle_opt
                    .step(&loss.backward().expect("bwd"))
                    .expect("adam");
                assert!((step.stats.grad_norm - st.grad_norm).abs() < 1e-5 * st.grad_norm);
            }
            let mut ck = Checkpoint::new();
            ck.put("disc", &disc).expect("save");
            let mut ours = ParamStore::new();
            for (k, v) in store.vars() {
                ours.insert(k, v.as_tensor().zeros_like().expect("z"))
                    .expect("insert");
            }
            ours.load(&ck.tensors, "disc/", Path::new("ck"))
                .expect("same names and shapes");
            for ((k, a), (_, b)) in ours.vars().zip(store.vars()) {
                let (a, b) = (flat(a.as_tensor()), flat(b.as_tensor()));
                for (x, y) in a.iter().zip(&b) {
                    assert!((x - y).abs() <= 1e-5 * y.abs().max(1e-2), "{k}: {x} vs {y}");
                }
            }
        }
    }
}

#[test]
fn non_finite_losses_and_wrong_labels_are_refused() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut disc = Discriminator::new(spec(true), &mut rng).expect("disc");
    let mut opt = disc.optimizer(AdamConfig::with_lr(1e-3));
    let mut b = batch(4, true, &mut rng);
    let err = disc
        .train_step(&mut opt, &b, &[1.0])
        .err()
        .expect("refused");
    assert!(err.to_string().contains("1 labels for 4 pairs"), "{err}");
    b.obs[0] = f32::NAN;
    let err = disc
        .train_step(&mut opt, &b, &[1.0, 1.0, 0.0, 0.0])
        .err()
        .expect("refused");
    assert!(matches!(err, imitate::Error::NonFinite(_)), "{err}");
}

/// The largest singular value of the row-major `(m, n)` matrix `w`, by 500 power iterations
/// in `f64` from a vector of ones (independent of the library's estimate).
fn largest_singular_value(w: &[f32], m: usize, n: usize) -> f64 {
    let mut v = vec![1.0f64; n];
    let mut sigma = 0.0;
    for _ in 0..500 {
        let u: Vec<f64> = (0..m)
            .map(|r| (0..n).map(|c| w[r * n + c] as f64 * v[c]).sum())
            .collect();
        let next: Vec<f64> = (0..n)
            .map(|c| (0..m).map(|r| w[r * n + c] as f64 * u[r]).sum())
            .collect();
        let norm = next.iter().map(|x| x * x).sum::<f64>().sqrt();
        sigma = norm.sqrt();
        v = next.iter().map(|x| x / norm).collect();
    }
    sigma
}

fn normalized_spec() -> DiscriminatorSpec {
    DiscriminatorSpec {
        spectral_norm: true,
        ..spec(false)
    }
}

/// With spectral normalization the discriminator still learns to tell the two halves apart,
/// every layer it computes with has a largest singular value of 1 (one power-iteration step per
/// update keeps up), and a checkpoint resumes it exactly.
#[test]
fn a_spectrally_normalized_discriminator_learns_with_unit_norm_layers_and_resumes_exactly() {
    set_kernel_path(KernelPath::Reproducible);
    let mut disc =
        Discriminator::new(normalized_spec(), &mut ChaCha8Rng::seed_from_u64(5)).expect("disc");
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let mut opt = disc.optimizer(AdamConfig::with_lr(1e-2));
    let labels: Vec<f32> = (0..40).map(|i| if i < 20 { 1.0 } else { 0.0 }).collect();
    // Policy pairs have states shifted by +1, expert pairs by -1.
    let shifted = |rng: &mut ChaCha8Rng| {
        let mut b = batch(40, false, rng);
        for (i, s) in b.obs.iter_mut().enumerate() {
            *s = *s / 3.0 + if i < 80 { 1.0 } else { -1.0 };
        }
        b
    };
    let mut losses = Vec::new();
    let mut ck = Checkpoint::new();
    for step in 0..200 {
        if step == 100 {
            ck.put("disc", &disc).expect("save");
            ck.put("disc_opt", &opt).expect("save");
        }
        let b = shifted(&mut rng);
        losses.push(disc.train_step(&mut opt, &b, &labels).expect("step").loss);
    }
    assert!(
        losses[0] > 0.6 && losses[199] < 0.45,
        "{} -> {}",
        losses[0],
        losses[199]
    );
    let mut saved = Checkpoint::new();
    saved.put("disc", &disc).expect("save");
    for (i, (m, n)) in [(16, 7), (16, 16), (1, 16)].into_iter().enumerate() {
        let w = flat(&saved.tensors[&format!("disc/disc.l{i}.weight")]);
        let sigma = largest_singular_value(&w, m, n);
        assert!((sigma - 1.0).abs() < 0.02, "layer {i}: sigma {sigma}");
    }

    // From step 100's checkpoint, in a discriminator drawn with another seed.
    let mut again =
        Discriminator::new(normalized_spec(), &mut ChaCha8Rng::seed_from_u64(9)).expect("disc");
    let mut again_opt = again.optimizer(AdamConfig::with_lr(1e-2));
    let (tensors, state) = ck.into_parts();
    let reader = imitate::checkpoint::Restore::new(&tensors, &state, Path::new("ck"));
    reader.take("disc", &mut again).expect("restore");
    reader.take("disc_opt", &mut again_opt).expect("restore");
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    for _ in 0..100 {
        shifted(&mut rng);
    }
    for (step, &straight) in losses.iter().enumerate().skip(100) {
        let b = shifted(&mut rng);
        let l = again
            .train_step(&mut again_opt, &b, &labels)
            .expect("step")
            .loss;
        assert_eq!(l, straight, "step {step}");
    }
    let probe = shifted(&mut rng);
    assert_eq!(
        flat(&disc.logits(&probe).expect("logits")),
        flat(&again.logits(&probe).expect("logits"))
    );
}

/// Spectral normalization is the MLP discriminator's only: others are refused by name.
#[test]
fn spectral_normalization_of_other_discriminators_is_refused() {
    let attention = DiscriminatorSpec {
        kind: DiscKind::Attention,
        history: 2,
        attn_dim: 4,
        ..normalized_spec()
    };
    let err = Discriminator::new(attention, &mut ChaCha8Rng::seed_from_u64(0))
        .err()
        .expect("refused");
    assert!(err.to_string().contains("spectral normalization"), "{err}");
    for disc in [DiscKind::Attention, DiscKind::Airl] {
        let g = imitate::imitation::gail::GailConfig {
            disc,
            history: if disc == DiscKind::Attention { 2 } else { 0 },
            spectral_norm: true,
            ..Default::default()
        };
        let err = g.validate().expect_err("refused");
        assert!(
            err.to_string().contains("--spectral-norm"),
            "{disc:?}: {err}"
        );
    }
}
