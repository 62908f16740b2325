//! `imitate train`: trains a method of the registry on demonstrations, resumably.

use super::{env_steps_tick, finish, load_demos_for, OnTick, OutputMode, Tick, TrainOutcome};
use crate::run::{self, RunDir};
use crate::{Error, Result};
use imitate::imitation::bc::{train_bc, BcConfig};
use imitate::imitation::dagger::DaggerConfig;
use imitate::imitation::gail::{Gail, GailConfig};
use imitate::imitation::{Demonstrations, Method};
use imitate::policy::{Actor, PolicyMeta};
use imitate::rl::PpoConfig;
use imitate::trainer::{Row, Trainer};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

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
    /// DAgger's hyperparameters, for `method = dagger`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dagger: Option<DaggerConfig>,
    /// The saved policy that labels DAgger's states (`--expert`), for `method = dagger`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expert: Option<PathBuf>,
    /// Version of `imitate` that ran it.
    pub imitate_version: String,
}

impl TrainConfig {
    /// Refuses a configuration for another kind of method: `gail` with `method = bc`, `bc`
    /// with an adversarial method, `dagger` with any but `dagger`.
    pub fn check(&self) -> Result<()> {
        let method = self.method;
        let (takes, ok) = match method {
            Method::Bc => ("bc", self.gail.is_none() && self.dagger.is_none()),
            Method::Dagger => ("dagger", self.bc.is_none() && self.gail.is_none()),
            _ => ("gail", self.bc.is_none() && self.dagger.is_none()),
        };
        if ok {
            return Ok(());
        }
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

/// Trains the method of `config` on its demonstrations and saves the policy (with its
/// evaluation) in `out`.
pub fn train_imitation(
    config: TrainConfig,
    out: &Path,
    mode: OutputMode,
    on_tick: OnTick<'_>,
) -> Result<TrainOutcome> {
    if config.method == Method::Dagger {
        return super::dagger::train_dagger(config, out, mode, on_tick);
    }
    // Validate everything before touching the output directory.
    config.check()?;
    let demos = load_demos_for(&config.demos, &config.env_id)?;
    let run = RunDir::open(out, mode.force, mode.resume)?;
    let config = match mode.resume {
        true => run.read_config()?,
        false => config,
    };
    run.write_config(&config)?;
    let (actor, env_steps, wall) = match config.method {
        Method::Bc => train_bc_run(&config, &demos, &run, on_tick)?,
        _ => train_adversarial_run(&config, &demos, &run, mode.resume, on_tick)?,
    };
    let meta = PolicyMeta {
        env_id: config.env_id.clone(),
        spec: actor.spec.clone(),
        algo: config.method.name().into(),
        preset: config.gail.as_ref().map(|g| g.ppo.preset.name().into()),
        seed: config.seed,
        env_steps,
        wall_seconds: wall,
        expert_return: Some(demos.meta.expert_return),
        eval_return: None,
        imitate_version: imitate::VERSION.into(),
        source: Some(config.demos.clone()),
    };
    finish(&actor, meta, config.eval_episodes, out)
}

/// Behaviour cloning into `run`: a metrics row per epoch and `bc_report.json`. Returns the
/// policy, the environment steps (none) and the wall time.
fn train_bc_run(
    config: &TrainConfig,
    demos: &Demonstrations,
    run: &RunDir,
    on_tick: OnTick<'_>,
) -> Result<(Actor, u64, f64)> {
    let start = Instant::now();
    let bc = config.bc.clone().unwrap_or_default();
    let max = bc.max_epochs as u64;
    let (actor, report) = train_bc(demos, &bc, config.seed, &mut |row: &Row| {
        run.append_metrics(row)?;
        on_tick(Tick {
            done: row.get("epoch").unwrap_or(0.0) as u64,
            total: max,
            latest: row.get("val_loss"),
        });
        Ok(())
    })?;
    imitate::io::write_json_atomic(&run.path().join("bc_report.json"), &report)?;
    Ok((actor, 0, start.elapsed().as_secs_f64()))
}

/// An adversarial method into `run` (resuming its checkpoint with `resume`), with the attention
/// weights of the first 256 expert pairs where the discriminator attends. Returns the policy,
/// the environment steps and the wall time.
fn train_adversarial_run(
    config: &TrainConfig,
    demos: &Demonstrations,
    run: &RunDir,
    resume: bool,
    on_tick: OnTick<'_>,
) -> Result<(Actor, u64, f64)> {
    let (env, seed, steps) = (&config.env_id, config.seed, config.total_steps);
    let mut gail = Gail::new(env, demos, config.adversarial()?, seed, steps)?;
    let (_, wall) = run::train(
        &mut gail,
        run,
        steps,
        config.checkpoint_every,
        resume,
        &mut env_steps_tick(on_tick),
    )?;
    let expert = gail.expert_batch(256);
    if let Some(w) = gail.disc.attention_weights(&expert)? {
        save_attention(&run.path().join(ATTENTION_FILE), &w, &expert.hist_len)?;
    }
    let env_steps = gail.env_steps();
    Ok((gail.generator.into_actor(), env_steps, wall))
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
