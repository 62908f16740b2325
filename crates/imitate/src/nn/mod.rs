//! Small neural-network building blocks on candle: seeded parameters, linear layers and MLPs on
//! a chosen kernel path, Adam.

pub(crate) mod adam;
pub mod engine;
mod input;
pub mod kernels;
mod linear;
mod matmul;
mod mlp;
mod params;
mod tanh;

pub use adam::{Adam, AdamConfig, StepStats};
pub use input::InputTransform;
pub use kernels::{kernel_path, set_kernel_path, with_kernel_path, ComputeInfo, KernelPath};
pub use linear::Linear;
pub use matmul::{fixed_order_gemm, matmul, FixedOrderIsa};
pub use mlp::{check_hidden, linear, Activation, Mlp, MlpSpec, HIDDEN_LAYERS, LAYER_WIDTH};
pub use params::ParamStore;
pub use tanh::{tanh, tanh_f32};

use candle_core::{Device, Tensor};

/// All networks run on the CPU; candle's per-op overhead is amortised by batching.
pub fn device() -> Device {
    Device::Cpu
}

/// `softplus(x) = log(1 + exp(x))`, computed stably as `max(x, 0) + log(1 + exp(-|x|))`.
pub fn softplus(x: &Tensor) -> crate::Result<Tensor> {
    Ok((x.relu()? + (x.abs()?.neg()?.exp()? + 1.0)?.log()?)?)
}
