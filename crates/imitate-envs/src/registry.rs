//! Environments by Gymnasium id.

use crate::box2d::LunarLander;
use crate::classic_control::CartPole;
use crate::{Env, EnvError, TimeLimit};

/// What the registry knows about one id (as Gymnasium's `EnvSpec`).
#[derive(Debug, Clone, Copy)]
pub struct EnvSpec {
    /// Gymnasium id.
    pub id: &'static str,
    /// `max_episode_steps` of the registered `TimeLimit`.
    pub max_episode_steps: usize,
    /// Gymnasium's `reward_threshold`, the return at which the task counts as solved.
    pub reward_threshold: Option<f64>,
}

const SPECS: &[EnvSpec] = &[
    EnvSpec {
        id: "CartPole-v1",
        max_episode_steps: 500,
        reward_threshold: Some(475.0),
    },
    EnvSpec {
        id: "LunarLander-v3",
        max_episode_steps: 1000,
        reward_threshold: Some(200.0),
    },
    // Gymnasium 1.x: gym.make("LunarLander-v3", continuous=True), same spec.
    EnvSpec {
        id: "LunarLanderContinuous-v3",
        max_episode_steps: 1000,
        reward_threshold: Some(200.0),
    },
];

/// The ids [`make`] accepts.
pub fn registered_ids() -> Vec<&'static str> {
    SPECS.iter().map(|s| s.id).collect()
}

/// The spec registered under `id`.
pub fn spec(id: &str) -> Result<EnvSpec, EnvError> {
    SPECS
        .iter()
        .find(|s| s.id == id)
        .copied()
        .ok_or_else(|| EnvError::UnknownId {
            id: id.to_string(),
            known: registered_ids().join(", "),
        })
}

/// Creates the environment registered as `id`, with its time limit, as `gymnasium.make(id)`.
pub fn make(id: &str) -> Result<Box<dyn Env>, EnvError> {
    let spec = spec(id)?;
    match spec.id {
        "CartPole-v1" => Ok(Box::new(TimeLimit::new(
            CartPole::new(),
            spec.max_episode_steps,
        ))),
        "LunarLander-v3" => Ok(Box::new(TimeLimit::new(
            LunarLander::discrete(),
            spec.max_episode_steps,
        ))),
        "LunarLanderContinuous-v3" => Ok(Box::new(TimeLimit::new(
            LunarLander::continuous(),
            spec.max_episode_steps,
        ))),
        _ => unreachable!("every spec has a constructor"),
    }
}
