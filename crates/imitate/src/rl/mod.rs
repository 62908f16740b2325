//! Reinforcement learning: rollouts, generalised advantage estimation, PPO, and SAC with its
//! replay buffer.

mod gae;
pub mod ppo;
mod recent;
pub mod replay_buffer;
mod rollout;
pub mod running_norm;
pub mod sac;

pub use gae::gae;
pub use ppo::{Ppo, PpoConfig, PpoPreset, UpdateStats};
pub use recent::RecentEpisodes;
pub use replay_buffer::{Batch, ReplayBuffer};
pub use rollout::Rollout;
pub use running_norm::RunningMeanStd;
pub use sac::{Sac, SacConfig};
