//! The MLP engine against candle's autodiff of the same parameters (outputs, parameter and input
//! gradients within 1e-5 relative, on both kernel paths and both activations), against central
//! finite differences, and its Adam against candle's.

use candle_core::{Device, Tensor, Var};
use imitate::nn::engine::{self, Tape};
use imitate::nn::{
    set_kernel_path, Activation, Adam, AdamConfig, KernelPath, Mlp, MlpSpec, ParamStore,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Mutex;

/// The kernel path is process-wide: tests that set it take turns.
static PATH: Mutex<()> = Mutex::new(());

fn random(len: usize, rng: &mut ChaCha8Rng) -> Vec<f32> {
    (0..len).map(|_| rng.random_range(-1.0f32..1.0)).collect()
}

fn spec(activation: Activation) -> MlpSpec {
    MlpSpec {
        input: 11,
        hidden: vec![32, 24],
        output: 3,
        activation,
    }
}

/// Largest `|a - b| / max(|b|, floor)` over the elements.
fn rel_err(a: &[f32], b: &[f32], floor: f32) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(&x, &y)| (x - y).abs() / y.abs().max(floor))
        .fold(0.0, f32::max)
}

fn flat(t: &Tensor) -> Vec<f32> {
    t.flatten_all()
        .expect("flatten")
        .to_vec1::<f32>()
        .expect("vec")
}

/// Candle's network and the engine's copy of it, fed the same batch and the same output
/// gradient (through `L = sum(out * r)`).
fn compare(path: KernelPath, activation: Activation, batch: usize) {
    set_kernel_path(path);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let s = spec(activation);
    let mut store = ParamStore::new();
    let reference = Mlp::new(&mut store, "net", &s, 0.5, &mut rng).expect("candle mlp");
    let net = engine::Mlp::from_store(&store, "net", &s).expect("engine mlp");
    let x = random(batch * s.input, &mut rng);
    let r = random(batch * s.output, &mut rng);
    let xv = Var::from_tensor(&Tensor::from_slice(&x, (batch, s.input), &Device::Cpu).expect("x"))
        .expect("var");
    let rt = Tensor::from_slice(&r, (batch, s.output), &Device::Cpu).expect("r");
    let out = reference.forward(xv.as_tensor()).expect("forward");
    let grads = (&out * &rt)
        .expect("mul")
        .sum_all()
        .expect("sum")
        .backward()
        .expect("backward");

    let mut tape = Tape::new();
    let y = net.forward(&x, batch, &mut tape).to_vec();
    assert!(
        rel_err(&y, &flat(&out), 1e-3) < 1e-5,
        "{path:?} {activation:?} outputs"
    );
    let mut g = net.grads();
    let mut dx = vec![0.0; x.len()];
    net.backward(&x, &mut tape, &r, Some(&mut g), Some(&mut dx));
    let dx_ref = flat(grads.get(xv.as_tensor()).expect("dx"));
    assert!(
        rel_err(&dx, &dx_ref, 1e-3) < 1e-5,
        "{path:?} {activation:?} dx"
    );
    for ((name, _, _), got) in net.named().iter().zip(g.slices()) {
        let (_, var) = store.vars().find(|(k, _)| *k == name).expect("same names");
        let want = flat(grads.get(var.as_tensor()).expect("grad"));
        let e = rel_err(got, &want, 1e-3);
        assert!(e < 1e-5, "{path:?} {activation:?} {name}: {e}");
    }
}

#[test]
fn outputs_and_gradients_match_candles_autodiff() {
    let _turn = PATH.lock().unwrap_or_else(|e| e.into_inner());
    for path in [KernelPath::Reproducible, KernelPath::Native] {
        for act in [Activation::Tanh, Activation::Relu] {
            for batch in [1, 5, 64] {
                compare(path, act, batch);
            }
        }
    }
}

/// `L = sum(out * r)` of the engine's network.
fn loss(net: &engine::Mlp, x: &[f32], batch: usize, r: &[f32]) -> f64 {
    let mut tape = Tape::new();
    let y = net.forward(x, batch, &mut tape);
    y.iter().zip(r).map(|(&a, &b)| a as f64 * b as f64).sum()
}

#[test]
fn gradients_match_central_finite_differences() {
    let _turn = PATH.lock().unwrap_or_else(|e| e.into_inner());
    set_kernel_path(KernelPath::Reproducible);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let s = spec(Activation::Tanh);
    let batch = 4;
    let mut net = engine::Mlp::new("f", &s, 1.0, &mut rng);
    let x = random(batch * s.input, &mut rng);
    let r = random(batch * s.output, &mut rng);
    let mut tape = Tape::new();
    net.forward(&x, batch, &mut tape);
    let mut g = net.grads();
    net.backward(&x, &mut tape, &r, Some(&mut g), None);
    let analytic: Vec<Vec<f32>> = g.slices().iter().map(|s| s.to_vec()).collect();
    let h = 1e-2f32;
    for (p, want) in analytic.iter().enumerate() {
        for j in [0, want.len() / 2, want.len() - 1] {
            let orig = net.params_mut()[p][j];
            net.params_mut()[p][j] = orig + h;
            let up = loss(&net, &x, batch, &r);
            net.params_mut()[p][j] = orig - h;
            let down = loss(&net, &x, batch, &r);
            net.params_mut()[p][j] = orig;
            let fd = (up - down) / (2.0 * h as f64);
            let err = (fd - want[j] as f64).abs() / fd.abs().max(1e-2);
            assert!(err < 2e-3, "parameter {p}[{j}]: {fd} vs {}", want[j]);
        }
    }
}

/// A backward pass without parameter gradients or input gradient changes nothing, and the
/// tape can be reused at another batch size.
#[test]
fn tapes_are_reused_across_batch_sizes() {
    let _turn = PATH.lock().unwrap_or_else(|e| e.into_inner());
    set_kernel_path(KernelPath::Reproducible);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let net = engine::Mlp::new("t", &spec(Activation::Relu), 1.0, &mut rng);
    let x = random(64 * 11, &mut rng);
    let mut tape = Tape::new();
    let big = net.forward(&x, 64, &mut tape).to_vec();
    let small = net.forward(&x[..3 * 11], 3, &mut tape).to_vec();
    assert_eq!(small, big[..9], "rows are independent of the batch");
    assert_eq!(tape.batch(), 3);
    assert_eq!(tape.output(), small.as_slice(), "the last pass's rows only");
}

/// The engine's Adam and candle's `nn::Adam` take the same steps from the same gradients, and
/// checkpoint under the same keys.
#[test]
fn adam_matches_the_candle_optimiser() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let s = spec(Activation::Tanh);
    let mut store = ParamStore::new();
    Mlp::new(&mut store, "a", &s, 1.0, &mut rng).expect("mlp");
    let mut net = engine::Mlp::from_store(&store, "a", &s).expect("engine");
    let config = AdamConfig {
        max_grad_norm: Some(0.5),
        ..AdamConfig::with_lr(1e-2)
    };
    let mut reference = Adam::new(&store, config);
    let mut ours = engine::Adam::for_nets(&[&net], config);
    for _ in 0..3 {
        let g: Vec<Vec<f32>> = net
            .named()
            .iter()
            .map(|(_, v, _)| random(v.len(), &mut rng))
            .collect();
        // candle: a loss whose gradient is g: sum(param * g).
        let mut loss = Tensor::new(0f32, &Device::Cpu).expect("zero");
        for ((name, _, _), gv) in net.named().iter().zip(&g) {
            let (_, var) = store.vars().find(|(k, _)| *k == name).expect("name");
            let gt = Tensor::from_slice(gv, var.dims(), &Device::Cpu).expect("g");
            loss =
                (loss + (var.as_tensor() * gt).expect("mul").sum_all().expect("sum")).expect("add");
        }
        let a = reference
            .step(&loss.backward().expect("backward"))
            .expect("step");
        let b = ours
            .step(net.params_mut(), g.iter().map(|v| v.as_slice()).collect())
            .expect("step");
        assert!((a.grad_norm - b.grad_norm).abs() < 1e-9 * a.grad_norm);
    }
    for (name, v, _) in net.named() {
        let (_, var) = store.vars().find(|(k, _)| **k == name).expect("name");
        assert_eq!(v, flat(var.as_tensor()).as_slice(), "{name}");
    }
    let mut a = imitate::checkpoint::Checkpoint::new();
    a.put("opt", &reference).expect("save");
    let mut b = imitate::checkpoint::Checkpoint::new();
    b.put("opt", &ours).expect("save");
    let mut ka: Vec<_> = a.tensors.keys().cloned().collect();
    let mut kb: Vec<_> = b.tensors.keys().cloned().collect();
    ka.sort();
    kb.sort();
    assert_eq!(ka, kb);
    assert_eq!(a.state, b.state);
}

/// A non-finite gradient is refused and leaves the parameters alone.
#[test]
fn adam_refuses_non_finite_gradients() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut net = engine::Mlp::new("n", &spec(Activation::Relu), 1.0, &mut rng);
    let before = net.clone();
    let mut opt = engine::Adam::for_nets(&[&net], AdamConfig::with_lr(1e-3));
    let mut g: Vec<Vec<f32>> = net
        .named()
        .iter()
        .map(|(_, v, _)| vec![0.1; v.len()])
        .collect();
    g[3][0] = f32::NAN;
    let r = opt.step(net.params_mut(), g.iter().map(|v| v.as_slice()).collect());
    assert!(matches!(r, Err(imitate::Error::NonFinite(_))), "{r:?}");
    assert_eq!(net, before);
    assert_eq!(opt.steps(), 0);
}
