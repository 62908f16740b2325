//! The adversarial-imitation base, shared by every method that trains a discriminator against
//! a reinforcement learner (GAIL, [`super::gail`]; AIRL is its discriminator kind
//! [`DiscKind::Airl`] with the `logit` reward form, [`super::airl`]; an off-policy variant adds
//! a [`Generator`], not a copy). One iteration (the paper's Algorithm 1):
//!
//! 1. the generator collects transitions; their `(s, a)` pairs (with windows for the attention
//!    discriminator, [`super::windows`]) go into the FIFO replay buffer R (lines 4-7);
//! 2. the discriminator trains on balanced minibatches: policy pairs from R (label 1) and expert
//!    pairs (label 0), loss Eq. (2) (lines 8-10; `discriminator_step.rs`);
//! 3. the collected pairs are relabelled with the reward form and the generator learns from
//!    them (line 11);
//! 4. with residual state normalization, its statistics are refreshed from R (expert states plus
//!    the policy states held) and the new input map goes to the networks (lines 12-13). The
//!    statistics stay fixed within an iteration; the first come from the expert alone (line 1).

pub(crate) mod absorbing;
mod checkpoint;
pub(crate) mod discriminator_step;
mod generator;
mod reward;

pub use generator::{Generator, Transitions};
pub use reward::RewardForm;

use super::airl::{self, AirlSpec};
use super::discriminator::{Batch, DiscKind, DiscOptimizer, Discriminator, DiscriminatorSpec};
use super::gail_config::GailConfig;
use super::replay::PairReplay;
use super::residual_state_norm::{compute_stats_of, NormSource, NormStats};
use super::windows::{policy_pairs, ExpertPairs, History};
use super::Demonstrations;
use crate::checkpoint::{Checkpoint, Restore};
use crate::nn::AdamConfig;
use crate::trainer::{Row, Trainer, Vitals};
use crate::Result;

/// A discriminator trained against the generator `G`.
pub struct Adversarial<G: Generator> {
    /// Hyperparameters (the discriminator's, the replay's and the state normalization's; the
    /// generator was built from the rest).
    pub config: GailConfig,
    /// The reinforcement learner.
    pub generator: G,
    /// The discriminator.
    pub disc: Discriminator,
    disc_opt: DiscOptimizer,
    /// Policy samples R.
    pub replay: PairReplay,
    expert: ExpertPairs,
    /// The running episodes' recent steps, for the windows of the next transitions.
    history: History,
    /// The normalization statistics in force, if normalization is on.
    pub norm: Option<NormStats>,
    /// The largest magnitude of the last iteration's rewards (for [`Trainer::vitals`]).
    reward_absmax: f64,
}

/// The real states of `states` (rows of width `d + 1` when `flagged`: absorbing states carry a
/// flag, and the statistics are of the real states), borrowed when there is nothing to drop.
fn unflagged(states: &[f32], d: usize, flagged: bool) -> std::borrow::Cow<'_, [f32]> {
    match flagged {
        true => absorbing::real_states(states, d).into(),
        false => states.into(),
    }
}

impl<G: Generator> Adversarial<G> {
    /// Imitates `demos` with `generator` as the learner; the discriminator is initialised from
    /// the generator's random stream.
    pub fn with_generator(
        mut generator: G,
        demos: &Demonstrations,
        config: GailConfig,
    ) -> Result<Self> {
        config.validate()?;
        let space = generator.action_space().clone();
        let is_airl = config.disc == DiscKind::Airl;
        let d = generator.obs_dim();
        let spec = DiscriminatorSpec {
            // With absorbing states, the discriminator's states carry a flag; AIRL's carry the
            // transition.
            obs_dim: match is_airl {
                true => airl::row_width(d + config.absorbing as usize),
                false => d + config.absorbing as usize,
            },
            n_actions: match &space {
                imitate_envs::Space::Discrete { n } => *n,
                imitate_envs::Space::Box { low, .. } => low.len(),
            },
            discrete: space.discrete_n().is_some(),
            hidden: config.disc_hidden.clone(),
            activation: config.disc_activation,
            kind: config.disc,
            history: config.history,
            attn_dim: config.attn_dim,
            airl: is_airl.then(|| AirlSpec {
                state_only: config.airl_state_only,
                gamma: generator.gamma(),
            }),
            spectral_norm: config.spectral_norm,
        };
        let disc = Discriminator::new(spec, generator.rng_mut())?;
        let disc_opt = disc.optimizer(AdamConfig::with_lr(config.disc_lr));
        let (d, k, w) = (generator.obs_dim(), disc.history(), disc.spec.act_width());
        let expert = match (is_airl, config.absorbing) {
            (true, absorbing) => {
                let (obs, next, t) = (&demos.obs, &demos.next_obs, &demos.terminated);
                let mut pairs = Batch {
                    obs: airl::rows(obs, next, t, d, absorbing),
                    actions: demos.actions.clone(),
                    hist_len: vec![0; demos.len()],
                    ..Batch::default()
                };
                if absorbing {
                    pairs = airl::absorbing_rows(&pairs, t, d, w);
                }
                ExpertPairs::from_flat(pairs.obs, pairs.actions, disc.spec.obs_dim, w)
            }
            (false, true) => absorbing::expert_pairs(demos, d, w),
            (false, false) => ExpertPairs::new(demos, d, w, k),
        };
        let mut base = Self {
            replay: PairReplay::new(config.replay_capacity, disc.spec.obs_dim, k, w),
            expert,
            history: History::new(generator.n_envs(), k),
            config,
            generator,
            disc,
            disc_opt,
            norm: None,
            reward_absmax: 0.0,
        };
        base.refresh_normalization()?;
        Ok(base)
    }

    /// The generator's rewards for the collected `batch` from the reward form, and with
    /// absorbing states the absorbing pair's reward, whose value is added to each terminal
    /// step's (`absorbing.rs`).
    fn rewards(&self, batch: &Batch, terminated: &[bool]) -> Result<(Vec<f32>, Option<f32>)> {
        let form = self.config.reward;
        if self.disc.needs_log_pi() {
            return self.airl_rewards(batch, terminated);
        }
        if !self.config.absorbing {
            return Ok((form.rewards(&self.disc.logits(batch)?)?, None));
        }
        let (d, w) = (self.generator.obs_dim(), self.disc.spec.act_width());
        let mut rewards = form.rewards(&self.disc.logits(&absorbing::flagged(batch, d))?)?;
        let pair = absorbing::absorbing_pair(d, w);
        let r_a = form.rewards(&self.disc.logits(&pair)?)?[0];
        absorbing::add_terminal_value(&mut rewards, terminated, r_a, self.generator.gamma());
        Ok((rewards, Some(r_a)))
    }

    /// AIRL's rewards of the collected `batch` (its rows and `log pi` made): the reward form
    /// of its logits, and with absorbing states the absorbing transition's reward (its
    /// `log pi` taken as 0, the dummy action's), whose value is added to each terminal step's.
    fn airl_rewards(&self, batch: &Batch, terminated: &[bool]) -> Result<(Vec<f32>, Option<f32>)> {
        let form = self.config.reward;
        let mut rewards = form.rewards(&self.disc.logits(batch)?)?;
        if !self.config.absorbing {
            return Ok((rewards, None));
        }
        let (d, w) = (self.generator.obs_dim(), self.disc.spec.act_width());
        let pair = Batch {
            obs: airl::absorbing_row(d),
            actions: vec![0.0; w],
            hist_len: vec![0],
            log_pi: vec![0.0],
            ..Batch::default()
        };
        let r_a = form.rewards(&self.disc.logits(&pair)?)?[0];
        absorbing::add_terminal_value(&mut rewards, terminated, r_a, self.generator.gamma());
        Ok((rewards, Some(r_a)))
    }

    /// The last transitions as discriminator pairs: with windows (advancing the histories), or
    /// as AIRL's `[s | s' | terminated]` rows ([`airl::rows`]).
    fn collected_pairs(&mut self) -> Batch {
        let t = self.generator.transitions();
        if !self.disc.needs_log_pi() {
            return policy_pairs(&t, &mut self.history);
        }
        let absorbing = self.config.absorbing;
        Batch {
            obs: airl::rows(t.obs, t.next_obs, t.terminated, t.obs_dim, absorbing),
            actions: t.actions.to_vec(),
            hist_len: vec![0; t.len()],
            ..Batch::default()
        }
    }

    /// The collected `batch` as the replay buffer holds it: with absorbing states, flagged
    /// (GAIL's pairs; AIRL's rows are already) and with the absorbing pair after each step
    /// that `terminated` its episode.
    fn stored_pairs(&self, batch: &Batch, terminated: &[bool]) -> Batch {
        let (d, w) = (self.generator.obs_dim(), self.disc.spec.act_width());
        match self.disc.needs_log_pi() {
            true => airl::absorbing_rows(batch, terminated, d, w),
            false => absorbing::with_absorbing(batch, terminated, d, w),
        }
    }

    /// Gives `batch` the current policy's `log pi(a|s)` of its pairs if the discriminator
    /// needs them (AIRL; 0 for the absorbing state's, whose action is a dummy).
    fn with_log_pi(&mut self, batch: &mut Batch) -> Result<()> {
        if !self.disc.needs_log_pi() {
            return Ok(());
        }
        let d = self.generator.obs_dim();
        if !self.config.absorbing {
            let s = airl::states(&batch.obs, d);
            batch.log_pi = self.generator.log_probs(&s, &batch.actions)?;
            return Ok(());
        }
        let w = self.disc.spec.act_width();
        let flagged = airl::states(&batch.obs, d + 1);
        let real: Vec<usize> = (0..batch.len())
            .filter(|&i| flagged[i * (d + 1) + d] == 0.0)
            .collect();
        let s: Vec<f32> = real
            .iter()
            .flat_map(|&i| flagged[i * (d + 1)..i * (d + 1) + d].iter().copied())
            .collect();
        let a: Vec<f32> = real
            .iter()
            .flat_map(|&i| batch.actions[i * w..(i + 1) * w].iter().copied())
            .collect();
        let lp = self.generator.log_probs(&s, &a)?;
        batch.log_pi = vec![0.0; batch.len()];
        real.iter().zip(lp).for_each(|(&i, v)| batch.log_pi[i] = v);
        Ok(())
    }

    /// The first `n` expert pairs (for exporting attention weights).
    pub fn expert_batch(&self, n: usize) -> Batch {
        self.expert.first(n)
    }

    /// Recomputes the normalization statistics from expert states plus the replay buffer's
    /// policy states (Algorithm 1, lines 12-13), or from the expert's alone once (`source`
    /// `expert`), and gives the networks the new input map.
    fn refresh_normalization(&mut self) -> Result<()> {
        let cfg = self.config.state_norm;
        let fixed = cfg.source == NormSource::Expert && self.norm.is_some();
        if !cfg.enabled() || fixed {
            return Ok(());
        }
        let d = self.generator.obs_dim();
        let flagged = self.config.absorbing;
        let expert = unflagged(self.expert.states(), d, flagged);
        let stats = match cfg.source {
            NormSource::Replay => {
                let policy = unflagged(self.replay.states(), d, flagged);
                compute_stats_of(&[&expert, &policy], d, &cfg)?
            }
            NormSource::Expert => compute_stats_of(&[&expert], d, &cfg)?,
        };
        self.apply_normalization(stats)
    }

    fn apply_normalization(&mut self, stats: NormStats) -> Result<()> {
        let cfg = self.config.state_norm;
        let t = stats.transform(cfg.residual)?;
        self.generator
            .set_input_transform(t.clone(), cfg.inputs.policy, cfg.inputs.value)?;
        let disc = match (cfg.inputs.disc, self.config.absorbing) {
            (false, _) => None,
            (true, false) => Some(t),
            (true, true) => Some(absorbing::widen(&t)?),
        };
        self.disc.set_input_transform(disc);
        self.norm = Some(stats);
        Ok(())
    }

    /// The state normalization's columns: guards hit, the largest network input over the
    /// policy's latest states (how far Eq. 5 stretches them) and the smallest mid-range.
    fn normalization_columns(&self, batch: &Batch, row: &mut Row) -> Result<()> {
        let Some(s) = &self.norm else {
            return Ok(());
        };
        row.push("norm_guarded_scale", s.guarded_scale as f64);
        row.push("norm_guarded_midrange", s.guarded_midrange as f64);
        let t = s.transform(self.config.state_norm.residual)?;
        let max = batch
            .obs
            .chunks(self.generator.obs_dim())
            .flat_map(|s| {
                s.iter()
                    .enumerate()
                    .map(|(i, &x)| (x * t.mul()[i] + t.add()[i]).abs())
            })
            .fold(0.0f32, f32::max);
        row.push("norm_input_absmax", max as f64);
        let min_mid = s
            .midrange
            .iter()
            .map(|m| m.abs())
            .fold(f64::INFINITY, f64::min);
        row.push("norm_min_abs_midrange", min_mid);
        Ok(())
    }
}

impl<G: Generator> Trainer for Adversarial<G> {
    fn iterate(&mut self) -> Result<Row> {
        self.generator.collect()?;
        let mut batch = self.collected_pairs();
        // Only absorbing states read the terminal flags.
        let terminated = if self.config.absorbing {
            let t = self.generator.transitions().terminated.to_vec();
            self.replay.push(&self.stored_pairs(&batch, &t));
            t
        } else {
            self.replay.push(&batch);
            Vec::new()
        };
        let d = self.train_discriminator()?;
        self.with_log_pi(&mut batch)?;
        let (rewards, absorbing_reward) = self.rewards(&batch, &terminated)?;
        let airl_reward = self.disc.airl_reward(&batch)?;
        self.reward_absmax = crate::divergence::max_abs([&rewards[..]]);
        let mut row = self.generator.learn(&rewards)?;
        if let Some(r) = absorbing_reward {
            row.push("absorbing_reward", r as f64);
        }
        if let Some(g) = airl_reward {
            let mean = g.iter().map(|&v| v as f64).sum::<f64>() / g.len().max(1) as f64;
            row.push("airl_reward_mean", mean);
        }
        self.refresh_normalization()?;
        let n = rewards.len().max(1) as f64;
        let mean_reward = rewards.iter().map(|&r| r as f64).sum::<f64>() / n;
        d.write_to(&mut row, mean_reward);
        self.normalization_columns(&batch, &mut row)?;
        Ok(row)
    }

    fn env_steps(&self) -> u64 {
        self.generator.env_steps()
    }

    fn checkpoint(&self) -> Result<Checkpoint> {
        self.save_state()
    }

    fn restore(&mut self, ck: &Restore<'_>) -> Result<()> {
        self.load_state(ck)
    }

    fn vitals(&self) -> Result<Vitals> {
        let generator = self.generator.max_abs_weight();
        Ok(Vitals {
            max_abs_weight: generator.max(self.disc.max_abs_weight()?),
            max_abs_reward: Some(self.reward_absmax),
        })
    }
}
