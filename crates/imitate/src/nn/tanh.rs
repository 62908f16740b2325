//! A vectorizable `tanh` for the CPU, with a fused backward.
//!
//! candle's `Tensor::tanh` calls libm's scalar `tanhf` per element; in PPO and GAIL with
//! tanh networks that was about 30% of the training time (a `perf` profile of GAIL on
//! HalfCheetah-v5: `__expm1f` 19%, `__tanhf` 10%). [`tanh_f32`] is a branch-free rational
//! function the compiler turns into SIMD code, within 7 ulp (4.1e-7) of `f64::tanh` over every
//! `f32` (measured once over all of `[0, 9]`; `tests/tanh.rs` checks every 64th; libm is within
//! 1-2 ulp), and [`tanh`] applies it as a candle op whose backward `grad * (1 - tanh(x)^2)` is
//! one fused pass instead of three tensor ops.

use crate::Result;
use candle_core::{CpuStorage, CustomOp1, CustomOp2, Layout, Shape, Tensor};

/// Inputs are clamped to `±CLAMP`, where the approximation reaches 1.0 in single precision
/// without fused multiply-adds (Eigen's value; the tests check it never exceeds 1).
#[allow(clippy::excessive_precision)]
const CLAMP: f32 = 7.905_311_107_635_498;
/// Below this magnitude `tanh(x)` is within an ulp of `x` (`x - tanh(x) ~ x^3/3`).
const TINY: f32 = 0.0004;
// The 13/6-degree odd/even rational interpolant of Eigen's `generic_fast_tanh_float`.
#[allow(clippy::excessive_precision)]
const ALPHA: [f32; 7] = [
    4.893_524_558_917_86e-3,
    6.372_619_288_754_36e-4,
    1.485_722_357_179_79e-5,
    5.122_297_090_371_14e-8,
    -8.604_671_522_137_35e-11,
    2.000_187_904_824_77e-13,
    -2.760_768_477_423_55e-16,
];
#[allow(clippy::excessive_precision)]
const BETA: [f32; 4] = [
    4.893_525_185_543_85e-3,
    2.268_434_632_439_00e-3,
    1.185_347_056_866_54e-4,
    1.198_258_394_667_02e-6,
];

/// `tanh(x)` in single precision, branch-free so that loops over it vectorize. NaN stays
/// NaN and `±inf` gives `±1`.
#[inline(always)]
pub fn tanh_f32(x: f32) -> f32 {
    // `clamp` keeps NaN (`max`/`min` would turn it into a bound).
    let c = x.clamp(-CLAMP, CLAMP);
    let x2 = c * c;
    let mut p = ALPHA[6];
    for a in ALPHA[..6].iter().rev() {
        p = p * x2 + a;
    }
    p *= c;
    let mut q = BETA[3];
    for b in BETA[..3].iter().rev() {
        q = q * x2 + b;
    }
    if x.abs() < TINY {
        x
    } else {
        p / q
    }
}

/// `tanh` of every element, as [`tanh_f32`]; differentiable. `f32` CPU tensors use the fast
/// kernel, anything else candle's own `tanh`.
pub fn tanh(x: &Tensor) -> Result<Tensor> {
    if x.dtype() != candle_core::DType::F32 || !x.device().is_cpu() {
        return Ok(x.tanh()?);
    }
    Ok(x.contiguous()?.apply_op1(Tanh)?)
}

/// The elements of a contiguous `f32` CPU tensor ([`tanh`] makes its input contiguous first).
fn contiguous<'a>(storage: &'a CpuStorage, layout: &Layout) -> candle_core::Result<&'a [f32]> {
    let (start, end) = layout
        .contiguous_offsets()
        .ok_or_else(|| candle_core::Error::Msg("fast-tanh needs a contiguous tensor".into()))?;
    Ok(&storage.as_slice::<f32>()?[start..end])
}

struct Tanh;

impl CustomOp1 for Tanh {
    fn name(&self) -> &'static str {
        "fast-tanh"
    }

    fn cpu_fwd(
        &self,
        storage: &CpuStorage,
        layout: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let out: Vec<f32> = contiguous(storage, layout)?
            .iter()
            .map(|&v| tanh_f32(v))
            .collect();
        Ok((CpuStorage::F32(out), layout.shape().clone()))
    }

    fn bwd(
        &self,
        _arg: &Tensor,
        res: &Tensor,
        grad_res: &Tensor,
    ) -> candle_core::Result<Option<Tensor>> {
        Ok(Some(
            grad_res
                .contiguous()?
                .apply_op2_no_bwd(&res.contiguous()?, &TanhGrad)?,
        ))
    }
}

/// `grad * (1 - y^2)` for `y = tanh(x)`: the derivative of [`Tanh`] in one pass.
struct TanhGrad;

impl CustomOp2 for TanhGrad {
    fn name(&self) -> &'static str {
        "fast-tanh-grad"
    }

    fn cpu_fwd(
        &self,
        grad: &CpuStorage,
        grad_layout: &Layout,
        y: &CpuStorage,
        y_layout: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        if grad_layout.shape() != y_layout.shape() {
            return Err(candle_core::Error::ShapeMismatchBinaryOp {
                lhs: grad_layout.shape().clone(),
                rhs: y_layout.shape().clone(),
                op: "fast-tanh-grad",
            });
        }
        let f = |g: f32, y: f32| g * (1.0 - y * y);
        let (g, y) = (contiguous(grad, grad_layout)?, contiguous(y, y_layout)?);
        let out: Vec<f32> = g.iter().zip(y).map(|(&g, &y)| f(g, y)).collect();
        Ok((CpuStorage::F32(out), grad_layout.shape().clone()))
    }
}
