//! Absorbing states for terminal transitions (`gail.absorbing`; Kostrikov et al. 2019, DAC,
//! Section 4.2).
//!
//! Without them a terminal state is worth 0 to the learner, so a reward of one sign decides
//! by itself whether ending an episode pays: `-log D > 0` pays for living on, `log(1 - D) < 0`
//! for dying early, whatever the expert did. With them, the discriminator sees states widened
//! by a flag, `[s, 0]`, plus one absorbing pair `[0.., 1]` (action zeros; index 0 for a
//! discrete space) after each terminal transition, in the expert's data and in the policy's
//! alike; it learns how expert-like ending is. The learner is then paid for a terminal
//! transition as if the episode went on in the absorbing state forever: with the absorbing
//! pair's reward `r_a`, the value after a terminal step is `r_a / (1 - gamma)`, which is
//! added to that step's reward as `gamma r_a / (1 - gamma)` (the episode still ends there, so
//! returns and GAE are exactly those of the absorbing chain). Truncations are no terminal
//! states and get nothing. The MLP discriminator only (no windows).

use crate::imitation::discriminator::Batch;
use crate::imitation::windows::ExpertPairs;
use crate::imitation::Demonstrations;
use crate::nn::InputTransform;
use crate::Result;

/// `[s, 0]` for each state row of width `d`.
fn flag_rows(obs: &[f32], d: usize, out: &mut Vec<f32>) {
    for s in obs.chunks_exact(d) {
        out.extend_from_slice(s);
        out.push(0.0);
    }
}

/// Appends the absorbing pair `([0; d], 1)`, `w` zero action floats, to `out`.
fn push_absorbing(out: &mut Batch, d: usize, w: usize) {
    out.obs.extend(std::iter::repeat_n(0.0, d));
    out.obs.push(1.0);
    out.actions.extend(std::iter::repeat_n(0.0, w));
    out.hist_len.push(0);
}

/// The absorbing pair alone (states of width `d`, actions of `w` floats).
pub(crate) fn absorbing_pair(d: usize, w: usize) -> Batch {
    let mut b = Batch::default();
    push_absorbing(&mut b, d, w);
    b
}

/// `pairs` (window-less, states of width `d`) with their states flagged as real.
pub(crate) fn flagged(pairs: &Batch, d: usize) -> Batch {
    let mut obs = Vec::with_capacity(pairs.obs.len() + pairs.len());
    flag_rows(&pairs.obs, d, &mut obs);
    Batch {
        obs,
        actions: pairs.actions.clone(),
        hist_len: pairs.hist_len.clone(),
        ..Batch::default()
    }
}

/// `pairs` flagged, each followed by the absorbing pair where `terminated` says the step
/// ended its episode in a terminal state.
pub(crate) fn with_absorbing(pairs: &Batch, terminated: &[bool], d: usize, w: usize) -> Batch {
    let mut out = Batch::default();
    for (i, &done) in terminated.iter().enumerate().take(pairs.len()) {
        flag_rows(&pairs.obs[i * d..(i + 1) * d], d, &mut out.obs);
        out.actions
            .extend_from_slice(&pairs.actions[i * w..(i + 1) * w]);
        out.hist_len.push(0);
        if done {
            push_absorbing(&mut out, d, w);
        }
    }
    out
}

/// The demonstrations' pairs flagged, with the absorbing pair after every terminal step.
pub(crate) fn expert_pairs(demos: &Demonstrations, d: usize, w: usize) -> ExpertPairs {
    let pairs = Batch {
        obs: demos.obs.clone(),
        actions: demos.actions.clone(),
        hist_len: vec![0; demos.len()],
        ..Default::default()
    };
    let b = with_absorbing(&pairs, &demos.terminated, d, w);
    ExpertPairs::from_flat(b.obs, b.actions, d + 1, w)
}

/// The real states among flagged rows (width `d + 1`), without the flag: what the state
/// normalization's statistics are made of.
pub(crate) fn real_states(flagged: &[f32], d: usize) -> Vec<f32> {
    flagged
        .chunks_exact(d + 1)
        .filter(|r| r[d] == 0.0)
        .flat_map(|r| &r[..d])
        .copied()
        .collect()
}

/// `gamma r_a / (1 - gamma)`: what a terminal step is worth after it, in the absorbing state.
pub(crate) fn terminal_value(r_a: f32, gamma: f64) -> f32 {
    (gamma / (1.0 - gamma) * r_a as f64) as f32
}

/// Adds [`terminal_value`] to the reward of every terminal step.
pub(crate) fn add_terminal_value(rewards: &mut [f32], terminated: &[bool], r_a: f32, gamma: f64) {
    let v = terminal_value(r_a, gamma);
    for (r, _) in rewards.iter_mut().zip(terminated).filter(|(_, &t)| t) {
        *r += v;
    }
}

/// `t` widened to flagged states: the flag passes unchanged.
pub(crate) fn widen(t: &InputTransform) -> Result<InputTransform> {
    let mut mul = t.mul().to_vec();
    let mut add = t.add().to_vec();
    mul.push(1.0);
    add.push(0.0);
    let wide = InputTransform::new(mul, add)?;
    match t.clip() {
        // A clip below 1 would clip the flag: none of the project's maps has one.
        Some(c) => wide.with_clip(c),
        None => Ok(wide),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pairs(obs: &[f32], actions: &[f32]) -> Batch {
        Batch {
            obs: obs.to_vec(),
            actions: actions.to_vec(),
            hist_len: vec![0; actions.len()],
            ..Default::default()
        }
    }

    /// Two-feature states, one discrete action each; the second step ends its episode.
    #[test]
    fn terminal_steps_are_followed_by_the_flagged_absorbing_pair() {
        let p = pairs(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], &[1.0, 0.0, 1.0]);
        let b = with_absorbing(&p, &[false, true, false], 2, 1);
        let want_obs = [1., 2., 0., 3., 4., 0., 0., 0., 1., 5., 6., 0.];
        assert_eq!(b.obs, want_obs);
        assert_eq!(b.actions, [1.0, 0.0, 0.0, 1.0]);
        assert_eq!(b.hist_len, [0; 4]);
        assert_eq!(flagged(&p, 2).obs, [1., 2., 0., 3., 4., 0., 5., 6., 0.]);
        assert_eq!(absorbing_pair(2, 3).obs, [0., 0., 1.]);
        assert_eq!(absorbing_pair(2, 3).actions, [0.; 3]);
        assert_eq!(real_states(&b.obs, 2), [1., 2., 3., 4., 5., 6.]);
    }

    /// `gamma r_a / (1 - gamma)` on terminal steps only: 0.9 * -2 / 0.1 = -18.
    #[test]
    fn terminal_steps_get_the_absorbing_states_discounted_value() {
        let mut r = vec![1.0f32, 1.0, 1.0];
        add_terminal_value(&mut r, &[false, true, false], -2.0, 0.9);
        assert_eq!(r[0], 1.0);
        assert!((r[1] - (1.0 - 18.0)).abs() < 1e-5, "{r:?}");
        assert_eq!(r[2], 1.0);
    }

    /// The flag is neither scaled, shifted nor clipped away.
    #[test]
    fn the_widened_map_passes_the_flag() {
        let t = InputTransform::new(vec![2.0, 3.0], vec![1.0, -1.0])
            .and_then(|t| t.with_clip(5.0))
            .expect("map");
        let wide = widen(&t).expect("wide");
        assert_eq!(wide.mul(), [2.0, 3.0, 1.0]);
        assert_eq!(wide.add(), [1.0, -1.0, 0.0]);
        assert_eq!(wide.clip(), Some(5.0));
        let mut out = Vec::new();
        wide.apply_slice(&[1.0, 1.0, 1.0], &mut out);
        assert_eq!(out, [3.0, 2.0, 1.0]);
    }
}
