//! Matrix products through the kernel path of [`super::kernels`]; the reproducible path's
//! fixed-order kernel, with its backward pass.
//!
//! The fixed order: every output element `c[i][j]` starts at `0` and takes
//! `c = fma(a[i][p], b[p][j], c)` for `p = 0, 1, ..., k-1`, one IEEE fused multiply-add after
//! another. The work is tiled over rows and columns only, never over `p`, so tiling, vector width
//! and instruction set (AVX-512, AVX2 + FMA, or the scalar `fmaf`) leave the result unchanged:
//! vectorization runs across `j`, where each lane is its own element.

use super::kernels::{kernel_path, KernelPath};
use crate::Result;
use candle_core::{CpuStorage, CustomOp2, DType, Layout, Shape, Tensor};

/// `a.matmul(b)` on the kernel path in force: candle's own for [`KernelPath::Native`], the
/// fixed-order kernel for [`KernelPath::Reproducible`] (`f32` CPU tensors; anything else falls
/// back to candle's). Shapes as candle's `matmul` without broadcasting: `(.., m, k) x (.., k, n)`
/// with equal leading dimensions.
pub fn matmul(a: &Tensor, b: &Tensor) -> Result<Tensor> {
    let fixed = kernel_path()? == KernelPath::Reproducible
        && a.dtype() == DType::F32
        && b.dtype() == DType::F32
        && a.device().is_cpu();
    if !fixed {
        return Ok(a.matmul(b)?);
    }
    Ok(a.contiguous()?
        .apply_op2(&b.contiguous()?, FixedOrderMatmul)?)
}

/// The instruction sets the fixed-order kernel can run with; each gives the same bits
/// (`tests/kernels.rs` checks it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FixedOrderIsa {
    /// Scalar code with the C library's `fmaf` (any CPU).
    Generic,
    /// AVX2 and FMA.
    Avx2,
    /// AVX-512F.
    Avx512,
}

impl FixedOrderIsa {
    /// The fastest this CPU has.
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return FixedOrderIsa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return FixedOrderIsa::Avx2;
            }
        }
        FixedOrderIsa::Generic
    }

    /// Its name in `config.json`'s `compute.isa`: `generic`, `avx2+fma` or `avx512f`.
    pub fn name(self) -> &'static str {
        match self {
            FixedOrderIsa::Generic => "generic",
            FixedOrderIsa::Avx2 => "avx2+fma",
            FixedOrderIsa::Avx512 => "avx512f",
        }
    }

    /// Whether this CPU can run it.
    pub fn available(self) -> bool {
        use FixedOrderIsa::{Avx2, Avx512, Generic};
        matches!(
            (self, Self::detect()),
            (Generic, _) | (Avx2, Avx2 | Avx512) | (Avx512, Avx512)
        )
    }
}

/// `c = a · b` in the fixed order for row-major `a` `(m, k)`, `b` `(k, n)` and `c` `(m, n)`,
/// run with `isa`.
///
/// # Panics
/// If the slices' lengths do not match `m`, `k`, `n`, or `isa` is not
/// [`FixedOrderIsa::available`] on this CPU.
pub fn fixed_order_gemm(
    isa: FixedOrderIsa,
    a: &[f32],
    b: &[f32],
    c: &mut [f32],
    (m, k, n): (usize, usize, usize),
) {
    assert!(a.len() == m * k && b.len() == k * n && c.len() == m * n);
    assert!(isa.available(), "{isa:?} is not available on this CPU");
    let dims = Dims { m, k, n };
    match isa {
        FixedOrderIsa::Generic => gemm_tiles::<4, 8>(a, b, c, dims),
        // SAFETY: `available` checked that the CPU has the features.
        #[cfg(target_arch = "x86_64")]
        FixedOrderIsa::Avx2 => unsafe { gemm_avx2(a, b, c, dims) },
        #[cfg(target_arch = "x86_64")]
        FixedOrderIsa::Avx512 => unsafe { gemm_avx512(a, b, c, dims) },
        #[cfg(not(target_arch = "x86_64"))]
        _ => unreachable!("only Generic is available off x86-64"),
    }
}

#[derive(Clone, Copy)]
struct Dims {
    m: usize,
    k: usize,
    n: usize,
}

/// 6 x 16 tiles: 12 accumulators of 8 lanes, two loads of `b` and a broadcast of `a` fit AVX2's
/// 16 registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn gemm_avx2(a: &[f32], b: &[f32], c: &mut [f32], d: Dims) {
    gemm_tiles::<6, 16>(a, b, c, d)
}

/// 8 x 32 tiles: 16 accumulators of 16 lanes in AVX-512's 32 registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn gemm_avx512(a: &[f32], b: &[f32], c: &mut [f32], d: Dims) {
    gemm_tiles::<8, 32>(a, b, c, d)
}

/// Column panels of `b` (`NR` wide, zero-padded, rows contiguous) are packed one at a time and
/// swept by every row tile. The padding only adds lanes whose results are dropped: each kept
/// element's sequence is unchanged.
#[inline(always)]
fn gemm_tiles<const MR: usize, const NR: usize>(a: &[f32], b: &[f32], c: &mut [f32], d: Dims) {
    let mut panel = vec![0f32; d.k * NR];
    for j in (0..d.n).step_by(NR) {
        let cols = NR.min(d.n - j);
        for (p, dst) in panel.chunks_exact_mut(NR).enumerate() {
            dst[..cols].copy_from_slice(&b[p * d.n + j..p * d.n + j + cols]);
        }
        for i in (0..d.m).step_by(MR) {
            if i + MR <= d.m {
                full_tile::<MR, NR>(a, &panel, c, d, i, (j, cols));
            } else {
                for r in i..d.m {
                    full_tile::<1, NR>(a, &panel, c, d, r, (j, cols));
                }
            }
        }
    }
}

/// The `MR x NR` block of `c` at row `i`, columns `j..j + cols`, accumulated in registers.
#[inline(always)]
fn full_tile<const MR: usize, const NR: usize>(
    a: &[f32],
    panel: &[f32],
    c: &mut [f32],
    d: Dims,
    i: usize,
    (j, cols): (usize, usize),
) {
    let mut acc = [[0f32; NR]; MR];
    for p in 0..d.k {
        let b_row = &panel[p * NR..p * NR + NR];
        for (r, acc_row) in acc.iter_mut().enumerate() {
            let av = a[(i + r) * d.k + p];
            for (acc, &bv) in acc_row.iter_mut().zip(b_row) {
                *acc = av.mul_add(bv, *acc);
            }
        }
    }
    for (r, acc_row) in acc.iter().enumerate() {
        // Only static indices into `acc` (a copy takes the partial row), or the compiler keeps
        // it in memory instead of registers (measured: 8 instead of 50-80 GFLOP/s).
        let row: [f32; NR] = *acc_row;
        c[(i + r) * d.n + j..(i + r) * d.n + j + cols].copy_from_slice(&row[..cols]);
    }
}

/// The reproducible path's matrix product as a candle op; its backward pass is two more
/// fixed-order products (`da = g · bᵀ`, `db = aᵀ · g`).
struct FixedOrderMatmul;

impl FixedOrderMatmul {
    /// `(batch, m, k, n)` from two contiguous operands' shapes.
    fn dims(l1: &Layout, l2: &Layout) -> candle_core::Result<(usize, usize, usize, usize, Shape)> {
        let (s1, s2) = (l1.dims(), l2.dims());
        let bad = || candle_core::Error::ShapeMismatchBinaryOp {
            lhs: l1.shape().clone(),
            rhs: l2.shape().clone(),
            op: "fixed-order-matmul",
        };
        let r = s1.len();
        if r < 2 || s2.len() != r || s1[..r - 2] != s2[..r - 2] || s1[r - 1] != s2[r - 2] {
            return Err(bad());
        }
        let (m, k, n) = (s1[r - 2], s1[r - 1], s2[r - 1]);
        let batch = s1[..r - 2].iter().product();
        let mut out = s1.to_vec();
        out[r - 1] = n;
        Ok((batch, m, k, n, Shape::from(out)))
    }
}

fn contiguous_f32<'a>(s: &'a CpuStorage, l: &Layout) -> candle_core::Result<&'a [f32]> {
    let (start, end) = l.contiguous_offsets().ok_or_else(|| {
        candle_core::Error::Msg("fixed-order-matmul needs contiguous input".into())
    })?;
    Ok(&s.as_slice::<f32>()?[start..end])
}

impl CustomOp2 for FixedOrderMatmul {
    fn name(&self) -> &'static str {
        "fixed-order-matmul"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (batch, m, k, n, shape) = Self::dims(l1, l2)?;
        let (a, b) = (contiguous_f32(s1, l1)?, contiguous_f32(s2, l2)?);
        let mut c = vec![0f32; batch * m * n];
        let isa = FixedOrderIsa::detect();
        for t in 0..batch {
            fixed_order_gemm(
                isa,
                &a[t * m * k..(t + 1) * m * k],
                &b[t * k * n..(t + 1) * k * n],
                &mut c[t * m * n..(t + 1) * m * n],
                (m, k, n),
            );
        }
        Ok((CpuStorage::F32(c), shape))
    }

    fn bwd(
        &self,
        a: &Tensor,
        b: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>)> {
        let r = a.rank();
        let g = grad.contiguous()?;
        let bt = b.transpose(r - 2, r - 1)?.contiguous()?;
        let at = a.transpose(r - 2, r - 1)?.contiguous()?;
        let da = g.apply_op2_no_bwd(&bt, &FixedOrderMatmul)?;
        let db = at.apply_op2_no_bwd(&g, &FixedOrderMatmul)?;
        Ok((Some(da), Some(db)))
    }
}
