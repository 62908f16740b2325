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
pub use replay_buffer::ReplayBuffer;
pub use rollout::Rollout;
pub use running_norm::RunningMeanStd;
pub use sac::{Sac, SacConfig};

/// Restores a learner's environments from checkpoint field `venv`. Environments that cannot
/// snapshot their state are reset with seeds derived from `env_steps` (not from the restored
/// generator, so exact restorations stay exact), with a warning that the run will not match an
/// uninterrupted one exactly.
pub(crate) fn restore_venv(
    venv: &mut imitate_envs::VecEnv,
    state: &crate::trainer::StateReader<'_>,
    env_steps: u64,
    file: &std::path::Path,
) -> crate::Result<()> {
    let fallback = env_steps.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    let exact = venv
        .load_state(state.field("venv")?, fallback)
        .map_err(|e| crate::Error::bad_file(file, format!("checkpoint field `venv`: {e}")))?;
    if !exact {
        tracing::warn!(
            "{}: {} cannot snapshot its state; its episodes were restarted on resume, so this \
             run will not match an uninterrupted one exactly",
            file.display(),
            venv.id()
        );
    }
    Ok(())
}
