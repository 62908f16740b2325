//! Small neural-network building blocks on candle: seeded parameters, MLPs, Adam.

mod adam;
mod input;
mod mlp;
mod params;

pub use adam::{Adam, AdamConfig, StepStats};
pub use input::InputTransform;
pub use mlp::{linear, Activation, Mlp, MlpSpec};
pub use params::ParamStore;

use candle_core::Device;

/// All networks run on the CPU; candle's per-op overhead is amortised by batching.
pub fn device() -> Device {
    Device::Cpu
}
