//! Imitation learning: expert demonstrations, behaviour cloning, DAgger, GAIL, AIRL, DAC and SQIL
//! on SAC, and the registry of named methods ([`Method`]).

pub mod adversarial;
pub mod airl;
pub mod attention_discriminator;
pub mod bc;
pub mod dac;
pub mod dac_config;
pub mod dagger;
pub mod demos;
pub mod discriminator;
pub mod gail;
pub mod gail_config;
pub mod learned_reward;
pub mod method;
pub mod replay;
pub mod residual_state_norm;
pub mod sqil;
pub mod tuned;
pub mod windows;

pub use demos::{DemoMeta, Demonstrations};
pub use method::Method;
