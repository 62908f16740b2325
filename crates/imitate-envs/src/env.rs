//! The environment interface.

use crate::{Action, Space};

/// Errors raised by environments.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// The action is not an element of the action space.
    #[error("invalid action: {0}")]
    InvalidAction(String),
    /// `step` was called before the first `reset`.
    #[error("step() called before reset()")]
    NotReset,
    /// No environment is registered under this id.
    #[error("unknown environment id `{id}`; known ids: {known}")]
    UnknownId {
        /// The id asked for.
        id: String,
        /// The registered ids, comma separated.
        known: String,
    },
    /// The id is known but this build leaves it out (a cargo feature is off).
    #[error(
        "environment `{id}` needs imitate-envs built with `--features {feature}`; \
         run scripts/setup_mujoco.sh first and use the exports it prints"
    )]
    FeatureDisabled {
        /// The id asked for.
        id: String,
        /// The cargo feature of imitate-envs that provides it.
        feature: &'static str,
    },
    /// A native dependency (MuJoCo, its model files) is missing or the wrong version.
    #[error("{0}")]
    Setup(String),
    /// The id is registered at run time by a call that is still running.
    #[error("environment id `{0}` is already registered by a call that is still running")]
    IdInUse(String),
    /// An environment implemented outside Rust was interrupted (Ctrl-C inside a Python
    /// environment's `step`).
    #[error("interrupted inside the environment")]
    Interrupted,
    /// An environment implemented outside Rust (a Python `gymnasium.Env`) failed.
    #[error("{0}")]
    External(String),
    /// A saved environment state could not be restored.
    #[error("cannot restore environment state: {0}")]
    BadState(String),
}

/// The result of one `step`, as Gymnasium's `(obs, reward, terminated, truncated, info)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Observation after the step.
    pub obs: Vec<f32>,
    /// Reward for the transition.
    pub reward: f64,
    /// The episode reached a terminal state of the MDP (no bootstrapping past it).
    pub terminated: bool,
    /// The episode was cut short, e.g. by a time limit (the next state still has value).
    pub truncated: bool,
}

/// An environment with Gymnasium's semantics.
pub trait Env: Send {
    /// The Gymnasium id this environment implements, such as `"CartPole-v1"`.
    fn id(&self) -> &str;
    /// The observation space.
    fn observation_space(&self) -> &Space;
    /// The action space.
    fn action_space(&self) -> &Space;
    /// Starts an episode. `Some(seed)` reseeds the environment's generator first, as
    /// `env.reset(seed=seed)`; `None` continues from its current generator state.
    fn reset(&mut self, seed: Option<u64>) -> Vec<f32>;
    /// Advances one step. Actions outside the action space are errors, never clamped.
    fn step(&mut self, action: Action<'_>) -> Result<Step, EnvError>;
    /// Time limit after which episodes are truncated, if any.
    fn max_episode_steps(&self) -> Option<usize> {
        None
    }
    /// The last step's named reward terms and diagnostics, as Gymnasium's `info` dict holds
    /// them (e.g. `reward_forward`, `reward_ctrl`); empty for environments without any.
    fn reward_terms(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }
    /// The complete dynamic state (physics and generator), for checkpoints that resume exactly;
    /// `null` for an environment that cannot snapshot its state (a Python environment).
    fn save_state(&self) -> serde_json::Value;
    /// Restores a state produced by [`Env::save_state`].
    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), EnvError>;
}
