//! Imitation learning: expert demonstrations, behaviour cloning and GAIL.

pub mod bc;
pub mod demos;
pub mod discriminator;
pub mod gail;
pub mod replay;

pub use demos::{DemoMeta, Demonstrations};
