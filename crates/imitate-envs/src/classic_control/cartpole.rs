//! CartPole-v1, ported line by line from Gymnasium 1.4.0
//! (`gymnasium/envs/classic_control/cartpole.py`, default arguments: `sutton_barto_reward=False`).
//!
//! The physics runs in float64 as in Gymnasium; observations are the float32 cast of the state.
//! The initial state is drawn uniformly from [-0.05, 0.05)^4, but from this crate's ChaCha8
//! generator rather than numpy's PCG64, so seeds do not give Gymnasium's initial states; parity
//! tests set the recorded initial state with [`CartPole::set_state`].

use crate::{Action, Env, EnvError, Space, Step};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

const GRAVITY: f64 = 9.8;
const MASSCART: f64 = 1.0;
const MASSPOLE: f64 = 0.1;
const LENGTH: f64 = 0.5; // half the pole's length
const FORCE_MAG: f64 = 10.0;
const TAU: f64 = 0.02;
const X_THRESHOLD: f64 = 2.4;

/// The cart-pole balancing task (without its time limit; [`crate::make`] adds the 500 steps).
pub struct CartPole {
    state: Option<[f64; 4]>,
    steps_beyond_terminated: Option<u64>,
    rng: ChaCha8Rng,
    obs_space: Space,
    act_space: Space,
}

#[derive(Serialize, Deserialize)]
struct Saved {
    state: Option<[f64; 4]>,
    steps_beyond_terminated: Option<u64>,
    rng: ChaCha8Rng,
}

impl Default for CartPole {
    fn default() -> Self {
        Self::new()
    }
}

impl CartPole {
    /// A fresh environment; call [`Env::reset`] before stepping.
    pub fn new() -> Self {
        let theta_threshold = Self::theta_threshold_radians() as f32;
        let x_threshold = X_THRESHOLD as f32;
        // Gymnasium's observation bounds: twice the termination thresholds, velocities unbounded.
        let high = vec![x_threshold * 2.0, f32::MAX, theta_threshold * 2.0, f32::MAX];
        let low = high.iter().map(|h| -h).collect();
        Self {
            state: None,
            steps_beyond_terminated: None,
            rng: ChaCha8Rng::seed_from_u64(0),
            obs_space: Space::Box { low, high },
            act_space: Space::Discrete { n: 2 },
        }
    }

    /// `12 * 2 * pi / 360`, the pole angle at which the episode terminates.
    pub fn theta_threshold_radians() -> f64 {
        12.0 * 2.0 * std::f64::consts::PI / 360.0
    }

    /// The float64 state `(x, x_dot, theta, theta_dot)`, if reset.
    pub fn state(&self) -> Option<[f64; 4]> {
        self.state
    }

    /// Sets the state exactly (as assigning `env.unwrapped.state` in Gymnasium) and starts a
    /// new episode from it. Returns the observation.
    pub fn set_state(&mut self, state: [f64; 4]) -> Vec<f32> {
        self.state = Some(state);
        self.steps_beyond_terminated = None;
        obs(&state)
    }
}

fn obs(s: &[f64; 4]) -> Vec<f32> {
    s.iter().map(|&v| v as f32).collect()
}

impl Env for CartPole {
    fn id(&self) -> &str {
        "CartPole-v1"
    }
    fn observation_space(&self) -> &Space {
        &self.obs_space
    }
    fn action_space(&self) -> &Space {
        &self.act_space
    }

    fn reset(&mut self, seed: Option<u64>) -> Vec<f32> {
        if let Some(seed) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        // np_random.uniform(low=-0.05, high=0.05, size=(4,)) computes low + (high-low) * U[0,1).
        let mut s = [0.0f64; 4];
        for v in &mut s {
            *v = -0.05 + 0.1 * self.rng.random::<f64>();
        }
        self.set_state(s)
    }

    fn step(&mut self, action: Action<'_>) -> Result<Step, EnvError> {
        self.act_space.check(&action)?;
        let [x, x_dot, theta, theta_dot] = self.state.ok_or(EnvError::NotReset)?;
        let force = if action == Action::Discrete(1) {
            FORCE_MAG
        } else {
            -FORCE_MAG
        };
        let total_mass = MASSPOLE + MASSCART;
        let polemass_length = MASSPOLE * LENGTH;
        let costheta = theta.cos();
        let sintheta = theta.sin();
        // https://coneural.org/florian/papers/05_cart_pole.pdf, as in Gymnasium.
        let temp = (force + polemass_length * (theta_dot * theta_dot) * sintheta) / total_mass;
        let thetaacc = (GRAVITY * sintheta - costheta * temp)
            / (LENGTH * (4.0 / 3.0 - MASSPOLE * (costheta * costheta) / total_mass));
        let xacc = temp - polemass_length * thetaacc * costheta / total_mass;
        // kinematics_integrator == "euler"
        let x = x + TAU * x_dot;
        let x_dot = x_dot + TAU * xacc;
        let theta = theta + TAU * theta_dot;
        let theta_dot = theta_dot + TAU * thetaacc;
        let state = [x, x_dot, theta, theta_dot];
        self.state = Some(state);

        let th = Self::theta_threshold_radians();
        // Written as in Gymnasium, comparison for comparison.
        #[allow(clippy::manual_range_contains)]
        let terminated = x < -X_THRESHOLD || x > X_THRESHOLD || theta < -th || theta > th;
        let reward = if !terminated {
            1.0
        } else if self.steps_beyond_terminated.is_none() {
            // The pole just fell: Gymnasium still pays 1.0 for this step.
            self.steps_beyond_terminated = Some(0);
            1.0
        } else {
            // Stepping past termination: Gymnasium warns and pays 0.
            *self.steps_beyond_terminated.get_or_insert(0) += 1;
            0.0
        };
        Ok(Step {
            obs: obs(&state),
            reward,
            terminated,
            truncated: false,
        })
    }

    fn save_state(&self) -> serde_json::Value {
        serde_json::to_value(Saved {
            state: self.state,
            steps_beyond_terminated: self.steps_beyond_terminated,
            rng: self.rng.clone(),
        })
        .unwrap_or(serde_json::Value::Null)
    }

    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), EnvError> {
        let saved: Saved = serde_json::from_value(state.clone())
            .map_err(|e| EnvError::BadState(format!("CartPole: {e}")))?;
        self.state = saved.state;
        self.steps_beyond_terminated = saved.steps_beyond_terminated;
        self.rng = saved.rng;
        Ok(())
    }
}
