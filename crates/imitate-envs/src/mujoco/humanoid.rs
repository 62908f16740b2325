//! Humanoid-v5, ported from Gymnasium 1.4.0 (`gymnasium/envs/mujoco/humanoid_v5.py`, default
//! arguments: `frame_skip=5`, `forward_reward_weight=1.25`, `ctrl_cost_weight=0.1`,
//! `contact_cost_weight=5e-7`, `contact_cost_range=(-inf, 10)`, `healthy_reward=5`,
//! `terminate_when_unhealthy=True`, `healthy_z_range=(1, 2)`, `reset_noise_scale=1e-2`,
//! `exclude_current_positions_from_observation=True` and cinert, cvel, qfrc_actuator and
//! cfrc_ext in the observation).

use super::{np_sum_f64, to_f32, unbounded, uniform, Saved, Sim};
use crate::{Action, Env, EnvError, Space, Step};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

const ID: &str = "Humanoid-v5";
const FRAME_SKIP: usize = 5;
const FORWARD_REWARD_WEIGHT: f64 = 1.25;
const CTRL_COST_WEIGHT: f64 = 0.1;
const CONTACT_COST_WEIGHT: f64 = 5e-7;
const CONTACT_COST_MAX: f64 = 10.0;
const HEALTHY_REWARD: f64 = 5.0;
const HEALTHY_Z_RANGE: (f64, f64) = (1.0, 2.0);
const RESET_NOISE_SCALE: f64 = 1e-2;

const TERM_NAMES: [&str; 8] = [
    "reward_survive",
    "reward_forward",
    "reward_ctrl",
    "reward_contact",
    "x_position",
    "y_position",
    "x_velocity",
    "y_velocity",
];

/// The 3-D humanoid walking forward (without its time limit; [`crate::make`] adds the 1000
/// steps). Terminates when the torso's height `qpos[2]` leaves (1, 2).
pub struct Humanoid {
    sim: Sim,
    rng: ChaCha8Rng,
    reset: bool,
    obs_space: Space,
    /// The last step's values, in the order of [`TERM_NAMES`].
    terms: [f64; 8],
    /// `mass_center` as the previous step left it: after `mj_step`, `xipos` belongs to the
    /// state before the last integration, so it cannot be recomputed from qpos on a restore.
    mass_center: [f64; 2],
}

#[derive(Serialize, Deserialize)]
struct Extra {
    terms: [f64; 8],
    mass_center: [f64; 2],
}

impl Humanoid {
    /// Loads `humanoid.xml` from [`super::assets_dir`]; an error (saying how to set MuJoCo up)
    /// when MuJoCo or the XML is missing. Call [`Env::reset`] before stepping.
    pub fn new() -> Result<Self, EnvError> {
        let sim = Sim::load("humanoid.xml", FRAME_SKIP)?;
        let m = sim.model();
        let nbody = m.ffi().nbody as usize;
        let nv = m.ffi().nv as usize;
        let nq = m.ffi().nq as usize;
        let n = (nq - 2) + nv + (nbody - 1) * 10 + (nbody - 1) * 6 + (nv - 6) + (nbody - 1) * 6;
        Ok(Self {
            sim,
            rng: ChaCha8Rng::seed_from_u64(0),
            reset: false,
            obs_space: unbounded(n),
            terms: [0.0; 8],
            mass_center: [0.0; 2],
        })
    }

    /// Starts an episode from `qpos`, `qvel` exactly (as `mj_resetData` then
    /// `set_state(qpos, qvel)`); returns the observation.
    pub fn set_state(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<Vec<f32>, EnvError> {
        self.sim.reset_to(qpos, qvel)?;
        self.reset = true;
        self.mass_center = self.compute_mass_center();
        Ok(to_f32(&self.observation_f64()))
    }

    /// `qpos` and `qvel` now.
    pub fn qpos_qvel(&self) -> (Vec<f64>, Vec<f64>) {
        (self.sim.data.qpos().to_vec(), self.sim.data.qvel().to_vec())
    }

    /// Gymnasium's float64 observation: `qpos[2:]`, `qvel`, `cinert[1:]`, `cvel[1:]`,
    /// `qfrc_actuator[6:]`, `cfrc_ext[1:]`; [`Env::step`] returns its float32 cast.
    pub fn observation_f64(&self) -> Vec<f64> {
        let d = &self.sim.data;
        let mut obs = Vec::with_capacity(self.obs_space.flat_dim());
        obs.extend_from_slice(&d.qpos()[2..]);
        obs.extend_from_slice(d.qvel());
        for c in &d.cinert()[1..] {
            obs.extend_from_slice(c);
        }
        for c in &d.cvel()[1..] {
            obs.extend_from_slice(c);
        }
        obs.extend_from_slice(&d.qfrc_actuator()[6..]);
        for c in &d.cfrc_ext()[1..] {
            obs.extend_from_slice(c);
        }
        obs
    }

    /// The last step's `info` values: `reward_survive`, `reward_forward`, `reward_ctrl`,
    /// `reward_contact` (which add up to the reward), `x_position`, `y_position`,
    /// `x_velocity`, `y_velocity`.
    pub fn terms(&self) -> Vec<(&'static str, f64)> {
        TERM_NAMES.iter().copied().zip(self.terms).collect()
    }

    /// `mass_center(model, data)`: the mass-weighted mean of `xipos`, x and y.
    fn compute_mass_center(&self) -> [f64; 2] {
        let mass = self.sim.model().body_mass();
        let xipos = self.sim.data.xipos();
        let mut num = [0.0f64; 2];
        for (m, p) in mass.iter().zip(xipos) {
            num[0] += m * p[0];
            num[1] += m * p[1];
        }
        let denom = np_sum_f64(mass);
        [num[0] / denom, num[1] / denom]
    }

    fn is_healthy(&self) -> bool {
        let z = self.sim.data.qpos()[2];
        HEALTHY_Z_RANGE.0 < z && z < HEALTHY_Z_RANGE.1
    }
}

impl Env for Humanoid {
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
        let (lo, hi) = (-RESET_NOISE_SCALE, RESET_NOISE_SCALE);
        let nq = self.sim.init_qpos.len();
        let nv = self.sim.init_qvel.len();
        let noise = uniform(&mut self.rng, lo, hi, nq);
        let qpos: Vec<f64> = self
            .sim
            .init_qpos
            .iter()
            .zip(&noise)
            .map(|(a, b)| a + b)
            .collect();
        let noise = uniform(&mut self.rng, lo, hi, nv);
        let qvel: Vec<f64> = self
            .sim
            .init_qvel
            .iter()
            .zip(&noise)
            .map(|(a, b)| a + b)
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
        let before = self.mass_center;
        self.sim.simulate(a, true);
        let after = self.compute_mass_center();
        self.mass_center = after;
        let dt = self.sim.dt();
        let x_velocity = (after[0] - before[0]) / dt;
        let y_velocity = (after[1] - before[1]) / dt;

        let healthy = self.is_healthy();
        let forward_reward = FORWARD_REWARD_WEIGHT * x_velocity;
        let healthy_reward = if healthy { HEALTHY_REWARD } else { 0.0 };
        let rewards = forward_reward + healthy_reward;
        // control_cost uses data.ctrl (the float32 action widened to float64).
        let d = &self.sim.data;
        let sq: Vec<f64> = d.ctrl().iter().map(|c| c * c).collect();
        let ctrl_cost = CTRL_COST_WEIGHT * np_sum_f64(&sq);
        let sq: Vec<f64> = d.cfrc_ext().iter().flatten().map(|c| c * c).collect();
        let contact_cost = (CONTACT_COST_WEIGHT * np_sum_f64(&sq)).min(CONTACT_COST_MAX);
        let costs = ctrl_cost + contact_cost;
        let reward = rewards - costs;
        let qpos = d.qpos();
        self.terms = [
            healthy_reward,
            forward_reward,
            -ctrl_cost,
            -contact_cost,
            qpos[0],
            qpos[1],
            x_velocity,
            y_velocity,
        ];
        Ok(Step {
            obs: to_f32(&self.observation_f64()),
            reward,
            terminated: !healthy,
            truncated: false,
        })
    }

    fn reward_terms(&self) -> Vec<(&'static str, f64)> {
        self.terms()
    }

    fn save_state(&self) -> serde_json::Value {
        serde_json::to_value(Saved {
            id: ID.to_string(),
            sim: self.sim.save(),
            rng: self.rng.clone(),
            reset: self.reset,
            extra: Extra {
                terms: self.terms,
                mass_center: self.mass_center,
            },
        })
        .unwrap_or(serde_json::Value::Null)
    }

    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), EnvError> {
        let saved: Saved<Extra> = serde_json::from_value(state.clone())
            .map_err(|e| EnvError::BadState(format!("{ID}: {e}")))?;
        if saved.id != ID {
            return Err(EnvError::BadState(format!(
                "a saved {} state given to {ID}",
                saved.id
            )));
        }
        self.sim.restore(&saved.sim, true)?;
        self.rng = saved.rng;
        self.reset = saved.reset;
        self.terms = saved.extra.terms;
        self.mass_center = saved.extra.mass_center;
        Ok(())
    }
}
