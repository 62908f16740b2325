//! Which matrix-product kernels the networks use, and what the CPU is.
//!
//! candle's matrix products (the `gemm` crate) pick their kernel at run time: AVX-512 where the
//! CPU has it, AVX2 + FMA elsewhere, and block the work by the CPU's cache sizes. Each choice
//! sums in another order, so the same seed follows another trajectory on another CPU. The
//! [`KernelPath::Reproducible`] path replaces them with [`super::matmul`]'s fixed-order kernel,
//! whose every element is the same sequence of fused multiply-adds on any x86-64 CPU (and on any
//! other CPU whose `fmaf` is IEEE's fused multiply-add), so a seed gives the same numbers
//! everywhere. It is the setting of the test suite; [`KernelPath::Native`] (the fastest kernels
//! for the CPU) is the default elsewhere.

use serde::{Deserialize, Serialize};
use std::cell::Cell;
use std::sync::atomic::{AtomicU8, Ordering};

/// The environment variable that chooses the kernel path (`native` or `reproducible`) for a
/// process that does not call [`set_kernel_path`].
pub const KERNELS_ENV: &str = "IMITATE_KERNELS";

/// The matrix-product kernels networks run on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum KernelPath {
    /// candle's `gemm`: the fastest kernel for this CPU (AVX-512 or AVX2); results depend on the
    /// CPU.
    #[default]
    Native,
    /// [`super::matmul`]'s fixed-order kernel: the same numbers on every CPU, slower on wide
    /// networks (figures in `docs/benchmarks.md`).
    Reproducible,
}

impl KernelPath {
    /// Its name, as the environment variable, the command line and `config.json` spell it.
    pub fn name(self) -> &'static str {
        match self {
            KernelPath::Native => "native",
            KernelPath::Reproducible => "reproducible",
        }
    }

    /// Parses a name written by [`KernelPath::name`].
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "native" => Some(KernelPath::Native),
            "reproducible" => Some(KernelPath::Reproducible),
            _ => None,
        }
    }
}

const UNSET: u8 = 0;
const NATIVE: u8 = 1;
const REPRODUCIBLE: u8 = 2;
static PATH: AtomicU8 = AtomicU8::new(UNSET);

fn encode(path: KernelPath) -> u8 {
    match path {
        KernelPath::Native => NATIVE,
        KernelPath::Reproducible => REPRODUCIBLE,
    }
}

/// Chooses the kernel path for the whole process (every network, every thread).
pub fn set_kernel_path(path: KernelPath) {
    PATH.store(encode(path), Ordering::Relaxed);
}

thread_local! {
    /// The path [`with_kernel_path`] puts in force on this thread ([`UNSET`]: none).
    static SCOPED: Cell<u8> = const { Cell::new(UNSET) };
}

/// Runs `f` with `path` in force on this thread only (other threads keep theirs), restoring
/// what was there after, even if `f` panics: for work whose numbers must not depend on the CPU
/// whatever the process chose, such as recording demonstrations.
pub fn with_kernel_path<R>(path: KernelPath, f: impl FnOnce() -> R) -> R {
    struct Restore(u8);
    impl Drop for Restore {
        fn drop(&mut self) {
            SCOPED.with(|s| s.set(self.0));
        }
    }
    let _restore = Restore(SCOPED.with(|s| s.replace(encode(path))));
    f()
}

/// The kernel path in force: [`with_kernel_path`]'s on this thread, else the one
/// [`set_kernel_path`] chose, else the one [`KERNELS_ENV`]
/// names, else [`KernelPath::Native`].
///
/// # Errors
/// [`KERNELS_ENV`] holds something other than `native` or `reproducible`: a typo there must not
/// silently give CPU-dependent results.
pub fn kernel_path() -> crate::Result<KernelPath> {
    match SCOPED.with(Cell::get) {
        NATIVE => return Ok(KernelPath::Native),
        REPRODUCIBLE => return Ok(KernelPath::Reproducible),
        _ => {}
    }
    match PATH.load(Ordering::Relaxed) {
        NATIVE => Ok(KernelPath::Native),
        REPRODUCIBLE => Ok(KernelPath::Reproducible),
        _ => {
            let path = match std::env::var(KERNELS_ENV) {
                Ok(v) => KernelPath::parse(v.trim()).ok_or_else(|| {
                    crate::Error::Config(format!(
                        "{KERNELS_ENV}=`{v}`: expected `native` or `reproducible`"
                    ))
                })?,
                Err(_) => KernelPath::default(),
            };
            // Another thread may have set the path meanwhile; keep its choice.
            let _ =
                PATH.compare_exchange(UNSET, encode(path), Ordering::Relaxed, Ordering::Relaxed);
            kernel_path()
        }
    }
}

/// What a run's numbers depend on: the CPU and the kernels that ran on it, as `config.json`
/// records them.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ComputeInfo {
    /// The CPU's model name (`/proc/cpuinfo`), or `unknown`.
    pub cpu: String,
    /// The kernel path (`native` or `reproducible`).
    pub kernels: KernelPath,
    /// The instructions the kernels ran with: `avx512f`, `avx2+fma` or `generic` for the native
    /// path (what `gemm` picks), the same names for the reproducible path (which gives the same
    /// numbers whichever it runs).
    pub isa: String,
}

impl ComputeInfo {
    /// This process's CPU and kernels.
    pub fn current() -> crate::Result<Self> {
        Ok(Self {
            cpu: cpu_model(),
            kernels: kernel_path()?,
            isa: isa().into(),
        })
    }

    /// One line for logs and CI output: `CPU; kernels PATH (ISA)`.
    pub fn summary(&self) -> String {
        format!(
            "{}; kernels {} ({})",
            self.cpu,
            self.kernels.name(),
            self.isa
        )
    }
}

/// The widest instruction set `gemm` and [`super::matmul()`] use on this CPU (both pick the same:
/// AVX-512F, else AVX2 + FMA, else scalar code).
pub fn isa() -> &'static str {
    super::FixedOrderIsa::detect().name()
}

/// The CPU's model name from `/proc/cpuinfo` (Linux), else `unknown`.
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}
