//! What an imitation method changes in SAC's learning (DAC, SQIL: [`crate::imitation::dac`],
//! [`crate::imitation::sqil`]): the rewards of every sampled minibatch, recomputed just before
//! its gradient step, and work on the replay buffer between environment steps.

use crate::rl::{Batch, ReplayBuffer};
use crate::trainer::Row;
use crate::Result;
use rand_chacha::ChaCha8Rng;

/// Called by [`super::Sac::iterate_with`] once learning has started.
pub trait LearnHook {
    /// After each environment step, before its gradient step: may learn from the replay
    /// buffer (DAC's discriminator), drawing from SAC's generator.
    fn before_step(&mut self, replay: &ReplayBuffer, rng: &mut ChaCha8Rng) -> Result<()>;
    /// Rewrites the sampled minibatch before SAC learns from it: its rewards (and, for SQIL,
    /// some of its rows). `batch.dones` is 1 where the transition ended its episode in a
    /// terminal state.
    fn relabel(&mut self, batch: &mut Batch, rng: &mut ChaCha8Rng) -> Result<()>;
    /// Appends the iteration's columns to `row` and starts the next iteration's sums.
    fn finish_row(&mut self, row: &mut Row);
}

/// SAC on the environment's own rewards: changes nothing.
pub struct TrueReward;

impl LearnHook for TrueReward {
    fn before_step(&mut self, _: &ReplayBuffer, _: &mut ChaCha8Rng) -> Result<()> {
        Ok(())
    }
    fn relabel(&mut self, _: &mut Batch, _: &mut ChaCha8Rng) -> Result<()> {
        Ok(())
    }
    fn finish_row(&mut self, _: &mut Row) {}
}
