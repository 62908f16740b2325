//! The on-policy rollout buffer (Stable-Baselines3's `RolloutBuffer`).

/// `n_steps` steps of `n_envs` environments, stored time-major: row `t * n_envs + env`.
#[derive(Debug, Clone, Default)]
pub struct Rollout {
    /// Steps per environment.
    pub n_steps: usize,
    /// Number of environments.
    pub n_envs: usize,
    /// Observation width.
    pub obs_dim: usize,
    /// Floats per action (1 for a discrete index).
    pub act_width: usize,
    /// Observations `s_t`, `len * obs_dim`.
    pub obs: Vec<f32>,
    /// Actions `a_t` as flat rows, `len * act_width` (for a box: the unclipped samples).
    pub actions: Vec<f32>,
    /// `log pi_old(a_t|s_t)`.
    pub log_probs: Vec<f32>,
    /// `V_old(s_t)`.
    pub values: Vec<f32>,
    /// The environment's own rewards.
    pub env_rewards: Vec<f32>,
    /// Episode ended in a terminal state after this step.
    pub terminated: Vec<bool>,
    /// Episode was truncated after this step.
    pub truncated: Vec<bool>,
    /// `V_old(final_obs)` where truncated, else 0.
    pub final_values: Vec<f32>,
    /// `V_old` of the observations that follow the last step, one per environment.
    pub last_values: Vec<f32>,
    /// Observation that followed each step (the final observation where an episode ended),
    /// `len * obs_dim`: the demonstrations' `next_obs`.
    pub next_obs: Vec<f32>,
}

impl Rollout {
    /// An empty buffer for the given sizes.
    pub fn new(n_steps: usize, n_envs: usize, obs_dim: usize, act_width: usize) -> Self {
        let len = n_steps * n_envs;
        Self {
            n_steps,
            n_envs,
            obs_dim,
            act_width,
            obs: Vec::with_capacity(len * obs_dim),
            next_obs: Vec::with_capacity(len * obs_dim),
            actions: Vec::with_capacity(len * act_width),
            log_probs: Vec::with_capacity(len),
            values: Vec::with_capacity(len),
            env_rewards: Vec::with_capacity(len),
            terminated: Vec::with_capacity(len),
            truncated: Vec::with_capacity(len),
            final_values: Vec::with_capacity(len),
            last_values: Vec::new(),
        }
    }

    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.log_probs.len()
    }

    /// Whether it holds no transition.
    pub fn is_empty(&self) -> bool {
        self.log_probs.is_empty()
    }

    /// Empties the buffer, keeping its allocations.
    pub fn clear(&mut self) {
        self.obs.clear();
        self.next_obs.clear();
        self.actions.clear();
        self.log_probs.clear();
        self.values.clear();
        self.env_rewards.clear();
        self.terminated.clear();
        self.truncated.clear();
        self.final_values.clear();
        self.last_values.clear();
    }
}
