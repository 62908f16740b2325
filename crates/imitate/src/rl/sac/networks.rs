//! SAC's networks on the MLP engine: the tanh-squashed Gaussian policy with its
//! reparameterised sample and hand-written backward pass, and the twin Q-functions.

use crate::checkpoint::{Checkpoint, Checkpointed, Restore};
use crate::distributions::{Squash, HALF_LN_2PI, LOG_STD_MAX, LOG_STD_MIN};
use crate::nn::engine::{self, Grads, Tape};
use crate::nn::{tanh_f32, Activation, MlpSpec};
use crate::policy::{Actor, ActorSpec};
use crate::{Error, Result};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

/// SAC's policy: an engine MLP `s -> [mu | raw log-std]` and the squash onto the action box,
/// with the formulas of [`crate::distributions::SquashedGaussian`].
pub struct SquashedPolicy {
    net: engine::Mlp,
    squash: Squash,
    spec: ActorSpec,
}

/// A reparameterised sample of a batch and what its backward pass needs.
#[derive(Default)]
pub struct PolicySample {
    /// Actions `a = scale * tanh(u) + bias`, `(batch, dim)`.
    pub actions: Vec<f32>,
    /// `log pi(a|s)`, `(batch,)`.
    pub log_prob: Vec<f32>,
    tanh_u: Vec<f32>,
    std_noise: Vec<f32>,
    raw_tanh: Vec<f32>,
    d_out: Vec<f32>,
}

fn resize(buf: &mut Vec<f32>, n: usize) {
    buf.resize(n, 0.0);
}

/// `softplus(x) = max(x, 0) + ln(1 + exp(-|x|))`, as [`crate::nn::softplus`].
fn softplus(x: f32) -> f32 {
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

impl SquashedPolicy {
    /// A fresh policy of `spec` (squashed, on a box), drawn from `rng` as [`Actor::new`] draws
    /// one (PyTorch's initialisation of every layer, as CleanRL's SAC actor).
    pub fn new(spec: ActorSpec, rng: &mut ChaCha8Rng) -> Result<Self> {
        let squash = Squash::new(&spec.action_space)?;
        let mlp = MlpSpec {
            input: spec.obs_dim,
            hidden: spec.hidden.clone(),
            output: 2 * squash.dim(),
            activation: spec.activation,
        };
        let net = engine::Mlp::new("actor", &mlp, 1.0, rng);
        Ok(Self { net, squash, spec })
    }

    /// The network.
    pub fn net(&self) -> &engine::Mlp {
        &self.net
    }

    /// The network, mutably (for the optimiser).
    pub fn net_mut(&mut self) -> &mut engine::Mlp {
        &mut self.net
    }

    /// Actions for the `obs.len() / obs_dim` observations: sampled with `rng`, the squashed
    /// mean without, as [`Actor::act`] computes them.
    ///
    /// # Errors
    /// [`Error::NonFinite`] if the network's outputs are not all finite.
    pub fn act(
        &self,
        obs: &[f32],
        rng: Option<&mut ChaCha8Rng>,
        tape: &mut Tape,
    ) -> Result<Vec<f32>> {
        let out = self.net.forward(obs, obs.len() / self.spec.obs_dim, tape);
        if out.iter().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite("policy outputs".into()));
        }
        Ok(self.squash.draw(out, rng))
    }

    /// `a = scale * tanh(mu + sigma * noise) + bias` and `log pi(a|s)` for a batch
    /// (`noise` standard normal, `(batch, dim)`), as [`crate::distributions::SquashedGaussian::rsample`]
    /// computes them in `f32` (with the fast [`tanh_f32`], within 7 ulp of libm's); keeps on `s`
    /// and `tape` what [`Self::backward`] needs.
    pub fn rsample(&self, obs: &[f32], noise: &[f32], tape: &mut Tape, s: &mut PolicySample) {
        let d = self.squash.dim();
        let batch = noise.len() / d;
        let out = self.net.forward(obs, batch, tape);
        for buf in [
            &mut s.actions,
            &mut s.tanh_u,
            &mut s.std_noise,
            &mut s.raw_tanh,
        ] {
            resize(buf, batch * d);
        }
        resize(&mut s.log_prob, batch);
        let half = (0.5 * (LOG_STD_MAX - LOG_STD_MIN)) as f32;
        let (scale, bias) = (self.squash.scale(), self.squash.bias());
        for b in 0..batch {
            let row = &out[b * 2 * d..(b + 1) * 2 * d];
            let mut lp = 0f32;
            for j in 0..d {
                let k = b * d + j;
                let raw_t = tanh_f32(row[d + j]);
                let log_std = (raw_t + 1.0) * half + LOG_STD_MIN as f32;
                let z = noise[k];
                let sn = log_std.exp() * z;
                let u = row[j] + sn;
                let t = tanh_f32(u);
                s.actions[k] = t * scale[j] + bias[j];
                let log_n = z * z * -0.5 - log_std - HALF_LN_2PI as f32;
                let log_jac = (-(softplus(u * -2.0) + u) + std::f32::consts::LN_2) * 2.0;
                lp += log_n - log_jac;
                (s.tanh_u[k], s.std_noise[k], s.raw_tanh[k]) = (t, sn, raw_t);
            }
            s.log_prob[b] = lp - self.squash.log_scale_sum() as f32;
        }
    }

    /// Parameter gradients of a loss given its gradients by the sample's log-probabilities
    /// (`(batch,)`) and actions (`(batch, dim)`), the noise held fixed:
    /// `dlogp/du = 2 tanh(u)` (of the Jacobian term), `dlogp/dlog_std = -1`, `du/dmu = 1`,
    /// `du/dlog_std = sigma * noise`, `da/du = scale (1 - tanh(u)^2)`.
    pub fn backward(
        &self,
        obs: &[f32],
        tape: &mut Tape,
        s: &mut PolicySample,
        g_logp: &[f32],
        g_actions: &[f32],
        grads: &mut Grads,
    ) {
        let d = self.squash.dim();
        let batch = g_logp.len();
        let half = (0.5 * (LOG_STD_MAX - LOG_STD_MIN)) as f32;
        resize(&mut s.d_out, batch * 2 * d);
        let scale = self.squash.scale();
        for (b, &gl) in g_logp.iter().enumerate() {
            for (j, &sc) in scale.iter().enumerate() {
                let k = b * d + j;
                let t = s.tanh_u[k];
                let du = gl * 2.0 * t + g_actions[k] * sc * (1.0 - t * t);
                let dlog_std = du * s.std_noise[k] - gl;
                let rt = s.raw_tanh[k];
                s.d_out[b * 2 * d + j] = du;
                s.d_out[b * 2 * d + d + j] = dlog_std * half * (1.0 - rt * rt);
            }
        }
        self.net.backward(obs, tape, &s.d_out, Some(grads), None);
    }

    /// The policy as a candle [`Actor`] with these parameters (to save and evaluate).
    pub fn actor(&self) -> Result<Actor> {
        actor_of(&self.spec, &self.net)
    }
}

/// The candle [`Actor`] of `spec` with the parameters of the engine network `net` (the same
/// layout): how SAC's policies are saved and evaluated.
pub(super) fn actor_of(spec: &ActorSpec, net: &engine::Mlp) -> Result<Actor> {
    let mut rng = rand::SeedableRng::seed_from_u64(0);
    let actor = Actor::new(spec.clone(), &mut rng)?;
    actor
        .params
        .load(&net.tensors("")?, "", Path::new("(SAC policy)"))?;
    Ok(actor)
}

/// Twin Q-functions `Q_k(s, a) = MLP_k([s, a])` (ReLU), parameters `q1.*` and `q2.*`; for
/// discrete actions `Q_k(s, .) = MLP_k(s)`, one output per action.
#[derive(Clone)]
pub struct TwinQ {
    /// The first Q-network.
    pub q1: engine::Mlp,
    /// The second Q-network.
    pub q2: engine::Mlp,
}

impl TwinQ {
    /// Fresh networks of `input` (`dim(S) + dim(A)`, or `dim(S)`) to `output` (1, or the
    /// number of actions), drawn from `rng` (first `q1`, then `q2`).
    pub fn new(input: usize, hidden: &[usize], output: usize, rng: &mut ChaCha8Rng) -> Self {
        let spec = MlpSpec {
            input,
            hidden: hidden.to_vec(),
            output,
            activation: Activation::Relu,
        };
        let q1 = engine::Mlp::new("q1", &spec, 1.0, rng);
        let q2 = engine::Mlp::new("q2", &spec, 1.0, rng);
        Self { q1, q2 }
    }

    /// An optimiser over both networks.
    pub fn adam(&self, config: crate::nn::AdamConfig) -> engine::Adam {
        engine::Adam::for_nets(&[&self.q1, &self.q2], config)
    }

    /// Every parameter of both, in the optimiser's order.
    pub fn params_mut(&mut self) -> Vec<&mut [f32]> {
        let mut p = self.q1.params_mut();
        p.extend(self.q2.params_mut());
        p
    }

    /// Polyak averaging towards `src` (see [`engine::Mlp::polyak_from`]).
    pub fn polyak_from(&mut self, src: &TwinQ, tau: f64) {
        self.q1.polyak_from(&src.q1, tau);
        self.q2.polyak_from(&src.q2, tau);
    }
}

/// Tensors `{name}/q1.*` and `{name}/q2.*`, as the candle twin networks wrote them.
impl Checkpointed for TwinQ {
    fn save(&self, name: &str, ck: &mut Checkpoint) -> Result<()> {
        ck.put(name, &self.q1)?;
        ck.put(name, &self.q2)
    }
    fn restore(&mut self, name: &str, ck: &Restore<'_>) -> Result<()> {
        let (mut q1, mut q2) = (self.q1.clone(), self.q2.clone());
        ck.take(name, &mut q1)?;
        ck.take(name, &mut q2)?;
        (self.q1, self.q2) = (q1, q2);
        Ok(())
    }
}
