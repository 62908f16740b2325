//! HalfCheetah-v5, ported from Gymnasium 1.4.0 (`gymnasium/envs/mujoco/half_cheetah_v5.py`,
//! default arguments: `frame_skip=5`, `forward_reward_weight=1.0`, `ctrl_cost_weight=0.1`,
//! `reset_noise_scale=0.1`, `exclude_current_positions_from_observation=True`).

use super::{standard_normal, to_f32, unbounded, uniform, Saved, Sim};
use crate::{Action, Env, EnvError, Space, Step};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const ID: &str = "HalfCheetah-v5";
const FRAME_SKIP: usize = 5;
const FORWARD_REWARD_WEIGHT: f64 = 1.0;
const CTRL_COST_WEIGHT: f32 = 0.1;
const RESET_NOISE_SCALE: f64 = 0.1;

/// The planar cheetah running forward (without its time limit; [`crate::make`] adds the 1000
/// steps). Never terminates.
pub struct HalfCheetah {
    sim: Sim,
    rng: ChaCha8Rng,
    reset: bool,
    obs_space: Space,
    terms: [(&'static str, f64); 4],
}

impl HalfCheetah {
    /// Loads `half_cheetah.xml` from [`super::assets_dir`]; an error (saying how to set MuJoCo
    /// up) when MuJoCo or the XML is missing. Call [`Env::reset`] before stepping.
    pub fn new() -> Result<Self, EnvError> {
        let sim = Sim::load("half_cheetah.xml", FRAME_SKIP)?;
        let n = sim.init_qpos.len() + sim.init_qvel.len() - 1;
        Ok(Self {
            sim,
            rng: ChaCha8Rng::seed_from_u64(0),
            reset: false,
            obs_space: unbounded(n),
            terms: [
                ("reward_forward", 0.0),
                ("reward_ctrl", 0.0),
                ("x_position", 0.0),
                ("x_velocity", 0.0),
            ],
        })
    }

    /// Starts an episode from `qpos`, `qvel` exactly (as `mj_resetData` then
    /// `set_state(qpos, qvel)`); returns the observation.
    pub fn set_state(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<Vec<f32>, EnvError> {
        self.sim.reset_to(qpos, qvel)?;
        self.reset = true;
        Ok(to_f32(&self.observation_f64()))
    }

    /// `qpos` and `qvel` now.
    pub fn qpos_qvel(&self) -> (Vec<f64>, Vec<f64>) {
        (self.sim.data.qpos().to_vec(), self.sim.data.qvel().to_vec())
    }

    /// Gymnasium's float64 observation `(qpos[1:], qvel)`; [`Env::step`] returns its float32 cast.
    pub fn observation_f64(&self) -> Vec<f64> {
        let d = &self.sim.data;
        let mut obs = Vec::with_capacity(self.obs_space.flat_dim());
        obs.extend_from_slice(&d.qpos()[1..]);
        obs.extend_from_slice(d.qvel());
        obs
    }

    /// The last step's `info` values: `reward_forward`, `reward_ctrl`, `x_position`,
    /// `x_velocity` (reward = reward_forward + reward_ctrl).
    pub fn terms(&self) -> &[(&'static str, f64)] {
        &self.terms
    }
}

impl Env for HalfCheetah {
    fn id(&self) -> &str {
        ID
    }
    fn observation_space(&self) -> &Space {
        &self.obs_space
    }
    fn action_space(&self) -> &Space {
        &self.sim.action_space
    }

    fn reset(&mut self, seed: Option<u64>) -> Vec<f32> {
        if let Some(seed) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        let nq = self.sim.init_qpos.len();
        let nv = self.sim.init_qvel.len();
        let noise = uniform(&mut self.rng, -RESET_NOISE_SCALE, RESET_NOISE_SCALE, nq);
        let qpos: Vec<f64> = self
            .sim
            .init_qpos
            .iter()
            .zip(&noise)
            .map(|(a, b)| a + b)
            .collect();
        let noise = standard_normal(&mut self.rng, nv);
        let qvel: Vec<f64> = self
            .sim
            .init_qvel
            .iter()
            .zip(&noise)
            .map(|(a, b)| a + RESET_NOISE_SCALE * b)
            .collect();
        self.set_state(&qpos, &qvel)
            .expect("qpos and qvel have the model's sizes")
    }

    fn step(&mut self, action: Action<'_>) -> Result<Step, EnvError> {
        self.sim.action_space.check(&action)?;
        if !self.reset {
            return Err(EnvError::NotReset);
        }
        let Action::Continuous(a) = action else {
            unreachable!("checked against a Box space")
        };
        let x_before = self.sim.data.qpos()[0];
        self.sim.simulate(a, false);
        let x_after = self.sim.data.qpos()[0];
        let x_velocity = (x_after - x_before) / self.sim.dt();
        let forward_reward = FORWARD_REWARD_WEIGHT * x_velocity;
        // `0.1 * np.sum(np.square(action))` on the float32 action stays float32 (NumPy 2).
        let mut sq = 0.0f32;
        for &x in a {
            sq += x * x;
        }
        let ctrl_cost = f64::from(CTRL_COST_WEIGHT * sq);
        let reward = forward_reward - ctrl_cost;
        self.terms = [
            ("reward_forward", forward_reward),
            ("reward_ctrl", -ctrl_cost),
            ("x_position", x_after),
            ("x_velocity", x_velocity),
        ];
        Ok(Step {
            obs: to_f32(&self.observation_f64()),
            reward,
            terminated: false,
            truncated: false,
        })
    }

    fn reward_terms(&self) -> Vec<(&'static str, f64)> {
        self.terms.to_vec()
    }

    fn save_state(&self) -> serde_json::Value {
        serde_json::to_value(Saved {
            id: ID.to_string(),
            sim: self.sim.save(),
            rng: self.rng.clone(),
            reset: self.reset,
            extra: self.terms.map(|(_, v)| v),
        })
        .unwrap_or(serde_json::Value::Null)
    }

    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), EnvError> {
        let saved: Saved<[f64; 4]> = serde_json::from_value(state.clone())
            .map_err(|e| EnvError::BadState(format!("{ID}: {e}")))?;
        if saved.id != ID {
            return Err(EnvError::BadState(format!(
                "a saved {} state given to {ID}",
                saved.id
            )));
        }
        self.sim.restore(&saved.sim, false)?;
        self.rng = saved.rng;
        self.reset = saved.reset;
        for (t, v) in self.terms.iter_mut().zip(saved.extra) {
            t.1 = v;
        }
        Ok(())
    }
}
