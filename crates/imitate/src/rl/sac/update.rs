//! One SAC gradient step on the engine: the Q-networks' TD step, the delayed policy and
//! temperature steps, and the target update (CleanRL's `sac_continuous_action.py`), with every
//! buffer kept between steps. The discrete policy's TD and policy steps are in
//! `update_discrete.rs`; the schedule, the optimiser steps and the temperature are shared.

use super::networks::{PolicySample, SquashedPolicy, TwinQ};
use super::update_discrete::DiscreteWork;
use super::LearnHook;
use super::{Sac, SacPolicy, StepSums};
use crate::nn::engine::{self, Grads, Mlp, Tape};
use crate::rl::Batch;
use crate::{Error, Result};
use rand::Rng;

/// The buffers of a gradient step, sized on first use and reused after.
#[derive(Default)]
pub(super) struct Workspace {
    pub(super) batch: Batch,
    pub(super) noise: Vec<f32>,
    pub(super) next: PolicySample,
    pub(super) pi: PolicySample,
    /// `[s | a]` rows, the Q-networks' input.
    pub(super) x: Vec<f32>,
    pub(super) y: Vec<f32>,
    pub(super) dq: [Vec<f32>; 2],
    /// `dL/dQ_k` of the policy loss: `-1/batch` where `Q_k` was the minimum.
    pub(super) mask: [Vec<f32>; 2],
    pub(super) dx: [Vec<f32>; 2],
    pub(super) g_logp: Vec<f32>,
    pub(super) g_actions: Vec<f32>,
    pub(super) tape_pi: Tape,
    pub(super) tape_q: [Tape; 2],
    pub(super) grads_q: Option<[Grads; 2]>,
    pub(super) grads_pi: Option<Grads>,
    pub(super) discrete: DiscreteWork,
}

/// `[a | b]` row by row into `dst`: `a` has `ad` columns, `b` has `bd`.
fn concat_rows(dst: &mut Vec<f32>, a: &[f32], ad: usize, b: &[f32], bd: usize) {
    dst.clear();
    for (ra, rb) in a.chunks_exact(ad).zip(b.chunks_exact(bd)) {
        dst.extend_from_slice(ra);
        dst.extend_from_slice(rb);
    }
}

/// `f(a)` and `f(b)`: side by side on two threads when the engine may use two
/// ([`engine::threads`]), else one after the other. Each call's arithmetic is the same either
/// way, so the results are too. The other threads' CPU time is credited to this one
/// ([`engine::join`]).
pub(super) fn pair<A: Send, R: Send>([a, b]: [A; 2], f: impl Fn(A) -> R + Sync) -> [R; 2] {
    if engine::threads() > 1 {
        let (x, y) = engine::join(|| f(a), || f(b));
        [x, y]
    } else {
        [f(a), f(b)]
    }
}

/// One TD target: `r + gamma (1 - done) (soft + offset)` where `soft` is the next state's soft
/// value and `offset` the entropy target's term ([`Sac::entropy_offset`]); `done` is 1 on a
/// terminal transition, which has no next state and so neither.
pub(super) fn td_target(r: f32, soft: f32, done: f32, gamma: f32, offset: f32) -> f32 {
    r + gamma * (1.0 - done) * (soft + offset)
}

/// The bootstrapped Q-value of a next state-action: the smaller of the twin target networks'
/// estimates (clipped double Q), clamped into `[low, high]` ([`SacConfig::value_bounds`]).
///
/// [`SacConfig::value_bounds`]: crate::rl::SacConfig::value_bounds
pub(super) fn next_q(q1: f32, q2: f32, (low, high): (f32, f32)) -> f32 {
    q1.min(q2).clamp(low, high)
}

/// Runs `Q1` and `Q2` on the `[s | a]` rows in `x`; their outputs `(batch,)` are then on the
/// tapes.
pub(super) fn twin_forward(q: &TwinQ, x: &[f32], batch: usize, tapes: &mut [Tape; 2]) {
    let [t1, t2] = tapes;
    pair([(&q.q1, t1), (&q.q2, t2)], |(net, tape)| {
        net.forward(x, batch, tape);
    });
}

impl Sac {
    /// Standard normal noise for `batch` rows of the action width, from the learner's generator
    /// (`f32` draws, row by row).
    fn fill_noise(&mut self, batch: usize) {
        let n = batch * self.policy.net().output() / 2;
        let ws = &mut self.work;
        ws.noise.clear();
        ws.noise
            .extend((0..n).map(|_| self.rng.sample::<f32, _>(rand_distr::StandardNormal)));
    }

    /// One gradient step of the Q-networks, the delayed policy and temperature steps, and the
    /// target update, on a minibatch `hook` relabelled.
    pub(super) fn learn(&mut self, sums: &mut StepSums, hook: &mut dyn LearnHook) -> Result<()> {
        let batch = self.config.batch_size;
        let discrete = matches!(self.policy, SacPolicy::Categorical(_));
        self.replay
            .sample_into(batch, &mut self.rng, &mut self.work.batch)?;
        hook.relabel(&mut self.work.batch, &mut self.rng)?;
        if discrete {
            self.discrete_q_step(batch, sums)?;
        } else {
            self.fill_noise(batch);
            self.q_step(batch, sums)?;
        }
        let freq = self.config.policy_frequency;
        if self.updates % freq == 0 {
            for _ in 0..freq {
                if discrete {
                    self.discrete_policy_step(batch, sums)?;
                } else {
                    self.fill_noise(batch);
                    self.policy_step(batch, sums)?;
                }
            }
        }
        if self.updates % self.config.target_network_frequency == 0 {
            self.q_target.polyak_from(&self.q, self.config.tau);
        }
        Ok(())
    }

    /// What the next state's soft value gets besides `-alpha log pi`: with `soft_terminal`,
    /// `-alpha H`, so that each step's entropy bonus is `alpha (-log pi - H)`, the Lagrangian
    /// of SAC's entropy constraint, and an episode's end forfeits no cost of the steps it
    /// would have gone on for; else 0.
    pub(super) fn entropy_offset(&self) -> f32 {
        match self.config.soft_terminal {
            true => -(self.alpha() * self.target_entropy) as f32,
            false => 0.0,
        }
    }

    /// `y = r + gamma (1 - done) (min_k Q'_k(s', a') - alpha log pi(a'|s') + offset)` with
    /// `a' ~ pi(.|s')` and the minimum clamped into the value bounds ([`td_target`],
    /// [`next_q`], [`Sac::entropy_offset`]), into the workspace's `y`.
    fn td_targets(&mut self, batch: usize) -> Result<()> {
        let alpha = self.alpha() as f32;
        let gamma = self.config.gamma as f32;
        let offset = self.entropy_offset();
        let bounds = self.config.value_clamp();
        let (od, ad) = (self.obs_dim(), self.act_dim());
        let policy = squashed(&self.policy)?;
        let ws = &mut self.work;
        policy.rsample(&ws.batch.next_obs, &ws.noise, &mut ws.tape_pi, &mut ws.next);
        concat_rows(&mut ws.x, &ws.batch.next_obs, od, &ws.next.actions, ad);
        twin_forward(&self.q_target, &ws.x, batch, &mut ws.tape_q);
        let (t1, t2) = (ws.tape_q[0].output(), ws.tape_q[1].output());
        ws.y.clear();
        for b in 0..batch {
            let soft = next_q(t1[b], t2[b], bounds) - ws.next.log_prob[b] * alpha;
            let (r, done) = (ws.batch.rewards[b], ws.batch.dones[b]);
            ws.y.push(td_target(r, soft, done, gamma, offset));
        }
        Ok(())
    }

    /// The TD step: `L = mean (Q1 - y)^2 + mean (Q2 - y)^2`.
    fn q_step(&mut self, batch: usize, sums: &mut StepSums) -> Result<()> {
        self.td_targets(batch)?;
        let (od, ad) = (self.obs_dim(), self.act_dim());
        let ws = &mut self.work;
        concat_rows(&mut ws.x, &ws.batch.obs, od, &ws.batch.actions, ad);
        let grads = ws
            .grads_q
            .get_or_insert_with(|| [self.q.q1.grads(), self.q.q2.grads()]);
        let [g1, g2] = grads;
        let [t1, t2] = &mut ws.tape_q;
        let [d1, d2] = &mut ws.dq;
        let (x, y) = (&ws.x, &ws.y);
        let [(l1, q_mean), (l2, _)] = pair(
            [(&self.q.q1, t1, g1, d1), (&self.q.q2, t2, g2, d2)],
            |(net, tape, g, dq)| td_step(net, x, y, tape, g, dq),
        );
        self.q_opt_step(l1 + l2, q_mean, sums)
    }

    /// Adam on both Q-networks from the workspace's gradients of the TD loss `loss` (the
    /// networks' mean Q `q_mean`), into the sums; counts the gradient step.
    pub(super) fn q_opt_step(&mut self, loss: f64, q_mean: f64, sums: &mut StepSums) -> Result<()> {
        if !loss.is_finite() {
            return Err(Error::NonFinite(format!(
                "SAC Q loss at gradient step {}",
                self.updates
            )));
        }
        let Some(grads) = &self.work.grads_q else {
            return Err(Error::Config("SAC: no Q gradients to step on".into()));
        };
        let g: Vec<&[f32]> = grads.iter().flat_map(|g| g.slices()).collect();
        let st = self.q_opt.step(self.q.params_mut(), g)?;
        sums.q_loss += loss;
        sums.q_value += q_mean;
        sums.q_grad_norm += st.grad_norm;
        sums.q_steps += 1;
        self.updates += 1;
        Ok(())
    }

    /// The policy step, `L = mean (alpha log pi(a|s) - min_k Q_k(s, a))` with `a ~ pi(.|s)`
    /// reparameterised (the Q-networks held fixed), then the temperature step.
    fn policy_step(&mut self, batch: usize, sums: &mut StepSums) -> Result<()> {
        let alpha = self.alpha() as f32;
        let (od, ad) = (self.obs_dim(), self.act_dim());
        let policy = squashed(&self.policy)?;
        let ws = &mut self.work;
        policy.rsample(&ws.batch.obs, &ws.noise, &mut ws.tape_pi, &mut ws.pi);
        concat_rows(&mut ws.x, &ws.batch.obs, od, &ws.pi.actions, ad);
        twin_forward(&self.q, &ws.x, batch, &mut ws.tape_q);
        let (q1, q2) = (ws.tape_q[0].output(), ws.tape_q[1].output());
        let inv = 1.0 / batch as f32;
        let mut total = 0f32;
        let [m_1, m_2] = &mut ws.mask;
        m_1.clear();
        m_2.clear();
        for b in 0..batch {
            total += ws.pi.log_prob[b] * alpha - q1[b].min(q2[b]);
            // candle's `minimum` gradient: to the smaller, split in half on a tie.
            let (m1, m2) = match q1[b].partial_cmp(&q2[b]) {
                Some(std::cmp::Ordering::Less) => (1.0, 0.0),
                Some(std::cmp::Ordering::Greater) => (0.0, 1.0),
                _ => (0.5, 0.5),
            };
            m_1.push(-inv * m1);
            m_2.push(-inv * m2);
        }
        let actor_loss = (total / batch as f32) as f64;
        if !actor_loss.is_finite() {
            return Err(Error::NonFinite(format!(
                "SAC policy loss at gradient step {}",
                self.updates
            )));
        }
        self.policy_backward(batch, alpha * inv)?;
        self.finish_policy_step(actor_loss, false, sums)
    }

    /// Adam on the policy from the workspace's gradients, the sums of a policy step of loss
    /// `actor_loss`, then the temperature step on the policy step's log-probabilities.
    pub(super) fn finish_policy_step(
        &mut self,
        actor_loss: f64,
        discrete: bool,
        sums: &mut StepSums,
    ) -> Result<()> {
        let st = self.actor_opt_step()?;
        sums.actor_loss += actor_loss;
        sums.actor_grad_norm += st;
        sums.actor_steps += 1;
        // The temperature step: `J(alpha) = E[-alpha (log pi(a|s) + target_entropy)]` (Haarnoja
        // et al. 2018b, Eq. 18; Christodoulou 2019, Eq. 11, exact over discrete actions) on the
        // policy step's sample (as SB3; CleanRL draws anew); its gradient in `log alpha` is `J`.
        // The policy step's `log pi(a|s)` per state: its sample's, or for discrete actions the
        // exact `sum_a pi(a|s) log pi(a|s)`.
        let logp = match discrete {
            true => &self.work.discrete.mean_logp,
            false => &self.work.pi.log_prob,
        };
        let mean_logp = logp.iter().sum::<f32>() / logp.len() as f32;
        sums.entropy -= mean_logp as f64;
        if self.config.autotune {
            let a = self.log_alpha[0].exp();
            let h = self.target_entropy as f32;
            let loss = -(logp.iter().map(|&l| a * (l + h)).sum::<f32>() / logp.len() as f32);
            sums.alpha_loss += loss as f64;
            self.alpha_opt
                .step(vec![&mut self.log_alpha[..]], vec![&[loss][..]])?;
        }
        Ok(())
    }

    /// The policy's gradients: `dL/dlogp = alpha / batch`, `dL/da` through the Q-networks'
    /// input gradients weighted by the workspace's `mask` (`-1/batch` where that network was
    /// the minimum).
    fn policy_backward(&mut self, batch: usize, g_logp: f32) -> Result<()> {
        let (od, ad) = (self.obs_dim(), self.act_dim());
        let policy = squashed(&self.policy)?;
        let ws = &mut self.work;
        let [t1, t2] = &mut ws.tape_q;
        let [x1, x2] = &mut ws.dx;
        let (x, [k1, k2]) = (&ws.x, &ws.mask);
        pair(
            [(&self.q.q1, t1, k1, x1), (&self.q.q2, t2, k2, x2)],
            |(net, tape, m, dx)| {
                dx.resize(batch * (od + ad), 0.0);
                net.backward(x, tape, m, None, Some(dx));
            },
        );
        ws.g_actions.clear();
        for b in 0..batch {
            let row = b * (od + ad) + od;
            for j in 0..ad {
                ws.g_actions.push(ws.dx[0][row + j] + ws.dx[1][row + j]);
            }
        }
        ws.g_logp.clear();
        ws.g_logp.resize(batch, g_logp);
        let grads = ws.grads_pi.get_or_insert_with(|| policy.net().grads());
        policy.backward(
            &ws.batch.obs,
            &mut ws.tape_pi,
            &mut ws.pi,
            &ws.g_logp,
            &ws.g_actions,
            grads,
        );
        Ok(())
    }

    /// Adam on the policy from the workspace's gradients; returns the gradient norm.
    fn actor_opt_step(&mut self) -> Result<f64> {
        let Some(grads) = &self.work.grads_pi else {
            return Err(Error::Config("SAC: no policy gradients to step on".into()));
        };
        let st = self
            .actor_opt
            .step(self.policy.net_mut().params_mut(), grads.slices())?;
        Ok(st.grad_norm)
    }
}

/// The squashed policy, which the continuous steps need.
fn squashed(policy: &SacPolicy) -> Result<&SquashedPolicy> {
    match policy {
        SacPolicy::Squashed(p) => Ok(p),
        SacPolicy::Categorical(_) => Err(Error::Config(
            "SAC: a continuous gradient step on a discrete policy".into(),
        )),
    }
}

/// One Q-network's part of the TD step: forward on `x`, `mean (Q - y)^2`, and the parameter
/// gradients of it into `grads`; returns the loss and the mean of `Q`.
fn td_step(
    net: &Mlp,
    x: &[f32],
    y: &[f32],
    tape: &mut Tape,
    grads: &mut Grads,
    dq: &mut Vec<f32>,
) -> (f64, f64) {
    let batch = y.len();
    let q = net.forward(x, batch, tape);
    dq.clear();
    let mut sq = 0f32;
    for (&q, &y) in q.iter().zip(y) {
        sq += (q - y) * (q - y);
        dq.push(2.0 * (q - y) / batch as f32);
    }
    let mean = (q.iter().sum::<f32>() / batch as f32) as f64;
    net.backward(x, tape, dq, Some(grads), None);
    ((sq / batch as f32) as f64, mean)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::SacConfig;

    /// A target by hand: the next state's soft value and the offset bootstrapped where the
    /// episode goes on, the reward alone where it ended.
    #[test]
    fn td_target_matches_hand_computed_cases() {
        assert_eq!(td_target(1.0, 10.0, 0.0, 0.5, 4.0), 8.0);
        assert_eq!(td_target(1.0, 10.0, 0.0, 0.5, 0.0), 6.0);
        assert_eq!(td_target(1.0, 10.0, 1.0, 0.5, 4.0), 1.0);
    }

    /// The bootstrap takes the smaller estimate, then clamps it.
    #[test]
    fn next_q_is_the_clamped_minimum() {
        let open = (f32::NEG_INFINITY, f32::INFINITY);
        assert_eq!(next_q(3.0, -2.0, open), -2.0);
        assert_eq!(next_q(300.0, 250.0, (0.0, 100.0)), 100.0);
        assert_eq!(next_q(-1.0, 5.0, (0.0, 100.0)), 0.0);
        assert_eq!(next_q(42.0, 50.0, (0.0, 100.0)), 42.0);
    }

    /// Bounds above everything fresh target networks estimate lift each continuing
    /// transition's target by exactly `gamma (low - min_k Q'_k)` and leave a terminal one's
    /// alone: the same learner, seed and minibatch, with and without them.
    #[test]
    fn value_bounds_clamp_the_bootstrap_in_td_targets() {
        let targets = |value_bounds: Option<[f64; 2]>| {
            let config = SacConfig {
                value_bounds,
                ..SacConfig::default()
            };
            let mut sac = Sac::new("LunarLanderContinuous-v3", config, 7).expect("sac");
            let batch = 4;
            let ws = &mut sac.work;
            ws.batch.obs = (0..batch * 8).map(|i| (i as f32 * 0.37).sin()).collect();
            ws.batch.next_obs = (0..batch * 8).map(|i| (i as f32 * 0.53).cos()).collect();
            ws.batch.actions = vec![0.5; batch * 2];
            ws.batch.rewards = vec![-1.0, 0.5, 2.0, 0.0];
            ws.batch.dones = vec![0.0, 0.0, 1.0, 0.0];
            sac.fill_noise(batch);
            sac.td_targets(batch).expect("targets");
            let (t1, t2) = (sac.work.tape_q[0].output(), sac.work.tape_q[1].output());
            let q: Vec<f32> = (0..batch).map(|b| t1[b].min(t2[b])).collect();
            (sac.work.y.clone(), q)
        };
        let (free, q) = targets(None);
        let (bounded, _) = targets(Some([1000.0, 2000.0]));
        assert!(q.iter().all(|&q| q.abs() < 100.0), "{q:?}");
        for b in 0..4 {
            let lift = if b == 2 { 0.0 } else { 0.99 * (1000.0 - q[b]) };
            let got = bounded[b] - free[b];
            assert!((got - lift).abs() < 1e-3, "row {b}: {got} against {lift}");
        }
    }

    /// `soft_terminal`: `-alpha H` on LunarLanderContinuous (`H = -2`, `alpha = 0.2` at the
    /// start): `0.4`; nothing without it.
    #[test]
    fn the_entropy_offset_is_the_targets_lagrangian_term() {
        let config = SacConfig {
            soft_terminal: true,
            ..SacConfig::default()
        };
        let sac = Sac::new("LunarLanderContinuous-v3", config, 0).expect("sac");
        let offset = sac.entropy_offset();
        assert!((offset - 0.4).abs() < 1e-6, "{offset}");
        let sac = Sac::new("LunarLanderContinuous-v3", SacConfig::default(), 0).expect("sac");
        assert_eq!(sac.entropy_offset(), 0.0);
    }

    /// With `soft_terminal`, a policy that keeps its entropy at the target earns the same soft
    /// return whether its episode ends or goes on, so its values do not grow with `alpha`:
    /// under rewards of 0, the fixed point `V = gamma (V - alpha log pi + offset)` is 0 at
    /// `-log pi = H`, whatever `alpha`; without it, `gamma alpha H / (1 - gamma)`.
    #[test]
    fn at_the_target_entropy_the_fixed_point_does_not_move_with_alpha() {
        let (gamma, h) = (0.99f32, -17.0f32);
        for alpha in [0.01f32, 0.5] {
            let log_pi = -h;
            let fixed = |offset: f32| {
                let mut v = 0f32;
                for _ in 0..5000 {
                    v = td_target(0.0, v - alpha * log_pi, 0.0, gamma, offset);
                }
                v
            };
            assert!(fixed(-alpha * h).abs() < 1e-3, "{alpha}");
            let plain = gamma * alpha * h / (1.0 - gamma);
            assert!((fixed(0.0) - plain).abs() < 1e-2 * plain.abs(), "{alpha}");
        }
    }
}
