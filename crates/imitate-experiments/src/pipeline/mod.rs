//! The jobs a user runs, each end to end: train an expert ([`expert`]), record demonstrations
//! ([`demos`]), train an imitation method ([`imitation`], DAgger in [`dagger`]), evaluate
//! ([`evaluate`]), and the whole CartPole pipeline ([`quickstart`]); and the [`warnings`] about
//! setups that cannot give a useful result. The CLI is a thin layer over these.

pub mod dagger;
pub mod demos;
pub mod evaluate;
pub mod expert;
pub mod imitation;
pub mod quickstart;
pub mod resume;
pub mod warnings;

pub use demos::{load_demos_for, record_demos};
pub use evaluate::{evaluate_policy, EvalReport};
pub use expert::{resume_expert, train_expert, ExpertConfig, RewardSource, EXPERT_STEPS};
pub use imitation::{
    resume_imitation, train_imitation, NewBudget, TrainConfig, ATTENTION_FILE, CHECKPOINT_EVERY,
    EVAL_EPISODES, IMITATION_STEPS,
};
pub use quickstart::{run_pipeline, PipelineConfig, PipelineSummary};
pub use resume::ResumeOverrides;

use crate::run;
use crate::Result;
use imitate::eval::{self, EvalSummary};
use imitate::policy::{Actor, PolicyMeta};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What a job reports while it runs (for progress bars).
#[derive(Debug, Clone, Copy)]
pub struct Tick {
    /// Work done (environment steps, or epochs for BC).
    pub done: u64,
    /// Work planned.
    pub total: u64,
    /// Latest mean training return, or BC's validation loss.
    pub latest: Option<f64>,
}

/// A progress sink.
pub type OnTick<'a> = &'a mut dyn FnMut(Tick);

/// How to open the output directory.
#[derive(Debug, Clone, Copy, Default)]
pub struct OutputMode {
    /// Overwrite a run that is there.
    pub force: bool,
    /// Continue the run that is there from its checkpoint.
    pub resume: bool,
}

/// Seed offset of evaluations made at the end of training, so they never reuse training seeds.
pub const FINAL_EVAL_SEED: u64 = 10_000;

/// What a training job produced.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrainOutcome {
    /// Run directory.
    pub dir: PathBuf,
    /// Environment steps used.
    pub env_steps: u64,
    /// Wall-clock seconds of training.
    pub wall_seconds: f64,
    /// Final evaluation.
    pub eval: EvalSummary,
}

pub(crate) fn env_steps_tick(on_tick: OnTick<'_>) -> impl FnMut(&run::Progress<'_>) + '_ {
    move |p| {
        on_tick(Tick {
            done: p.env_steps,
            total: p.total_steps,
            latest: p.row.get("ep_return_mean").filter(|v| v.is_finite()),
        })
    }
}

/// Saves a trained `actor` in `out` with `meta`, evaluates it on its final seeds, saves it again
/// with its evaluation added and says what the job produced. The policy is saved before the
/// evaluation runs, so an evaluation that fails never loses a trained policy.
pub(crate) fn finish(
    actor: &Actor,
    mut meta: PolicyMeta,
    eval_episodes: usize,
    out: &Path,
) -> Result<TrainOutcome> {
    actor.save(out, &meta)?;
    let summary = eval::evaluate(actor, &meta.env_id, eval_episodes, FINAL_EVAL_SEED, true)?;
    meta.eval_return = Some(summary.mean_return);
    meta.expert_return = meta.expert_return.or(Some(summary.mean_return));
    actor.save(out, &meta)?;
    Ok(TrainOutcome {
        dir: out.to_path_buf(),
        env_steps: meta.env_steps,
        wall_seconds: meta.wall_seconds,
        eval: summary,
    })
}
