//! `gymnasium.wrappers.TimeLimit`.

use crate::{Action, Env, EnvError, Space, Step};

/// Truncates episodes after `max_episode_steps` steps, as `gymnasium.wrappers.TimeLimit`:
/// the step that reaches the limit returns `truncated = true` (and may also be `terminated`).
pub struct TimeLimit<E> {
    inner: E,
    max_episode_steps: usize,
    elapsed: usize,
}

impl<E: Env> TimeLimit<E> {
    /// Wraps `inner` with a limit of `max_episode_steps` steps per episode.
    pub fn new(inner: E, max_episode_steps: usize) -> Self {
        Self {
            inner,
            max_episode_steps,
            elapsed: 0,
        }
    }

    /// The wrapped environment.
    pub fn inner(&self) -> &E {
        &self.inner
    }

    /// The wrapped environment, mutably.
    pub fn inner_mut(&mut self) -> &mut E {
        &mut self.inner
    }
}

impl<E: Env> Env for TimeLimit<E> {
    fn id(&self) -> &str {
        self.inner.id()
    }
    fn observation_space(&self) -> &Space {
        self.inner.observation_space()
    }
    fn action_space(&self) -> &Space {
        self.inner.action_space()
    }
    fn reset(&mut self, seed: Option<u64>) -> Vec<f32> {
        self.elapsed = 0;
        self.inner.reset(seed)
    }
    fn step(&mut self, action: Action<'_>) -> Result<Step, EnvError> {
        let mut step = self.inner.step(action)?;
        self.elapsed += 1;
        if self.elapsed >= self.max_episode_steps {
            step.truncated = true;
        }
        Ok(step)
    }
    fn max_episode_steps(&self) -> Option<usize> {
        Some(self.max_episode_steps)
    }
    fn reward_terms(&self) -> Vec<(&'static str, f64)> {
        self.inner.reward_terms()
    }
    fn save_state(&self) -> serde_json::Value {
        match self.inner.save_state() {
            // An inner environment without snapshots makes the wrapper one too.
            serde_json::Value::Null => serde_json::Value::Null,
            inner => serde_json::json!({ "elapsed": self.elapsed, "inner": inner }),
        }
    }
    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), EnvError> {
        let elapsed = state
            .get("elapsed")
            .and_then(|v| v.as_u64())
            .ok_or_else(|| EnvError::BadState("TimeLimit: missing `elapsed`".into()))?;
        let inner = state
            .get("inner")
            .ok_or_else(|| EnvError::BadState("TimeLimit: missing `inner`".into()))?;
        self.inner.load_state(inner)?;
        self.elapsed = elapsed as usize;
        Ok(())
    }
}
