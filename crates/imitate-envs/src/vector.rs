//! `gymnasium.vector.SyncVectorEnv` with `autoreset_mode=AutoresetMode.SAME_STEP`.

use crate::{Action, Env, EnvError, Space};

/// Actions for every copy of a [`VecEnv`], flat and borrowed.
#[derive(Debug, Clone, Copy)]
pub enum VecActions<'a> {
    /// One discrete action per environment.
    Discrete(&'a [usize]),
    /// `num_envs * act_dim` floats, environment-major.
    Continuous(&'a [f32]),
}

/// A finished episode, reported by [`VecEnv::step`] (as `RecordEpisodeStatistics`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeStats {
    /// Which copy finished it.
    pub env_index: usize,
    /// Undiscounted return.
    pub ret: f64,
    /// Number of steps.
    pub len: usize,
}

/// N copies of one environment stepped together.
///
/// Auto-reset follows Gymnasium's `SAME_STEP` mode: when copy `i` terminates or truncates, it is
/// reset within the same `step` call, [`VecEnv::obs`] holds the first observation of the new
/// episode and [`VecEnv::final_obs`] the last observation of the old one (Gymnasium's
/// `info["final_obs"]`), which a learner needs to bootstrap truncated episodes.
pub struct VecEnv {
    envs: Vec<Box<dyn Env>>,
    obs_dim: usize,
    act_dim: usize,
    obs: Vec<f32>,
    final_obs: Vec<f32>,
    rewards: Vec<f64>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    ep_ret: Vec<f64>,
    ep_len: Vec<usize>,
    finished: Vec<EpisodeStats>,
    ready: bool,
}

impl VecEnv {
    /// Builds a vector of `num_envs` environments from a constructor.
    pub fn new(
        num_envs: usize,
        mut make: impl FnMut() -> Result<Box<dyn Env>, EnvError>,
    ) -> Result<Self, EnvError> {
        let envs = (0..num_envs.max(1))
            .map(|_| make())
            .collect::<Result<Vec<_>, _>>()?;
        let obs_dim = envs[0].observation_space().flat_dim();
        let act_dim = envs[0].action_space().flat_dim();
        let n = envs.len();
        Ok(Self {
            envs,
            obs_dim,
            act_dim,
            obs: vec![0.0; n * obs_dim],
            final_obs: vec![0.0; n * obs_dim],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            ep_ret: vec![0.0; n],
            ep_len: vec![0; n],
            finished: Vec::new(),
            ready: false,
        })
    }

    /// Number of copies.
    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }
    /// Width of one observation.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    /// The observation space of each copy.
    pub fn observation_space(&self) -> &Space {
        self.envs[0].observation_space()
    }
    /// The action space of each copy.
    pub fn action_space(&self) -> &Space {
        self.envs[0].action_space()
    }
    /// The Gymnasium id of the copies.
    pub fn id(&self) -> &str {
        self.envs[0].id()
    }

    /// Resets every copy; copy `i` is seeded with `seed + i` (Gymnasium's vector convention).
    pub fn reset(&mut self, seed: u64) -> &[f32] {
        for (i, env) in self.envs.iter_mut().enumerate() {
            let o = env.reset(Some(seed.wrapping_add(i as u64)));
            self.obs[i * self.obs_dim..(i + 1) * self.obs_dim].copy_from_slice(&o);
        }
        self.ep_ret.iter_mut().for_each(|r| *r = 0.0);
        self.ep_len.iter_mut().for_each(|l| *l = 0);
        self.finished.clear();
        self.ready = true;
        &self.obs
    }

    /// Steps every copy with its action, resetting finished ones (see the type's docs).
    pub fn step(&mut self, actions: VecActions<'_>) -> Result<(), EnvError> {
        if !self.ready {
            return Err(EnvError::NotReset);
        }
        let n = self.envs.len();
        let given = match actions {
            VecActions::Discrete(a) => a.len(),
            VecActions::Continuous(a) => a.len() / self.act_dim.max(1),
        };
        if given != n || matches!(actions, VecActions::Continuous(a) if a.len() != n * self.act_dim)
        {
            return Err(EnvError::InvalidAction(format!(
                "{n} environments need {n} actions, got {given}"
            )));
        }
        self.finished.clear();
        let d = self.obs_dim;
        for (i, env) in self.envs.iter_mut().enumerate() {
            let action = match actions {
                VecActions::Discrete(a) => Action::Discrete(a[i]),
                VecActions::Continuous(a) => {
                    Action::Continuous(&a[i * self.act_dim..(i + 1) * self.act_dim])
                }
            };
            let step = env.step(action)?;
            self.rewards[i] = step.reward;
            self.terminated[i] = step.terminated;
            self.truncated[i] = step.truncated;
            self.ep_ret[i] += step.reward;
            self.ep_len[i] += 1;
            let slot = i * d..(i + 1) * d;
            if step.terminated || step.truncated {
                self.final_obs[slot.clone()].copy_from_slice(&step.obs);
                self.finished.push(EpisodeStats {
                    env_index: i,
                    ret: self.ep_ret[i],
                    len: self.ep_len[i],
                });
                self.ep_ret[i] = 0.0;
                self.ep_len[i] = 0;
                let o = env.reset(None);
                self.obs[slot].copy_from_slice(&o);
            } else {
                self.obs[slot].copy_from_slice(&step.obs);
            }
        }
        Ok(())
    }

    /// Current observations, `num_envs * obs_dim`, environment-major.
    pub fn obs(&self) -> &[f32] {
        &self.obs
    }
    /// Last observation of the episode that copy `i` just finished (valid where done).
    pub fn final_obs(&self, i: usize) -> &[f32] {
        &self.final_obs[i * self.obs_dim..(i + 1) * self.obs_dim]
    }
    /// Rewards of the last step.
    pub fn rewards(&self) -> &[f64] {
        &self.rewards
    }
    /// `terminated` flags of the last step.
    pub fn terminated(&self) -> &[bool] {
        &self.terminated
    }
    /// `truncated` flags of the last step.
    pub fn truncated(&self) -> &[bool] {
        &self.truncated
    }
    /// Episodes that finished during the last step.
    pub fn finished(&self) -> &[EpisodeStats] {
        &self.finished
    }

    /// The state of every copy plus the episode counters, for exact resumption.
    pub fn save_state(&self) -> serde_json::Value {
        serde_json::json!({
            "envs": self.envs.iter().map(|e| e.save_state()).collect::<Vec<_>>(),
            "obs": self.obs,
            "ep_ret": self.ep_ret,
            "ep_len": self.ep_len,
        })
    }

    /// Restores what [`VecEnv::save_state`] produced. Returns whether the restoration is
    /// exact: an environment that cannot snapshot its state (a Python environment; its saved state is
    /// `null`) is instead reset with seed `fallback_seed + i`, and its running episode is lost.
    pub fn load_state(
        &mut self,
        state: &serde_json::Value,
        fallback_seed: u64,
    ) -> Result<bool, EnvError> {
        let bad = |w: &str| EnvError::BadState(format!("vector env: {w}"));
        let envs = state
            .get("envs")
            .and_then(|v| v.as_array())
            .ok_or_else(|| bad("missing `envs`"))?;
        if envs.len() != self.envs.len() {
            return Err(bad(&format!(
                "saved {} environments, this vector has {}",
                envs.len(),
                self.envs.len()
            )));
        }
        if envs.iter().any(|s| s.is_null()) {
            self.reset(fallback_seed);
            return Ok(false);
        }
        for (env, s) in self.envs.iter_mut().zip(envs) {
            env.load_state(s)?;
        }
        let get = |k: &str| state.get(k).cloned().ok_or_else(|| bad(k));
        let obs: Vec<f32> = serde_json::from_value(get("obs")?).map_err(|e| bad(&e.to_string()))?;
        let ep_ret: Vec<f64> =
            serde_json::from_value(get("ep_ret")?).map_err(|e| bad(&e.to_string()))?;
        let ep_len: Vec<usize> =
            serde_json::from_value(get("ep_len")?).map_err(|e| bad(&e.to_string()))?;
        if obs.len() != self.obs.len()
            || ep_ret.len() != self.envs.len()
            || ep_len.len() != ep_ret.len()
        {
            return Err(bad("array sizes do not match"));
        }
        self.obs = obs;
        self.ep_ret = ep_ret;
        self.ep_len = ep_len;
        self.ready = true;
        Ok(true)
    }
}
