//! The fast `tanh` kernel: accuracy against `f64::tanh` over the whole useful range, special
//! values, monotonicity, and its fused backward against finite differences and the closed form.

use candle_core::{Device, Tensor, Var};
use imitate::nn::{tanh, tanh_f32};

/// Distance in units in the last place between two finite `f32` of the same sign or zero.
fn ulps(a: f32, b: f32) -> u64 {
    // Map the sign-magnitude bit patterns onto a monotone integer line.
    let key = |x: f32| {
        let bits = x.to_bits() as i64;
        if bits & 0x8000_0000 != 0 {
            -(bits & 0x7fff_ffff)
        } else {
            bits
        }
    };
    (key(a) - key(b)).unsigned_abs()
}

#[test]
fn fast_tanh_is_within_a_few_ulp_of_the_exact_value() {
    // Every 64th float in [0, 9] (about 17 million values, every exponent), mirrored.
    let mut worst_ulp = 0u64;
    let mut worst_abs = 0f64;
    let mut worst_dip = 0u64;
    let mut prev = 0f32;
    let end = 9f32.to_bits();
    let mut bits = 0u32;
    while bits <= end {
        let x = f32::from_bits(bits);
        let exact = (x as f64).tanh();
        let y = tanh_f32(x);
        assert!(y <= 1.0, "tanh({x}) = {y} > 1");
        if y < prev {
            worst_dip = worst_dip.max(ulps(y, prev));
        }
        assert_eq!(
            tanh_f32(-x).to_bits(),
            (-y).to_bits(),
            "odd symmetry at {x}"
        );
        worst_ulp = worst_ulp.max(ulps(y, exact as f32));
        worst_abs = worst_abs.max((y as f64 - exact).abs());
        prev = y;
        bits += 64;
    }
    // Measured on this grid: 6 ulp and 3.6e-7 at worst (over every float in [0, 9]: 7 ulp and
    // 4.1e-7), and the approximation's error wobbles so that it can step down by up to 8 ulp
    // (libm's tanhf is within 1-2 ulp). A wrong coefficient or clamp shows up as errors
    // orders of magnitude larger.
    assert!(worst_ulp <= 8, "worst error {worst_ulp} ulp");
    assert!(worst_abs <= 5e-7, "worst absolute error {worst_abs}");
    assert!(worst_dip <= 8, "steps down by {worst_dip} ulp");
}

#[test]
fn fast_tanh_handles_zero_tiny_huge_infinite_and_nan_inputs() {
    assert_eq!(tanh_f32(0.0).to_bits(), 0f32.to_bits());
    assert_eq!(tanh_f32(-0.0).to_bits(), (-0f32).to_bits());
    let sub = f32::from_bits(1); // the smallest subnormal
    assert_eq!(tanh_f32(sub), sub);
    assert_eq!(tanh_f32(1e-5), 1e-5);
    assert_eq!(tanh_f32(9.0), 1.0);
    assert_eq!(tanh_f32(1e30), 1.0);
    assert_eq!(tanh_f32(f32::INFINITY), 1.0);
    assert_eq!(tanh_f32(f32::NEG_INFINITY), -1.0);
    assert!(
        tanh_f32(f32::NAN).is_nan(),
        "NaN must stay NaN, not become ±1"
    );
}

#[test]
fn tanh_tensor_matches_the_scalar_kernel_also_on_strided_inputs(
) -> Result<(), Box<dyn std::error::Error>> {
    let dev = Device::Cpu;
    let v: Vec<f32> = (0..60).map(|i| (i as f32 - 30.0) * 0.37).collect();
    let x = Tensor::from_vec(v, (6, 10), &dev)?;
    let xt = x.t()?; // not contiguous
    let y = tanh(&xt)?.to_vec2::<f32>()?;
    let xs = xt.to_vec2::<f32>()?;
    for (row, xrow) in y.iter().zip(&xs) {
        for (&a, &b) in row.iter().zip(xrow) {
            assert_eq!(a.to_bits(), tanh_f32(b).to_bits());
        }
    }
    // Another dtype goes through candle's own tanh.
    let y64 = tanh(&xt.to_dtype(candle_core::DType::F64)?)?.to_vec2::<f64>()?;
    assert!((y64[0][1] - ((xs[0][1] as f64).tanh())).abs() < 1e-12);
    Ok(())
}

#[test]
fn tanh_backward_matches_finite_differences_and_the_closed_form(
) -> Result<(), Box<dyn std::error::Error>> {
    let dev = Device::Cpu;
    let xs: Vec<f32> = vec![
        -3.0, -1.2, -0.4, -1e-3, 0.0, 2e-4, 0.3, 0.9, 1.7, 4.0, 8.5, 20.0,
    ];
    let w: Vec<f32> = (0..xs.len()).map(|i| 0.5 + i as f32 * 0.25).collect();
    let x = Var::from_vec(xs.clone(), (3, 4), &dev)?;
    let wt = Tensor::from_vec(w.clone(), (3, 4), &dev)?;
    // Through a transpose, so the incoming gradient is strided too.
    let loss = (tanh(&x.as_tensor().t()?)?.t()? * &wt)?.sum_all()?;
    let grads = loss.backward()?;
    let g = grads
        .get(x.as_tensor())
        .ok_or("no gradient for x")?
        .flatten_all()?
        .to_vec1::<f32>()?;
    let h = 1e-2f32;
    for i in 0..xs.len() {
        let exact = w[i] as f64 * (1.0 - (xs[i] as f64).tanh().powi(2));
        assert!(
            (g[i] as f64 - exact).abs() <= 1e-6,
            "x={}: {} vs {exact}",
            xs[i],
            g[i]
        );
        let fd = w[i] as f64 * (tanh_f32(xs[i] + h) as f64 - tanh_f32(xs[i] - h) as f64)
            / (2.0 * h as f64);
        // Central differences: truncation h^2 |tanh'''| / 6 <= 3.4e-5 here, rounding ~1e-5.
        assert!(
            (g[i] as f64 - fd).abs() <= 1e-4 * w[i] as f64,
            "x={}: {} vs fd {fd}",
            xs[i],
            g[i]
        );
    }
    Ok(())
}
