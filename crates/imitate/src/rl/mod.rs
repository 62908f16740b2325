//! Reinforcement learning: rollouts, generalised advantage estimation, PPO.

mod gae;
pub mod ppo;
mod rollout;

pub use gae::gae;
pub use ppo::{Ppo, PpoConfig, UpdateStats};
pub use rollout::Rollout;
