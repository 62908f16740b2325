//! Soft Q imitation learning (Reddy, Dragan & Levine 2020, "SQIL: Imitation Learning via
//! Reinforcement Learning with Sparse Rewards") on SAC: every minibatch is part the learner's
//! own transitions, rewarded 0, and part the expert's, rewarded 1, drawn from the
//! demonstrations kept in their own buffer (never overwritten); the rest is SAC. The expert's
//! transitions keep their terminal flags (a terminal one is not bootstrapped) and their next
//! states. The environment's rewards are logged (`ep_return_mean`), never learned from.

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
}

impl Default for SqilConfig {
    fn default() -> Self {
        Self {
            sac: SacConfig::default(),
            expert_fraction: 0.5,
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
        let expert = ExpertRows {
            demos: demos.clone(),
            obs_dim: d,
            act_dim: w,
            rows: config.expert_rows(),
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
    fn before_step(&mut self, _: &ReplayBuffer, _: &mut ChaCha8Rng) -> Result<()> {
        Ok(())
    }

    /// The learner's rows are rewarded 0; the last `rows` are replaced by expert transitions
    /// (one `random_range` draw each), rewarded 1.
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
        Ok(())
    }

    fn finish_row(&mut self, _: &mut Row) {}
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
        }
    }

    /// Of four rows, the first two stay the learner's with reward 0; the last two become
    /// expert transitions (state, action, next state and terminal flag of one transition)
    /// with reward 1.
    #[test]
    fn the_last_rows_become_expert_transitions_rewarded_one() {
        let mut hook = rows(2);
        let mut b = Batch {
            obs: vec![1.0; 8],
            actions: vec![0.5; 4],
            rewards: vec![3.0; 4],
            next_obs: vec![2.0; 8],
            dones: vec![1.0, 0.0, 1.0, 1.0],
        };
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
