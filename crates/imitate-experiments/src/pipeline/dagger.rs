//! `imitate train --algo dagger`: DAgger with a saved expert as the labeller, resumably.

use super::{finish, load_demos_for, OnTick, OutputMode, Tick, TrainConfig, TrainOutcome};
use crate::run::{self, RunDir};
use crate::{Error, Result};
use imitate::imitation::dagger::Dagger;
use imitate::policy::{Actor, PolicyMeta};
use imitate::trainer::Trainer;
use std::path::Path;

/// Trains DAgger as `config` says (its `expert` labelling, its `dagger` hyperparameters) and
/// saves the final learner (with its evaluation) in `out`. With `mode.resume`, the run in `out`
/// continues with its saved configuration; `config.dagger.rounds`, unless 0, becomes its budget
/// (nothing else depends on it, so a run resumed to `N` rounds equals one run straight to `N`).
/// Every round is checkpointed (`config.checkpoint_every` is set to 1: a round is costly).
pub fn train_dagger(
    config: TrainConfig,
    out: &Path,
    mode: OutputMode,
    on_tick: OnTick<'_>,
) -> Result<TrainOutcome> {
    // Validate everything before touching the output directory.
    let resumed = match mode.resume {
        true => Some(RunDir::open(out, false, true)?),
        false => None,
    };
    let config = resolved(config, resumed.as_ref())?;
    let dagger_config = config.dagger.clone().unwrap_or_default();
    dagger_config.validate()?;
    let demos = load_demos_for(&config.demos, &config.env_id)
        .map_err(|e| Error::Config(format!("--demos: {e}")))?;
    let expert_dir = config.expert.clone().ok_or_else(|| {
        Error::Config("dagger needs --expert DIR: the saved policy that labels the states".into())
    })?;
    let on_expert = |e: Error| {
        let why = match e {
            Error::Config(m) => m,
            e => e.to_string(),
        };
        Error::Config(format!("--expert {}: {why}", expert_dir.display()))
    };
    let (expert, _) = Actor::load(&expert_dir).map_err(on_expert)?;
    let (env, seed) = (&config.env_id, config.seed);
    let mut dagger =
        Dagger::new(env, &demos, expert, dagger_config.clone(), seed).map_err(on_expert)?;
    let run = match resumed {
        Some(run) => run,
        None => RunDir::open(out, mode.force, false)?,
    };
    run.write_config(&config)?;
    let total = dagger_config.total_steps();
    let every = config.checkpoint_every;
    let (_, wall) = run::train(&mut dagger, &run, total, every, mode.resume, &mut |p| {
        on_tick(Tick {
            done: p.env_steps,
            total: p.total_steps,
            latest: p.row.get("learner_return").filter(|v| v.is_finite()),
        })
    })?;
    let env_steps = dagger.env_steps();
    let actor = dagger.into_learner()?;
    let meta = PolicyMeta {
        env_id: config.env_id.clone(),
        spec: actor.spec.clone(),
        algo: config.method.name().into(),
        preset: None,
        seed,
        env_steps,
        wall_seconds: wall,
        expert_return: Some(demos.meta.expert_return),
        eval_return: None,
        imitate_version: imitate::VERSION.into(),
        source: Some(config.demos.clone()),
    };
    finish(&actor, meta, config.eval_episodes, out)
}

/// The configuration to run: `config` (checkpointed every round), or with `resumed` the saved
/// one, its rounds (and budget) replaced by `config`'s unless those are 0.
fn resolved(config: TrainConfig, resumed: Option<&RunDir>) -> Result<TrainConfig> {
    config.check()?;
    let Some(run) = resumed else {
        return Ok(TrainConfig {
            checkpoint_every: 1,
            ..config
        });
    };
    let mut saved: TrainConfig = run.read_config()?;
    saved.check()?;
    let rounds = config.dagger.map_or(0, |d| d.rounds);
    if let Some(d) = saved.dagger.as_mut().filter(|_| rounds > 0) {
        d.rounds = rounds;
        saved.total_steps = d.total_steps();
    }
    Ok(saved)
}
