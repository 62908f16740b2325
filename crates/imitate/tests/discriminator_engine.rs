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
