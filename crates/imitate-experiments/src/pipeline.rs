//! The jobs a user runs, each end to end: train an expert, record demonstrations, train BC or
//! GAIL, evaluate, and the whole CartPole pipeline. The CLI is a thin layer over these.

use crate::run::{self, RunDir};
use crate::{Error, Result};
use imitate::eval::{self, EvalSummary};
use imitate::imitation::bc::{train_bc, BcConfig, BcReport};
use imitate::imitation::gail::{Gail, GailConfig};
use imitate::imitation::{Demonstrations, Method};
use imitate::policy::{Actor, PolicyMeta};
use imitate::rl::{Ppo, PpoConfig, Sac, SacConfig};
use imitate::trainer::{Row, Trainer};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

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

/// The resolved configuration of `imitate expert`, saved as the run's `config.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExpertConfig {
    /// Gymnasium id.
    pub env_id: String,
    /// Seed of everything random.
    pub seed: u64,
    /// Environment-step budget.
    pub total_steps: u64,
    /// Episodes of the final evaluation (greedy actions, seeds `10_000 + k`).
    pub eval_episodes: usize,
    /// Iterations between checkpoints.
    pub checkpoint_every: u64,
    /// The learner when it is PPO (exactly one of `ppo` and `sac` is set).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ppo: Option<PpoConfig>,
    /// The learner when it is SAC.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sac: Option<SacConfig>,
    /// Version of `imitate` that ran it.
    pub imitate_version: String,
}

impl ExpertConfig {
    /// A PPO expert's configuration, with 50 evaluation episodes and a checkpoint every 50
    /// iterations.
    pub fn ppo(env_id: &str, seed: u64, total_steps: u64, ppo: PpoConfig) -> Self {
        Self {
            env_id: env_id.into(),
            seed,
            total_steps,
            eval_episodes: 50,
            checkpoint_every: 50,
            ppo: Some(ppo),
            sac: None,
            imitate_version: imitate::VERSION.into(),
        }
    }

    /// A SAC expert's configuration, as [`ExpertConfig::ppo`].
    pub fn sac(env_id: &str, seed: u64, total_steps: u64, sac: SacConfig) -> Self {
        Self {
            ppo: None,
            sac: Some(sac),
            ..Self::ppo(env_id, seed, total_steps, PpoConfig::default())
        }
    }

    /// The learner's name, `ppo` or `sac`.
    pub fn algo(&self) -> &'static str {
        if self.sac.is_some() {
            "sac"
        } else {
            "ppo"
        }
    }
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

fn env_steps_tick(on_tick: OnTick<'_>) -> impl FnMut(&run::Progress<'_>) + '_ {
    move |p| {
        on_tick(Tick {
            done: p.env_steps,
            total: p.total_steps,
            latest: p.row.get("ep_return_mean").filter(|v| v.is_finite()),
        })
    }
}

/// Trains an expert (PPO or SAC) on the environment's reward and saves it (with its
/// evaluation) in `out`. With `mode.resume`, the run in `out` continues with its saved
/// configuration; `config.total_steps`, unless 0, becomes its budget (SAC's training does not
/// depend on the budget, so a run resumed to `N` steps equals one run straight to `N`; PPO's
/// learning-rate annealing follows the new budget from then on).
pub fn train_expert(
    config: ExpertConfig,
    out: &Path,
    mode: OutputMode,
    on_tick: OnTick<'_>,
) -> Result<TrainOutcome> {
    // Resuming keeps the saved configuration; a non-zero budget replaces the saved one (more
    // trains on; no more than is done ends the run at its checkpoint, policy and evaluation).
    let resumed = if mode.resume {
        Some(RunDir::open(out, false, true)?)
    } else {
        None
    };
    let config = if let Some(run) = &resumed {
        let mut saved: ExpertConfig = run.read_config()?;
        if config.total_steps > 0 {
            saved.total_steps = config.total_steps;
        }
        saved
    } else {
        config
    };
    let (preset, what) = match (&config.ppo, &config.sac) {
        (Some(p), None) => (p.preset.name().to_string(), "ppo"),
        (None, Some(s)) => (s.preset.clone(), "sac"),
        _ => {
            return Err(Error::Config(format!(
                "{}: an expert configuration names exactly one learner, `ppo` or `sac`",
                out.join(run::CONFIG).display()
            )))
        }
    };
    // The learner first: a configuration it refuses leaves no run directory behind.
    enum Learner {
        Ppo(Box<Ppo>),
        Sac(Box<Sac>),
    }
    let mut learner = match (&config.ppo, &config.sac) {
        (Some(p), _) => Learner::Ppo(Box::new(Ppo::new(
            &config.env_id,
            p.clone(),
            config.seed,
            config.total_steps,
        )?)),
        (None, s) => Learner::Sac(Box::new(Sac::new(
            &config.env_id,
            s.clone().unwrap_or_default(),
            config.seed,
        )?)),
    };
    let run = match resumed {
        Some(run) => run,
        None => RunDir::open(out, mode.force, false)?,
    };
    run.write_config(&config)?;
    let trainer: &mut dyn Trainer = match &mut learner {
        Learner::Ppo(p) => p.as_mut(),
        Learner::Sac(s) => s.as_mut(),
    };
    let (_, wall) = run::train(
        trainer,
        &run,
        config.total_steps,
        config.checkpoint_every,
        mode.resume,
        &mut env_steps_tick(on_tick),
    )?;
    let (actor, env_steps) = match learner {
        Learner::Ppo(p) => {
            let steps = p.env_steps();
            (p.into_actor(), steps)
        }
        Learner::Sac(s) => (s.actor, s.env_steps),
    };
    let summary = eval::evaluate(
        &actor,
        &config.env_id,
        config.eval_episodes,
        FINAL_EVAL_SEED,
        true,
    )?;
    let meta = PolicyMeta {
        env_id: config.env_id.clone(),
        spec: actor.spec.clone(),
        algo: what.into(),
        preset: Some(preset),
        seed: config.seed,
        env_steps,
        wall_seconds: wall,
        expert_return: Some(summary.mean_return),
        eval_return: Some(summary.mean_return),
        imitate_version: imitate::VERSION.into(),
        source: Some(out.to_path_buf()),
    };
    actor.save(out, &meta)?;
    Ok(TrainOutcome {
        dir: out.to_path_buf(),
        env_steps,
        wall_seconds: wall,
        eval: summary,
    })
}

/// Records `episodes` episodes of the policy in `expert` (greedy unless `stochastic`),
/// episode `k` seeded with `seed + k`, and writes them to `out` (refusing to overwrite unless
/// `force`).
pub fn record_demos(
    expert: &Path,
    episodes: usize,
    seed: u64,
    stochastic: bool,
    out: &Path,
    force: bool,
) -> Result<Demonstrations> {
    if out.exists() && !force {
        return Err(Error::Config(format!(
            "{} already exists; pass --force to overwrite it",
            out.display()
        )));
    }
    let (actor, meta) = Actor::load(expert)?;
    let mut rng = rand::SeedableRng::seed_from_u64(seed ^ 0xde40);
    let eps = eval::run_episodes(&meta.env_id, episodes, seed, true, &mut |obs| {
        let r = if stochastic { Some(&mut rng) } else { None };
        Ok(actor.act(obs, r)?.0)
    })?;
    let demos = Demonstrations::from_episodes(
        &eps,
        &meta.env_id,
        actor.spec.obs_dim,
        actor.spec.action_space.clone(),
        seed,
        !stochastic,
        Some(expert.to_path_buf()),
    );
    demos.save(out)?;
    Ok(demos)
}

/// The resolved configuration of `imitate train`, saved as the run's `config.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// The method, by its registry name (files written before the registry say `algo`, with
    /// `bc` or `gail`).
    #[serde(alias = "algo")]
    pub method: Method,
    /// Gymnasium id.
    pub env_id: String,
    /// Demonstrations file.
    pub demos: PathBuf,
    /// Seed of everything random.
    pub seed: u64,
    /// Environment-step budget (BC uses none).
    pub total_steps: u64,
    /// Episodes of the final evaluation.
    pub eval_episodes: usize,
    /// Iterations between checkpoints.
    pub checkpoint_every: u64,
    /// BC's hyperparameters, for `method = bc`.
    pub bc: Option<BcConfig>,
    /// The adversarial methods' hyperparameters, for every other method.
    pub gail: Option<GailConfig>,
    /// Version of `imitate` that ran it.
    pub imitate_version: String,
}

impl TrainConfig {
    /// Refuses a configuration for another kind of method: `gail` with `method = bc`, or `bc`
    /// with an adversarial method.
    pub fn check(&self) -> Result<()> {
        let (method, ok) = match self.method.is_adversarial() {
            true => (self.method, self.bc.is_none()),
            false => (self.method, self.gail.is_none()),
        };
        if ok {
            return Ok(());
        }
        let takes = if method.is_adversarial() {
            "gail"
        } else {
            "bc"
        };
        Err(Error::Config(format!(
            "method `{method}` takes a `{takes}` configuration only"
        )))
    }

    /// The adversarial configuration: `gail`, or the method's own (with the default PPO
    /// learner) where it is missing.
    pub fn adversarial(&self) -> Result<GailConfig> {
        self.check()?;
        let method = self.method;
        self.gail
            .clone()
            .or_else(|| method.gail_config(PpoConfig::default()))
            .ok_or_else(|| Error::Config(format!("method `{method}` is not adversarial")))
    }
}

/// Loads demonstrations for `env_id` and checks them against the environment's spaces.
pub fn load_demos_for(path: &Path, env_id: &str) -> Result<Demonstrations> {
    let env = imitate_envs::make(env_id)?;
    let demos = Demonstrations::load(path, Some(env_id))?;
    demos.check_env(env.observation_space().flat_dim(), env.action_space(), path)?;
    Ok(demos)
}

/// Trains BC or GAIL on demonstrations and saves the policy (with its evaluation) in `out`.
pub fn train_imitation(
    config: TrainConfig,
    out: &Path,
    mode: OutputMode,
    on_tick: OnTick<'_>,
) -> Result<TrainOutcome> {
    // Validate everything before touching the output directory.
    config.check()?;
    let demos = load_demos_for(&config.demos, &config.env_id)?;
    let run = RunDir::open(out, mode.force, mode.resume)?;
    let config = if mode.resume {
        run.read_config()?
    } else {
        config
    };
    run.write_config(&config)?;
    let expert_return = demos.meta.expert_return;
    let start = Instant::now();
    let (actor, env_steps, wall) = match config.method {
        Method::Bc => {
            let bc = config.bc.clone().unwrap_or_default();
            let max = bc.max_epochs as u64;
            let (actor, report): (Actor, BcReport) =
                train_bc(&demos, &bc, config.seed, &mut |row: &Row| {
                    run.append_metrics(row)?;
                    on_tick(Tick {
                        done: row.get("epoch").unwrap_or(0.0) as u64,
                        total: max,
                        latest: row.get("val_loss"),
                    });
                    Ok(())
                })?;
            imitate::io::write_json_atomic(&out.join("bc_report.json"), &report)?;
            (actor, 0, start.elapsed().as_secs_f64())
        }
        _ => {
            let gail_cfg = config.adversarial()?;
            let mut gail = Gail::new(
                &config.env_id,
                &demos,
                gail_cfg,
                config.seed,
                config.total_steps,
            )?;
            let (_, wall) = run::train(
                &mut gail,
                &run,
                config.total_steps,
                config.checkpoint_every,
                mode.resume,
                &mut env_steps_tick(on_tick),
            )?;
            let steps = gail.env_steps();
            if let Some(w) = gail.disc.attention_weights(&gail.expert_batch(256))? {
                save_attention(
                    &out.join(ATTENTION_FILE),
                    &w,
                    &gail.expert_batch(256).hist_len,
                )?;
            }
            (gail.generator.into_actor(), steps, wall)
        }
    };
    let summary = eval::evaluate(
        &actor,
        &config.env_id,
        config.eval_episodes,
        FINAL_EVAL_SEED,
        true,
    )?;
    let meta = PolicyMeta {
        env_id: config.env_id.clone(),
        spec: actor.spec.clone(),
        algo: config.method.name().into(),
        preset: config.gail.as_ref().map(|g| g.ppo.preset.name().into()),
        seed: config.seed,
        env_steps,
        wall_seconds: wall,
        expert_return: Some(expert_return),
        eval_return: Some(summary.mean_return),
        imitate_version: imitate::VERSION.into(),
        source: Some(config.demos.clone()),
    };
    actor.save(out, &meta)?;
    Ok(TrainOutcome {
        dir: out.to_path_buf(),
        env_steps,
        wall_seconds: wall,
        eval: summary,
    })
}

/// Where a GAIL run with the attention discriminator writes its attention weights.
pub const ATTENTION_FILE: &str = "attention_weights.npz";

/// Writes attention weights `(B, K)` (oldest slot first) and each window's real length, for the
/// first `B` expert pairs, as an `.npz`: arrays `weights` (float32) and `hist_len` (int64).
fn save_attention(path: &Path, weights: &[Vec<f32>], hist_len: &[usize]) -> Result<()> {
    let err = |e: &dyn std::fmt::Display| Error::bad_file(path, format!("cannot write: {e}"));
    let (b, k) = (weights.len(), weights.first().map_or(0, |r| r.len()));
    let flat: Vec<f32> = weights.iter().flatten().copied().collect();
    let w = ndarray::Array2::from_shape_vec((b, k), flat).map_err(|e| err(&e))?;
    let lens = ndarray::Array1::from(hist_len.iter().map(|&l| l as i64).collect::<Vec<_>>());
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut z = ndarray_npy::NpzWriter::new(&mut buf);
        z.add_array("weights", &w).map_err(|e| err(&e))?;
        z.add_array("hist_len", &lens).map_err(|e| err(&e))?;
        z.finish().map_err(|e| err(&e))?;
    }
    imitate::io::write_atomic(path, &buf.into_inner())
}

/// The answer of `imitate eval --json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EvalReport {
    /// Gymnasium id.
    pub env: String,
    /// Episodes run.
    pub episodes: usize,
    /// Seed of the first episode.
    pub seed: u64,
    /// Whether actions were greedy.
    pub deterministic: bool,
    /// Mean return.
    pub mean_return: f64,
    /// Standard deviation of returns.
    pub std_return: f64,
    /// Mean episode length.
    pub mean_length: f64,
    /// The expert's return (from the demonstrations' metadata, via the policy's).
    pub expert_return: f64,
    /// The uniform random policy's mean return.
    pub random_return: f64,
    /// Episodes behind `random_return`.
    pub random_episodes: usize,
    /// `(mean - random) / (expert - random)`.
    pub normalized_score: f64,
    /// The policy directory.
    pub policy: PathBuf,
    /// How the policy was trained.
    pub algo: String,
}

/// Evaluates the policy in `dir` and scales its score (expert = 1, random = 0). The expert's
/// return is `expert_return` if given, else the policy's metadata (the demonstrations' figure).
pub fn evaluate_policy(
    dir: &Path,
    episodes: usize,
    seed: u64,
    deterministic: bool,
    expert_return: Option<f64>,
    random_episodes: usize,
) -> Result<EvalReport> {
    let (actor, meta) = Actor::load(dir)?;
    let expert_return = expert_return.or(meta.expert_return).ok_or_else(|| {
        Error::bad_file(
            dir.join(imitate::policy::POLICY_META),
            "field `expert_return` is empty; pass --expert-return",
        )
    })?;
    let s = eval::evaluate(&actor, &meta.env_id, episodes, seed, deterministic)?;
    let random = eval::random_baseline(
        &meta.env_id,
        random_episodes.max(100),
        seed,
        &eval::cache_dir(),
    )?;
    Ok(EvalReport {
        env: meta.env_id.clone(),
        episodes,
        seed,
        deterministic,
        mean_return: s.mean_return,
        std_return: s.std_return,
        mean_length: s.mean_length,
        expert_return,
        random_return: random.mean_return,
        random_episodes: random.episodes,
        normalized_score: eval::normalized_score(s.mean_return, expert_return, random.mean_return),
        policy: dir.to_path_buf(),
        algo: meta.algo,
    })
}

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
            expert_steps: 150_000,
            demo_episodes: 50,
            gail_steps: 200_000,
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
    let timed = |name: &str, stages: &mut Vec<(String, f64)>, t: Instant| {
        stages.push((name.to_string(), t.elapsed().as_secs_f64()));
    };
    let (expert_dir, demos_path) = (out.join("expert"), out.join("demos.npz"));
    let (bc_dir, gail_dir) = (out.join("bc"), out.join("gail"));

    on_stage("expert (PPO)");
    let t = Instant::now();
    let expert_cfg = ExpertConfig::ppo(
        &config.env_id,
        config.seed,
        config.expert_steps,
        PpoConfig::default(),
    );
    train_expert(expert_cfg, &expert_dir, mode, &mut *on_tick)?;
    timed("expert", &mut stages, t);

    on_stage("demonstrations");
    let t = Instant::now();
    record_demos(
        &expert_dir,
        config.demo_episodes,
        config.seed,
        false,
        &demos_path,
        force,
    )?;
    timed("demos", &mut stages, t);

    let base = TrainConfig {
        method: Method::Bc,
        env_id: config.env_id.clone(),
        demos: demos_path.clone(),
        seed: config.seed,
        total_steps: config.gail_steps,
        eval_episodes: config.eval_episodes,
        checkpoint_every: 50,
        bc: Method::Bc.bc_config(),
        gail: None,
        imitate_version: imitate::VERSION.into(),
    };
    on_stage("behaviour cloning");
    let t = Instant::now();
    train_imitation(base.clone(), &bc_dir, mode, &mut *on_tick)?;
    timed("bc", &mut stages, t);

    on_stage("GAIL");
    let t = Instant::now();
    let gail_cfg = TrainConfig {
        method: Method::Gail,
        bc: None,
        gail: Method::Gail.gail_config(PpoConfig::default()),
        ..base
    };
    train_imitation(gail_cfg, &gail_dir, mode, &mut *on_tick)?;
    timed("gail", &mut stages, t);

    on_stage("evaluation");
    let t = Instant::now();
    let results = [&expert_dir, &bc_dir, &gail_dir]
        .iter()
        .map(|d| evaluate_policy(d, config.eval_episodes, 1, true, None, 100))
        .collect::<Result<Vec<_>>>()?;
    timed("eval", &mut stages, t);

    let plot = out.join("learning_curves.png");
    let curve = run::read_curve(&gail_dir.join(run::METRICS), "ep_return_mean")?;
    let (expert, bc, gail) = (&results[0], &results[1], &results[2]);
    crate::plot::learning_curves(
        &plot,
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
    )?;
    let summary = PipelineSummary {
        config: config.clone(),
        results,
        stage_seconds: stages,
        plot,
    };
    imitate::io::write_json_atomic(&out.join("summary.json"), &summary)?;
    Ok(summary)
}
