//! `imitate pipeline`: expert, demonstrations, BC, GAIL, evaluation and a plot on one task.

use super::evaluate::RANDOM_EPISODES;
use super::{
    evaluate_policy, record_demos, train_expert, train_imitation, EvalReport, ExpertConfig, OnTick,
    OutputMode, TrainConfig,
};
use crate::run;
use crate::{Error, Result};
use imitate::imitation::Method;
use imitate::rl::PpoConfig;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Settings of the whole pipeline (`imitate pipeline`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PipelineConfig {
    /// Gymnasium id.
    pub env_id: String,
    /// Seed of the expert, the demonstrations and the learners.
    pub seed: u64,
    /// PPO steps for the expert.
    pub expert_steps: u64,
    /// Expert episodes recorded.
    pub demo_episodes: usize,
    /// GAIL's environment-step budget.
    pub gail_steps: u64,
    /// Evaluation episodes per policy.
    pub eval_episodes: usize,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        Self {
            env_id: "CartPole-v1".into(),
            seed: 0,
            expert_steps: super::EXPERT_STEPS,
            demo_episodes: 50,
            gail_steps: super::IMITATION_STEPS,
            eval_episodes: 100,
        }
    }
}

/// What the pipeline produced, also written to `OUT/summary.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PipelineSummary {
    /// The settings.
    pub config: PipelineConfig,
    /// Evaluation of the expert, BC and GAIL, in that order.
    pub results: Vec<EvalReport>,
    /// Wall-clock seconds of each stage: expert, demos, bc, gail, eval.
    pub stage_seconds: Vec<(String, f64)>,
    /// The learning-curve plot.
    pub plot: PathBuf,
}

/// Runs expert -> demonstrations -> BC -> GAIL -> evaluation -> plot in `out`.
/// `on_stage` is told each stage's name before it starts.
pub fn run_pipeline(
    config: &PipelineConfig,
    out: &Path,
    force: bool,
    on_stage: &mut dyn FnMut(&str),
    on_tick: OnTick<'_>,
) -> Result<PipelineSummary> {
    let mode = OutputMode {
        force,
        resume: false,
    };
    if out.join("summary.json").exists() && !force {
        return Err(Error::RunExists(out.to_path_buf()));
    }
    let mut stages = Vec::new();
    let mut stage = |label: &str, name: &str, job: &mut dyn FnMut() -> Result<()>| {
        on_stage(label);
        let t = Instant::now();
        job()?;
        stages.push((name.to_string(), t.elapsed().as_secs_f64()));
        Result::Ok(())
    };
    let (expert_dir, demos_path) = (out.join("expert"), out.join("demos.npz"));
    let (bc_dir, gail_dir) = (out.join("bc"), out.join("gail"));
    let expert = ExpertConfig::ppo(
        &config.env_id,
        config.seed,
        config.expert_steps,
        PpoConfig::default(),
    );
    stage("expert (PPO)", "expert", &mut || {
        train_expert(expert.clone(), &expert_dir, mode, &mut *on_tick).map(drop)
    })?;
    stage("demonstrations", "demos", &mut || {
        let (n, seed) = (config.demo_episodes, config.seed);
        record_demos(&expert_dir, n, seed, false, &demos_path, force).map(drop)
    })?;
    let bc = learner_config(config, &demos_path, Method::Bc);
    stage("behaviour cloning", "bc", &mut || {
        train_imitation(bc.clone(), &bc_dir, mode, &mut *on_tick).map(drop)
    })?;
    let gail = learner_config(config, &demos_path, Method::Gail);
    stage("GAIL", "gail", &mut || {
        train_imitation(gail.clone(), &gail_dir, mode, &mut *on_tick).map(drop)
    })?;
    let mut results = Vec::new();
    stage("evaluation", "eval", &mut || {
        results = [&expert_dir, &bc_dir, &gail_dir]
            .iter()
            .map(|d| {
                evaluate_policy(
                    d,
                    config.eval_episodes,
                    1,
                    true,
                    None,
                    RANDOM_EPISODES.min as usize,
                )
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(())
    })?;
    let plot = out.join("learning_curves.png");
    plot_learning_curves(config, &plot, &gail_dir, &results)?;
    let summary = PipelineSummary {
        config: config.clone(),
        results,
        stage_seconds: stages,
        plot,
    };
    imitate::io::write_json_atomic(&out.join("summary.json"), &summary)?;
    Ok(summary)
}

/// The pipeline's run of `method` (BC or GAIL, the registry's configurations).
fn learner_config(config: &PipelineConfig, demos: &Path, method: Method) -> TrainConfig {
    TrainConfig {
        method,
        env_id: config.env_id.clone(),
        demos: demos.to_path_buf(),
        seed: config.seed,
        total_steps: config.gail_steps,
        eval_episodes: config.eval_episodes,
        checkpoint_every: 50,
        bc: method.bc_config(),
        gail: method.gail_config(PpoConfig::default()),
        divergence: Default::default(),
        dagger: None,
        dac: None,
        sqil: None,
        expert: None,
        imitate_version: imitate::VERSION.into(),
    }
}

/// GAIL's training curve against the expert's, BC's and the random policy's returns.
fn plot_learning_curves(
    config: &PipelineConfig,
    plot: &Path,
    gail_dir: &Path,
    results: &[EvalReport],
) -> Result<()> {
    let curve = run::read_curve(&gail_dir.join(run::METRICS), "ep_return_mean")?;
    let (expert, bc, gail) = (&results[0], &results[1], &results[2]);
    crate::plot::learning_curves(
        plot,
        &format!(
            "{}: GAIL from {} expert episodes",
            config.env_id, config.demo_episodes
        ),
        "environment steps",
        "mean episode return (training, last 20 episodes)",
        &[crate::plot::Series {
            label: format!("GAIL (final eval {:.1})", gail.mean_return),
            points: curve,
        }],
        &[
            ("expert".into(), expert.expert_return),
            ("BC".into(), bc.mean_return),
            ("random".into(), expert.random_return),
        ],
    )
}
