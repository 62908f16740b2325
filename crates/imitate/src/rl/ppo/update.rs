//! PPO's minibatch loss on flat buffers, with its gradient by hand: the clipped surrogate
//! `-mean(min(A r, A clip(r, 1 - eps, 1 + eps)))` with `r = exp(log pi - log pi_old)`, the
//! entropy bonus `-ent_coef mean(H)` and the value loss `mean((V - R)^2)`, each in `f32` as
//! candle computed it, the gradients as candle's autodiff propagates them (`minimum` and
//! `clamp` pass the gradient to the selected side, halved on ties).

use super::networks::{PolicyEval, PpoPolicy, ValueNet};
use crate::nn::engine::{Grads, Tape};
use crate::{Error, Result};

/// Transitions as flat rows, with their advantages and returns: a rollout or a minibatch.
#[derive(Debug, Default, Clone)]
pub struct Batch {
    /// Observations, `(n, obs_dim)`.
    pub obs: Vec<f32>,
    /// Action rows, `(n, act_width)`.
    pub acts: Vec<f32>,
    /// `log pi_old(a|s)` recorded when acting, `(n,)`.
    pub old_logp: Vec<f32>,
    /// Advantages, `(n,)`.
    pub adv: Vec<f32>,
    /// Value targets, `(n,)`.
    pub ret: Vec<f32>,
    /// Observation width.
    pub obs_dim: usize,
    /// Floats per action row.
    pub act_width: usize,
}

/// PPO's loss settings.
#[derive(Debug, Clone, Copy)]
pub struct LossConfig {
    /// Clipping range epsilon.
    pub clip_range: f64,
    /// Entropy bonus coefficient.
    pub ent_coef: f64,
    /// Normalise the advantages (with more than one row).
    pub normalize_advantage: bool,
}

/// The loss's values on one minibatch.
#[derive(Debug, Clone, Copy)]
pub struct LossValues {
    /// The clipped surrogate and its diagnostics.
    pub surrogate: Surrogate,
    /// `mean((V - R)^2)`.
    pub value_loss: f32,
    /// `mean(H)`.
    pub entropy: f32,
}

/// The loss `L = policy_loss - ent_coef mean(H) + value_loss` of a minibatch and its gradients
/// by every parameter, with the buffers the passes reuse.
pub struct Loss {
    pi_tape: Tape,
    v_tape: Tape,
    ev: PolicyEval,
    pi_grads: Grads,
    log_std_grad: Vec<f32>,
    v_grads: Grads,
    g_logp: Vec<f32>,
    g_ent: Vec<f32>,
    g_v: Vec<f32>,
}

impl Loss {
    /// Buffers for these networks.
    pub fn new(policy: &PpoPolicy, value: &ValueNet) -> Self {
        Self {
            pi_tape: Tape::new(),
            v_tape: Tape::new(),
            ev: PolicyEval::default(),
            pi_grads: policy.net().grads(),
            log_std_grad: vec![0.0; policy.log_std_len()],
            v_grads: value.net().grads(),
            g_logp: Vec::new(),
            g_ent: Vec::new(),
            g_v: Vec::new(),
        }
    }

    /// The loss on `mb` (whose advantages it normalizes in place when asked) and its gradients,
    /// kept for [`Self::policy_grads`] and [`Self::value_grads`].
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a non-finite loss; an action outside the policy's range.
    pub fn compute(
        &mut self,
        policy: &PpoPolicy,
        value: &mut ValueNet,
        mb: &mut Batch,
        cfg: &LossConfig,
    ) -> Result<LossValues> {
        let n = mb.old_logp.len();
        if cfg.normalize_advantage && n > 1 {
            normalize_advantages(&mut mb.adv);
        }
        policy.evaluate(&mb.obs, &mb.acts, &mut self.pi_tape, &mut self.ev)?;
        let sur = surrogate(
            &self.ev.log_prob,
            &mb.old_logp,
            &mb.adv,
            cfg.clip_range,
            &mut self.g_logp,
        );
        let entropy = mean(&self.ev.entropy);
        let g_ent = -((cfg.ent_coef as f32) * (1.0 / n as f64) as f32);
        self.g_ent.clear();
        self.g_ent.resize(n, g_ent);
        let v = value.forward(&mb.obs, &mut self.v_tape);
        let value_loss = value_loss(v, &mb.ret, &mut self.g_v);
        if !sur.policy_loss.is_finite() || !value_loss.is_finite() {
            return Err(Error::NonFinite(format!(
                "PPO loss (policy {}, value {value_loss})",
                sur.policy_loss
            )));
        }
        policy.backward(
            &mut self.pi_tape,
            &mut self.ev,
            &mb.acts,
            &self.g_logp,
            &self.g_ent,
            &mut self.pi_grads,
            &mut self.log_std_grad,
        );
        value.backward(&mb.obs, &mut self.v_tape, &self.g_v, &mut self.v_grads);
        Ok(LossValues {
            surrogate: sur,
            value_loss,
            entropy,
        })
    }

    /// The policy's gradients, in [`PpoPolicy::param_shapes`]'s order.
    pub fn policy_grads(&self) -> Vec<&[f32]> {
        let mut g = self.pi_grads.slices();
        if !self.log_std_grad.is_empty() {
            g.push(&self.log_std_grad);
        }
        g
    }

    /// The value function's gradients, in [`crate::nn::engine::Mlp::named`]'s order.
    pub fn value_grads(&self) -> Vec<&[f32]> {
        self.v_grads.slices()
    }
}

impl Batch {
    /// The rows `idx` of `src` into `self` (resized).
    pub fn gather(&mut self, src: &Batch, idx: &[u32]) {
        let (d, w) = (src.obs_dim, src.act_width);
        (self.obs_dim, self.act_width) = (d, w);
        for buf in [
            &mut self.obs,
            &mut self.acts,
            &mut self.old_logp,
            &mut self.adv,
            &mut self.ret,
        ] {
            buf.clear();
        }
        for &i in idx {
            let i = i as usize;
            self.obs.extend_from_slice(&src.obs[i * d..(i + 1) * d]);
            self.acts.extend_from_slice(&src.acts[i * w..(i + 1) * w]);
            self.old_logp.push(src.old_logp[i]);
            self.adv.push(src.adv[i]);
            self.ret.push(src.ret[i]);
        }
    }
}

/// `sum(x) * (1 / n)` in `f32`, as candle's `mean_all`.
fn mean(x: &[f32]) -> f32 {
    let mut s = 0f32;
    for &v in x {
        s += v;
    }
    s * (1.0 / x.len() as f64) as f32
}

/// Centres `adv` and divides by its sample standard deviation (`n - 1` in the denominator)
/// plus 1e-8; `n > 1` rows.
fn normalize_advantages(adv: &mut [f32]) {
    let n = adv.len();
    let m = mean(adv);
    let mut sq = 0f32;
    for a in adv.iter_mut() {
        *a -= m;
        sq += *a * *a;
    }
    let std = (sq * (1.0 / (n - 1) as f64) as f32).sqrt() + 1e-8f32;
    for a in adv.iter_mut() {
        *a /= std;
    }
}

/// The surrogate's value and diagnostics for one minibatch.
#[derive(Debug, Clone, Copy)]
pub struct Surrogate {
    /// `-mean(min(A r, A clip(r)))`.
    pub policy_loss: f32,
    /// `mean((r - 1) - log r)`.
    pub approx_kl: f32,
    /// The fraction with `|r - 1| > clip_range`.
    pub clip_fraction: f32,
}

/// The gradient of `min(a, b)` to `a`, as candle's `minimum`: all of it when `a` is the
/// smaller, half on a tie.
fn min_share(a: f32, b: f32) -> f32 {
    let m = if a > b { b } else { a };
    let (ea, eb) = ((m == a) as u8 as f32, (m == b) as u8 as f32);
    ea / (eb + 1.0)
}

/// `d clamp(r, lo, hi) / dr` as candle's `maximum(lo)` then `minimum(hi)` propagate it.
fn clamp_share(r: f32, lo: f32, hi: f32) -> f32 {
    let m = if r < lo { lo } else { r };
    let up = (m == r) as u8 as f32 / ((m == lo) as u8 as f32 + 1.0);
    up * min_share(m, hi)
}

/// The clipped surrogate of log-probabilities `logp` against `old` with advantages `adv`,
/// writing `dL/dlogp` of `L = policy_loss` into `g_logp`.
fn surrogate(
    logp: &[f32],
    old: &[f32],
    adv: &[f32],
    clip_range: f64,
    g_logp: &mut Vec<f32>,
) -> Surrogate {
    let n = logp.len();
    let (lo, hi) = ((1.0 - clip_range) as f32, (1.0 + clip_range) as f32);
    let clip = clip_range as f32;
    let g_s = -((1.0 / n as f64) as f32);
    g_logp.resize(n, 0.0);
    let (mut s_sum, mut kl_sum, mut clipped) = (0f32, 0f32, 0f32);
    for b in 0..n {
        let log_ratio = logp[b] - old[b];
        let r = log_ratio.exp();
        let c = if r < lo { lo } else { r };
        let c = if c > hi { hi } else { c };
        let (s1, s2) = (adv[b] * r, adv[b] * c);
        s_sum += if s1 > s2 { s2 } else { s1 };
        let g_r = g_s * min_share(s1, s2) * adv[b]
            + g_s * min_share(s2, s1) * adv[b] * clamp_share(r, lo, hi);
        g_logp[b] = g_r * r;
        kl_sum += (r - 1.0) - log_ratio;
        clipped += ((r - 1.0).abs() > clip) as u8 as f32;
    }
    let inv = (1.0 / n as f64) as f32;
    Surrogate {
        policy_loss: -(s_sum * inv),
        approx_kl: kl_sum * inv,
        clip_fraction: clipped * inv,
    }
}

/// The value loss `mean((v - ret)^2)`, writing its gradient by `v` into `g_v`.
fn value_loss(v: &[f32], ret: &[f32], g_v: &mut Vec<f32>) -> f32 {
    let inv = (1.0 / v.len() as f64) as f32;
    g_v.resize(v.len(), 0.0);
    let mut s = 0f32;
    for ((g, &v), &r) in g_v.iter_mut().zip(v).zip(ret) {
        let d = v - r;
        s += d * d;
        *g = 2.0 * d * inv;
    }
    s * inv
}
