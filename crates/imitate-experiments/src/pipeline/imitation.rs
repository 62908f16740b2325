//! `imitate train`: trains a method of the registry on demonstrations, resumably.

use super::warnings::imitation_warnings;
use super::{
    env_steps_tick, finish, load_demos_for, OnTick, OutputMode, ResumeOverrides, Tick, TrainOutcome,
};
use crate::clocks::{Clocks, Spent};
use crate::run::{self, RunDir};
use crate::{Error, Result};
use imitate::divergence::DivergenceGuard;
use imitate::eval;
use imitate::imitation::bc::{check_bc, train_bc, BcConfig};
use imitate::imitation::dac::{Dac, DacConfig};
use imitate::imitation::dagger::DaggerConfig;
use imitate::imitation::gail::{Gail, GailConfig};
use imitate::imitation::learned_reward::LearnedReward;
use imitate::imitation::sqil::{Sqil, SqilConfig};
use imitate::imitation::{Demonstrations, Method};
use imitate::policy::{Actor, PolicyMeta};
use imitate::rl::PpoConfig;
use imitate::trainer::{Row, Trainer, STEP_BUDGET};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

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
    /// DAC's hyperparameters, for `method = dac`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dac: Option<DacConfig>,
    /// SQIL's hyperparameters, for `method = sqil`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sqil: Option<SqilConfig>,
    /// The saved policy that labels DAgger's states (`--expert`), for `method = dagger`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expert: Option<PathBuf>,
    /// Bounds on losses, weights and rewards beyond which training stops (files written
    /// before the guard get its defaults).
    #[serde(default)]
    pub divergence: DivergenceGuard,
    /// Version of `imitate` that ran it.
    pub imitate_version: String,
}

/// Iterations between checkpoints of a run by default (`--checkpoint-every`).
pub const CHECKPOINT_EVERY: u64 = 50;
/// The environment-step budget of an adversarial method when none is given.
pub const IMITATION_STEPS: u64 = 200_000;
/// Episodes of a run's final evaluation by default (`--eval-episodes`).
pub const EVAL_EPISODES: usize = 100;

impl TrainConfig {
    /// The run's behaviour-cloning fit: BC's own, or the one DAgger refits every round
    /// (none for any other method).
    pub fn bc_fit_mut(&mut self) -> Option<&mut BcConfig> {
        match self.dagger.as_mut() {
            Some(d) => Some(&mut d.bc),
            None => self.bc.as_mut(),
        }
    }

    /// The configuration `method` runs with when nothing is overridden (`imitate train` without
    /// its method flags, the Python package's `train` without `config`): the registry's
    /// configuration with `ppo` as the adversarial methods' learner; DAgger's defaults, whose
    /// budget is their rounds x round steps (not `total_steps`), checkpointed every round;
    /// [`EVAL_EPISODES`] evaluation episodes, a checkpoint every [`CHECKPOINT_EVERY`]
    /// iterations and the default divergence bounds.
    pub fn for_method(
        method: Method,
        env_id: &str,
        demos: PathBuf,
        seed: u64,
        total_steps: u64,
        ppo: PpoConfig,
    ) -> Self {
        let dagger = (method == Method::Dagger).then(DaggerConfig::default);
        Self {
            method,
            env_id: env_id.to_string(),
            demos,
            seed,
            total_steps: dagger.as_ref().map_or(total_steps, |d| d.total_steps()),
            eval_episodes: EVAL_EPISODES,
            checkpoint_every: if dagger.is_some() {
                1
            } else {
                CHECKPOINT_EVERY
            },
            bc: method.bc_config(),
            gail: method.gail_config(ppo),
            dagger,
            dac: method.dac_config(),
            sqil: method.sqil_config(),
            expert: None,
            divergence: DivergenceGuard::default(),
            imitate_version: imitate::VERSION.into(),
        }
    }

    /// Refuses a configuration for another kind of method (`gail` with `method = bc`, `bc`
    /// with an adversarial method, `dagger`, `dac` or `sqil` with any but its own) and bounds
    /// of the divergence guard that are not positive.
    pub fn check(&self) -> Result<()> {
        self.divergence.validate()?;
        let method = self.method;
        let given = [
            ("bc", self.bc.is_some()),
            ("gail", self.gail.is_some()),
            ("dagger", self.dagger.is_some()),
            ("dac", self.dac.is_some()),
            ("sqil", self.sqil.is_some()),
        ];
        let takes = match method {
            Method::Bc => "bc",
            Method::Dagger => "dagger",
            Method::Dac => "dac",
            Method::Sqil => "sqil",
            _ => "gail",
        };
        if given.iter().all(|&(name, set)| !set || name == takes) {
            return Ok(());
        }
        Err(Error::Config(format!(
            "method `{method}` takes a `{takes}` configuration only"
        )))
    }

    /// Checks every value before any work: [`TrainConfig::check`], the step budget
    /// ([`STEP_BUDGET`]), the evaluation episodes ([`eval::EPISODES`]) and the method's
    /// hyperparameters, naming the first bad one with its flag and range.
    pub fn validate(&self) -> Result<()> {
        self.check()?;
        // DAgger's budget is its rounds x round_steps: its fields are named first.
        if let Some(d) = &self.dagger {
            d.validate()?;
        }
        STEP_BUDGET.check("total_steps (--steps)", self.total_steps)?;
        eval::EPISODES.check_usize("eval_episodes (--eval-episodes)", self.eval_episodes)?;
        if let Some(g) = &self.gail {
            g.validate()?;
        }
        if let Some(d) = &self.dac {
            d.validate()?;
        }
        if let Some(q) = &self.sqil {
            q.validate()?;
        }
        self.bc.as_ref().map_or(Ok(()), BcConfig::validate)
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
/// evaluation) in `out`. Everything a new run's configuration can be refused for (its values,
/// its demonstrations, the learner's constructor) is checked before `out` is touched, so a
/// refused run leaves nothing behind. With `mode.resume`, continues the run in `out` with its
/// saved configuration instead (as [`resume_imitation`] with no overrides; `config` is not used).
pub fn train_imitation(
    config: TrainConfig,
    out: &Path,
    mode: OutputMode,
    on_tick: OnTick<'_>,
) -> Result<TrainOutcome> {
    if mode.resume {
        return resume_imitation(out, NewBudget::Saved, ResumeOverrides::default(), on_tick);
    }
    if config.method == Method::Dagger {
        return super::dagger::train_dagger(config, out, mode.force, on_tick);
    }
    config.validate()?;
    let demos = load_demos_for(&config.demos, &config.env_id)?;
    let learner = Learner::new(&config, &demos)?;
    let run = RunDir::open(out, mode.force, false)?;
    run_imitation(config, learner, &demos, &run, false, on_tick)
}

/// The budget a resumed run trains to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NewBudget {
    /// The one saved in its `config.json`.
    #[default]
    Saved,
    /// DAgger: this many rounds after round 0 (`--rounds`).
    Rounds(usize),
    /// An adversarial or off-policy method: this many environment steps (`--steps`).
    Steps(u64),
}

/// Continues the run in `out` from its checkpoint with the configuration saved in its
/// `config.json` (read under the directory's lock), the evaluation settings of `overrides`
/// replacing the saved ones (and recorded there), and `budget` as its new budget (recorded
/// too): rounds for DAgger, environment steps for the other methods but BC, each refused for
/// the rest. A run whose training had finished trains on to a larger budget; at one no larger
/// than what is done it trains no further: it writes its policy and evaluates it. SAC's and
/// DAgger's training does not depend on the budget, so DAC, SQIL and DAgger resumed to `N`
/// equal one run straight to `N`; PPO's learning-rate annealing (GAIL's family) follows the
/// new budget from then on.
pub fn resume_imitation(
    out: &Path,
    budget: NewBudget,
    overrides: ResumeOverrides,
    on_tick: OnTick<'_>,
) -> Result<TrainOutcome> {
    let run = RunDir::open(out, false, true)?;
    let mut config: TrainConfig = run.read_config()?;
    overrides.apply(&mut config.eval_episodes, &mut config.checkpoint_every);
    let m = config.method;
    let refuse = |flag: &str, what: &str| {
        let at = out.display();
        Err(Error::Config(format!(
            "--{flag} is for {what}; the run in {at} is `{m}`"
        )))
    };
    match (m, budget) {
        (Method::Dagger, NewBudget::Steps(_)) => {
            return refuse(
                "steps",
                "methods other than DAgger (its budget is --rounds)",
            )
        }
        (Method::Bc, NewBudget::Steps(_)) => {
            return refuse(
                "steps",
                "methods that take environment steps (BC takes none)",
            )
        }
        (Method::Dagger, NewBudget::Rounds(n)) => {
            return super::dagger::resume_dagger(config, Some(n), &run, on_tick)
        }
        (Method::Dagger, NewBudget::Saved) => {
            return super::dagger::resume_dagger(config, None, &run, on_tick)
        }
        (_, NewBudget::Rounds(_)) => return refuse("rounds", "DAgger runs"),
        (_, NewBudget::Steps(n)) => config.total_steps = n,
        (_, NewBudget::Saved) => {}
    }
    config.validate()?;
    let demos = load_demos_for(&config.demos, &config.env_id)?;
    let learner = Learner::new(&config, &demos)?;
    run_imitation(config, learner, &demos, &run, true, on_tick)
}

/// Records `config` in `run`, trains `learner` (resuming its checkpoint with `resume`), saves
/// and evaluates the policy.
fn run_imitation(
    config: TrainConfig,
    learner: Learner,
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
    let (actor, env_steps, spent) = match learner {
        Learner::Bc(bc) => train_bc_run(&config, &bc, demos, run, on_tick)?,
        Learner::Adversarial(gail) => train_adversarial_run(*gail, &config, run, resume, on_tick)?,
        Learner::Dac(mut dac) => {
            let spent = train_run(dac.as_mut(), &config, run, resume, on_tick)?;
            (dac.actor()?, dac.sac.env_steps, spent)
        }
        Learner::Sqil(mut sqil) => {
            let spent = train_run(sqil.as_mut(), &config, run, resume, on_tick)?;
            (sqil.actor()?, sqil.sac.env_steps, spent)
        }
    };
    let meta = policy_meta(&config, &actor, demos, env_steps, spent);
    finish(&actor, meta, config.eval_episodes, run.path())
}

/// What `policy.json` says of `actor`, trained by `config`'s method on `demos` in `env_steps`
/// environment steps, taking `spent` (its evaluation is added by [`finish`]).
pub(super) fn policy_meta(
    config: &TrainConfig,
    actor: &Actor,
    demos: &Demonstrations,
    env_steps: u64,
    spent: Spent,
) -> PolicyMeta {
    PolicyMeta {
        env_id: config.env_id.clone(),
        spec: actor.spec.clone(),
        algo: config.method.name().into(),
        preset: match (&config.gail, &config.dac, &config.sqil) {
            (Some(g), _, _) => Some(g.ppo.preset.name().into()),
            (_, Some(d), _) => Some(d.sac.preset.clone()),
            (_, _, Some(q)) => Some(q.sac.preset.clone()),
            _ => None,
        },
        seed: config.seed,
        env_steps,
        wall_seconds: spent.wall_seconds,
        cpu_seconds: spent.cpu_seconds,
        expert_return: Some(demos.meta.expert_return),
        eval_return: None,
        imitate_version: imitate::VERSION.into(),
        source: Some(config.demos.clone()),
    }
}

/// What trains, made before the run directory is opened: a configuration either refuses is
/// refused with nothing written.
enum Learner {
    /// Behaviour cloning's configuration, checked against the demonstrations.
    Bc(BcConfig),
    /// An adversarial learner.
    Adversarial(Box<Gail>),
    /// DAC, on SAC.
    Dac(Box<Dac>),
    /// SQIL, on SAC.
    Sqil(Box<Sqil>),
}

impl Learner {
    fn new(config: &TrainConfig, demos: &Demonstrations) -> Result<Self> {
        let (env, seed, steps) = (&config.env_id, config.seed, config.total_steps);
        match config.method {
            Method::Dac => {
                let c = config.dac.clone().unwrap_or_default();
                return Ok(Learner::Dac(Box::new(Dac::new(env, demos, c, seed)?)));
            }
            Method::Sqil => {
                let c = config.sqil.clone().unwrap_or_default();
                return Ok(Learner::Sqil(Box::new(Sqil::new(env, demos, c, seed)?)));
            }
            _ => {}
        }
        if !config.method.is_adversarial() {
            let bc = config.bc.clone().unwrap_or_default();
            check_bc(demos, &bc)?;
            return Ok(Learner::Bc(bc));
        }
        let gail = Gail::new(env, demos, config.adversarial()?, seed, steps)?;
        Ok(Learner::Adversarial(Box::new(gail)))
    }
}

/// Behaviour cloning with `bc` into `run`: a metrics row per epoch and [`run::BC_REPORT`].
/// Returns the policy, the environment steps (none) and what it took.
fn train_bc_run(
    config: &TrainConfig,
    bc: &BcConfig,
    demos: &Demonstrations,
    run: &RunDir,
    on_tick: OnTick<'_>,
) -> Result<(Actor, u64, Spent)> {
    let clocks = Clocks::start(None);
    let max = bc.max_epochs as u64;
    let guard = &config.divergence;
    let (actor, report) = train_bc(demos, bc, guard, config.seed, &mut |row: &Row| {
        run.append_metrics(row)?;
        on_tick(Tick {
            done: row.get("epoch").unwrap_or(0.0) as u64,
            total: max,
            latest: row.get("val_loss"),
        });
        // BC keeps no checkpoint: a stop requested (Ctrl-C from Python) just ends it.
        if imitate::interrupt::requested() {
            let epoch = row.get("epoch").unwrap_or(0.0);
            return Err(Error::Interrupted {
                at: format!("epoch {epoch}"),
                checkpoint: false,
            });
        }
        Ok(())
    })?;
    imitate::io::write_json_atomic(&run.path().join(run::BC_REPORT), &report)?;
    Ok((actor, 0, clocks.spent()))
}

/// `trainer` into `run` for the configuration's budget, resuming its checkpoint with `resume`;
/// returns what the run took.
fn train_run(
    trainer: &mut dyn Trainer,
    config: &TrainConfig,
    run: &RunDir,
    resume: bool,
    on_tick: OnTick<'_>,
) -> Result<Spent> {
    let (_, spent) = run::train(
        trainer,
        run,
        config.total_steps,
        config.checkpoint_every,
        resume,
        &config.divergence,
        &mut env_steps_tick(on_tick),
    )?;
    Ok(spent)
}

/// `gail` (an adversarial method) into `run` (resuming its checkpoint with `resume`), with the
/// attention weights of the first 256 expert pairs where the discriminator attends, and AIRL's
/// learned reward ([`LearnedReward::save`]) where it is AIRL's. Returns the
/// policy, the environment steps and what it took.
fn train_adversarial_run(
    mut gail: Gail,
    config: &TrainConfig,
    run: &RunDir,
    resume: bool,
    on_tick: OnTick<'_>,
) -> Result<(Actor, u64, Spent)> {
    let spent = train_run(&mut gail, config, run, resume, on_tick)?;
    let expert = gail.expert_batch(256);
    if let Some(w) = gail.disc.attention_weights(&expert)? {
        save_attention(&run.path().join(ATTENTION_FILE), &w, &expert.hist_len)?;
    }
    if let Some(net) = gail.disc.airl() {
        let layers = (
            gail.config.disc_hidden.as_slice(),
            gail.config.disc_activation,
        );
        let space = gail.generator.action_space();
        let absorbing = gail.config.absorbing;
        LearnedReward::new(net, &config.env_id, space, layers, absorbing).save(run.path())?;
    }
    let env_steps = gail.env_steps();
    Ok((gail.generator.into_actor(), env_steps, spent))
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
