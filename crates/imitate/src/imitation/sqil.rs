//! Soft Q imitation learning (Reddy, Dragan & Levine 2020, "SQIL: Imitation Learning via
//! Reinforcement Learning with Sparse Rewards") on SAC: every minibatch is part the learner's
//! own transitions, rewarded 0, and part the expert's, rewarded 1, drawn from the
//! demonstrations kept in their own buffer (never overwritten); the rest is SAC. The expert's
//! transitions keep their terminal flags and their next states. The environment's rewards are
//! logged (`ep_return_mean`), never learned from.
//!
//! With absorbing states (`absorbing`, off by default; Kostrikov et al. 2019, Section 4.2) a
//! terminal transition is worth what SQIL would learn for the absorbing state were it a state
//! of its own: each terminal transition, the expert's and the learner's alike, leads to it, and
//! an absorbing row is rewarded 1 where it is the expert's, 0 where it is the learner's. Its
//! reward `r_a` is then the expert's share of the absorbing rows a minibatch would draw (one
//! after each terminal transition of either buffer, in each buffer's part of the batch), its
//! value `r_a / (1 - gamma)`, and a terminal transition's target gets `gamma r_a / (1 - gamma)`
//! more (it still bootstraps nothing). Without them an expert that ends its episodes (a lander
//! at rest) is worth imitating only until its last step: its terminal transition is worth 1, a
//! hover beside it up to `1 / (1 - gamma)`, so the learner learns not to finish. With them every
//! ending, a crash as much as a landing, is worth the absorbing state's value, which exceeds
//! that of the learner's own states (their Q sits near its replay's share of expert-like
//! states), so the learner learns to crash. The LunarLanderContinuous sweep
//! (`results/sweeps/LunarLanderContinuous-v3/sqil/`) chose the first.

use super::adversarial::absorbing;
use super::Demonstrations;
use crate::checkpoint::{Checkpoint, Restore};
use crate::policy::Actor;
use crate::rl::sac::LearnHook;
use crate::rl::{Batch, ReplayBuffer, Sac, SacConfig};
use crate::trainer::{Row, Trainer, Vitals};
use crate::{Error, Result};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// SQIL's hyperparameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SqilConfig {
    /// The SAC learner.
    pub sac: SacConfig,
    /// The fraction of every minibatch drawn from the demonstrations (the paper's balanced
    /// batches: one half).
    pub expert_fraction: f64,
    /// Terminal transitions lead to an absorbing state worth the expert's share of terminal
    /// transitions (see the module's documentation). A configuration saved before the field
    /// existed reads as `false`, how its run was trained, the default.
    #[serde(default)]
    pub absorbing: bool,
}

impl Default for SqilConfig {
    fn default() -> Self {
        Self {
            sac: SacConfig::default(),
            expert_fraction: 0.5,
            absorbing: false,
        }
    }
}

impl SqilConfig {
    /// Checks every value, naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        self.sac.validate()?;
        let f = self.expert_fraction;
        if !(f > 0.0 && f < 1.0) {
            return Err(Error::Config(format!(
                "sqil.expert_fraction (--expert-fraction): must be in (0, 1), got {f}"
            )));
        }
        if self.absorbing && self.sac.gamma >= 1.0 {
            return Err(Error::Config(
                "sqil.absorbing: an absorbing state's value r / (1 - gamma) needs sac.gamma \
                 below 1"
                    .into(),
            ));
        }
        let n = self.expert_rows();
        if n == 0 || n == self.sac.batch_size {
            return Err(Error::Config(format!(
                "sqil.expert_fraction (--expert-fraction): {f} of a minibatch of {} leaves no \
                 room for the expert's or the learner's transitions",
                self.sac.batch_size
            )));
        }
        Ok(())
    }

    /// Expert transitions per minibatch: the fraction of `sac.batch_size`, rounded.
    pub fn expert_rows(&self) -> usize {
        (self.expert_fraction * self.sac.batch_size as f64).round() as usize
    }
}

/// A SQIL learner: SAC with the demonstrations in their own buffer.
pub struct Sqil {
    /// Hyperparameters.
    pub config: SqilConfig,
    /// The learner.
    pub sac: Sac,
    expert: ExpertRows,
}

/// The demonstrations as SQIL's second buffer, with reward 1.
struct ExpertRows {
    demos: Demonstrations,
    obs_dim: usize,
    act_dim: usize,
    rows: usize,
    /// With absorbing states: the discount, and the absorbing reward of the current step.
    absorbing: Option<Absorbing>,
}

/// SQIL's absorbing state (see the module's documentation).
struct Absorbing {
    gamma: f64,
    /// The expert's part of each minibatch, as drawn (`rows` of the batch size).
    fraction: f64,
    /// The demonstrations' terminal transitions.
    expert_terminals: usize,
    /// `r_a`, set before each gradient step from the replay buffer's counts.
    reward: Option<f32>,
}

/// `r_a`: the expert's share of the absorbing rows of a minibatch whose part `f` is drawn from
/// `expert` transitions (`expert_terminals` of them terminal) and the rest from `own`
/// (`own_terminals`), each terminal transition followed by one absorbing row; 0 where neither
/// buffer has a terminal transition.
fn absorbing_reward(
    f: f64,
    (expert, expert_terminals): (usize, usize),
    (own, own_terminals): (usize, usize),
) -> f32 {
    let share = |n: usize, t: usize| match n + t {
        0 => 0.0,
        all => t as f64 / all as f64,
    };
    let e = f * share(expert, expert_terminals);
    let o = (1.0 - f) * share(own, own_terminals);
    match e + o {
        0.0 => 0.0,
        all => (e / all) as f32,
    }
}

impl Sqil {
    /// A SQIL learner imitating `demos` on `env_id` (continuous actions, or discrete ones with
    /// discrete SAC), seeded with `seed`.
    pub fn new(
        env_id: &str,
        demos: &Demonstrations,
        config: SqilConfig,
        seed: u64,
    ) -> Result<Self> {
        config.validate()?;
        let sac = Sac::new(env_id, config.sac.clone(), seed)?;
        let (d, w, n) = (sac.obs_dim(), sac.act_dim(), demos.len());
        if n == 0
            || demos.obs.len() != n * d
            || demos.next_obs.len() != n * d
            || demos.actions.len() != n * w
        {
            return Err(Error::Config(format!(
                "the demonstrations' transitions do not fit {env_id} ({d}-wide states, \
                 {w}-wide actions) or are empty"
            )));
        }
        let absorbing = config.absorbing.then(|| Absorbing {
            gamma: config.sac.gamma,
            fraction: config.expert_rows() as f64 / config.sac.batch_size as f64,
            expert_terminals: demos.terminated.iter().filter(|&&t| t).count(),
            reward: None,
        });
        let expert = ExpertRows {
            demos: demos.clone(),
            obs_dim: d,
            act_dim: w,
            rows: config.expert_rows(),
            absorbing,
        };
        Ok(Self {
            config,
            sac,
            expert,
        })
    }

    /// The policy.
    pub fn actor(&self) -> Result<Actor> {
        self.sac.actor()
    }
}

impl LearnHook for ExpertRows {
    /// With absorbing states: `r_a` from the demonstrations' and the replay buffer's counts.
    fn before_step(&mut self, replay: &ReplayBuffer, _: &mut ChaCha8Rng) -> Result<()> {
        if let Some(a) = self.absorbing.as_mut() {
            let expert = (self.demos.len(), a.expert_terminals);
            let own = (replay.len(), replay.terminals());
            a.reward = Some(absorbing_reward(a.fraction, expert, own));
        }
        Ok(())
    }

    /// The learner's rows are rewarded 0; the last `rows` are replaced by expert transitions
    /// (one `random_range` draw each), rewarded 1; with absorbing states every terminal row
    /// then gets `gamma r_a / (1 - gamma)` more.
    fn relabel(&mut self, batch: &mut Batch, rng: &mut ChaCha8Rng) -> Result<()> {
        let (d, w, b) = (self.obs_dim, self.act_dim, batch.rewards.len());
        let own = b - self.rows.min(b);
        batch.rewards.iter_mut().for_each(|r| *r = 0.0);
        let e = &self.demos;
        for k in own..b {
            let i = rng.random_range(0..e.len());
            batch.obs[k * d..(k + 1) * d].copy_from_slice(&e.obs[i * d..(i + 1) * d]);
            batch.actions[k * w..(k + 1) * w].copy_from_slice(&e.actions[i * w..(i + 1) * w]);
            batch.next_obs[k * d..(k + 1) * d].copy_from_slice(&e.next_obs[i * d..(i + 1) * d]);
            batch.rewards[k] = 1.0;
            batch.dones[k] = if e.terminated[i] { 1.0 } else { 0.0 };
        }
        if let Some(a) = &self.absorbing {
            let r_a = a.reward.ok_or_else(|| {
                Error::Config("SQIL's absorbing reward is set before each gradient step".into())
            })?;
            let v = absorbing::terminal_value(r_a, a.gamma);
            for (r, _) in batch
                .rewards
                .iter_mut()
                .zip(&batch.dones)
                .filter(|(_, &d)| d == 1.0)
            {
                *r += v;
            }
        }
        Ok(())
    }

    /// With absorbing states: the last step's `r_a` (`absorbing_reward`).
    fn finish_row(&mut self, row: &mut Row) {
        if let Some(a) = &self.absorbing {
            row.push("absorbing_reward", a.reward.map_or(f64::NAN, f64::from));
        }
    }
}

impl Trainer for Sqil {
    fn iterate(&mut self) -> Result<Row> {
        self.sac.iterate_with(&mut self.expert)
    }
    fn env_steps(&self) -> u64 {
        self.sac.env_steps
    }
    /// SAC's checkpoint (under `sac`): the demonstrations come from the run's configuration.
    fn checkpoint(&self) -> Result<Checkpoint> {
        let mut ck = Checkpoint::new();
        ck.nest("sac", self.sac.checkpoint()?);
        Ok(ck)
    }
    fn restore(&mut self, ck: &Restore<'_>) -> Result<()> {
        self.sac.restore(&ck.nested("sac")?)
    }
    fn vitals(&self) -> Result<Vitals> {
        self.sac.vitals()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Three expert transitions (2-wide states, 1-wide actions), the second terminal.
    fn rows(n: usize) -> ExpertRows {
        let space = imitate_envs::Space::Box {
            low: vec![-1.0],
            high: vec![1.0],
        };
        let mut d = Demonstrations::empty("X", 2, space, 0, true, None);
        for k in 0..3 {
            let k = k as f32;
            d.obs.extend([10.0 + k, 20.0 + k]);
            d.next_obs.extend([30.0 + k, 40.0 + k]);
            d.actions.push(0.1 * k);
            d.rewards.push(-5.0);
            d.terminated.push(k == 1.0);
            d.truncated.push(false);
        }
        ExpertRows {
            demos: d,
            obs_dim: 2,
            act_dim: 1,
            rows: n,
            absorbing: None,
        }
    }

    /// Four rows, the first learner row and (sometimes) an expert row terminal.
    fn batch() -> Batch {
        Batch {
            obs: vec![1.0; 8],
            actions: vec![0.5; 4],
            rewards: vec![3.0; 4],
            next_obs: vec![2.0; 8],
            dones: vec![1.0, 0.0, 1.0, 1.0],
        }
    }

    /// Of four rows, the first two stay the learner's with reward 0; the last two become
    /// expert transitions (state, action, next state and terminal flag of one transition)
    /// with reward 1.
    #[test]
    fn the_last_rows_become_expert_transitions_rewarded_one() {
        let mut hook = rows(2);
        let mut b = batch();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut seen = [false; 3];
        for _ in 0..20 {
            hook.relabel(&mut b, &mut rng).expect("relabel");
            assert_eq!(b.rewards, [0.0, 0.0, 1.0, 1.0]);
            assert_eq!(&b.obs[..4], [1.0; 4]);
            assert_eq!(&b.dones[..2], [1.0, 0.0]);
            for k in 2..4 {
                let i = (b.obs[2 * k] - 10.0) as usize;
                seen[i] = true;
                let f = i as f32;
                assert_eq!(&b.obs[2 * k..2 * k + 2], [10.0 + f, 20.0 + f]);
                assert_eq!(&b.next_obs[2 * k..2 * k + 2], [30.0 + f, 40.0 + f]);
                assert_eq!(b.actions[k], 0.1 * f);
                assert_eq!(b.dones[k], if i == 1 { 1.0 } else { 0.0 });
            }
        }
        assert_eq!(seen, [true; 3], "every expert transition is drawn");
    }

    /// Hand-computed shares: a quarter of each buffer's rows (with their absorbing rows) are
    /// absorbing, so `r_a` is the expert's part of the batch; with no terminal transition on
    /// one side, all or nothing.
    #[test]
    fn the_absorbing_reward_is_the_experts_share_of_absorbing_rows() {
        assert_eq!(absorbing_reward(0.5, (3, 1), (6, 2)), 0.5);
        assert_eq!(absorbing_reward(0.25, (3, 1), (6, 2)), 0.25);
        // Expert 1/4 of 1/2, learner 1/10 of 1/2: 0.125 / 0.175.
        let r = absorbing_reward(0.5, (3, 1), (9, 1));
        assert!((r - 0.125 / 0.175).abs() < 1e-6, "{r}");
        assert_eq!(absorbing_reward(0.5, (3, 1), (6, 0)), 1.0);
        assert_eq!(absorbing_reward(0.5, (3, 0), (6, 2)), 0.0);
        assert_eq!(absorbing_reward(0.5, (3, 0), (0, 0)), 0.0);
    }

    /// With absorbing states (gamma 0.9, so a value of 9 r_a is added) every terminal row, the
    /// learner's and the expert's, gets `9 r_a` more, `r_a` from the replay buffer's counts set
    /// before the step; a relabel before it is refused, and the row logs `r_a`.
    #[test]
    fn terminal_rows_get_the_absorbing_value_with_absorbing_states() {
        let mut hook = rows(2);
        hook.absorbing = Some(Absorbing {
            gamma: 0.9,
            fraction: 0.5,
            expert_terminals: 1,
            reward: None,
        });
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        assert!(hook.relabel(&mut batch(), &mut rng).is_err());
        // Six learner transitions, two terminal: r_a = 0.5 (as above, 3 expert rows, 1 terminal).
        let mut replay = ReplayBuffer::new(10, 2, 1).expect("replay");
        for k in 0..6 {
            replay.push(&[0.0, 0.0], &[0.0], 0.0, &[0.0, 0.0], k % 3 == 0);
        }
        hook.before_step(&replay, &mut rng).expect("before");
        let mut row = Row::default();
        hook.finish_row(&mut row);
        assert_eq!(row.get("absorbing_reward"), Some(0.5));
        for _ in 0..20 {
            let mut b = batch();
            hook.relabel(&mut b, &mut rng).expect("relabel");
            assert_eq!(
                &b.rewards[..2],
                [4.5, 0.0],
                "the learner's terminal row: 0 + 9 * 0.5"
            );
            for k in 2..4 {
                let want = if b.dones[k] == 1.0 { 5.5 } else { 1.0 };
                assert_eq!(b.rewards[k], want, "an expert row");
            }
        }
    }

    /// An old configuration (no `absorbing` field) reads as it was trained: without them, the
    /// default; with them a discount below 1 is needed.
    #[test]
    fn configurations_saved_before_absorbing_states_read_without_them() {
        let mut v = serde_json::to_value(SqilConfig::default()).expect("json");
        assert_eq!(v["absorbing"], false);
        v.as_object_mut().expect("object").remove("absorbing");
        let old: SqilConfig = serde_json::from_value(v).expect("old config");
        assert_eq!(old, SqilConfig::default());
        let mut c = SqilConfig {
            absorbing: true,
            ..SqilConfig::default()
        };
        c.sac.gamma = 1.0;
        let err = c.validate().expect_err("refused");
        assert!(err.to_string().contains("sqil.absorbing"), "{err}");
        c.absorbing = false;
        c.validate().expect("no absorbing state, no value");
    }

    /// The fraction must leave rows for both.
    #[test]
    fn fractions_that_leave_one_side_empty_are_refused() {
        for f in [0.0, 1.0, -0.5, f64::NAN, 0.001, 0.999] {
            let c = SqilConfig {
                expert_fraction: f,
                ..SqilConfig::default()
            };
            let err = c.validate().expect_err("refused");
            assert!(err.to_string().contains("--expert-fraction"), "{f}: {err}");
        }
        assert_eq!(SqilConfig::default().expert_rows(), 128);
    }
}
