//! Imitation learning: expert demonstrations, behaviour cloning and GAIL.

pub mod attention_discriminator;
pub mod bc;
pub mod demos;
pub mod discriminator;
pub mod gail;
pub mod replay;
pub mod residual_state_norm;

pub use demos::{DemoMeta, Demonstrations};
