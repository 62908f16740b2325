//! The generator of adversarial imitation: the reinforcement learner whose policy the
//! discriminator tells from the expert, and which learns from the discriminator's rewards.
//! PPO is one ([`Ppo`]); an off-policy learner implements the same trait.

pub use crate::imitation::windows::Transitions;

use crate::checkpoint::{Checkpoint, Restore};
use crate::nn::InputTransform;
use crate::policy::Actor;
use crate::rl::Ppo;
use crate::trainer::Row;
use crate::Result;
use imitate_envs::Space;
use rand_chacha::ChaCha8Rng;

/// A reinforcement learner driven by adversarial imitation.
pub trait Generator {
    /// Collects transitions with the current policy.
    fn collect(&mut self) -> Result<()>;
    /// The transitions of the last [`Generator::collect`].
    fn transitions(&self) -> Transitions<'_>;
    /// Learns from the last transitions with `rewards` (one each); returns its metrics.
    fn learn(&mut self, rewards: &[f32]) -> Result<Row>;
    /// The current policy's `log pi(a|s)` of each of the pairs `obs`, `actions` (flat rows).
    fn log_probs(&mut self, obs: &[f32], actions: &[f32]) -> Result<Vec<f32>>;
    /// Gives the policy and/or the value networks the state normalization's map.
    fn set_input_transform(&mut self, t: InputTransform, policy: bool, value: bool) -> Result<()>;
    /// The generator of every random draw (the discriminator's minibatches too).
    fn rng_mut(&mut self) -> &mut ChaCha8Rng;
    /// Environment steps taken so far.
    fn env_steps(&self) -> u64;
    /// Learning updates done so far.
    fn iteration(&self) -> u64;
    /// Observation width.
    fn obs_dim(&self) -> usize;
    /// Action space.
    fn action_space(&self) -> &Space;
    /// Environments collected from in parallel.
    fn n_envs(&self) -> usize;
    /// The discount of its returns (what an absorbing state's value is discounted by).
    fn gamma(&self) -> f64;
    /// The policy.
    fn actor(&self) -> &Actor;
    /// The policy, keeping nothing else.
    fn into_actor(self) -> Actor;
    /// The largest magnitude among its trained parameters (for [`crate::divergence`]).
    fn max_abs_weight(&self) -> f64;
    /// Everything a resume needs.
    fn checkpoint(&self) -> Result<Checkpoint>;
    /// Restores a checkpoint.
    fn restore(&mut self, ck: &Restore<'_>) -> Result<()>;
}

impl Generator for Ppo {
    fn collect(&mut self) -> Result<()> {
        Ppo::collect(self)
    }
    fn transitions(&self) -> Transitions<'_> {
        let ro = self.rollout();
        Transitions {
            n_envs: ro.n_envs,
            obs_dim: ro.obs_dim,
            act_width: ro.act_width,
            obs: &ro.obs,
            next_obs: &ro.next_obs,
            actions: &ro.actions,
            terminated: &ro.terminated,
            truncated: &ro.truncated,
        }
    }
    fn learn(&mut self, rewards: &[f32]) -> Result<Row> {
        let stats = self.update(rewards)?;
        Ok(self.metrics_row(&stats))
    }
    fn log_probs(&mut self, obs: &[f32], actions: &[f32]) -> Result<Vec<f32>> {
        Ppo::log_probs(self, obs, actions)
    }
    fn set_input_transform(&mut self, t: InputTransform, policy: bool, value: bool) -> Result<()> {
        Ppo::set_input_transform(self, t, policy, value)
    }
    fn rng_mut(&mut self) -> &mut ChaCha8Rng {
        Ppo::rng_mut(self)
    }
    fn env_steps(&self) -> u64 {
        Ppo::env_steps(self)
    }
    fn iteration(&self) -> u64 {
        Ppo::iteration(self)
    }
    fn obs_dim(&self) -> usize {
        Ppo::obs_dim(self)
    }
    fn action_space(&self) -> &Space {
        Ppo::action_space(self)
    }
    fn n_envs(&self) -> usize {
        self.config().n_envs
    }
    fn gamma(&self) -> f64 {
        self.config().gamma
    }
    fn actor(&self) -> &Actor {
        Ppo::actor(self)
    }
    fn into_actor(self) -> Actor {
        Ppo::into_actor(self)
    }
    fn max_abs_weight(&self) -> f64 {
        Ppo::max_abs_weight(self)
    }
    fn checkpoint(&self) -> Result<Checkpoint> {
        Ppo::checkpoint(self)
    }
    fn restore(&mut self, ck: &Restore<'_>) -> Result<()> {
        Ppo::restore(self, ck)
    }
}
