//! The microbenchmarks without an environment: residual-normalization statistics
//! (`norm-stats`), the Adam step over SAC's Humanoid Q-networks (`adam`) and matrix products of
//! the networks' shapes on each kernel path (`kernels`).

use super::peak_mib;
use anyhow::Result;
use candle_core::backprop::GradStore;
use candle_core::Tensor;
use imitate::nn::{Activation, Adam, AdamConfig, Mlp, MlpSpec, ParamStore};
use rand::{Rng, SeedableRng};
use std::time::Instant;

/// Adam steps timed in each phase of the `adam` item.
const ADAM_STEPS: u64 = 2_000;

/// The `norm-stats` item: the paper-mode statistics of 10^6 uniform states x 400 features.
pub(super) fn norm_stats(seed: u64) -> Result<()> {
    use imitate::imitation::residual_state_norm::{compute_stats, StateNormConfig};
    let (n, d) = (1_000_000usize, 400usize);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let states: Vec<f32> = (0..n * d).map(|_| rng.random_range(-3.0..3.0f32)).collect();
    let t = Instant::now();
    let s = compute_stats(&states, d, &StateNormConfig::paper())?;
    let secs = t.elapsed().as_secs_f64();
    println!(
        "{:<32} {:>10.0} states/s  {n} x {d}  {secs:>7.2} s  peak {:>6.1} MiB  (median, IQR, mid-range per feature; guarded {})",
        "normalization statistics",
        n as f64 / secs,
        peak_mib().unwrap_or(f64::NAN),
        s.guarded_midrange
    );
    Ok(())
}

/// SAC's Humanoid-v5 twin Q-networks (2 x 365-256-256-1) and a fixed batch of 256 inputs.
struct TwinQ {
    store: ParamStore,
    q1: Mlp,
    q2: Mlp,
    x: Tensor,
}

impl TwinQ {
    /// Initialises both networks from `seed` and draws the batch.
    fn new(seed: u64) -> Result<Self> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut store = ParamStore::new();
        let spec = MlpSpec {
            input: 365,
            hidden: vec![256, 256],
            output: 1,
            activation: Activation::Relu,
        };
        let q1 = Mlp::new(&mut store, "q1", &spec, 1.0, &mut rng)?;
        let q2 = Mlp::new(&mut store, "q2", &spec, 1.0, &mut rng)?;
        let x = Tensor::randn(0f32, 1.0, (256, 365), &imitate::nn::device())?;
        Ok(Self { store, q1, q2, x })
    }

    /// Gradients of the mean squared outputs of both networks on the batch.
    fn grads(&self) -> Result<GradStore> {
        let loss = (self.q1.forward(&self.x)?.sqr()?.mean_all()?
            + self.q2.forward(&self.x)?.sqr()?.mean_all()?)?;
        Ok(loss.backward()?)
    }

    /// Kills half of each first layer's units: a bias of -1000 keeps them below 0.
    fn kill_half_first_layer(&self) -> Result<()> {
        for (name, var) in self.store.vars() {
            if name.ends_with("l0.bias") {
                let mut b = var.as_tensor().to_vec1::<f32>()?;
                b.iter_mut().step_by(2).for_each(|v| *v = -1000.0);
                var.set(&Tensor::from_vec(b, var.dims(), &imitate::nn::device())?)?;
            }
        }
        Ok(())
    }
}

/// The `adam` item: the optimiser step alone, on gradients of a fixed batch; first with every
/// unit alive, then with half the first layer's units dead (their gradients 0), after their
/// moments have had 1000 steps to decay into the subnormal range, as in a long SAC run.
pub(super) fn adam(seed: u64) -> Result<()> {
    let net = TwinQ::new(seed)?;
    let mut opt = Adam::new(&net.store, AdamConfig::with_lr(3e-4));
    let params = net.store.num_params();
    time_adam(&mut opt, params, "every unit alive", &net.grads()?)?;
    net.kill_half_first_layer()?;
    let dead = net.grads()?;
    for _ in 0..1_000 {
        opt.step(&dead)?;
    }
    time_adam(&mut opt, params, "half the first layer's units dead", &dead)
}

/// Times [`ADAM_STEPS`] steps of `opt` on `g` and prints the rate over its `params` parameters.
fn time_adam(opt: &mut Adam, params: usize, what: &str, g: &GradStore) -> Result<()> {
    let n = ADAM_STEPS;
    let t = Instant::now();
    for _ in 0..n {
        opt.step(g)?;
    }
    let secs = t.elapsed().as_secs_f64();
    println!(
        "{:<32} {:>10.1} M params/s  {params} params  {:>7.3} ms per step  peak {:>6.1} MiB  {what}",
        "Adam step (SAC Humanoid Q)",
        (params as f64 * n as f64) / secs / 1e6,
        secs / n as f64 * 1e3,
        peak_mib().unwrap_or(f64::NAN)
    );
    Ok(())
}

/// The `kernels` item: `(m, k, n)` products as a layer's forward `x wᵀ` and backward `g w`,
/// `xᵀ g` see them, on each kernel path. The path in force is restored afterwards.
pub(super) fn matmul(seed: u64) -> Result<()> {
    use imitate::nn::{kernel_path, set_kernel_path};
    let before = kernel_path()?;
    let dev = imitate::nn::device();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut random = |r: usize, c: usize| -> Result<Tensor> {
        let v: Vec<f32> = (0..r * c).map(|_| rng.random_range(-1.0..1.0)).collect();
        Ok(Tensor::from_vec(v, (r, c), &dev)?)
    };
    // (batch, fan_in, fan_out): CartPole's PPO layer, SAC's Humanoid first and hidden layers.
    for (b, i, o) in [(256, 64, 64), (256, 365, 256), (256, 256, 256)] {
        let (x, w, g) = (random(b, i)?, random(o, i)?.t()?, random(b, o)?);
        let line = matmul_line((b, i, o), &x, &w, &g)?;
        println!("{line} ({})", imitate::nn::kernels::isa());
    }
    set_kernel_path(before);
    Ok(())
}

/// One line of the `kernels` item: the forward and both backward products of a `(b, i, o)`
/// layer (`x` is b x i, `w` i x o, `g` b x o), repeated to about 2 GFLOP on each kernel path.
fn matmul_line(
    (b, i, o): (usize, usize, usize),
    x: &Tensor,
    w: &Tensor,
    g: &Tensor,
) -> Result<String> {
    use imitate::nn::{matmul, set_kernel_path, KernelPath};
    let (wt, xt) = (w.t()?, x.t()?);
    let flops = 3.0 * 2.0 * (b * i * o) as f64;
    let mut line = format!("{:<32}", format!("matmul {b}x{i}x{o} fwd+bwd"));
    for path in [KernelPath::Native, KernelPath::Reproducible] {
        set_kernel_path(path);
        let reps = (2e9 / flops).ceil() as usize;
        let t = Instant::now();
        for _ in 0..reps {
            matmul(x, w)?;
            matmul(g, &wt)?;
            matmul(&xt, g)?;
        }
        let gflops = flops * reps as f64 / t.elapsed().as_secs_f64() / 1e9;
        line += &format!(" {:>7.1} GFLOP/s {:<13}", gflops, path.name());
    }
    Ok(line)
}

/// The matrix-product peak of this machine on `threads` threads, in GFLOP/s: `gemm` on
/// 1024 x 1024 x 1024 `f32` products (large enough that packing and edges cost nothing),
/// the best of 20 timings of 2 products each, after 10 products of warm-up (the core's clock
/// settles).
pub(super) fn peak_gflops(threads: usize) -> Result<f64> {
    let n = 1024usize;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let a: Vec<f32> = (0..n * n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let b: Vec<f32> = (0..n * n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut c = vec![0f32; n * n];
    let parallelism = if threads > 1 {
        gemm::Parallelism::Rayon(threads)
    } else {
        gemm::Parallelism::None
    };
    let mut best = f64::INFINITY;
    for rep in 0..25 {
        let t = Instant::now();
        for _ in 0..2 {
            // SAFETY: three distinct n x n row-major buffers of n * n elements.
            unsafe {
                gemm::gemm(
                    n,
                    n,
                    n,
                    c.as_mut_ptr(),
                    1,
                    n as isize,
                    false,
                    a.as_ptr(),
                    1,
                    n as isize,
                    b.as_ptr(),
                    1,
                    n as isize,
                    0.0,
                    1.0,
                    false,
                    false,
                    false,
                    parallelism,
                );
            }
        }
        if rep >= 5 {
            best = best.min(t.elapsed().as_secs_f64() / 2.0);
        }
    }
    std::hint::black_box(&c);
    Ok(2.0 * (n * n * n) as f64 / best / 1e9)
}
