//! The checkpoint of the adversarial base: everything an exact resume needs.

use super::{Adversarial, Generator};
use crate::checkpoint::{Checkpoint, Restore};
use crate::imitation::residual_state_norm::NormStats;
use crate::Result;

impl<G: Generator> Adversarial<G> {
    /// The discriminator, its optimiser, the replay buffer with its windows, the running
    /// episodes' histories and the normalization statistics, with the generator's checkpoint
    /// nested under `ppo` (its key since the first GAIL checkpoints).
    pub(super) fn save_state(&self) -> Result<Checkpoint> {
        let mut ck = Checkpoint::new();
        ck.nest("ppo", self.generator.checkpoint()?);
        ck.put("disc", &self.disc)?;
        ck.put("disc_opt", &self.disc_opt)?;
        ck.put("replay", &self.replay)?;
        ck.set("history", &self.history)?;
        ck.set("norm", &self.norm)?;
        Ok(ck)
    }

    /// Restores what [`Adversarial::save_state`] wrote, checking it fits the configuration.
    pub(super) fn load_state(&mut self, ck: &Restore<'_>) -> Result<()> {
        self.generator.restore(&ck.nested("ppo")?)?;
        ck.take("disc", &mut self.disc)?;
        ck.take("disc_opt", &mut self.disc_opt)?;
        ck.take("replay", &mut self.replay)?;
        self.history = ck.parse("history")?;
        if self.history.k() != self.disc.history() {
            return Err(
                ck.bad("checkpoint field `history`: window length differs from the configuration")
            );
        }
        let norm: Option<NormStats> = ck.parse("norm")?;
        match norm {
            Some(s) if self.config.state_norm.enabled() => {
                let d = self.generator.obs_dim();
                if s.center.len() != d {
                    return Err(ck.bad(format!(
                        "checkpoint field `norm`: statistics for {} features, the environment's \
                         observations have {d}",
                        s.center.len()
                    )));
                }
                self.apply_normalization(s)
            }
            None if !self.config.state_norm.enabled() => Ok(()),
            _ => {
                Err(ck.bad("checkpoint field `norm` does not match the configuration's state_norm"))
            }
        }
    }
}
