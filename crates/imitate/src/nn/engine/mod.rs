//! The MLP engine: forward, backward and Adam for fully connected networks over preallocated,
//! batch-major `f32` buffers, without candle's per-operation graph and allocations.
//!
//! A candle step of a small network is mostly overhead: every element-wise operation allocates
//! its output and records a graph node, and a hand-written MLP step measured 3.4-4.5x faster on
//! the project's shapes (`../shared/reference.md`). Here a layer is one matrix product into a
//! buffer kept on the [`Tape`], then one fused pass adding the bias and applying the activation;
//! backward is the two products of the chain rule and one fused pass through the activation's
//! derivative. The products run on the kernel path in force ([`crate::nn::kernel_path`]):
//! `gemm` for [`KernelPath::Native`], the fixed-order kernel for [`KernelPath::Reproducible`]
//! (so a seed gives the same numbers on every CPU, as with candle's networks).
//!
//! Candle stays the reference: `tests/engine.rs` checks outputs and gradients against candle's
//! autodiff of the same parameters, and against finite differences.

mod adam;
mod grad_penalty;
mod grads;
mod join;
mod mlp;
mod product;
mod spectral_norm;

pub use adam::Adam;
pub use grad_penalty::{GradPenalty, PenaltyValue};
pub use grads::Grads;
pub use join::{handed_off_cpu_seconds, join};
pub use mlp::{Dense, Mlp, Tape};
pub use spectral_norm::SpectralNorm;

use crate::nn::kernels::{kernel_path, KernelPath};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The environment variable that sets [`threads`] for a process that does not call
/// [`set_threads`].
pub const THREADS_ENV: &str = "IMITATE_ENGINE_THREADS";

/// 0: not yet read from [`THREADS_ENV`].
static THREADS: AtomicUsize = AtomicUsize::new(0);

/// Sets the threads the engine's large products may use (at least 1). One keeps a process on
/// one core, for running seeds in parallel.
pub fn set_threads(n: usize) {
    THREADS.store(n.max(1), Ordering::Relaxed);
}

/// The threads the engine's large products may use: [`set_threads`]'s, else [`THREADS_ENV`]'s
/// (a positive integer), else 1.
pub fn threads() -> usize {
    match THREADS.load(Ordering::Relaxed) {
        0 => {
            let n = std::env::var(THREADS_ENV)
                .ok()
                .and_then(|v| v.trim().parse::<usize>().ok())
                .filter(|&n| n >= 1)
                .unwrap_or(1);
            let _ = THREADS.compare_exchange(0, n, Ordering::Relaxed, Ordering::Relaxed);
            THREADS.load(Ordering::Relaxed)
        }
        n => n,
    }
}

/// Runs `f` compiled for AVX-512F or AVX2 where the CPU has them (else for the baseline): for the
/// engine's element-wise passes, whose arithmetic (IEEE multiplies, adds, divisions and selects,
/// never contracted into fused multiply-adds) gives the same bits at every vector width.
#[inline(always)]
pub(crate) fn simd<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F.
            return unsafe { avx512(f) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2.
            return unsafe { avx2(f) };
        }
    }
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn avx512<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// The kernel path and thread count for one pass. A bad [`crate::nn::kernels::KERNELS_ENV`]
/// has already been refused when the learner was built (it reads the path first), so here it
/// falls back to the reproducible path rather than panicking.
fn settings() -> (KernelPath, usize) {
    (kernel_path().unwrap_or(KernelPath::Reproducible), threads())
}
