//! `imitate train --algo dagger`: DAgger with a saved expert as the labeller, resumably.

use super::warnings::imitation_warnings;
use super::{finish, load_demos_for, OnTick, Tick, TrainConfig, TrainOutcome};
use crate::run::{self, RunDir};
use crate::{Error, Result};
use imitate::imitation::dagger::Dagger;
use imitate::imitation::Demonstrations;
use imitate::policy::Actor;
use imitate::trainer::Trainer;
use std::path::Path;

/// Trains DAgger as `config` says (its `expert` labelling, its `dagger` hyperparameters) and
/// saves the final learner (with its evaluation) in `out`, a new run (`force`: replacing the one
/// there). Everything is checked (the expert and the demonstrations loaded) before `out` is
/// touched. Every round is checkpointed (`config.checkpoint_every` is 1: a round is costly).
pub fn train_dagger(
    config: TrainConfig,
    out: &Path,
    force: bool,
    on_tick: OnTick<'_>,
) -> Result<TrainOutcome> {
    let config = TrainConfig {
        checkpoint_every: 1,
        ..config
    };
    config.validate()?;
    let (demos, dagger) = prepare(&config)?;
    let run = RunDir::open(out, force, false)?;
    run_dagger(config, dagger, &demos, &run, false, on_tick)
}

/// Continues the DAgger run `run` with its saved `config`; `rounds`, if given, becomes its
/// budget (nothing else depends on it, so a run resumed to `N` rounds equals one run straight
/// to `N`).
pub fn resume_dagger(
    mut config: TrainConfig,
    rounds: Option<usize>,
    run: &RunDir,
    on_tick: OnTick<'_>,
) -> Result<TrainOutcome> {
    if let (Some(n), Some(d)) = (rounds, config.dagger.as_mut()) {
        d.rounds = n;
        config.total_steps = d.total_steps();
    }
    config.validate()?;
    let (demos, dagger) = prepare(&config)?;
    run_dagger(config, dagger, &demos, run, true, on_tick)
}

/// The demonstrations and a fresh learner for `config`, its expert loaded and checked against
/// the environment; errors name the flag.
fn prepare(config: &TrainConfig) -> Result<(Demonstrations, Dagger)> {
    let dagger_config = config.dagger.clone().unwrap_or_default();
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
    let dagger = Dagger::new(env, &demos, expert, dagger_config, seed)
        .map_err(on_expert)?
        .with_guard(config.divergence);
    Ok((demos, dagger))
}

/// Records `config` in `run`, runs `dagger`'s rounds (resuming its checkpoint with `resume`),
/// saves and evaluates the learner.
fn run_dagger(
    config: TrainConfig,
    mut dagger: Dagger,
    demos: &Demonstrations,
    run: &RunDir,
    resume: bool,
    on_tick: OnTick<'_>,
) -> Result<TrainOutcome> {
    let unbound = run.bind_demos(demos, &config.demos)?;
    run.write_config(&config)?;
    let mut warnings = imitation_warnings(&config, demos)?;
    warnings.extend(unbound);
    run.record_warnings(&warnings)?;
    let (total, every) = (config.total_steps, config.checkpoint_every);
    let guard = &config.divergence;
    let (_, spent) = run::train(&mut dagger, run, total, every, resume, guard, &mut |p| {
        on_tick(Tick {
            done: p.env_steps,
            total: p.total_steps,
            latest: p.row.get("learner_return").filter(|v| v.is_finite()),
        })
    })?;
    let env_steps = dagger.env_steps();
    let actor = dagger.into_learner()?;
    let meta = super::imitation::policy_meta(&config, &actor, demos, env_steps, spent);
    finish(&actor, meta, config.eval_episodes, run.path())
}
