//! The engine's matrix products on the kernel path in force: `gemm` with strides on
//! [`KernelPath::Native`], [`fixed_order_gemm`] on packed row-major copies on
//! [`KernelPath::Reproducible`]. Every product overwrites its destination.

use crate::nn::kernels::KernelPath;
use crate::nn::{fixed_order_gemm, FixedOrderIsa};
use std::cell::RefCell;

/// A read-only matrix of `rows x cols` over `data`: element `(i, j)` is
/// `data[i * row_stride + j * col_stride]`.
#[derive(Clone, Copy)]
pub(crate) struct View<'a> {
    pub data: &'a [f32],
    pub rows: usize,
    pub cols: usize,
    pub row_stride: usize,
    pub col_stride: usize,
}

impl<'a> View<'a> {
    /// A row-major `rows x cols` matrix.
    pub fn rows(data: &'a [f32], rows: usize, cols: usize) -> Self {
        debug_assert!(data.len() >= rows * cols);
        Self {
            data,
            rows,
            cols,
            row_stride: cols,
            col_stride: 1,
        }
    }

    /// The transpose (no copy).
    pub fn t(self) -> Self {
        Self {
            rows: self.cols,
            cols: self.rows,
            row_stride: self.col_stride,
            col_stride: self.row_stride,
            ..self
        }
    }

    fn is_row_major(&self) -> bool {
        self.col_stride == 1 && self.row_stride == self.cols
    }

    /// Copies the matrix row-major into `buf` (grown, never shrunk).
    fn pack_into<'b>(&self, buf: &'b mut Vec<f32>) -> &'b [f32] {
        let n = self.rows * self.cols;
        if buf.len() < n {
            buf.resize(n, 0.0);
        }
        for i in 0..self.rows {
            let dst = &mut buf[i * self.cols..(i + 1) * self.cols];
            for (j, d) in dst.iter_mut().enumerate() {
                *d = self.data[i * self.row_stride + j * self.col_stride];
            }
        }
        &buf[..n]
    }
}

thread_local! {
    /// Packing buffers of the reproducible path, kept between products.
    static PACK: RefCell<(Vec<f32>, Vec<f32>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

/// `dst = a · b` for `a` `(m, k)`, `b` `(k, n)` and row-major `dst` `(m, n)`, on `path`, with up
/// to `threads` threads for `gemm` (the fixed-order kernel runs on one).
///
/// # Panics
/// If the shapes disagree or `dst` is too short.
pub(crate) fn product(path: KernelPath, threads: usize, dst: &mut [f32], a: View, b: View) {
    let (m, k, n) = (a.rows, a.cols, b.cols);
    assert!(b.rows == k && dst.len() >= m * n, "product shapes");
    let dst = &mut dst[..m * n];
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        dst.fill(0.0);
        return;
    }
    match path {
        KernelPath::Native => native(threads, dst, a, b),
        KernelPath::Reproducible => reproducible(dst, a, b),
    }
}

fn reproducible(dst: &mut [f32], a: View, b: View) {
    let isa = FixedOrderIsa::detect();
    let dims = (a.rows, a.cols, b.cols);
    if a.is_row_major() && b.is_row_major() {
        return fixed_order_gemm(
            isa,
            &a.data[..a.rows * a.cols],
            &b.data[..b.rows * b.cols],
            dst,
            dims,
        );
    }
    PACK.with(|cell| {
        let (pa, pb) = &mut *cell.borrow_mut();
        let a = if a.is_row_major() {
            &a.data[..a.rows * a.cols]
        } else {
            a.pack_into(pa)
        };
        let b = if b.is_row_major() {
            &b.data[..b.rows * b.cols]
        } else {
            b.pack_into(pb)
        };
        fixed_order_gemm(isa, a, b, dst, dims);
    });
}

/// Products below this many multiply-adds run on one thread: splitting them costs more than
/// it saves. Measured on SAC (`imitate bench --item sac`, Intel Xeon, 2 cores): `gemm` on two
/// threads for every 256 x 256 x 256 product was slower than on one (148-165 against 191-194
/// env steps/s on HalfCheetah-v5), so the networks' products stay on one thread and SAC splits
/// its twin Q-networks between the threads instead.
const PARALLEL_MIN_FMAS: usize = 1 << 26;

fn native(threads: usize, dst: &mut [f32], a: View, b: View) {
    let (m, k, n) = (a.rows, a.cols, b.cols);
    let last = |v: &View| (v.rows - 1) * v.row_stride + (v.cols - 1) * v.col_stride;
    assert!(
        last(&a) < a.data.len() && last(&b) < b.data.len(),
        "product views"
    );
    let parallelism = if threads > 1 && m * n * k >= PARALLEL_MIN_FMAS {
        gemm::Parallelism::Rayon(threads)
    } else {
        gemm::Parallelism::None
    };
    // SAFETY: the views' last elements are inside their slices (checked above), `dst` holds
    // `m * n` elements row-major, and no view aliases `dst` (it is borrowed mutably).
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            n as isize,
            false,
            a.data.as_ptr(),
            a.col_stride as isize,
            a.row_stride as isize,
            b.data.as_ptr(),
            b.col_stride as isize,
            b.row_stride as isize,
            0.0,
            1.0,
            false,
            false,
            false,
            parallelism,
        );
    }
}
