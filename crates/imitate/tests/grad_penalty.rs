//! The engine's gradient penalty (`coef * mean (|grad_x f| - target)^2`): its value against the
//! input gradients of the engine's own backward pass (checked against candle in `engine.rs`),
//! a hand-computed linear case, and its parameter gradients against central finite
//! differences on both activations and both kernel paths.

use imitate::nn::engine::{self, GradPenalty, Tape};
use imitate::nn::{set_kernel_path, Activation, KernelPath, MlpSpec};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random(len: usize, rng: &mut ChaCha8Rng) -> Vec<f32> {
    (0..len).map(|_| rng.random_range(-1.0f32..1.0)).collect()
}

fn net(hidden: Vec<usize>, activation: Activation, seed: u64) -> engine::Mlp {
    let spec = MlpSpec {
        input: 5,
        hidden,
        output: 1,
        activation,
    };
    engine::Mlp::new("d", &spec, 1.0, &mut ChaCha8Rng::seed_from_u64(seed))
}

const P: GradPenalty = GradPenalty {
    coef: 10.0,
    target: 1.0,
};

fn penalty(net: &engine::Mlp, x: &[f32], batch: usize, p: GradPenalty) -> f64 {
    let mut g = net.grads();
    net.grad_penalty(x, batch, p, &mut Tape::new(), &mut g)
        .penalty
}

/// For `f(x) = w·x + b` the input gradient is `w` at every point: the penalty is
/// `coef (|w| - t)^2`, its gradient `2 coef (|w| - t) w / |w|` in `w` and 0 in `b`.
#[test]
fn a_linear_network_gives_the_hand_computed_penalty_and_gradient() {
    set_kernel_path(KernelPath::Reproducible);
    let mut n = net(vec![], Activation::Tanh, 0);
    let w = [0.6f32, -0.8, 1.2, 0.0, 0.9];
    n.params_mut()[1].copy_from_slice(&w);
    let norm = w.iter().map(|v| v * v).sum::<f32>().sqrt();
    let x = random(3 * 5, &mut ChaCha8Rng::seed_from_u64(1));
    let mut g = n.grads();
    let v = n.grad_penalty(&x, 3, P, &mut Tape::new(), &mut g);
    let want = 10.0 * (norm as f64 - 1.0).powi(2);
    assert!((v.penalty - want).abs() < 1e-5 * want, "{v:?} vs {want}");
    assert!((v.grad_norm - norm as f64).abs() < 1e-6);
    let (db, dw) = g.layer(0);
    assert_eq!(db, &[0.0]);
    for (got, wi) in dw.iter().zip(w) {
        let want = 2.0 * 10.0 * (norm - 1.0) * wi / norm;
        assert!((got - want).abs() < 1e-5, "{got} vs {want}");
    }
}

/// The penalty's norms are those of the input gradients the ordinary backward pass gives.
#[test]
fn the_penalty_is_that_of_the_backward_passs_input_gradients() {
    set_kernel_path(KernelPath::Reproducible);
    for act in [Activation::Tanh, Activation::Relu] {
        let n = net(vec![16, 8], act, 2);
        let batch = 7;
        let x = random(batch * 5, &mut ChaCha8Rng::seed_from_u64(3));
        let mut tape = Tape::new();
        n.forward(&x, batch, &mut tape);
        let mut dx = vec![0.0; x.len()];
        n.backward(&x, &mut tape, &vec![1.0; batch], None, Some(&mut dx));
        let p = GradPenalty {
            coef: 3.0,
            target: 0.5,
        };
        let want: f64 = dx
            .chunks(5)
            .map(|r| (r.iter().map(|v| v * v).sum::<f32>().sqrt() as f64 - 0.5).powi(2))
            .sum::<f64>()
            * 3.0
            / batch as f64;
        let got = penalty(&n, &x, batch, p);
        assert!(
            (got - want).abs() < 1e-5 * want.max(1e-3),
            "{act:?}: {got} vs {want}"
        );
    }
}

/// Every parameter's gradient (first, middle and last entry of each buffer) against central
/// differences of the penalty.
#[test]
fn parameter_gradients_match_central_finite_differences() {
    for path in [KernelPath::Reproducible, KernelPath::Native] {
        set_kernel_path(path);
        for (act, target) in [(Activation::Tanh, 1.0), (Activation::Relu, 0.0)] {
            let mut n = net(vec![12, 9], act, 4);
            let batch = 6;
            let x = random(batch * 5, &mut ChaCha8Rng::seed_from_u64(5));
            let p = GradPenalty { coef: 2.0, target };
            let mut g = n.grads();
            n.grad_penalty(&x, batch, p, &mut Tape::new(), &mut g);
            let analytic: Vec<Vec<f32>> = g.slices().iter().map(|s| s.to_vec()).collect();
            let h = 1e-2f32;
            for (k, want) in analytic.iter().enumerate() {
                for j in [0, want.len() / 2, want.len() - 1] {
                    let orig = n.params_mut()[k][j];
                    n.params_mut()[k][j] = orig + h;
                    let up = penalty(&n, &x, batch, p);
                    n.params_mut()[k][j] = orig - h;
                    let down = penalty(&n, &x, batch, p);
                    n.params_mut()[k][j] = orig;
                    let fd = (up - down) / (2.0 * h as f64);
                    let err = (fd - want[j] as f64).abs() / fd.abs().max(1e-2);
                    assert!(
                        err < 5e-3,
                        "{path:?} {act:?} parameter {k}[{j}]: {fd} vs {}",
                        want[j]
                    );
                }
            }
        }
    }
}
