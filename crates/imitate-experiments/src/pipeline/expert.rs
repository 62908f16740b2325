//! `imitate expert`: trains a PPO or SAC expert on the environment's reward, resumably, or PPO
//! on a reward AIRL learned (`--reward RUN`), the test of reward recovery.

use super::{env_steps_tick, finish, OnTick, OutputMode, ResumeOverrides, TrainOutcome};
use crate::run::{self, RunDir};
use crate::{Error, Result};
use imitate::divergence::DivergenceGuard;
use imitate::eval;
use imitate::imitation::learned_reward::{LearnedReward, RewardTerms, RewardedPpo};
use imitate::policy::{Actor, PolicyMeta};
use imitate::rl::{Ppo, PpoConfig, Sac, SacConfig};
use imitate::trainer::{Trainer, STEP_BUDGET};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The environment-step budget of an expert when none is given.
pub const EXPERT_STEPS: u64 = 150_000;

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
    /// Bounds on losses and weights beyond which training stops (files written before the
    /// guard get its defaults).
    #[serde(default)]
    pub divergence: DivergenceGuard,
    /// A learned reward the PPO learner optimises instead of the environment's (whose returns
    /// are still what is logged and evaluated; `null` for none, so that Python's `config` dict
    /// can set it).
    #[serde(default)]
    pub reward: Option<RewardSource>,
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
            checkpoint_every: super::CHECKPOINT_EVERY,
            ppo: Some(ppo),
            sac: None,
            divergence: DivergenceGuard::default(),
            reward: None,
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

/// Where a learned reward comes from, and which of its terms rewards the learner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardSource {
    /// The run of `imitate train --algo airl` that saved it.
    pub run: PathBuf,
    /// `base` (the recovered reward `g`) or `shaped` (`f`, with the potential's shaping).
    pub terms: RewardTerms,
}

/// The learner of an expert run.
enum Learner {
    Ppo(Box<Ppo>),
    Sac(Box<Sac>),
    Rewarded(Box<RewardedPpo>),
}

impl Learner {
    /// The learner `config` names (exactly one of `ppo` and `sac`); `file` is where the
    /// configuration lives, for the error.
    fn new(config: &ExpertConfig, file: &Path) -> Result<Self> {
        match (&config.ppo, &config.sac) {
            (Some(p), None) if config.reward.is_some() => Self::rewarded(config, p),
            (None, Some(_)) if config.reward.is_some() => Err(Error::Config(
                "a learned reward (--reward) trains PPO only (--algo ppo)".into(),
            )),
            (Some(p), None) => Ok(Learner::Ppo(Box::new(Ppo::new(
                &config.env_id,
                p.clone(),
                config.seed,
                config.total_steps,
            )?))),
            (None, Some(s)) => Ok(Learner::Sac(Box::new(Sac::new(
                &config.env_id,
                s.clone(),
                config.seed,
            )?))),
            _ => Err(Error::Config(format!(
                "{}: an expert configuration names exactly one learner, `ppo` or `sac`",
                file.display()
            ))),
        }
    }

    /// PPO rewarded by the learned reward `config.reward` names.
    fn rewarded(config: &ExpertConfig, ppo: &PpoConfig) -> Result<Self> {
        let Some(source) = &config.reward else {
            return Err(Error::Config("no learned reward named".into()));
        };
        let reward = LearnedReward::load(&source.run)?;
        let (env, seed, steps) = (&config.env_id, config.seed, config.total_steps);
        let ppo = Ppo::new(env, ppo.clone(), seed, steps)?;
        let learner = RewardedPpo::new(ppo, reward, source.terms, env)?;
        Ok(Learner::Rewarded(Box::new(learner)))
    }

    fn trainer(&mut self) -> &mut dyn Trainer {
        match self {
            Learner::Ppo(p) => p.as_mut(),
            Learner::Sac(s) => s.as_mut(),
            Learner::Rewarded(r) => r.as_mut(),
        }
    }

    /// The policy and the environment steps taken.
    fn into_actor(self) -> Result<(Actor, u64)> {
        Ok(match self {
            Learner::Ppo(p) => {
                let steps = p.env_steps();
                (p.into_actor(), steps)
            }
            Learner::Sac(s) => (s.actor()?, s.env_steps),
            Learner::Rewarded(r) => {
                let steps = r.ppo.env_steps();
                (r.ppo.into_actor(), steps)
            }
        })
    }

    /// `ppo` or `sac`, and the preset its hyperparameters started from.
    fn names(&self) -> (&'static str, String) {
        match self {
            Learner::Ppo(p) => ("ppo", p.config().preset.name().to_string()),
            Learner::Sac(s) => ("sac", s.config.preset.clone()),
            Learner::Rewarded(r) => ("ppo", r.ppo.config().preset.name().to_string()),
        }
    }
}

impl ExpertConfig {
    /// Checks every value before any work: the step budget ([`STEP_BUDGET`]), the evaluation
    /// episodes ([`eval::EPISODES`]) and the learner's hyperparameters, naming the first bad one
    /// with its flag and range.
    pub fn validate(&self) -> Result<()> {
        STEP_BUDGET.check("total_steps (--steps)", self.total_steps)?;
        eval::EPISODES.check_usize("eval_episodes (--eval-episodes)", self.eval_episodes)?;
        self.divergence.validate()?;
        if let Some(p) = &self.ppo {
            p.validate()?;
        }
        self.sac.as_ref().map_or(Ok(()), SacConfig::validate)
    }
}

/// Trains an expert (PPO or SAC) on the environment's reward and saves it (with its
/// evaluation) in `out`. With `mode.resume`, the run in `out` continues as [`resume_expert`]
/// does, with `config.total_steps`, unless 0, as its budget (the rest of `config` is not used).
pub fn train_expert(
    config: ExpertConfig,
    out: &Path,
    mode: OutputMode,
    on_tick: OnTick<'_>,
) -> Result<TrainOutcome> {
    if mode.resume {
        let steps = (config.total_steps > 0).then_some(config.total_steps);
        return resume_expert(out, steps, ResumeOverrides::default(), on_tick);
    }
    config.validate()?;
    // The learner first: a configuration it refuses leaves no run directory behind.
    let learner = Learner::new(&config, &out.join(run::CONFIG))?;
    let run = RunDir::open(out, mode.force, false)?;
    run_expert(config, learner, &run, false, on_tick)
}

/// Continues the expert run in `out` from its checkpoint with the configuration saved in its
/// `config.json`: `steps`, if given, becomes its budget (more trains on; no more than is done
/// ends the run at its checkpoint, policy and evaluation; SAC's training does not depend on the
/// budget, so a run resumed to `N` steps equals one run straight to `N`; PPO's learning-rate
/// annealing follows the new budget from then on), and the evaluation settings of `overrides`
/// replace the saved ones (all recorded there).
pub fn resume_expert(
    out: &Path,
    steps: Option<u64>,
    overrides: ResumeOverrides,
    on_tick: OnTick<'_>,
) -> Result<TrainOutcome> {
    let run = RunDir::open(out, false, true)?;
    let mut config: ExpertConfig = run.read_config()?;
    config.total_steps = steps.unwrap_or(config.total_steps);
    overrides.apply(&mut config.eval_episodes, &mut config.checkpoint_every);
    config.validate()?;
    let learner = Learner::new(&config, &out.join(run::CONFIG))?;
    run_expert(config, learner, &run, true, on_tick)
}

/// Records `config` in `run`, trains `learner` (resuming its checkpoint with `resume`), saves
/// and evaluates the policy.
fn run_expert(
    config: ExpertConfig,
    mut learner: Learner,
    run: &RunDir,
    resume: bool,
    on_tick: OnTick<'_>,
) -> Result<TrainOutcome> {
    run.write_config(&config)?;
    let (_, spent) = run::train(
        learner.trainer(),
        run,
        config.total_steps,
        config.checkpoint_every,
        resume,
        &config.divergence,
        &mut env_steps_tick(on_tick),
    )?;
    let (algo, preset) = learner.names();
    let (actor, env_steps) = learner.into_actor()?;
    let meta = PolicyMeta {
        env_id: config.env_id.clone(),
        spec: actor.spec.clone(),
        algo: algo.into(),
        preset: Some(preset),
        seed: config.seed,
        env_steps,
        wall_seconds: spent.wall_seconds,
        cpu_seconds: spent.cpu_seconds,
        expert_return: None,
        eval_return: None,
        imitate_version: imitate::VERSION.into(),
        source: Some(run.path().to_path_buf()),
    };
    finish(&actor, meta, config.eval_episodes, run.path())
}
