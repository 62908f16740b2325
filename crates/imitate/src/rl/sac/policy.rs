//! SAC's policy for either kind of action space: the tanh-squashed Gaussian on a box
//! (Haarnoja et al. 2018), the categorical policy on a discrete space (Christodoulou 2019).

use super::{CategoricalPolicy, SquashedPolicy};
use crate::nn::engine::{self, Tape};
use crate::nn::Activation;
use crate::policy::{Actor, ActorSpec};
use crate::Result;
use imitate_envs::Space;
use rand_chacha::ChaCha8Rng;

/// The policy SAC trains, by action space.
pub enum SacPolicy {
    /// Continuous actions.
    Squashed(SquashedPolicy),
    /// Discrete actions.
    Categorical(CategoricalPolicy),
}

impl SacPolicy {
    /// A fresh policy for `space` (ReLU layers of `hidden`), drawn from `rng`.
    pub fn new(
        obs_dim: usize,
        space: &Space,
        hidden: &[usize],
        rng: &mut ChaCha8Rng,
    ) -> Result<Self> {
        let spec = ActorSpec {
            obs_dim,
            action_space: space.clone(),
            hidden: hidden.to_vec(),
            activation: Activation::Relu,
            input_transform: false,
            squashed: space.discrete_n().is_none(),
        };
        Ok(match space {
            Space::Box { .. } => Self::Squashed(SquashedPolicy::new(spec, rng)?),
            Space::Discrete { .. } => Self::Categorical(CategoricalPolicy::new(spec, rng)?),
        })
    }

    /// The network.
    pub fn net(&self) -> &engine::Mlp {
        match self {
            Self::Squashed(p) => p.net(),
            Self::Categorical(p) => p.net(),
        }
    }

    /// The network, mutably (for the optimiser and restoring).
    pub fn net_mut(&mut self) -> &mut engine::Mlp {
        match self {
            Self::Squashed(p) => p.net_mut(),
            Self::Categorical(p) => p.net_mut(),
        }
    }

    /// Action rows for the observations: sampled with `rng`, the policy's mode without.
    pub fn act(
        &self,
        obs: &[f32],
        rng: Option<&mut ChaCha8Rng>,
        tape: &mut Tape,
    ) -> Result<Vec<f32>> {
        match self {
            Self::Squashed(p) => p.act(obs, rng, tape),
            Self::Categorical(p) => p.act(obs, rng, tape),
        }
    }

    /// The policy as a candle [`Actor`].
    pub fn actor(&self) -> Result<Actor> {
        match self {
            Self::Squashed(p) => p.actor(),
            Self::Categorical(p) => p.actor(),
        }
    }
}
