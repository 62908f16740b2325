//! The reproducible kernel path: the fixed-order matrix product gives the same bits with every
//! instruction set, matches hand-computed and float64 products, and its backward pass is the
//! two products it should be (checked against central finite differences too).

use candle_core::{Device, Tensor, Var};
use imitate::nn::{
    fixed_order_gemm, kernel_path, matmul, set_kernel_path, with_kernel_path, FixedOrderIsa,
    KernelPath, Linear,
};
use rand::{Rng, SeedableRng};

fn random(len: usize, seed: u64) -> Vec<f32> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..len).map(|_| rng.random_range(-1.0f32..1.0)).collect()
}

/// The definition itself: one fused multiply-add after another, `p` ascending, from 0.
fn sequential(a: &[f32], b: &[f32], (m, k, n): (usize, usize, usize)) -> Vec<f32> {
    let mut c = vec![0f32; m * n];
    for i in 0..m {
        for j in 0..n {
            let mut acc = 0f32;
            for p in 0..k {
                acc = a[i * k + p].mul_add(b[p * n + j], acc);
            }
            c[i * n + j] = acc;
        }
    }
    c
}

const ISAS: [FixedOrderIsa; 3] = [
    FixedOrderIsa::Generic,
    FixedOrderIsa::Avx2,
    FixedOrderIsa::Avx512,
];

/// Shapes of the project's networks and sizes that leave partial tiles on every side.
const SHAPES: [(usize, usize, usize); 8] = [
    (1, 4, 64),
    (256, 4, 64),
    (256, 64, 2),
    (255, 348, 256),
    (256, 256, 256),
    (64, 256, 256),
    (7, 1, 33),
    (13, 600, 17),
];

#[test]
fn a_hand_computed_product() {
    // [1 2 3; 4 5 6] x [7 8; 9 10; 11 12] = [58 64; 139 154]
    let a = [1f32, 2., 3., 4., 5., 6.];
    let b = [7f32, 8., 9., 10., 11., 12.];
    for isa in ISAS.into_iter().filter(|i| i.available()) {
        let mut c = [0f32; 4];
        fixed_order_gemm(isa, &a, &b, &mut c, (2, 3, 2));
        assert_eq!(c, [58., 64., 139., 154.], "{isa:?}");
    }
}

#[test]
fn every_instruction_set_gives_the_bits_of_the_sequential_definition() {
    let available: Vec<_> = ISAS.into_iter().filter(|i| i.available()).collect();
    println!("instruction sets here: {available:?}");
    for (s, &(m, k, n)) in SHAPES.iter().enumerate() {
        let (a, b) = (random(m * k, s as u64), random(k * n, 100 + s as u64));
        let want = sequential(&a, &b, (m, k, n));
        for &isa in &available {
            let mut c = vec![f32::NAN; m * n];
            fixed_order_gemm(isa, &a, &b, &mut c, (m, k, n));
            let same = c.iter().zip(&want).all(|(x, y)| x.to_bits() == y.to_bits());
            assert!(same, "{isa:?} differs from the definition at {m}x{k}x{n}");
        }
    }
}

#[test]
fn the_product_is_close_to_float64() {
    let (m, k, n) = (255, 348, 256);
    let (a, b) = (random(m * k, 1), random(k * n, 2));
    let mut c = vec![0f32; m * n];
    fixed_order_gemm(FixedOrderIsa::detect(), &a, &b, &mut c, (m, k, n));
    let mut worst = 0f64;
    for i in 0..m {
        for j in 0..n {
            let exact: f64 = (0..k)
                .map(|p| a[i * k + p] as f64 * b[p * n + j] as f64)
                .sum();
            worst = worst.max((c[i * n + j] as f64 - exact).abs());
        }
    }
    // k = 348 terms of magnitude < 1: a few float32 ulps of a sum of about sqrt(348)/3.
    assert!(worst < 1e-4, "worst error {worst}");
}

fn tensor(v: Vec<f32>, shape: &[usize]) -> Tensor {
    Tensor::from_vec(v, shape, &Device::Cpu).expect("tensor")
}

fn values(t: &Tensor) -> Vec<f32> {
    t.flatten_all().and_then(|t| t.to_vec1()).expect("values")
}

#[test]
fn the_op_runs_the_kernel_forwards_and_backwards() {
    set_kernel_path(KernelPath::Reproducible);
    let (m, k, n) = (9, 70, 20);
    let (av, bv) = (random(m * k, 3), random(k * n, 4));
    let a = Var::from_tensor(&tensor(av.clone(), &[m, k])).expect("var");
    let b = Var::from_tensor(&tensor(bv.clone(), &[k, n])).expect("var");
    let c = matmul(a.as_tensor(), b.as_tensor()).expect("matmul");
    assert_eq!(values(&c), sequential(&av, &bv, (m, k, n)));

    // loss = sum(c * w): dc = w, da = w bᵀ, db = aᵀ w, each in the fixed order.
    let wv = random(m * n, 5);
    let w = tensor(wv.clone(), &[m, n]);
    let grads = (&c * &w)
        .and_then(|x| x.sum_all())
        .expect("loss")
        .backward()
        .expect("bwd");
    let transpose = |v: &[f32], r: usize, c: usize| -> Vec<f32> {
        (0..c)
            .flat_map(|j| (0..r).map(move |i| v[i * c + j]))
            .collect()
    };
    let da = values(grads.get(a.as_tensor()).expect("da"));
    let db = values(grads.get(b.as_tensor()).expect("db"));
    assert_eq!(da, sequential(&wv, &transpose(&bv, k, n), (m, n, k)));
    assert_eq!(db, sequential(&transpose(&av, m, k), &wv, (k, m, n)));
}

#[test]
fn batched_products_and_shape_errors() {
    set_kernel_path(KernelPath::Reproducible);
    let (bsz, m, k, n) = (3, 1, 5, 4);
    let (av, bv) = (random(bsz * m * k, 6), random(bsz * k * n, 7));
    let c = matmul(
        &tensor(av.clone(), &[bsz, m, k]),
        &tensor(bv.clone(), &[bsz, k, n]),
    )
    .expect("batched");
    assert_eq!(c.dims(), &[bsz, m, n]);
    let c = values(&c);
    for t in 0..bsz {
        let want = sequential(
            &av[t * m * k..(t + 1) * m * k],
            &bv[t * k * n..(t + 1) * k * n],
            (m, k, n),
        );
        assert_eq!(&c[t * m * n..(t + 1) * m * n], &want[..], "batch {t}");
    }
    let bad = matmul(
        &tensor(av, &[bsz, m, k]),
        &tensor(random(k * n, 8), &[k, n]),
    );
    assert!(bad.is_err(), "mismatched ranks are refused");
    let bad = matmul(
        &tensor(random(6, 9), &[2, 3]),
        &tensor(random(8, 10), &[4, 2]),
    );
    assert!(bad.is_err(), "mismatched inner dimensions are refused");
}

/// Central finite differences in float64 of the float32 op's loss agree with its gradient.
#[test]
fn linear_gradients_match_finite_differences() {
    set_kernel_path(KernelPath::Reproducible);
    let (bsz, fan_in, fan_out) = (5, 6, 3);
    let xv = random(bsz * fan_in, 11);
    let wv = random(fan_out * fan_in, 12);
    let bias = tensor(random(fan_out, 13), &[fan_out]);
    let loss_of = |w: &[f32]| -> f64 {
        let layer = Linear::new(tensor(w.to_vec(), &[fan_out, fan_in]), Some(bias.clone()));
        let y = candle_core::Module::forward(&layer, &tensor(xv.clone(), &[bsz, fan_in]))
            .expect("forward");
        values(&y).iter().map(|&v| (v as f64).powi(2)).sum()
    };
    let w = Var::from_tensor(&tensor(wv.clone(), &[fan_out, fan_in])).expect("var");
    let layer = Linear::new(w.as_tensor().clone(), Some(bias.clone()));
    let y =
        candle_core::Module::forward(&layer, &tensor(xv.clone(), &[bsz, fan_in])).expect("forward");
    let grads = y
        .sqr()
        .and_then(|t| t.sum_all())
        .expect("loss")
        .backward()
        .expect("bwd");
    let g = values(grads.get(w.as_tensor()).expect("dw"));
    let h = 1e-2f32;
    for idx in 0..wv.len() {
        let (mut up, mut down) = (wv.clone(), wv.clone());
        up[idx] += h;
        down[idx] -= h;
        let fd = (loss_of(&up) - loss_of(&down)) / (2.0 * h as f64);
        assert!(
            (fd - g[idx] as f64).abs() < 1e-3 * (1.0 + fd.abs()),
            "weight {idx}: finite difference {fd}, gradient {}",
            g[idx]
        );
    }
}

#[test]
fn linear_layers_agree_between_paths() {
    let (bsz, fan_in, fan_out) = (33, 40, 24);
    let x = tensor(random(bsz * 2 * fan_in, 14), &[bsz, 2, fan_in]);
    let layer = Linear::new(
        tensor(random(fan_out * fan_in, 15), &[fan_out, fan_in]),
        Some(tensor(random(fan_out, 16), &[fan_out])),
    );
    set_kernel_path(KernelPath::Reproducible);
    let fixed = values(&candle_core::Module::forward(&layer, &x).expect("fixed"));
    // candle's own product on the same layer (the native path), without switching the
    // process-wide path under the other tests.
    let native = x
        .reshape((bsz * 2, fan_in))
        .and_then(|x| x.matmul(&layer.weight().t()?))
        .and_then(|y| y.broadcast_add(layer.bias().expect("bias")))
        .expect("native");
    for (f, n) in fixed.iter().zip(values(&native)) {
        assert!((f - n).abs() < 1e-5, "{f} vs {n}");
    }
}

/// `with_kernel_path` holds on its thread for its closure only, nests, and is undone by a
/// panic (the process-wide path, which other tests here set, is never read).
#[test]
fn a_scoped_kernel_path_nests_and_is_undone_by_a_panic() {
    use KernelPath::{Native, Reproducible};
    let path = || kernel_path().expect("path");
    with_kernel_path(Native, || {
        assert_eq!(path(), Native);
        with_kernel_path(Reproducible, || assert_eq!(path(), Reproducible));
        assert_eq!(path(), Native);
        let panicked = std::panic::catch_unwind(|| {
            with_kernel_path(Reproducible, || panic!("inside"));
        });
        assert!(panicked.is_err());
        assert_eq!(path(), Native, "restored after the panic");
        let other = std::thread::spawn(move || {
            with_kernel_path(Reproducible, || kernel_path().expect("path"))
        });
        assert_eq!(other.join().expect("thread"), Reproducible);
        assert_eq!(path(), Native, "another thread's scope is its own");
    });
}
