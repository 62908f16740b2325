//! Generalised advantage estimation (Schulman et al., 2016), with Gymnasium's two ways for an
//! episode to end.

use super::Rollout;

/// Computes advantages and returns (`advantage + value`) for a rollout, in its layout
/// (`t * n_envs + env`), with `rewards` in place of the rollout's own rewards.
///
/// `delta_t = r_t + gamma * V_next - V(s_t)`, `A_t = delta_t + gamma * lambda * c_t * A_{t+1}`,
/// where after a *terminated* step `V_next = 0` (the MDP ended), after a *truncated* step
/// `V_next = V(final_obs)` (the time limit cut an episode that still had value), otherwise the
/// value of the next state; `c_t` is 0 after either ending, since the next row starts a new
/// episode.
pub fn gae(rollout: &Rollout, rewards: &[f32], gamma: f64, lambda: f64) -> (Vec<f32>, Vec<f32>) {
    let (n_steps, n_envs) = (rollout.n_steps, rollout.n_envs);
    let len = n_steps * n_envs;
    let mut adv = vec![0.0f32; len];
    let mut ret = vec![0.0f32; len];
    for e in 0..n_envs {
        let mut next_adv = 0.0f64;
        for t in (0..n_steps).rev() {
            let i = t * n_envs + e;
            let value = rollout.values[i] as f64;
            let (next_value, cont) = if rollout.terminated[i] {
                (0.0, 0.0)
            } else if rollout.truncated[i] {
                (rollout.final_values[i] as f64, 0.0)
            } else if t + 1 < n_steps {
                (rollout.values[i + n_envs] as f64, 1.0)
            } else {
                (rollout.last_values[e] as f64, 1.0)
            };
            let delta = rewards[i] as f64 + gamma * next_value - value;
            next_adv = delta + gamma * lambda * cont * next_adv;
            adv[i] = next_adv as f32;
            ret[i] = (next_adv + value) as f32;
        }
    }
    (adv, ret)
}
