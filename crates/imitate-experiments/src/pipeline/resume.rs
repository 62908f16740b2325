//! What a resumed run may change: the settings of its final evaluation and of its bookkeeping,
//! which change nothing of its training. Everything else comes from the run's `config.json`.

/// Settings given at `--resume`, each replacing the saved value (and recorded in `config.json`);
/// `None` keeps the saved one.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ResumeOverrides {
    /// Episodes of the final evaluation (`--eval-episodes`).
    pub eval_episodes: Option<usize>,
    /// Iterations between checkpoints (`--checkpoint-every`): a resumed run continues exactly
    /// as if it had not stopped, whatever its checkpoints.
    pub checkpoint_every: Option<u64>,
}

impl ResumeOverrides {
    /// Replaces the saved `eval_episodes` and `checkpoint_every` by those given.
    pub fn apply(&self, eval_episodes: &mut usize, checkpoint_every: &mut u64) {
        *eval_episodes = self.eval_episodes.unwrap_or(*eval_episodes);
        *checkpoint_every = self.checkpoint_every.unwrap_or(*checkpoint_every);
    }
}
