//! Discrete SAC's TD and policy steps (Christodoulou 2019, "Soft Actor-Critic for Discrete
//! Action Settings"; CleanRL's `sac_atari.py`): with `Q_k(s, .)` over every action and the
//! policy's probabilities at hand, the expectations over actions are sums, not samples.
//!
//! - TD target: `y = r + gamma (1 - done) sum_a pi(a|s') (min_k Q'_k(s', a) - alpha log pi(a|s'))`.
//! - TD loss: `mean (Q_k(s, a) - y)^2` at the stored action `a`, for each `k`.
//! - Policy loss: `L = mean_s sum_a pi(a|s) (alpha log pi(a|s) - min_k Q_k(s, a))`, the
//!   Q-networks held fixed. With `f_a = alpha log pi(a|s) - min_k Q_k(s, a)` and
//!   `L_s = sum_a pi_a f_a`, its gradient by the logits is
//!   `dL_s/dz_j = pi_j (f_j - L_s)` (the `alpha sum_a pi_a dlog pi_a/dz_j` term is zero).
//!
//! CleanRL averages the policy loss over actions as well as states; this sums over actions
//! (the expectation of Eq. 12 of the paper), which only rescales the step by `1/n`.

use super::categorical_policy::{ActionProbs, CategoricalPolicy};
use super::update::{next_q, pair, td_target, twin_forward};
use super::{Sac, SacPolicy, StepSums};
use crate::nn::engine::{Grads, Mlp, Tape};
use crate::{Error, Result};

/// The discrete steps' own buffers.
#[derive(Default)]
pub(super) struct DiscreteWork {
    next: ActionProbs,
    pi: ActionProbs,
    d_logits: Vec<f32>,
    /// `sum_a pi(a|s) log pi(a|s)` per state of the last policy step (minus its entropy).
    pub(super) mean_logp: Vec<f32>,
}

/// The categorical policy, which the discrete steps need.
fn categorical(policy: &SacPolicy) -> Result<&CategoricalPolicy> {
    match policy {
        SacPolicy::Categorical(p) => Ok(p),
        SacPolicy::Squashed(_) => Err(Error::Config(
            "SAC: a discrete gradient step on a continuous policy".into(),
        )),
    }
}

impl Sac {
    /// The TD targets of the module's formula into the workspace's `y`.
    fn discrete_td_targets(&mut self, batch: usize) -> Result<()> {
        let alpha = self.alpha() as f32;
        let gamma = self.config.gamma as f32;
        let offset = self.entropy_offset();
        let bounds = self.config.value_clamp();
        let policy = categorical(&self.policy)?;
        let n = policy.n();
        let ws = &mut self.work;
        let next = &mut ws.discrete.next;
        policy.probs(&ws.batch.next_obs, batch, &mut ws.tape_pi, next);
        twin_forward(&self.q_target, &ws.batch.next_obs, batch, &mut ws.tape_q);
        let (t1, t2) = (ws.tape_q[0].output(), ws.tape_q[1].output());
        ws.y.clear();
        for b in 0..batch {
            let r = b * n..(b + 1) * n;
            let (p, lp) = (&next.probs[r.clone()], &next.log_probs[r.clone()]);
            let soft = soft_value(p, lp, &t1[r.clone()], &t2[r], alpha, bounds);
            let (reward, done) = (ws.batch.rewards[b], ws.batch.dones[b]);
            ws.y.push(td_target(reward, soft, done, gamma, offset));
        }
        Ok(())
    }

    /// The TD step at the stored actions: `L = mean (Q1(s, a) - y)^2 + mean (Q2(s, a) - y)^2`.
    pub(super) fn discrete_q_step(&mut self, batch: usize, sums: &mut StepSums) -> Result<()> {
        self.discrete_td_targets(batch)?;
        let n = self.q.q1.output();
        let ws = &mut self.work;
        let index = action_indices(&ws.batch.actions, n)?;
        let grads = ws
            .grads_q
            .get_or_insert_with(|| [self.q.q1.grads(), self.q.q2.grads()]);
        let [g1, g2] = grads;
        let [t1, t2] = &mut ws.tape_q;
        let [d1, d2] = &mut ws.dq;
        let (x, y, index) = (&ws.batch.obs, &ws.y, &index);
        let [(l1, q_mean), (l2, _)] = pair(
            [(&self.q.q1, t1, g1, d1), (&self.q.q2, t2, g2, d2)],
            |(net, tape, g, dq)| td_step_at(net, x, index, y, tape, g, dq),
        );
        self.q_opt_step(l1 + l2, q_mean, sums)
    }

    /// The policy step of the module's formula, then the temperature step on the exact
    /// `sum_a pi log pi`.
    pub(super) fn discrete_policy_step(&mut self, batch: usize, sums: &mut StepSums) -> Result<()> {
        let alpha = self.alpha() as f32;
        let policy = categorical(&self.policy)?;
        let n = policy.n();
        let ws = &mut self.work;
        let dw = &mut ws.discrete;
        policy.probs(&ws.batch.obs, batch, &mut ws.tape_pi, &mut dw.pi);
        twin_forward(&self.q, &ws.batch.obs, batch, &mut ws.tape_q);
        let (q1, q2) = (ws.tape_q[0].output(), ws.tape_q[1].output());
        let inv = 1.0 / batch as f32;
        let (p, lp) = (&dw.pi.probs, &dw.pi.log_probs);
        dw.d_logits.resize(batch * n, 0.0);
        dw.mean_logp.clear();
        let mut total = 0f32;
        for b in 0..batch {
            let r = b * n..(b + 1) * n;
            let (pr, lpr) = (&p[r.clone()], &lp[r.clone()]);
            let (qa, qb) = (&q1[r.clone()], &q2[r.clone()]);
            total += policy_row(pr, lpr, qa, qb, alpha, inv, &mut dw.d_logits[r]);
            dw.mean_logp
                .push(pr.iter().zip(lpr).map(|(p, l)| p * l).sum());
        }
        let actor_loss = (total / batch as f32) as f64;
        if !actor_loss.is_finite() {
            return Err(Error::NonFinite(format!(
                "SAC policy loss at gradient step {}",
                self.updates
            )));
        }
        let grads = ws.grads_pi.get_or_insert_with(|| policy.net().grads());
        policy.backward(&ws.batch.obs, &mut ws.tape_pi, &dw.d_logits, grads);
        self.finish_policy_step(actor_loss, true, sums)
    }
}

/// `V(s') = sum_a pi(a|s') (min(q1_a, q2_a) - alpha log pi(a|s'))` of one state, each minimum
/// clamped into `bounds` ([`next_q`]).
fn soft_value(
    p: &[f32],
    lp: &[f32],
    q1: &[f32],
    q2: &[f32],
    alpha: f32,
    bounds: (f32, f32),
) -> f32 {
    let mut v = 0f32;
    for a in 0..p.len() {
        v += p[a] * (next_q(q1[a], q2[a], bounds) - lp[a] * alpha);
    }
    v
}

/// One state's policy loss `L_s = sum_a pi_a f_a`, `f_a = alpha log pi_a - min(q1_a, q2_a)`,
/// and `scale * dL_s/dz` into `d`, by the logits `z`: `pi_j (f_j - L_s)`.
fn policy_row(
    p: &[f32],
    lp: &[f32],
    q1: &[f32],
    q2: &[f32],
    alpha: f32,
    scale: f32,
    d: &mut [f32],
) -> f32 {
    let f = |a: usize| lp[a] * alpha - q1[a].min(q2[a]);
    let loss: f32 = (0..p.len()).map(|a| p[a] * f(a)).sum();
    for (j, dj) in d.iter_mut().enumerate() {
        *dj = scale * p[j] * (f(j) - loss);
    }
    loss
}

/// The minibatch's actions as indices below `n`; an index outside is refused (the replay
/// buffer's come from the environment, SQIL's from validated demonstrations).
fn action_indices(actions: &[f32], n: usize) -> Result<Vec<usize>> {
    actions
        .iter()
        .map(|&a| {
            let i = a as usize;
            match a >= 0.0 && i < n && a.fract() == 0.0 {
                true => Ok(i),
                false => Err(Error::Config(format!(
                    "SAC: action {a} in a minibatch is not one of Discrete({n})"
                ))),
            }
        })
        .collect()
}

/// One Q-network's part of the discrete TD step: forward on the states `x`, `mean (Q(s, a) -
/// y)^2` at the actions `index`, and its parameter gradients into `grads`; returns the loss and
/// the mean of `Q(s, a)`.
fn td_step_at(
    net: &Mlp,
    x: &[f32],
    index: &[usize],
    y: &[f32],
    tape: &mut Tape,
    grads: &mut Grads,
    dq: &mut Vec<f32>,
) -> (f64, f64) {
    let (batch, n) = (y.len(), net.output());
    let q = net.forward(x, batch, tape);
    dq.clear();
    dq.resize(batch * n, 0.0);
    let (mut sq, mut sum) = (0f32, 0f32);
    for (b, (&a, &y)) in index.iter().zip(y).enumerate() {
        let qa = q[b * n + a];
        sq += (qa - y) * (qa - y);
        sum += qa;
        dq[b * n + a] = 2.0 * (qa - y) / batch as f32;
    }
    net.backward(x, tape, dq, Some(grads), None);
    ((sq / batch as f32) as f64, (sum / batch as f32) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `log softmax(z)` in `f64`.
    fn log_softmax(z: &[f64]) -> Vec<f64> {
        let m = z.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let lse = m + z.iter().map(|&v| (v - m).exp()).sum::<f64>().ln();
        z.iter().map(|&v| v - lse).collect()
    }

    /// The policy loss of one state as a function of its logits, in `f64`.
    fn loss_of(z: &[f64], q1: &[f64], q2: &[f64], alpha: f64) -> f64 {
        let lp = log_softmax(z);
        (0..z.len())
            .map(|a| lp[a].exp() * (alpha * lp[a] - q1[a].min(q2[a])))
            .sum()
    }

    /// The soft value of a hand-computed state: `pi = (1/4, 3/4)`, `min Q' = (0.5, 2)`,
    /// `alpha = 0.5`: `1/4 (0.5 - 0.5 ln 1/4) + 3/4 (2 - 0.5 ln 3/4) = 1.906168`.
    #[test]
    fn soft_value_matches_a_hand_computed_state() {
        let p = [0.25f32, 0.75];
        let lp = [0.25f32.ln(), 0.75f32.ln()];
        let open = (f32::NEG_INFINITY, f32::INFINITY);
        let v = soft_value(&p, &lp, &[1.0, 2.0], &[0.5, 3.0], 0.5, open);
        assert!((v - 1.906_168).abs() < 1e-5, "{v}");
        // Bounded to [0.6, 1.5]: the minima 0.5 and 2 become 0.6 and 1.5, so the value falls
        // by 0.75 * 0.5 and rises by 0.25 * 0.1.
        let v = soft_value(&p, &lp, &[1.0, 2.0], &[0.5, 3.0], 0.5, (0.6, 1.5));
        assert!((v - (1.906_168 - 0.375 + 0.025)).abs() < 1e-5, "{v}");
    }

    /// The analytic gradient by the logits against central differences of the loss, at
    /// states where the minimum switches between the networks.
    #[test]
    fn policy_gradient_matches_finite_differences() {
        type Case = ([f64; 3], [f64; 3], [f64; 3], f64);
        let cases: [Case; 3] = [
            ([0.3, -1.2, 0.8], [1.0, 0.5, -0.3], [0.7, 0.9, -0.2], 0.2),
            ([2.0, 0.0, -2.0], [-1.0, 3.0, 0.1], [-2.0, 2.5, 0.4], 1.3),
            ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.05),
        ];
        for (z, q1, q2, alpha) in cases {
            let lp: Vec<f32> = log_softmax(&z).iter().map(|&v| v as f32).collect();
            let p: Vec<f32> = lp.iter().map(|v| v.exp()).collect();
            let f32s = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
            let mut d = [0f32; 3];
            let loss = policy_row(&p, &lp, &f32s(&q1), &f32s(&q2), alpha as f32, 1.0, &mut d);
            assert!((loss as f64 - loss_of(&z, &q1, &q2, alpha)).abs() < 1e-5);
            for j in 0..3 {
                let h = 1e-5;
                let (mut up, mut down) = (z, z);
                up[j] += h;
                down[j] -= h;
                let numeric =
                    (loss_of(&up, &q1, &q2, alpha) - loss_of(&down, &q1, &q2, alpha)) / (2.0 * h);
                assert!(
                    (d[j] as f64 - numeric).abs() < 1e-4,
                    "logit {j}: {} against {numeric}",
                    d[j]
                );
            }
        }
    }

    /// Minibatch actions outside the space, negative or fractional are refused.
    #[test]
    fn bad_action_indices_are_refused() {
        assert_eq!(
            action_indices(&[0.0, 2.0, 1.0], 3).expect("valid"),
            [0, 2, 1]
        );
        for bad in [3.0, -1.0, 0.5, f32::NAN] {
            let err = action_indices(&[0.0, bad], 3).expect_err("refused");
            assert!(err.to_string().contains("Discrete(3)"), "{err}");
        }
    }
}
