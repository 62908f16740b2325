//! Discriminator-actor-critic (Kostrikov et al. 2019, "Discriminator-Actor-Critic: Addressing
//! Sample Inefficiency and Reward Bias in Adversarial Imitation Learning"): adversarial
//! imitation with SAC as the learner, off-policy.
//!
//! The discriminator (GAIL's, Eq. 2 of the paper: `D` is the probability that a pair is the
//! policy's) trains on pairs drawn from SAC's whole replay buffer against expert pairs, with a
//! gradient penalty, after every `disc_every` environment steps once learning has started; the
//! reward of every minibatch SAC samples is recomputed from the current discriminator just
//! before its gradient step ([`LearnHook`]), so no stored reward goes stale. With absorbing
//! states (`absorbing.rs` of the adversarial base), terminal transitions are scored as on-policy
//! GAIL scores them: the discriminator sees flagged states and one absorbing pair per terminal
//! transition, in the expert's data and the replay buffer's alike (drawn in proportion: a draw
//! over the buffer's transitions plus its terminal count), and a terminal transition's TD
//! target is its reward plus the absorbing state's value `gamma r_a / (1 - gamma)`, with no
//! bootstrap (DAC steps through the absorbing state instead; the value is the same but for
//! the entropy bonus, which SAC would also pay there). The environment's rewards are logged
//! (`ep_return_mean`), never learned from. With `state_norm`, the discriminator's states are
//! normalized with the demonstrations' statistics (fixed; the absorbing flag passes through),
//! so that the gradient penalty, taken in the network's input space, weighs every feature on
//! its own scale (Humanoid's contact forces span thousands, its joint angles tenths).

pub use super::dac_config::DacConfig;

use super::adversarial::absorbing;
use super::adversarial::discriminator_step::{balanced_labels, disc_step, penalty_of, DiscSums};
use super::discriminator::{Batch, DiscKind, DiscOptimizer, Discriminator, DiscriminatorSpec};
use super::residual_state_norm::{compute_stats, NormMode, NormSource, StateNormConfig};
use super::windows::ExpertPairs;
use super::Demonstrations;
use crate::checkpoint::{Checkpoint, Restore};
use crate::nn::engine::GradPenalty;
use crate::nn::{AdamConfig, InputTransform};
use crate::policy::Actor;
use crate::rl::sac::LearnHook;
use crate::rl::{self, ReplayBuffer, Sac};
use crate::trainer::{Row, Trainer, Vitals};
use crate::{Error, Result};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// A DAC learner: SAC and the discriminator that pays it.
pub struct Dac {
    /// The learner.
    pub sac: Sac,
    critic: Critic,
}

/// DAC's discriminator side: what SAC's [`LearnHook`] calls.
struct Critic {
    config: DacConfig,
    disc: Discriminator,
    disc_opt: DiscOptimizer,
    expert: ExpertPairs,
    penalty: Option<GradPenalty>,
    obs_dim: usize,
    act_width: usize,
    /// Calls of [`LearnHook::before_step`] so far (checkpointed: it paces `disc_every`).
    calls: u64,
    sums: DiscSums,
    reward_sum: f64,
    reward_count: u64,
    reward_absmax: f64,
    absorbing_reward: Option<f32>,
    labels: Vec<f32>,
    alphas: Vec<f32>,
    /// The discriminator's minibatch and the relabelled pairs, reused from step to step.
    batch: Batch,
    pairs: Batch,
    absorbing_pair: Batch,
}

impl Dac {
    /// A DAC learner imitating `demos` on `env_id` (continuous actions, or discrete ones with
    /// discrete SAC), seeded with `seed`; the discriminator is initialised from SAC's generator
    /// after SAC's networks.
    pub fn new(env_id: &str, demos: &Demonstrations, config: DacConfig, seed: u64) -> Result<Self> {
        config.validate()?;
        let mut sac = Sac::new(env_id, config.sac.clone(), seed)?;
        let (d, w) = (sac.obs_dim(), sac.act_dim());
        if demos.obs.len() != demos.len() * d || demos.actions.len() != demos.len() * w {
            return Err(Error::Config(format!(
                "the demonstrations' states or actions do not fit {env_id} ({d} and {w} wide)"
            )));
        }
        // A discrete action reaches the discriminator one-hot, as on-policy GAIL's.
        let n = sac.action_space().discrete_n();
        let spec = DiscriminatorSpec {
            obs_dim: d + config.absorbing as usize,
            n_actions: n.unwrap_or(w),
            discrete: n.is_some(),
            hidden: config.disc_hidden.clone(),
            activation: config.disc_activation,
            kind: DiscKind::Mlp,
            history: 0,
            attn_dim: 0,
            airl: None,
            spectral_norm: config.spectral_norm,
        };
        let mut disc = Discriminator::new(spec, &mut sac.rng)?;
        disc.set_input_transform(expert_normalization(&config, demos, d)?);
        let disc_opt = disc.optimizer(AdamConfig::with_lr(config.disc_lr));
        let penalty = penalty_of(config.grad_penalty, config.grad_penalty_target);
        let sums = DiscSums::with_columns(disc.layer_names(), penalty.is_some());
        let expert = match config.absorbing {
            true => absorbing::expert_pairs(demos, d, w),
            false => ExpertPairs::new(demos, d, w, 0),
        };
        let critic = Critic {
            labels: balanced_labels(config.disc_batch_size),
            config,
            disc,
            disc_opt,
            expert,
            penalty,
            obs_dim: d,
            act_width: w,
            calls: 0,
            sums,
            reward_sum: 0.0,
            reward_count: 0,
            reward_absmax: 0.0,
            absorbing_reward: None,
            alphas: Vec::new(),
            batch: Batch::default(),
            pairs: Batch::default(),
            absorbing_pair: absorbing::absorbing_pair(d, w),
        };
        Ok(Self { sac, critic })
    }

    /// Hyperparameters.
    pub fn config(&self) -> &DacConfig {
        &self.critic.config
    }

    /// The policy.
    pub fn actor(&self) -> Result<Actor> {
        self.sac.actor()
    }

    /// The discriminator's logits of `pairs` (flagged states with absorbing states).
    pub fn logits(&self, pairs: &Batch) -> Result<Vec<f32>> {
        Ok(self.critic.disc.logits(pairs)?.to_vec1::<f32>()?)
    }
}

/// The discriminator's input map of `config.state_norm` from the states of `demos` (`d`
/// wide), widened to pass the absorbing flag through; none without normalization.
fn expert_normalization(
    config: &DacConfig,
    demos: &Demonstrations,
    d: usize,
) -> Result<Option<InputTransform>> {
    if config.state_norm == NormMode::None {
        return Ok(None);
    }
    let norm = StateNormConfig {
        mode: config.state_norm,
        residual: false,
        source: NormSource::Expert,
        ..StateNormConfig::default()
    };
    let t = compute_stats(&demos.obs, d, &norm)?.transform(false)?;
    match config.absorbing {
        true => absorbing::widen(&t).map(Some),
        false => Ok(Some(t)),
    }
}

impl Critic {
    /// `n` policy pairs drawn from `replay` (flagged, with absorbing pairs in proportion to the
    /// terminal transitions held) into `out`.
    fn policy_pairs(&self, replay: &ReplayBuffer, n: usize, rng: &mut ChaCha8Rng, out: &mut Batch) {
        let absorbing = self.config.absorbing;
        let extra = if absorbing { replay.terminals() } else { 0 };
        for _ in 0..n {
            let j = rng.random_range(0..replay.len() + extra);
            match replay.pair(j) {
                Some((s, a)) => push_pair(out, s, a, absorbing),
                None => out.extend(&self.absorbing_pair),
            }
        }
    }

    /// The rewards of `pairs` from the reward form.
    fn rewards_of(&self, pairs: &Batch) -> Result<Vec<f32>> {
        self.config.reward.rewards(&self.disc.logits(pairs)?)
    }
}

/// Appends the pair `(s, a)`, its state flagged as real when `flag`.
fn push_pair(out: &mut Batch, s: &[f32], a: &[f32], flag: bool) {
    out.obs.extend_from_slice(s);
    if flag {
        out.obs.push(0.0);
    }
    out.actions.extend_from_slice(a);
    out.hist_len.push(0);
}

/// Empties `b` for reuse.
fn clear(b: &mut Batch) {
    b.obs.clear();
    b.actions.clear();
    b.hist_len.clear();
}

impl LearnHook for Critic {
    fn before_step(&mut self, replay: &ReplayBuffer, rng: &mut ChaCha8Rng) -> Result<()> {
        self.calls += 1;
        if self.calls % self.config.disc_every != 0 {
            return Ok(());
        }
        let b = self.config.disc_batch_size;
        let mut batch = std::mem::take(&mut self.batch);
        for _ in 0..self.config.disc_updates {
            clear(&mut batch);
            self.policy_pairs(replay, b, rng, &mut batch);
            for _ in 0..b {
                let i = rng.random_range(0..self.expert.len());
                self.expert.push(i, &mut batch);
            }
            let (disc, opt) = (&mut self.disc, &mut self.disc_opt);
            let step = disc_step(
                disc,
                opt,
                &batch,
                &self.labels,
                self.penalty,
                &mut self.alphas,
                rng,
            )
            .map_err(|e| match e {
                Error::NonFinite(what) => {
                    Error::NonFinite(format!("{what} at discriminator call {}", self.calls))
                }
                e => e,
            })?;
            self.sums.add(&step, b);
        }
        self.batch = batch;
        Ok(())
    }

    fn relabel(&mut self, batch: &mut rl::Batch, _: &mut ChaCha8Rng) -> Result<()> {
        let (d, w, absorbing) = (self.obs_dim, self.act_width, self.config.absorbing);
        let n = batch.rewards.len();
        let mut pairs = std::mem::take(&mut self.pairs);
        clear(&mut pairs);
        for (s, a) in batch.obs.chunks_exact(d).zip(batch.actions.chunks_exact(w)) {
            push_pair(&mut pairs, s, a, absorbing);
        }
        let rewards = self.rewards_of(&pairs);
        self.pairs = pairs;
        let mut r = rewards?;
        if absorbing {
            let r_a = self.rewards_of(&self.absorbing_pair)?[0];
            let terminal: Vec<bool> = batch.dones.iter().map(|&v| v == 1.0).collect();
            absorbing::add_terminal_value(&mut r, &terminal, r_a, self.config.sac.gamma);
            self.absorbing_reward = Some(r_a);
        }
        self.reward_sum += r.iter().map(|&v| v as f64).sum::<f64>();
        self.reward_count += n as u64;
        self.reward_absmax = self.reward_absmax.max(crate::divergence::max_abs([&r[..]]));
        batch.rewards = r;
        Ok(())
    }

    fn finish_row(&mut self, row: &mut Row) {
        let mean = match self.reward_count {
            0 => f64::NAN,
            n => self.reward_sum / n as f64,
        };
        row.push("disc_steps", self.sums.steps() as f64);
        self.sums.take().write_to(row, mean);
        if self.config.absorbing {
            let r = self.absorbing_reward.map_or(f64::NAN, |r| r as f64);
            row.push("absorbing_reward", r);
        }
        (self.reward_sum, self.reward_count) = (0.0, 0);
    }
}

impl Trainer for Dac {
    fn iterate(&mut self) -> Result<Row> {
        self.critic.reward_absmax = 0.0;
        self.sac.iterate_with(&mut self.critic)
    }
    fn env_steps(&self) -> u64 {
        self.sac.env_steps
    }
    /// SAC's checkpoint (under `sac`), the discriminator, its optimiser and the pacing counter.
    fn checkpoint(&self) -> Result<Checkpoint> {
        let mut ck = Checkpoint::new();
        ck.nest("sac", self.sac.checkpoint()?);
        ck.put("disc", &self.critic.disc)?;
        ck.put("disc_opt", &self.critic.disc_opt)?;
        ck.set("disc_calls", self.critic.calls)?;
        Ok(ck)
    }
    fn restore(&mut self, ck: &Restore<'_>) -> Result<()> {
        self.sac.restore(&ck.nested("sac")?)?;
        ck.take("disc", &mut self.critic.disc)?;
        ck.take("disc_opt", &mut self.critic.disc_opt)?;
        self.critic.calls = ck.u64("disc_calls")?;
        Ok(())
    }
    fn vitals(&self) -> Result<Vitals> {
        let sac = self.sac.vitals()?;
        Ok(Vitals {
            max_abs_weight: sac.max_abs_weight.max(self.critic.disc.max_abs_weight()?),
            max_abs_reward: Some(self.critic.reward_absmax),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::SacConfig;
    use rand::SeedableRng;

    const ENV: &str = "LunarLanderContinuous-v3";

    /// Three expert transitions of LunarLanderContinuous (8-wide states, 2-wide actions), the
    /// last one terminal.
    fn demos() -> Demonstrations {
        let space = imitate_envs::make(ENV).expect("env").action_space().clone();
        let mut d = Demonstrations::empty(ENV, 8, space, 0, true, None);
        for k in 0..3 {
            d.obs.extend((0..8).map(|j| 0.1 * (k * 8 + j) as f32));
            d.next_obs
                .extend((0..8).map(|j| 0.1 * (k * 8 + j + 1) as f32));
            d.actions.extend([0.5 - 0.3 * k as f32, -0.2]);
            d.rewards.push(0.0);
            d.terminated.push(k == 2);
            d.truncated.push(false);
        }
        d
    }

    fn dac(absorbing: bool) -> Dac {
        dac_with(absorbing, NormMode::None)
    }

    fn dac_with(absorbing: bool, state_norm: NormMode) -> Dac {
        let config = DacConfig {
            sac: SacConfig {
                hidden: vec![8],
                batch_size: 4,
                learning_starts: 10,
                ..SacConfig::default()
            },
            disc_hidden: vec![6],
            absorbing,
            state_norm,
            ..DacConfig::default()
        };
        Dac::new(ENV, &demos(), config, 3).expect("dac")
    }

    /// A minibatch of three transitions, the second terminal.
    fn minibatch() -> rl::Batch {
        rl::Batch {
            obs: (0..24).map(|v| v as f32 * 0.05 - 0.4).collect(),
            actions: vec![0.1, 0.2, -0.3, 0.4, 0.9, -0.9],
            rewards: vec![7.0; 3],
            next_obs: vec![0.0; 24],
            dones: vec![0.0, 1.0, 0.0],
        }
    }

    fn pairs(obs: &[f32], actions: &[f32]) -> Batch {
        Batch {
            obs: obs.to_vec(),
            actions: actions.to_vec(),
            hist_len: vec![0; actions.len() / 2],
            ..Batch::default()
        }
    }

    /// With absorbing states: `r = -x` of the flagged pair (the `logit` form), and the terminal
    /// transition gets `gamma r_a / (1 - gamma)` more, `r_a = -x` of the absorbing pair; the
    /// environment's rewards are gone.
    #[test]
    fn rewards_are_the_logit_of_flagged_pairs_plus_the_absorbing_value() {
        let mut dac = dac(true);
        let mut b = minibatch();
        let mut flagged = Vec::new();
        for s in b.obs.chunks(8) {
            flagged.extend_from_slice(s);
            flagged.push(0.0);
        }
        let x = dac.logits(&pairs(&flagged, &b.actions)).expect("logits");
        let mut absorbing = vec![0.0; 8];
        absorbing.push(1.0);
        let x_a = dac
            .logits(&pairs(&absorbing, &[0.0, 0.0]))
            .expect("absorbing")[0];
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        dac.critic.relabel(&mut b, &mut rng).expect("relabel");
        let v = (0.99 / (1.0 - 0.99) * -x_a as f64) as f32;
        let want = [-x[0], -x[1] + v, -x[2]];
        for (got, want) in b.rewards.iter().zip(want) {
            assert!(
                (got - want).abs() <= 1e-5 * want.abs().max(1.0),
                "{got} vs {want}"
            );
        }
        assert!(
            v.abs() > 1e-3,
            "the absorbing value should matter here: {v}"
        );
        assert_eq!(dac.critic.absorbing_reward, Some(-x_a));
    }

    /// With `state_norm` zscore the discriminator sees `(s - mean) / std` of the
    /// demonstrations' three states (feature j: 0.1 j, 0.8 + 0.1 j, 1.6 + 0.1 j, so mean
    /// 0.8 + 0.1 j and population std 0.8 sqrt(2/3)); the absorbing flag passes as it is.
    #[test]
    fn state_norm_feeds_the_discriminator_states_in_the_demonstrations_units() {
        let (plain, normed) = (dac(true), dac_with(true, NormMode::Zscore));
        let b = minibatch();
        let std = 0.8 * (2.0f64 / 3.0).sqrt();
        let (mut raw, mut z) = (Vec::new(), Vec::new());
        for s in b.obs.chunks(8) {
            raw.extend_from_slice(s);
            raw.push(0.0);
            z.extend(
                s.iter()
                    .enumerate()
                    .map(|(j, &x)| ((x as f64 - (0.8 + 0.1 * j as f64)) / std) as f32),
            );
            z.push(0.0);
        }
        raw.extend([0.0; 8].iter().chain(&[1.0]));
        z.extend(
            (0..8)
                .map(|j| (-(0.8 + 0.1 * j as f64) / std) as f32)
                .chain([1.0]),
        );
        let actions: Vec<f32> = b.actions.iter().copied().chain([0.0, 0.0]).collect();
        let got = normed.logits(&pairs(&raw, &actions)).expect("normalized");
        let want = plain.logits(&pairs(&z, &actions)).expect("by hand");
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() <= 1e-5, "{got:?} vs {want:?}");
        }
        let unnormalized = plain.logits(&pairs(&raw, &actions)).expect("raw");
        assert!(
            got.iter()
                .zip(&unnormalized)
                .any(|(g, u)| (g - u).abs() > 1e-3),
            "normalization should change the logits: {got:?} vs {unnormalized:?}"
        );
    }

    /// Without absorbing states the states go in unflagged and a terminal transition gets
    /// its pair's reward alone.
    #[test]
    fn without_absorbing_states_terminal_transitions_get_their_pair_reward() {
        let mut dac = dac(false);
        let mut b = minibatch();
        let x = dac.logits(&pairs(&b.obs, &b.actions)).expect("logits");
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        dac.critic.relabel(&mut b, &mut rng).expect("relabel");
        assert_eq!(b.rewards, vec![-x[0], -x[1], -x[2]]);
        assert_eq!(dac.critic.absorbing_reward, None);
    }

    /// Four transitions, two terminal: the absorbing pair is a third of the policy's draws,
    /// the rest are the buffer's flagged pairs.
    #[test]
    fn policy_pairs_draw_the_absorbing_pair_in_proportion_to_terminal_transitions() {
        let dac = dac(true);
        let mut replay = ReplayBuffer::new(10, 8, 2).expect("replay");
        for k in 0..4 {
            let s = [k as f32 + 1.0; 8];
            replay.push(&s, &[0.5, 0.5], 0.0, &s, k % 2 == 1);
        }
        assert_eq!(replay.terminals(), 2);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut out = Batch::default();
        let n = 6000;
        dac.critic.policy_pairs(&replay, n, &mut rng, &mut out);
        assert_eq!(out.obs.len(), n * 9);
        let rows: Vec<&[f32]> = out.obs.chunks(9).collect();
        let absorbing = rows.iter().filter(|r| r[8] == 1.0).count();
        let share = absorbing as f64 / n as f64;
        assert!((share - 1.0 / 3.0).abs() < 0.03, "{share}");
        for (r, a) in rows.iter().zip(out.actions.chunks(2)) {
            match r[8] {
                1.0 => assert!(r[..8].iter().chain(a).all(|&v| v == 0.0), "{r:?}"),
                _ => {
                    assert!(
                        (1..=4).any(|k| r[..8].iter().all(|&v| v == k as f32)),
                        "{r:?}"
                    );
                    assert_eq!(a, [0.5, 0.5]);
                }
            }
        }
    }
}
