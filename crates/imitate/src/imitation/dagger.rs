//! DAgger (Ross, Gordon & Bagnell 2011, "A Reduction of Imitation Learning and Structured
//! Prediction to No-Regret Online Learning") with a saved expert policy as the interactive
//! labeller, in the shape of `imitation`'s `SimpleDAggerTrainer`:
//!
//! - round 0 fits behaviour cloning ([`train_bc`], the same as `--algo bc`) on the
//!   demonstrations (`beta_0 = 1`: the demonstrations are the expert's own rollouts);
//! - each later round `i` rolls out, for exactly `round_steps` environment steps, the mixture
//!   policy that executes the expert's action with probability `beta_i` and the learner's greedy
//!   action otherwise ([`BetaSchedule`]); every visited state is labelled with the expert's greedy
//!   action (clipped to the box, as the demonstrations store actions), the round's episodes
//!   (the last one cut at the round's end, marked truncated) join the aggregate dataset (the
//!   demonstrations and every round's labelled states), and BC is refit on the whole aggregate
//!   **from scratch** with a seed drawn for the round (so the learner is a function of the
//!   aggregate and a checkpoint needs no optimiser state; `imitation` warm-starts instead);
//! - after each fit the learner is evaluated greedily for `eval_episodes` episodes (not counted
//!   as environment steps).
//!
//! One [`Trainer::iterate`] is one round; [`Trainer::env_steps`] counts the rollout steps, so a
//! budget of `rounds * round_steps` steps runs rounds `0..=rounds`. Every round starts its
//! environment afresh (seeded from the generator), so a checkpoint holds the aggregate, the
//! learner, the generator and the counters, and a resumed run equals an uninterrupted one bit for
//! bit.

use super::bc::{train_bc, BcConfig};
use super::Demonstrations;
use crate::checkpoint::{Checkpoint, Restore};
use crate::divergence::{DivergenceGuard, Vitals};
use crate::eval::{self, Episodes, Transition};
use crate::policy::{Actor, ActorSpec, EnvActions};
use crate::trainer::{Row, Trainer};
use crate::{Error, Result};
use imitate_envs::Space;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// How the probability `beta_i` of executing the expert's action falls with the round `i`
/// (`beta_0 = 1` under both).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum BetaSchedule {
    /// `beta_i = max(0, 1 - i / rampdown_rounds)`: `imitation`'s `LinearBetaSchedule`.
    Linear {
        /// Rounds until the expert no longer acts (at least 1).
        rampdown_rounds: usize,
    },
    /// `beta_i = decay^i`: the paper's `beta_i = p^(i-1)` counted from round 0.
    Exponential {
        /// `p`, in [0, 1].
        decay: f64,
    },
}

impl BetaSchedule {
    /// `beta_i`.
    pub fn beta(self, round: u64) -> f64 {
        match self {
            BetaSchedule::Linear { rampdown_rounds } => {
                (1.0 - round as f64 / rampdown_rounds as f64).max(0.0)
            }
            BetaSchedule::Exponential { decay } => decay.powi(round.min(i32::MAX as u64) as i32),
        }
    }
}

/// DAgger's hyperparameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DaggerConfig {
    /// Behaviour cloning, fit from scratch on the aggregate every round (default: `BcConfig`'s).
    pub bc: BcConfig,
    /// Rounds after round 0, at least 1 (default 10).
    pub rounds: usize,
    /// Environment steps rolled out per round, at least 1 (default 2000).
    pub round_steps: usize,
    /// The mixture's schedule (default linear over 4 rounds).
    pub beta: BetaSchedule,
    /// Greedy evaluation episodes of the learner after each round; 0 skips it (default 5).
    pub eval_episodes: usize,
}

impl Default for DaggerConfig {
    fn default() -> Self {
        Self {
            bc: BcConfig::default(),
            rounds: 10,
            round_steps: 2000,
            beta: BetaSchedule::Linear { rampdown_rounds: 4 },
            eval_episodes: 5,
        }
    }
}

impl DaggerConfig {
    /// Fails naming the first field outside its range.
    pub fn validate(&self) -> Result<()> {
        let bad = |msg: &str| Err(Error::Config(format!("dagger.{msg}")));
        if self.rounds == 0 {
            return bad("rounds must be at least 1");
        }
        if self.round_steps == 0 {
            return bad("round_steps must be at least 1");
        }
        match self.beta {
            BetaSchedule::Linear { rampdown_rounds: 0 } => {
                bad("beta.rampdown_rounds must be at least 1")
            }
            BetaSchedule::Exponential { decay } if !(0.0..=1.0).contains(&decay) => {
                bad(&format!("beta.decay must be in [0, 1], not {decay}"))
            }
            _ => Ok(()),
        }
    }

    /// The environment-step budget: `rounds * round_steps`.
    pub fn total_steps(&self) -> u64 {
        self.rounds as u64 * self.round_steps as u64
    }
}

/// A DAgger run: the expert, the learner, the aggregate dataset.
pub struct Dagger {
    config: DaggerConfig,
    env_id: String,
    expert: Actor,
    /// `None` until round 0 has fit it.
    learner: Option<Actor>,
    aggregate: Demonstrations,
    rng: ChaCha8Rng,
    /// Rounds completed.
    rounds: u64,
    env_steps: u64,
    /// The bounds every BC fit is checked against.
    guard: DivergenceGuard,
}

impl Dagger {
    /// A run on `env_id` starting from `demos`, labelled by `expert`; both must fit the
    /// environment's spaces.
    pub fn new(
        env_id: &str,
        demos: &Demonstrations,
        expert: Actor,
        config: DaggerConfig,
        seed: u64,
    ) -> Result<Self> {
        config.validate()?;
        let env = imitate_envs::make(env_id)?;
        let (obs_dim, space) = (env.observation_space().flat_dim(), env.action_space());
        if expert.spec.obs_dim != obs_dim || &expert.spec.action_space != space {
            return Err(Error::Config(format!(
                "the expert's observation width {} / action space {:?} do not match `{env_id}` \
                 ({obs_dim} / {space:?})",
                expert.spec.obs_dim, expert.spec.action_space
            )));
        }
        if demos.obs_dim() != obs_dim || &demos.meta.action_space != space {
            return Err(Error::Config(format!(
                "the demonstrations (of `{}`) do not match `{env_id}`",
                demos.meta.env_id
            )));
        }
        Ok(Self {
            config,
            env_id: env_id.into(),
            expert,
            learner: None,
            aggregate: demos.clone(),
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0xda66e5),
            rounds: 0,
            env_steps: 0,
            guard: DivergenceGuard::default(),
        })
    }

    /// The same run with every BC fit checked against `guard` (default: the guard's defaults).
    pub fn with_guard(mut self, guard: DivergenceGuard) -> Self {
        self.guard = guard;
        self
    }

    /// The learner (an error before round 0).
    pub fn learner(&self) -> Result<&Actor> {
        self.learner.as_ref().ok_or_else(not_fitted)
    }

    /// The learner, consumed.
    pub fn into_learner(self) -> Result<Actor> {
        self.learner.ok_or_else(not_fitted)
    }

    /// The aggregate dataset: the demonstrations, then every round's labelled episodes.
    pub fn aggregate(&self) -> &Demonstrations {
        &self.aggregate
    }

    /// Rolls out the mixture for `round_steps` steps with `beta`, labelling every state.
    fn roll_out(&mut self, beta: f64) -> Result<Rollout> {
        let learner = self.learner.as_ref().ok_or_else(not_fitted)?;
        let mut env = imitate_envs::make(&self.env_id)?;
        let space = env.action_space().clone();
        let mut out = Rollout::default();
        let mut episode = Vec::new();
        let mut ret = 0.0;
        let mut obs = env.reset(Some(self.rng.random::<u32>() as u64));
        for t in 0..self.config.round_steps {
            let label = stepped(&space, &self.expert.act(&obs, None)?.0);
            let mine = stepped(&space, &learner.act(&obs, None)?.0);
            out.disagreement += disagreement(&space, &label, &mine);
            let expert_acts = self.rng.random::<f64>() < beta;
            let executed = if expert_acts { &label } else { &mine };
            let step = env.step(EnvActions::from_rows(&space, executed).get(0, label.len()))?;
            ret += step.reward;
            let done = step.terminated || step.truncated;
            let last = t + 1 == self.config.round_steps;
            episode.push(Transition {
                obs: std::mem::replace(&mut obs, step.obs.clone()),
                action: label,
                reward: step.reward,
                next_obs: step.obs,
                terminated: step.terminated,
                // A cut at the round's end counts as a truncation.
                truncated: step.truncated || (last && !done),
            });
            if done || last {
                out.episodes.returns.push(ret);
                out.episodes.lengths.push(episode.len());
                out.episodes.transitions.push(std::mem::take(&mut episode));
                out.finished.extend(done.then_some(ret));
                ret = 0.0;
            }
            if done && !last {
                obs = env.reset(Some(self.rng.random::<u32>() as u64));
            }
        }
        out.disagreement /= self.config.round_steps as f64;
        Ok(out)
    }

    /// Fits BC from scratch on the aggregate; its validation loss and epochs.
    fn refit(&mut self) -> Result<(f64, usize)> {
        let seed = self.rng.random::<u64>();
        let bc = &self.config.bc;
        let (actor, report) = train_bc(&self.aggregate, bc, &self.guard, seed, &mut |_| Ok(()))?;
        self.learner = Some(actor);
        Ok((report.best_val_loss, report.epochs))
    }

    /// The learner's mean greedy return over `eval_episodes` episodes (NaN for none).
    fn evaluate(&mut self) -> Result<f64> {
        let seed = self.rng.random::<u32>() as u64;
        let learner = self.learner()?;
        match self.config.eval_episodes {
            0 => Ok(f64::NAN),
            n => Ok(eval::evaluate(learner, &self.env_id, n, seed, true)?.mean_return),
        }
    }

    fn discrete(&self) -> bool {
        self.aggregate.meta.action_space.discrete_n().is_some()
    }
}

/// The error of asking for the learner before round 0 has fit it.
fn not_fitted() -> Error {
    Error::Config("DAgger has not run round 0 yet".into())
}

/// What one round's rollout produced.
#[derive(Default)]
struct Rollout {
    /// The labelled episodes (the last one cut at the round's end).
    episodes: Episodes,
    /// Returns of the episodes that ended by termination or the time limit.
    finished: Vec<f64>,
    /// Mean over steps of [`disagreement`].
    disagreement: f64,
}

/// `rows` as the environment steps them: indices, or clipped to the box.
fn stepped(space: &Space, rows: &[f32]) -> Vec<f32> {
    match EnvActions::from_rows(space, rows) {
        EnvActions::Discrete(a) => a.into_iter().map(|i| i as f32).collect(),
        EnvActions::Continuous(a) => a,
    }
}

/// 1 where the learner's action differs from the expert's (discrete), else the mean squared
/// difference over the action's coordinates.
fn disagreement(space: &Space, expert: &[f32], learner: &[f32]) -> f64 {
    match space {
        Space::Discrete { .. } => (expert != learner) as u8 as f64,
        Space::Box { .. } => {
            let sq: f64 = expert
                .iter()
                .zip(learner)
                .map(|(e, l)| ((e - l) as f64).powi(2))
                .sum();
            sq / expert.len() as f64
        }
    }
}

impl Trainer for Dagger {
    /// One round: round 0 fits BC on the demonstrations; later rounds roll out, label,
    /// aggregate and refit. Columns: `round`, `beta`, `aggregate_size` (transitions),
    /// `action_mismatch` (discrete: the fraction of rollout steps where the learner's greedy
    /// action differed from the expert's) or `action_mse` (continuous: their mean squared
    /// difference), `val_loss` (BC's), `bc_epochs`, `rollout_return` (mean return of the
    /// mixture's finished episodes) and `learner_return` (the learner's greedy evaluation).
    fn iterate(&mut self) -> Result<Row> {
        let round = self.rounds;
        let beta = self.config.beta.beta(round);
        let rollout = match round {
            0 => None,
            _ => Some(self.roll_out(beta)?),
        };
        if let Some(r) = &rollout {
            self.aggregate.append_episodes(&r.episodes);
            self.env_steps += self.config.round_steps as u64;
        }
        let (val_loss, epochs) = self.refit()?;
        let learner_return = self.evaluate()?;
        self.rounds += 1;
        let mut row = Row::default();
        row.push("round", round as f64);
        row.push("beta", beta);
        row.push("aggregate_size", self.aggregate.len() as f64);
        let name = match self.discrete() {
            true => "action_mismatch",
            false => "action_mse",
        };
        row.push_opt(name, rollout.as_ref().map(|r| r.disagreement));
        row.push("val_loss", val_loss);
        row.push("bc_epochs", epochs as f64);
        let finished = rollout
            .as_ref()
            .map(|r| r.finished.as_slice())
            .unwrap_or(&[]);
        row.push("rollout_return", eval::mean_std(finished).0);
        row.push("learner_return", learner_return);
        Ok(row)
    }

    fn env_steps(&self) -> u64 {
        self.env_steps
    }

    /// The learner exists from round 0 on: the checkpoint before the first round (the run
    /// loop's initial one) holds none.
    fn checkpoint(&self) -> Result<Checkpoint> {
        let mut ck = Checkpoint::new();
        ck.set("rounds", self.rounds)?;
        ck.set("env_steps", self.env_steps)?;
        if let Some(learner) = &self.learner {
            ck.set("learner_spec", &learner.spec)?;
            ck.put("learner", &learner.params)?;
        }
        ck.put("aggregate", &self.aggregate)?;
        ck.put("rng", &self.rng)?;
        Ok(ck)
    }

    fn restore(&mut self, ck: &Restore<'_>) -> Result<()> {
        self.rounds = ck.u64("rounds")?;
        self.env_steps = ck.u64("env_steps")?;
        self.learner = match self.rounds {
            0 => None,
            _ => {
                let spec: ActorSpec = ck.parse("learner_spec")?;
                let mut learner = Actor::new(spec, &mut ChaCha8Rng::seed_from_u64(0))?;
                ck.take("learner", &mut learner.params)?;
                Some(learner)
            }
        };
        ck.take("aggregate", &mut self.aggregate)?;
        ck.take("rng", &mut self.rng)?;
        Ok(())
    }

    /// The learner's largest weight (none before round 0); DAgger learns no reward.
    fn vitals(&self) -> Result<Vitals> {
        let max_abs_weight = match &self.learner {
            Some(l) => l.params.max_abs()?,
            None => 0.0,
        };
        Ok(Vitals {
            max_abs_weight,
            max_abs_reward: None,
        })
    }
}
